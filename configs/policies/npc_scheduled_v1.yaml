# The numerical predictor-corrector (agents/npc.py) on the drag-scheduled selection's plan, benchmark
# v1: npc_v1.yaml's parameters (each with its reason there), but the schedule the corrector biases
# is the member the drag-scheduled table (configs/policies/scheduled_v1.yaml) picks at 150 s from the
# energy lost, instead of the one open-loop schedule; the reel holds until then.
#   python -m agents.evaluate --policy npc:configs/policies/npc_scheduled_v1.yaml --scenario control_benchmark_v1 ...
# Measured on training seeds 0-39 (nominal; in sample for the table, fitted on 0-59): 30/40 within
# limits, against 31/40 for the table's plan alone (scheduled_v1.yaml, its limiter included) and
# 26/40 for npc_v1.yaml. The corrector adds nothing to a plan that already fits the reading: its
# predictor (the dumbbell) is no better a judge of the lumped tether's tension than the table.
# The base: the drag-scheduled table's pick (sense_time_s 150 s there; first_decision_s below
# must not come before it).
base_selection: scheduled_v1.yaml
# Every other parameter as npc_v1.yaml, where each has its reason (measured there with the
# open-loop base):
first_decision_s: 150.0
decision_dt_s: 40.0
bias_range_m_s: 8.0
e_target: 0.99
tension_margin: 0.85
limiter_fraction: 0.85
limiter_gain_m_s: 100.0
n_grid: 5
n_refine: 2
pred_dt_s: 0.4
n_elements: 10
exit_altitude_km: 140.0
horizon_s: 700.0
sensing_altitude_km: 110.0
tension_calibration_tau_s: 10.0
