# PPO-Lagrangian on benchmark v1 (agents/lagrangian.py, the Safety-Gymnasium practice): as
# rate_residual_v1.yaml (a +-15 m/s residual on configs/policies/open_loop_v1.yaml, 10 s control,
# limit-weighted reward), and the learner's reward also loses lambda x info["cost"] (seconds over a
# working limit), lambda raised by dual ascent while the episodes' mean cost exceeds the budget of 0 s.
# lr 0.01 per second of mean excess per rollout (an episode's cost is tens of seconds early on);
# lambda_max 2: a 10 s step over a limit then costs 20, twice the capture bonus (reward_weights
# capture 10), so no violation is worth a capture at the cap. With a budget of 0 s the multiplier can
# only rise (a hard constraint): it reached the cap within the first 50k steps of every seed.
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
  lagrangian: {cost_limit: 0.0, lr: 0.01, lambda_init: 0.0, lambda_max: 2.0}
