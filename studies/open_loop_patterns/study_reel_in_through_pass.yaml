# Study schedule (lumped deployer note): reel in 3 km at 20 m/s through the drag pulse
# (t ~ 200-350 s). rate_m_s versus time_s (s), held flat outside. Works with the default reel.
versus: time_s
command: rate_m_s
points:
  - [0, 0]
  - [199, 0]
  - [200, -20]
  - [350, -20]
  - [351, 0]
