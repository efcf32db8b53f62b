# Pay out at 5 m/s for the first 100 s (500 m), then hold. The best single member of a 14-schedule
# family on the control benchmark under nominal dispersions (within limits on 19 of the first 100
# evaluation seeds, passive 15; issue 6 note). Base of the residual PPO config rate_residual_payout.
versus: time_s
command: rate_m_s
points:
  - [0, 5]
  - [99.9, 5]
  - [100, 0]
