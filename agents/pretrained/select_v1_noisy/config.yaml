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
fallback: null
ood_components: 10
max_record_residual: null
max_input_ratio: null
seed: 2
scenario: control_benchmark_v1
library: configs/policies/npc_select_v1.yaml
train_seeds:
- 60
- 500
val_seeds:
- 0
- 60
noise_augment:
  level: 1.0
  copies: 4
  sigmas:
    specific_energy_J_kg: 50.0
    probe_altitude_m: 100.0
    tension_reel_N: 10.0
    temperature_max_K: 2.0
    cm_radius_m: 100.0
    radial_velocity_m_s: 0.05
