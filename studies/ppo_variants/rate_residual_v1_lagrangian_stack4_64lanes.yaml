# rate_residual_v1_lagrangian_stack4.yaml with 4x the lanes and 4x the batch (the agents issue's
# "larger batches from the native vector env"): 64 lanes x 128 steps = 8192 samples per update,
# minibatches of 1024, the same 400k steps (so 1/4 of the updates).
TetherAerocapture-v1:
  residual_schedule: configs/policies/open_loop_v1.yaml
  residual_scale: 0.3
  env_kwargs:
    scenario: control_benchmark_v1
    action_mode: rate
    ctrl_dt_s: 10.0
    dispersions: nominal
    observation: measured
    reward_weights: {tension: 5.0, temperature: 10.0}
  n_envs: 64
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
  n_steps: 128               # x 64 lanes = 8192 per update
  batch_size: 1024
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
  lagrangian: {cost_limit: 0.0, lr: 0.01, lambda_init: 0.0, lambda_max: 2.0}
  frame_stack: 4
