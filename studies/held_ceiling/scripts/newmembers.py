"""Working script, step 1: held-150 optima on the training seeds (60-499) no library member flies within limits,
then each optimum flown on all those seeds (a coverage matrix for a greedy pick)."""
import json, sys, time
import numpy as np
from agents.design.fit_scheduled import optimum_members
from agents.policies.flyer import BatchFlyer, KNOT_TIMES
d = np.load("runs/select/select_v1.npz")
seeds = d["seeds"]; F = d["feasible"]
unc = [int(s) for s, f in zip(seeds, F) if s >= 60 and not f.any()]
print("uncovered training seeds", len(unc), flush=True)
budget = int(sys.argv[1])
t = time.time()
opt = optimum_members(unc, 150.0, budget=budget, progress=False)
print("optima feasible", sum(o["feasible"] for o in opt), "of", len(opt), time.time() - t, flush=True)
json.dump({"budget": budget, "optima": opt}, open("runs/edge/train_optima.json", "w"))
flyer = BatchFlyer("control_benchmark_v1", "nominal")
vmax = flyer.cfg.command_range[1]
feas = [o for o in opt if o["feasible"]]
X = []
for o in feas:
    m = np.asarray(o["member"]); X.append(np.interp(KNOT_TIMES, m[:, 0], m[:, 1], left=0.0) / vmax)
X = np.array(X)
M = np.zeros((len(unc), len(X)), bool); S = np.zeros((len(unc), len(X)))
t = time.time()
for i, s in enumerate(unc):
    res = flyer.fly(X, [s] * len(X))
    M[i] = [r["feasible"] for r in res]
print("matrix", time.time() - t, flush=True)
np.savez("runs/edge/train_cover.npz", unc=np.array(unc), X=X, M=M, opt_seeds=np.array([o["seed"] for o in feas]))
cov = M.sum(0); print("coverage per optimum (sorted)", sorted(cov.tolist(), reverse=True)[:30])
