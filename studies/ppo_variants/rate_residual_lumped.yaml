# Residual PPO, rate mode, lumped tether: the action corrects the open-loop-optimized schedule
# (residual RL; the plain agent of rate_lumped.yaml learns the whole profile from scratch and, in
# 100k steps, stays below the open loop). residual_scale 0.5: +-10 m/s around the schedule.
# Provenance: SB3 / rl-baselines3-zoo PPO defaults for short continuous-control episodes
# (Pendulum/MountainCarContinuous-class: small MLP, tanh, gae 0.95), sized for a 2-core machine:
# ctrl_dt_s 10 s gives ~60 decisions per pass (the reel's 0.5 m/s^2 limit takes 40 s to go from
# -20 to +20 m/s, so finer steps add little authority) and 0.16 s of simulation per episode.
# Dispersions "nominal" in training: the agent must learn to read the atmosphere, since the
# open-loop schedule already solves the nominal case.
TetherAerocapture-v0:
  env_kwargs:
    scenario: control_benchmark
    action_mode: rate
    ctrl_dt_s: 10.0
    dispersions: nominal
    observation: measured
  residual_schedule: configs/policies/open_loop_optimized.yaml
  residual_scale: 0.5
  n_envs: 16
  n_timesteps: 100000        # ~9 min wall on 2 shared cores (~190 steps/s with PPO updates)
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
    log_std_init: -1.0         # start close to the open loop (std 0.37 x 10 m/s)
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
  eval_freq: 20000
  n_eval_episodes: 64
  eval_seed_base: 900000000  # held out; below tether_env.envs.EVAL_SEED_BASE
  checkpoint_freq: 100000
