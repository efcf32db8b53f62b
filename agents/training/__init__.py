"""How the learned policies are trained: PPO with stable-baselines3 (:mod:`agents.training.ppo`, the
``python -m agents.train`` command) with its Lagrangian cost penalty (:mod:`agents.training.lagrangian`),
dispersion-set curriculum (:mod:`agents.training.curriculum`) and residual bases; and the learned
selector (:mod:`agents.training.select`, ``python -m agents.train_select``)."""
