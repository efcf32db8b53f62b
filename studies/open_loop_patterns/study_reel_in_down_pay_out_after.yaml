# Study schedule (lumped deployer note): reel in 3 km at 20 m/s on the way down (t = 0-150 s),
# pay it back out after periapsis (t = 300-450 s). rate_m_s versus time_s (s), held flat outside.
versus: time_s
command: rate_m_s
points:
  - [0, -20]
  - [150, -20]
  - [151, 0]
  - [299, 0]
  - [300, 20]
  - [450, 20]
  - [451, 0]
