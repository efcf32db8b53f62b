dispersions: nominal
model: lumped
sense_time_s: 150.0
feature_every_s: 10
hidden:
- 128
- 128
epochs: 200
learning_rate: 0.001
weight_decay: 0.0001
batch_size: 64
score_clip:
- -1.5
- 2.0
input_components: 16
fallback: configs/policies/npc_v1.yaml
ood_components: 10
max_record_residual: 0.03
max_input_ratio: 2.0
seed: 1
scenario: control_benchmark_v1
library: configs/policies/npc_select_v1.yaml
train_seeds:
- 60
- 500
val_seeds:
- 0
- 60
