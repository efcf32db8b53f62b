import json, sys, numpy as np
from agents.policies.learned_select import LearnedSelect
ev = np.load("runs/edge/new_eval.npz")
b = json.load(open("studies/learned_select/library_bound_eval.json"))
F = np.concatenate([np.array(b["feasible"]), ev["feasible"]], axis=1)
assert [int(s) for s in ev["seeds"]] == b["seeds"]
for run in sys.argv[1:]:
    pol = LearnedSelect.from_run(run)
    picks = [pol.pick(r) for r in ev["records"]]
    n_gate = sum(p is None for p in picks)
    ok = sum(bool(F[i, p]) for i, p in enumerate(picks) if p is not None)
    print(run, "within", ok, "gated", n_gate, "bound", F[:, :pol.members.shape[0]].any(1).sum(), "picked new", sum(p is not None and p >= 40 for p in picks))
