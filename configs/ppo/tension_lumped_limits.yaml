# PPO, TENSION mode, lumped tether: the agent commands the tension at the orbiter (action -1..1 ->
# 0..breaking strength, 0 -> half the strength); the reel's tension servo pays out above the command
# and reels in below it (tether_env/physics/deployer.py). Same reward weights as
# rate_lumped_limits.yaml (tension 5, temperature 10: an over-limit capture scores below an escape).
# log_std_init -1.0: exploration of +-0.37 x 4.25 kN around the mean command.
TetherAerocapture-v0:
  env_kwargs:
    scenario: control_benchmark
    action_mode: tension
    ctrl_dt_s: 10.0
    dispersions: nominal
    observation: measured
    reward_weights: {tension: 5.0, temperature: 10.0}
  n_envs: 16
  n_timesteps: 500000
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
    log_std_init: -1.0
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
  n_eval_episodes: 128
  eval_seed_base: 900000000  # held out; below tether_env.envs.EVAL_SEED_BASE
  checkpoint_freq: 100000
