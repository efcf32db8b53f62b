# PPO-Lagrangian with a 4-frame stack, residual on the drag-scheduled selection (benchmark v1): as
# rate_residual_v1_lagrangian_stack4.yaml (the learner, the stack, the budget), but the residual adds
# to the plan of configs/policies/scheduled_v1.yaml (agents/policies/scheduled.py: the reel holds to 150 s,
# the energy lost by then picks one member of a 60-schedule family) instead of to one open-loop
# schedule. Why: the two fail on different evaluation seeds (one of them within limits on 162/200),
# and the plan flown with a zero residual at this 10 s control step (its mean over each step, no
# limiter) is already within limits on 43/64 held-out seeds (0.672), against 33/64 (0.516) for
# open_loop_v1 flown the same way (agents.training.ppo.evaluate_vec with a model that always answers 0).
TetherAerocapture-v1:
  residual_policy: scheduled:configs/policies/scheduled_v1.yaml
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
  frame_stack: 4
