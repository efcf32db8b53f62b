# The identify-and-select predictor-corrector (agents/npc_select.py) for benchmark v1:
#   python -m agents.evaluate --policy npc:configs/policies/npc_select_v1.yaml --scenario control_benchmark_v1 ...
# At 150 s it fits the episode's draw to the measurements taken so far, flies each library member on
# the on-board lumped model with that draw, and flies the best predicted. Each parameter with its
# reason; chosen on training seeds 0-59 (never the evaluation seeds). Evaluation seeds (nominal):
# 0.840 [0.783, 0.884], paired against the late optimum +37 / -0; gram 0.515 (every seed falls back to
# npc_v1.yaml, below), studies/npc_select/.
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
# The residuals' weights (what one unit of misfit is worth, SI). The environment's measurements are
# noise free; these only balance the quantities against each other (about 1e-4 of each one's
# change over the record).
measurement_sigmas:
  specific_energy_J_kg: 0.05
  probe_altitude_m: 1.0
  tension_reel_N: 0.5
  temperature_max_K: 0.05
  cm_radius_m: 1.0
  radial_velocity_m_s: 0.01
# Model validation: where the fitted draw does not explain the record (rms of the weighted residuals
# above max_misfit_rms) the on-board model is not the truth and its predictions are not trusted; the
# fallback flies instead (it has seen every measurement from the start, and was told the hold sent).
# With the simulator as the model and noise-free measurements the misfit is 0.02-0.60 on nominal
# training seeds 0-29, and 139-2,300 on `gram` training seeds 60-81 (fitted-model density
# perturbations: one scale cannot describe an altitude-varying density); 10 sits far from both.
# Measured before the gate, on the gram evaluation tier this file's fit-and-select flew 0.355, barely
# above passive (0.345): its failures over the limits, the deeper atmosphere denser than the fit.
max_misfit_rms: 10.0
# The fallback: the dumbbell predictor-corrector on the late optimum (npc_v1.yaml: nominal 0.670,
# gram 0.515), which estimates one density scale online and corrects for it as the pass goes on.
fallback: npc_v1.yaml
