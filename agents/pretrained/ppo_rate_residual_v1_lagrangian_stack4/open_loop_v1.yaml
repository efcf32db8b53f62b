# Best single open-loop reel schedule for control_benchmark_v1, dispersions 'nominal': optimised on training
# seeds 0..59 (38 of 60 within the working limits), never on evaluation seeds.
# Search: 48 structured candidates, then CMA-ES, 8 generations of 8 (112 schedules, 4836 s wall).
# Regenerate: python -m agents.single_schedule --scenario control_benchmark_v1 --dispersions nominal --train-seeds 60 --generations 8 --out configs/policies/open_loop_v1.yaml
versus: time_s
command: rate_m_s
points:
  - [0.0, 0.000]
  - [50.0, 0.000]
  - [100.0, 0.000]
  - [150.0, 0.000]
  - [200.0, 25.000]
  - [250.0, 25.000]
  - [300.0, 25.000]
  - [350.0, 25.000]
  - [400.0, 25.000]
  - [450.0, 25.000]
