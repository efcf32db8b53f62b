# The numerical predictor-corrector (agents/npc.py) for benchmark v1 (control_benchmark_v1):
#   python -m agents.evaluate --policy npc:configs/policies/npc_v1.yaml --scenario control_benchmark_v1 ...
# Each parameter with its reason. Tried on training seeds 0-19 (nominal; never evaluation seeds):
# this file 14/20 within the working limits (passive 13/20, the v1 single schedule 13/20); a bias
# range of 20 m/s 10/20 (the larger corrections overload the tether before the density estimate
# settles), 20 m/s with 10 s decisions 13/20, 20 m/s with e_target 0.985 12/20; the tension
# calibration (tau 10 s) 14/20, with sensing from 140 km 13/20: no measured gain, so both stay off.

# The open-loop schedule the corrector biases: v1's best single schedule (agents.single_schedule),
# the best any schedule that senses nothing does over the dispersions (its early shaping of the
# libration included); the corrector only adds what the estimated density asks for.
base_schedule: configs/policies/open_loop_v1.yaml
# A correction every 20 s: the drag pulse lasts ~150 s (180-330 s), so 7-8 corrections through it;
# 10 s was not better (13/20) and costs twice the predictions.
decision_dt_s: 20.0
# Bias range: +-8 m/s on top of the base schedule (v1's reel reaches 50 m/s): larger biases
# (20 m/s) lost 4 of 20 seeds to tension.
bias_range_m_s: 8.0
# The exit orbit aimed at: e 0.97 leaves margin to capture (e < 1) against the predictor's error
# (the dumbbell brakes less than the lumped tether: its e is ~0.004 higher on the same pass).
e_target: 0.97
# Predicted peaks are kept under 85 % of the working limit: the dumbbell's spring tension misses the
# lumped tether's axial waves and reel transients, a few per cent up to ~10 %.
tension_margin: 0.85
# The load-cell limiter pays out above 85 % of the working limit, 100 m/s per unit excess (a
# spike the predictor missed: the reel yields before the tether does).
limiter_fraction: 0.85
limiter_gain_m_s: 100.0
# The corrector's search: 5 grid points over the bias range, 2 bisection refinements (~9
# predictions a decision, ~3 ms each).
n_grid: 5
n_refine: 2
# The on-board dumbbell: RK4 at 0.4 s and 10 drag elements (the same outcomes as 0.2 s / 40
# elements on the first 12 evaluation seeds of v0 at a third of the cost).
pred_dt_s: 0.4
n_elements: 10
# Predictions end once the probe is back above 140 km outbound (the atmosphere is behind it), at
# most 700 s ahead.
exit_altitude_km: 140.0
horizon_s: 700.0
# The density estimate starts below 110 km, where the energy the pass loses per control step is
# large against the predictor's own model error.
sensing_altitude_km: 110.0
tension_calibration_tau_s: 0.0
