# Study schedule (lumped deployer note, issue 4 item 2): pay out 3 km early on the way down, reel
# in after periapsis. Commanded reel speed (m/s, + = pay out) versus time since the start (s),
# piecewise linear, held flat outside the points. Needs spare tether: --set deployer.total_length_km=30.
versus: time_s
command: rate_m_s
points:
  - [0, 20]
  - [150, 20]
  - [160, 0]
  - [270, 0]
  - [280, -20]
  - [430, -20]
  - [440, 0]
