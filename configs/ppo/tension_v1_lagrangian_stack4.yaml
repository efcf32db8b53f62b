# PPO-Lagrangian with a 4-frame stack in TENSION mode on benchmark v1 (control_benchmark_v1): the
# agent commands the tension at the orbiter (action -1..1 -> 0..breaking strength); the reel's
# tension servo pays out above the command and reels in below it (tether_env/physics/deployer.py).
# Everything else as rate_residual_v1_lagrangian_stack4.yaml (the shipped rate agent), so the two
# modes are compared on the same learner: the Lagrangian multiplier on info["cost"]
# (agents/lagrangian.py), the last 4 observations (40 s at 10 s control), 400k steps.
# No residual: a residual adds to a rate schedule; in tension mode the action is the setpoint itself.
# log_std_init -1.0: exploration of +-0.37 x half the strength around the mean command, as v0's
# tension agent (configs/ppo/tension_lumped_limits.yaml).
TetherAerocapture-v1:
  env_kwargs:
    scenario: control_benchmark_v1
    action_mode: tension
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
  n_eval_episodes: 64
  eval_seed_base: 900000000  # held out; below tether_env.envs.EVAL_SEED_BASE
  checkpoint_freq: 100000
  lagrangian: {cost_limit: 0.0, lr: 0.01, lambda_init: 0.0, lambda_max: 2.0}
  frame_stack: 4
