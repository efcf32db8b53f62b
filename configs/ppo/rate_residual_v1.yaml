# Residual PPO on benchmark v1: the action corrects v1's best single schedule
# (configs/policies/open_loop_v1.yaml) by up to +-15 m/s (residual_scale 0.3 of the 50 m/s reel);
# otherwise as rate_residual_payout.yaml (limit-weighted reward, 10 s control).
# Tried once (seed 1, 400k steps, 16.5 min on 2 cores): held-out within-limits rate (64 seeds
# 900000000+) 0.48 / 0.52 / 0.44 / 0.58 / 0.58 / 0.62 / 0.59 / 0.59 at 50k..400k, against the single
# schedule 0.58 and passive 0.47 on the same seeds. Not shipped: not flown on the evaluation seeds, one
# training seed (the issue asks for three).
TetherAerocapture-v1:
  residual_schedule: ../policies/open_loop_v1.yaml
  residual_scale: 0.3
  env_kwargs:
    scenario: control_benchmark_v1
    action_mode: rate
    ctrl_dt_s: 10.0
    dispersions: nominal
    observation: measured
    reward_weights: {tension: 5.0, temperature: 10.0}
  n_envs: 16
  n_timesteps: 400000
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
    log_std_init: -1.5
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
  n_steps: 128               # x 16 lanes = 2048 per update (SB3 default)
  batch_size: 256
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  eval_freq: 50000
  n_eval_episodes: 64
  eval_seed_base: 900000000  # held out; below tether_env.envs.EVAL_SEED_BASE
  checkpoint_freq: 100000
