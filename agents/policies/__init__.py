"""What a user can fly: every reel policy of the agents, behind :class:`tether_env.policies.Policy`.

The names ``python -m agents.evaluate --policy`` and ``tether-aerocapture simulate --policy`` accept
are made by :func:`agents.evaluation.registry.make_policy`; the classes live here:

- :mod:`agents.policies.npc`: the numerical predictor-corrector (``npc``, ``npc:<file.yaml>``);
- :mod:`agents.policies.npc_select`: the predictor-corrector that identifies the draw, then selects;
- :mod:`agents.policies.scheduled`: drag-scheduled schedule selection (``scheduled:<file.yaml>``);
- :mod:`agents.policies.learned_select`: the learned selector (``select:<run dir>``);
- :mod:`agents.policies.ppo`: a trained PPO agent (``ppo:<run dir>``) and the tension set-point;
- :mod:`agents.policies.residual`: the base plans a residual agent corrects;
- :mod:`agents.policies.hold_pick`, :mod:`agents.policies.flyer`, :mod:`agents.policies.select_data`:
  what the selecting policies share (the hold-then-pick shape, lanes of schedules, held records).
"""
