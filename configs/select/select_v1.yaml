# The learned selector (agents/learned_select.py) for benchmark v1, trained by
#   python -m agents.train_select --config configs/select/select_v1.yaml --out agents/pretrained/select_v1
# Each key with its reason.
scenario: control_benchmark_v1
dispersions: nominal        # the main tier (trained on); gram is evaluated, never trained on
model: lumped
# The library: npc_select_v1's 40 members (the late-acting study's schedules in greedy-cover order),
# so that the network learns the choice the identify-and-select policy makes by simulation.
library: ../policies/npc_select_v1.yaml
sense_time_s: 150.0         # every member holds the reel until then (as npc_select)
# Training seeds 60-499 (flown: every member on every seed), validation 0-59 (the seeds the
# library and npc_select were chosen on; the held-out curve); the evaluation seeds are never seen.
# Why 440: in a study the validation rate reached the library's bound (51/60) from ~300
# training seeds on, and 500 seeds fly in ~27 min on 2 cores (the issue's 30 min for training).
train_seeds: [60, 500]
val_seeds: [0, 60]
feature_every_s: 10         # the record every 10 s: 15 points x 6 measurements = 90 inputs
input_components: 16        # the network sees the leading 16 principal components of the features, whitened
hidden: [128, 128]
epochs: 200
learning_rate: 0.001
weight_decay: 0.0001
batch_size: 64
score_clip: [-1.5, 2.0]     # the order near the limits matters, not how far past them a member fails
# Out of distribution: the records of the training tier lie on a thin manifold (eight dispersed
# numbers make the 90 features); a record whose standardised features sit off the training records'
# first 10 principal components by more than max_record_residual (rms) is not one the network has
# learned, and npc_v1 (the main job's predictor-corrector) flies instead. 0.03: 4x the largest
# residual of the training seeds (0.007), a quarter of the smallest of 60 Mars-GRAM training seeds
# (0.12; gram is never trained on, and its evaluation seeds were not looked at to set this).
fallback: ../policies/npc_v1.yaml
ood_components: 10
max_record_residual: 0.03
# And a bound on the network's inputs: the residual gate sees the leading 10 components, the network
# 16, whose last ones have training spreads of 0.001-0.02 and so, whitened, become large for a record
# the residual still accepts. A record whose whitened input exceeds twice the largest the training
# seeds gave (on any of the 16) is also handed to npc_v1: the network would extrapolate.
max_input_ratio: 2.0
seed: 1
