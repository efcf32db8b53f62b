# npc_select_v1.yaml with the whole 120-member library (2.8x its cost): evaluation seeds (nominal)
# 0.845 [0.788, 0.889], 1973 s on 2 cores (before BatchFlyer stopped re-flying finished lanes);
# npc_select_v1.yaml, with 40 of the members, 0.840 (paired +1 / -2).
#   python -m agents.evaluate --policy npc:configs/policies/npc_select_v1_full.yaml --scenario control_benchmark_v1 ...
# Each parameter with its reason; chosen on training seeds 0-59 (never the evaluation seeds).
method: identify_select
# The library the predictor flies: every member of the late-acting study (60 hand-made schedules and
# the 60 per-seed optima of training seeds 0-59, each held until 150 s). With the fitted draw the
# pick is within limits on 51/60 training seeds, which is every seed some member can fly, and 51/60
# again with each seed's own optimum left out (the evaluation seeds have none). A library cut by
# greedy cover on one half of the training seeds keeps 24-26/30 of the other half's 26 and 25
# coverable seeds at 20 members, all at 40: the cost is linear in members, the coverage is not.
library: scheduled_optima_study.json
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
