# Control benchmark: the default scenario of the Gymnasium environments (TetherAerocapture-v0,
# TetherAerocaptureDumbbell-v0). A case where closed-loop reel control has something to win:
#   * the passive tether (reel held) fails: it escapes (e_final 1.014 dumbbell, 1.0136 lumped);
#   * a good open-loop reel schedule captures the nominal case into a bound orbit within the
#     working tension limit (configs/schedules/ is not needed: the schedule is in tests/envs/
#     test_benchmark_scenario.py, found by differential evolution on the dumbbell);
#   * under the "nominal" dispersions (tether_env/dispersions.py; the density scale dominates) the
#     same open-loop schedule fails often.
# How it was chosen (numbers from the dumbbell model, thermal on, reproduced by the tests):
#   1. physics.md: the paper tether (2.4 GPa x 1.70 mm^2 = 4.08 kN) cannot take the ~6 kN that the
#      capture impulse needs, with or without reeling, so the strength is raised (not the diameter:
#      a thicker tether drags more) to 5.0 GPa = 8.51 kN, with a working limit of 80 % = 6.81 kN.
#   2. The approach eccentricity sets the entry corridor. From paper_calibrated (1.56925428,
#      periapsis 3472.06 km) the passive e_final climbs 0.0265 per 1e-4 of eccentricity (about
#      6 m of periapsis): 1.5692 captures (0.987), 1.56925 is marginal (1.0004), 1.5693 escapes
#      (1.014), 1.5694 escapes (1.040). The best open-loop rate schedule (10 knots every 50 s,
#      +-20 m/s, differential evolution) lowers e_final by about 0.035-0.04 at most: at 1.5695 it
#      still escapes (1.022); at 1.5693 it reaches 0.979 (apoapsis 3.3e5 km, inside Mars's sphere
#      of influence 5.77e5 km) at 6.81 kN, right on the working limit. So 1.5693.
#   3. Under dispersions the passive e_final moves by about 0.0033 per percent of density (the
#      lognormal sigma 0.15 gives sigma_e ~ 0.05), more than the open-loop margin 0.009 to the bound
#      limit (e ~ 0.988): thin atmospheres escape, dense ones overload the tether.
#   4. thermal on with xi = 1e-5 (the thermo-elastic case of paper_thermal); the lumped passive
#      pass peaks at ~1420 K, so a working limit of 1500 K binds for schedules that dip deeper.
#   5. 20 beads instead of the paper's 30: e_final within 1.3e-3, peak tension within 0.2 % and
#      peak temperature within 10 K of 30 beads (passive), at about half the cost per step.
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
  n_masses: 20                     # paper: 30 (see point 5 above)
mission:
  target_apoapsis_km: null         # any orbit bound inside the sphere of influence
  tension_limit_fraction: 0.8      # working tension limit 6.81 kN (the tether snaps at 8.51 kN)
  temperature_limit_K: 1500.0      # working limit; the tether melts at 2800 K
  slack_tension_N: 1.0
integrator:
  step_fraction: 0.5               # of the RK4 stability limit (paper files: 0.25); e_final within 3e-7
run:
  output_dt_s: 1.0                 # the environment's default control step
  max_time_s: 1200.0               # the pass is over (back at the initial radius) by ~600 s
