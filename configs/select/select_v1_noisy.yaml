# The learned selector trained on noisy records (agents/learned_select.py): select_v1.yaml with
# noise_augment, the robust variant. The environment's measurements are noise free; select_v1's
# network, trained on them, leans on differences far below any sensor's resolution (its whitened
# principal components amplify them) and picks within limits on 0.55 of the evaluation seeds once
# white noise of 1 % of the flight-like sigmas below is added (python -m agents.select_noise). This
# one learns from 4 noisy copies of every training record at the flight-like sigmas themselves
# (per sample, white): specific energy 50 J/kg (~1 cm/s of velocity knowledge at 4.7 km/s), probe
# altitude and centre-of-mass radius 100 m, load cell 10 N (~0.4 % of the 2.6 kN at 150 s),
# temperature 2 K, radial velocity 5 cm/s. Trained by
#   python -m agents.train_select --config configs/select/select_v1_noisy.yaml --out agents/pretrained/select_v1_noisy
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
# No out-of-distribution gate: select_v1's (the rms residual off the training records' principal
# subspace) does not survive the noise. Measured with this network on training seeds 0-59: clean
# nominal records 0.015-0.100 against clean Mars-GRAM ones 0.058-0.81, and with the noise nominal
# 0.36-0.62 against Mars-GRAM 0.39-1.08; a noise-aware test (a fit of the record's systematic
# deviation) would be needed. So this variant flies its pick on every record.
max_record_residual: null
seed: 1
noise_augment:
  level: 1.0
  copies: 4
  sigmas: {specific_energy_J_kg: 50.0, probe_altitude_m: 100.0, tension_reel_N: 10.0, temperature_max_K: 2.0,
           cm_radius_m: 100.0, radial_velocity_m_s: 0.05}
