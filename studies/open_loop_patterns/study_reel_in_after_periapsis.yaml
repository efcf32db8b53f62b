# Study schedule (lumped deployer note): hold until periapsis (t ~ 262 s), then reel in 3 km at
# 20 m/s. rate_m_s versus time_s (s), held flat outside. Works with the default reel (nothing stowed).
versus: time_s
command: rate_m_s
points:
  - [0, 0]
  - [264, 0]
  - [265, -20]
  - [415, -20]
  - [416, 0]
