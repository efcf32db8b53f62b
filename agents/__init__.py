"""The agents of tether-aerocapture: reel policies, their training and their evaluation.

Rooms, by role:

- :mod:`agents.policies`: everything a user can fly;
- :mod:`agents.training`: PPO (stable-baselines3) and the learned selector's training;
- :mod:`agents.evaluation`: the evaluation table, the ceiling search and the policy registry;
- :mod:`agents.design`: fitting open-loop and drag-scheduled policies to a scenario.

The commands are ``python -m agents.<command>`` or ``tether-agents <command>`` (:mod:`agents.__main__`).
"""
