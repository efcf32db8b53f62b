"""How policies are measured: the evaluation table (:mod:`agents.evaluation.evaluate`,
``python -m agents.evaluate``), the per-seed ceiling search (:mod:`agents.evaluation.ceiling`,
``python -m agents.ceiling``) and the policy registry that turns a spec into a policy
(:mod:`agents.evaluation.registry`)."""
