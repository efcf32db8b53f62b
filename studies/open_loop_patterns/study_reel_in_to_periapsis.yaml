# Study schedule (lumped deployer note): reel in at 5 m/s from the start to periapsis (t ~ 262 s),
# then hold. rate_m_s versus time_s (s), held flat outside.
versus: time_s
command: rate_m_s
points:
  - [0, -5]
  - [260, -5]
  - [261, 0]
