# Control benchmark v1: the default scenario of TetherAerocapture-v1 / TetherAerocaptureDumbbell-v1.
# Built so that closed-loop reel control has measured room: on the 200 evaluation seeds of the main
# tier (dispersions "nominal") the per-seed ceiling (agents.evaluation.ceiling: the best schedule with the draw
# known) must be >= 92 % within the working limits while the passive tether is <= 55 % and the best
# single open-loop schedule <= 70 %. Measured numbers: configs/ceiling/ and the README.
# What changes from control_benchmark (v0) and why:
#   1. Entry: approach eccentricity 1.5691 (v0: paper_calibrated's 1.56925428): a periapsis ~8 m
#      lower. v0's nominal case sat at the corridor's edge (passive escapes; half of the density
#      draws escape however the reel is flown); the deeper entry centres the density window the
#      reel can correct (ln-density about -0.23 .. +0.21 at v0's reel, wider at v1's) on the nominal
#      atmosphere.
#   2. Reel: top speed 50 m/s (v0: 20 m/s, a SEEDS-1/YES2-class deployer). Braking authority comes
#      from how much tether the reel moves during the ~100 s drag pulse; 50 m/s is an aggressive
#      but mechanically plausible capstan (surface speed of a 0.3 m capstan at ~3200 rpm), still
#      acceleration-limited at 0.5 m/s^2 (a step in speed would ring the ~30 s longitudinal mode).
#      Stowed length: 40 km in all (18.95 km stowed, riding on the orbiter: docs/physics.md),
#      enough for full pay-out through the pass.
#   3. Tether and margin: the same 5 GPa tether as v0 (8.51 kN; the paper's 2.4 GPa tether cannot
#      carry the capture impulse, docs/physics.md), with the working limit at 90 % of the breaking
#      strength (v0: 80 %): a 1.11 safety factor on a single-use tether for one pass, where the
#      tension is measured at the reel (the load cell) and the servo can act on it.
#   4. Dispersions: v0's "nominal" set (entry 0.2 km, libration 1 deg / 1 %, drag coefficients 5 %,
#      emissivity +-0.05, xi 1e-6/K) with the density's lognormal sigma 0.10 (v0: 0.15): the 1-sigma
#      scatter of Mars-GRAM's own density at the altitudes the probe flies through (sigma of
#      ln(rho / mean) 0.085 at 60 km, 0.13 at 70 km, tether_env/data/mars_gram), i.e. a mission that
#      knows its arrival season and local time and carries the atmosphere's weather as its
#      uncertainty. At 0.15 the ceiling was 0.835 (the feasible ln-density window, about -0.20 ..
#      +0.22, is +-1.4 sigma there): no policy could be told apart from another above that. Tiers
#      "hard" (sigma 0.25, entry 0.5 km) and "gram" (Mars-GRAM altitude-varying profiles) are
#      tabulated beside it.
#   5. Step: integrator.step_fraction 0.125 (v0: the project default 0.75, capped at 0.1 s). RK4
#      near its stability limit damps the tether's highest axial modes, so the default step
#      under-reads the tension peaks that the working limit is about (2.6 % on a hold-then-pay-out
#      schedule at 25 m/s, 3.8 % on a pay-out-then-reel-in one). The environment checks the limit on
#      the control step's peak over every integration step (docs/physics.md, section 8): read only
#      at the 1 s control steps, optima hid spikes up to 6 % above the sampled maximum. At 0.125
#      (dt 0.017 s, 59 RK4 substeps per 1 s control step) the peaks read within 0.4 % of 0.03125
#      (0.25: up to 3.5 % low); tests/envs/test_benchmark_v1.py re-flies such schedules at 0.03125,
#      and the ceiling tool re-flies every per-seed optimum there and reports the ratio. It costs
#      ~6x v0's step.
base: control_benchmark.yaml
name: control_benchmark_v1
approach:
  eccentricity: 1.5691             # slightly deeper than paper_calibrated's 1.56925428 (see 1.)
deployer:
  total_length_km: 40.0            # 21.046 km deployed + 18.954 km stowed (see 2.)
  max_speed_m_s: 50.0              # see 2.
  max_acceleration_m_s2: 0.5
mission:
  tension_limit_fraction: 0.9      # working tension limit 7.66 kN (the tether snaps at 8.51 kN), see 3.
  tension_check: peak              # the limits read every integration step's tension (see 5.)
integrator:
  step_fraction: 0.125             # converged tension peaks (see 5.)
  thermal_dt_s: 0.25               # heat fluxes once per 0.25 s (the project default, pinned here): every
                                   # ceiling verdict revalidated under it (docs/physics.md section 7)
dispersion:
  density_sigma_ln: 0.10           # the main tier's density scatter (see 4.)
