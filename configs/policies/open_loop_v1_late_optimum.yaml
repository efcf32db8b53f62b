# The best single open-loop schedule of a drag-scheduled study (agents/fit_scheduled.py): of its 120 members,
# the one flown within limits on the most training seeds: 42/60 (seeds 0..59, never evaluation seeds);
# member 84, the late-acting optimum of training seed 24.
# Regenerate: python -m agents.fit_scheduled --train-seeds 60 --study configs/policies/scheduled_optima_study.json --best-member-out configs/policies/open_loop_v1_late_optimum.yaml
versus: time_s
command: rate_m_s
points:
  - [0.0, 0.0]
  - [50.0, 0.0]
  - [100.0, 0.0]
  - [150.0, 0.0]
  - [200.0, 12.444308396137545]
  - [250.0, 6.470735607439204]
  - [300.0, 19.456506410539948]
  - [350.0, 18.829172424525392]
  - [400.0, 5.153376067960612]
  - [450.0, -8.474863038802011]
