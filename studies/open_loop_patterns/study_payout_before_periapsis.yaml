# Study schedule (lumped deployer note): pay out 3 km at 20 m/s on the way down, then hold.
# rate_m_s versus time_s (s), held flat outside. Needs spare tether: --set deployer.total_length_km=30.
versus: time_s
command: rate_m_s
points:
  - [0, 0]
  - [59, 0]
  - [60, 20]
  - [210, 20]
  - [211, 0]
