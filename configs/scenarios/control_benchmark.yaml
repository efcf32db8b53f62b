# Control benchmark: the default scenario of the Gymnasium environments (TetherAerocapture-v0,
# lumped model; TetherAerocaptureDumbbell-v0). A case where closed-loop reel control has something
# to win. Numbers from the environment (lumped, ctrl_dt_s 1 s; tests/envs/test_benchmark_scenario.py),
# measured with the drag area of the unstrained element (docs/physics.md; the earlier numbers, with
# the stretched length, are in git history):
#   * the passive tether (reel held) escapes: e_final 1.0065 (dumbbell 1.0029);
#   * the open-loop reel schedule tether_env.envs.open_loop.CONTROL_BENCHMARK_SCHEDULE captures the
#     nominal case into a bound orbit within every working limit: e_final 0.9862, apoapsis 4.99e5 km
#     (inside Mars's sphere of influence, 5.77e5 km), peak tension 6.60 kN (limit 6.81), peak
#     temperature 1442 K (limit 1500), no constraint cost, return 11.0;
#   * under dispersions="nominal", on the first 100 evaluation seeds (tether_env.envs.EVAL_SEEDS),
#     the same schedule captures into a bound orbit without snapping on 43 (escaped 35, snapped 8,
#     captured but not bound 14) and stays within all working limits on 6; the passive tether
#     succeeds on 36 (15 within limits). The dumbbell: schedule 54 (2), passive 39 (25).
# How it was chosen:
#   1. Strength. docs/physics.md: the paper tether (2.4 GPa x 1.70 mm^2 = 4.08 kN) cannot carry the
#      ~6 kN that the capture impulse needs, with or without reeling, so the strength is raised (not
#      the diameter: a thicker tether drags more) to 5.0 GPa = 8.51 kN, working limit 80 % = 6.81 kN.
#      The passive pass peaks at 6.13 kN: the limit leaves some, not much, room for more braking.
#   2. Entry corridor. The passive e_final climbs ~0.026 per 1e-4 of approach eccentricity (~6 m of
#      periapsis radius). Differential evolution over 10-knot reel-speed schedules (+-20 m/s) lowers
#      e_final by ~0.02 at most within the working limits: at eccentricity 1.5693 the best reaches
#      0.9933 (not bound); at paper_calibrated's 1.56925428 it reaches 0.985 (bound, e < ~0.988).
#      So the approach is paper_calibrated's: passive escapes, a good schedule captures, narrowly.
#      (Steps 2-4 were measured with the stretched drag area; the choice still holds, see above.)
#   3. Dispersions (tether_env/dispersions.py, "nominal"): the passive e_final moves ~0.0033 per
#      percent of density, and the density's lognormal sigma 0.15 gives sigma_e ~ 0.05, far more
#      than the schedule's margin: thin atmospheres escape, dense ones overload or snap the tether.
#      A closed-loop reel that senses the deceleration (tension) can pay out or reel in to adapt.
#   4. Thermal model on with xi = 1e-5 (paper_thermal's thermo-elastic case). The lumped pass peaks
#      at ~1430 K (the hottest element; the dumbbell's mean is ~1120 K), so a working limit of
#      1500 K binds for schedules that dip the probe deeper.
#   5. 20 beads instead of the paper's 30: passive e_final 1.0065 vs 1.0053, peak tension 6125 vs
#      6134 N, peak temperature 1426 vs 1435 K, at about half the cost per step.
#   6. Step: the project default (integrator.step_fraction 0.75, capped at max_dt_s 0.1 s: 10 RK4
#      substeps per 1 s control step) gets e_final to 1e-6, but the tension peaks, which the
#      constraint is about, come out low by the numerical damping of the highest axial modes: for
#      the shipped schedule 6599 N against 6639 N at step_fraction 0.125 (0.25: 6603 N), for a
#      harsher one 3 %. The shipped schedule stays 2.5 % below the limit even converged; for
#      final evaluations of a policy near the limit, fly overrides={"integrator.step_fraction": 0.125}.
base: paper_calibrated.yaml
name: control_benchmark
tether:
  ultimate_strength_GPa: 5.0       # strength 5.0 GPa x 1.70 mm^2 = 8.51 kN (paper: 2.4 GPa, 4.08 kN)
thermal:
  enabled: true
  expansion_coefficient_per_K: 1.0e-5   # the paper's thermo-elastic case (Fig. 15: "10e-6")
deployer:
  total_length_km: 30.0            # 21.046 km deployed + 8.954 km stowed: room to pay out
  min_length_km: 2.0
  max_speed_m_s: 20.0              # SEDS-1 / YES2 class reel (tether_env/physics/deployer.py)
  max_acceleration_m_s2: 0.5       # keeps reel steps from ringing the ~30 s longitudinal mode
model:
  kind: lumped                     # the environment id sets the model (lumped or dumbbell)
  n_masses: 20                     # paper: 30 (see 5.)
mission:
  target_apoapsis_km: null         # any orbit bound inside the sphere of influence
  tension_limit_fraction: 0.8      # working tension limit 6.81 kN (the tether snaps at 8.51 kN)
  temperature_limit_K: 1500.0      # working limit; the tether melts at 2800 K
  slack_tension_N: 1.0
  tension_check: control_step      # v0 as it was: the limits read the tension at the control steps' ends
                                   # (v1 reads every integration step's: docs/physics.md section 8)
run:
  output_dt_s: 1.0                 # the environment's default control step
  max_time_s: 1200.0               # the pass is over (back at the initial radius) by ~600 s
