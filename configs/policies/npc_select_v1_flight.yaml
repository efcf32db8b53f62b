# The identify-and-select predictor-corrector for benchmark v1 with flight-like sensors
# (agents.evaluate --sensor-noise flight; tether_env/envs/sensors.py): npc_select_v1.yaml with one
# change, its residual weights, which are the sensors' own one-sigmas instead of the noise-free
# balancing weights (~1e-4 of each signal). With the noise-free weights a noisy record reads a misfit
# of ~500 and the gate hands every seed to the fallback; with these the misfit reads ~1, as a fit to
# white noise of known sigma should (agents.select_noise --npc-select 40: 33/40 within limits on the
# first 40 evaluation seeds with the noise, against 34/40 noise free and 23/40 with the file's
# weights).
#   python -m agents.evaluate --policy npc:configs/policies/npc_select_v1_flight.yaml --scenario control_benchmark_v1 --sensor-noise flight ...
method: identify_select
# The library: the late-acting study's members (60 hand-made schedules and the 60 per-seed optima of
# training seeds 0-59, each held until 150 s). With the fitted draw, picking among all 120 is within
# limits on 51/60 training seeds, every seed some member can fly, and 51/60 again with each seed's
# own optimum left out (an evaluation seed has none).
library: scheduled_optima_study.json
# 40 of them, in greedy-cover order on training seeds 0-59 with each seed's own optimum left out: each
# next member the one within limits on the most seeds not yet covered (ties: on the most seeds). Why
# 40: cross-validated on halves of the training seeds (the order built on one half, counted on the
# other), 3 members cover 24/26 and 21/25 of the coverable seeds, 20 members 26/26 and 24/25, 40 all
# of both; the cost is linear in members, the coverage is not. On the evaluation seeds 0.840 against
# 0.845 for all 120 (npc_select_v1_full.yaml; paired +1 / -2) at 696 s against 1973 s on 2 cores.
members: [84, 64, 66, 69, 5, 79, 91, 67, 78, 95, 96, 99, 116, 3, 4, 72, 85, 103, 104, 2, 62, 83, 90, 98, 105, 109, 112, 117, 6, 24, 25, 26, 27, 61, 63, 74, 81, 87, 94, 23]
# The fit at 150 s: every library member holds the reel until then, and by then the pass has lost
# ~4,300 J/kg of specific energy (the density and drag coefficients are in the record).
identify_time_s: 150.0
# Three Gauss-Newton iterations from the nominal draw: on training seeds 0-59 the third moves the
# estimate by at most 0.03 prior sigmas (the second by up to 3). After them the density scale, entry
# radius, libration and emissivity sit within 0.002 sigmas of the truth (rms), the drag coefficients
# within 0.13 (probe) and 0.35 (orbiter, tether: they trade against each other) sigmas.
iterations: 3
# The finite-difference step of the Jacobian, in prior sigmas: small against the draws' spread,
# large against the integration's round-off.
fd_step_z: 0.1
# The residuals' weights (what one unit of misfit is worth, SI): the flight-like sensors' one-sigmas
# (tether_env.envs.sensors.FLIGHT_SIGMAS), so that the misfit is the noise's chi (~1 on a nominal
# record).
measurement_sigmas:
  specific_energy_J_kg: 50.0
  probe_altitude_m: 100.0
  tension_reel_N: 10.0
  temperature_max_K: 2.0
  cm_radius_m: 100.0
  radial_velocity_m_s: 0.05
# Model validation, recalibrated for these weights: the misfit is the rms of ~900 residuals
# (150 s x 6 measurements) in units of the noise's sigma, ~1 where the model explains the record,
# with a sampling sd of ~1/sqrt(2 x 900) = 0.024. On training seeds 0-29 with the flight noise
# (the fit alone, reel held): nominal 0.939-1.035 (median 0.998), gram 0.967-1.38 (median 1.094,
# 20 of 30 above 1.05). With the noise-free file's gate of 10 every gram evaluation seed passed and
# the fit-and-select flew 0.370 there (passive 0.345, npc_v1 0.505). 1.05, ~2 sd above 1, passes
# every nominal training seed and hands two thirds of the gram ones to the fallback.
max_misfit_rms: 1.05
# The fallback: the dumbbell predictor-corrector on the late optimum (npc_v1.yaml: nominal 0.670,
# gram 0.515), which estimates one density scale online and corrects for it as the pass goes on.
fallback: npc_v1.yaml
