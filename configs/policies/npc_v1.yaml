# The numerical predictor-corrector (agents/npc.py) for benchmark v1 (control_benchmark_v1):
#   python -m agents.evaluate --policy npc:configs/policies/npc_v1.yaml --scenario control_benchmark_v1 ...
# Each parameter with its reason. Chosen on training seeds 0-39 (nominal; never evaluation seeds),
# within the working limits: this file 29/40 (26/40 on the open_loop_v1 base, 20/40 before
# first_decision_s and decision_dt_s 40, below); passive 22/40, the v1 single schedule 24/40, the
# late optimum alone (its base) 42/60 on seeds 0-59, where this file flies 41/60. Tried:
# v0's parameters on the v1 schedule (e_target 0.97, no calibration) 17/40 (it over-brakes: e ~0.94,
# and the tether goes over its limit); e_target 0.99 19/40; 0.99 with margin and limiter at 0.8 of
# the working limit 14/40; this file with a 4 m/s bias range 16/40; on seeds 0-19, a 20 m/s bias
# range 10/20 and sensing from 140 km 13/20 (against 14/20 for v0's parameters). With corrections
# every 20 s from t = 0 it stayed below passive; its failures are tension (over_limits), the
# dumbbell predictor missing the lumped tether's peaks (agents/npc.py, issue notes).

# The open-loop schedule the corrector biases: the best single schedule known for v1, the late-acting
# optimum of training seed 24 (open_loop_v1_late_optimum.yaml: hold to 150 s, 6-19 m/s through the
# pulse, reel in after 400 s; 42/60 training seeds alone). On training seeds 0-59 this file flies 41/60
# on it against 36/60 on open_loop_v1.yaml (the search's hold-ramp-hold schedule, 25 m/s from
# 200 s, this file's earlier base): 29/40 + 12/20 against 26/40 + 10/20. The corrector
# only adds what the estimated density asks for.
base_schedule: open_loop_v1_late_optimum.yaml
# The first correction at 150 s, when the base schedule's reel starts to move: before it the reel
# holds, and the density estimate (from 110 km down) has barely started, so earlier predictions only
# re-fly the prior. Decisions before 150 s were 36 % of the predictions and the longest ones (the
# whole pass ahead); with them 20/40 at 0.73 CPU-s an episode, without them 20/40 at 0.45 s (training
# seeds 0-39, 2 busy cores, the episode's own physics included).
first_decision_s: 150.0
# A correction every 40 s from then on: 150, 190, ..., 4-5 corrections through the drag pulse
# (~180-330 s). On training seeds 0-39 with the first at 150 s: every 20 s 20/40, 30 s 18/40, 40 s
# 26/40 (0.35 CPU-s an episode, 70 predictions), 50 s 24/40, 60 s 23/40; 40 s with a 3-point grid
# 25/40. The spread (18-26) is that of 40 seeds (+-3); fewer corrections do not lose the pass, and
# each costs a fifth of the episode's physics. Before this file set a first decision, every 20 s
# from t = 0 (20/40), 10 s (13/20).
decision_dt_s: 40.0
# Bias range: +-8 m/s on top of the base schedule (v1's reel reaches 50 m/s): 20 m/s lost 4 of 20
# seeds to tension, 4 m/s 4 of 40 to too little correction.
bias_range_m_s: 8.0
# The exit orbit aimed at: e 0.99, just bound with a margin against the predictor's error; every
# bit of braking beyond capture costs tension (v0's 0.97 over-brakes v1's deeper pass: 17/40).
e_target: 0.99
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
# The on-board dumbbell: RK4 at 0.8 s and 5 drag elements. On training seeds 0-59 every verdict is
# the one of 0.4 s / 10 elements (this file's earlier setting, chosen as the same outcomes
# as 0.2 s / 40 elements on v0), at 0.25 CPU-s an episode against 0.33 (the episode's own physics,
# ~0.175 s, included): the predictions are the npc's cost, and these do not move its choices.
pred_dt_s: 0.8
n_elements: 5
# Predictions end once the probe is back above 140 km outbound (the atmosphere is behind it), at
# most 700 s ahead.
exit_altitude_km: 140.0
horizon_s: 700.0
# The density estimate starts below 110 km, where the energy the pass loses per control step is
# large against the predictor's own model error (from 140 km: 13/20 against 14/20).
sensing_altitude_km: 110.0
# Tension calibration: the measured load-cell tension over the on-board dumbbell's, filtered over
# 10 s, scales the predicted peaks (the dumbbell misses the lumped tether's axial waves): 20/40
# against 19/40 without.
tension_calibration_tau_s: 10.0
