# Open-loop reel schedule: pay out on the way down, reel in after periapsis.
# Commanded reel speed (m/s, + = pay out) versus time since the start (s), piecewise linear,
# held flat outside the points. Use with: --policy schedule:configs/policies/payout_then_reel_in.yaml
# (needs spare tether on the reel: --set deployer.total_length_km=30).
versus: time_s
command: rate_m_s
points:
  - [0, 0]
  - [60, 10]
  - [200, 10]
  - [260, 0]
  - [300, -10]
  - [420, -10]
  - [480, 0]
