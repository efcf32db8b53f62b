# Study schedule (lumped deployer note): reel in 3 km at 20 m/s on the way down (t = 0-150 s,
# before the drag pulse), then hold. rate_m_s versus time_s (s), held flat outside.
# Works with the default reel (nothing stowed).
versus: time_s
command: rate_m_s
points:
  - [0, -20]
  - [150, -20]
  - [151, 0]
