# Study schedule (lumped deployer note): pay out at 10 m/s while the probe swings down to periapsis
# (t ~ 262 s), then reel in fast after it. rate_m_s versus time_s (s), held flat outside.
# Needs spare tether: --set deployer.total_length_km=30.
versus: time_s
command: rate_m_s
points:
  - [0, 0]
  - [99, 0]
  - [100, 10]
  - [250, 10]
  - [260, -20]
  - [400, -20]
  - [410, 0]
