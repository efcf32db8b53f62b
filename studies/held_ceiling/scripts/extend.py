"""Working script, step 2: greedy pick of new members from the training optima, flown on all training seeds
and the evaluation seeds (bound); writes the extended library and the combined data cache."""
import json, sys
import numpy as np
from agents.policies.select_data import fly_dataset, member_knots
from agents.policies.flyer import BatchFlyer
K = int(sys.argv[1])
c = np.load("runs/edge/train_cover.npz"); M = c["M"]; X = c["X"]; opt_seeds = c["opt_seeds"]
opt = {o["seed"]: o for o in json.load(open("runs/edge/train_optima.json"))["optima"]}
covered = np.zeros(len(M), bool); order = []
for _ in range(K):
    gain = (M & ~covered[:, None]).sum(0)
    gain[order] = -1
    j = int(np.argmax(gain))
    if gain[j] <= 0: break
    order.append(j); covered |= M[:, j]
    print("pick", j, "seed", opt_seeds[j], "gain", gain[j], "covered", covered.sum(), "/", len(M))
new = [opt[int(opt_seeds[j])]["member"] for j in order]
json.dump({"new": new, "from_seeds": [int(opt_seeds[j]) for j in order]}, open("runs/edge/new_members.json", "w"))
d = np.load("runs/select/select_v1.npz")
seeds = [int(s) for s in d["seeds"]]
nd = fly_dataset("control_benchmark_v1", "nominal", new, seeds, "runs/edge/new_train.npz", progress=False)
print("train new members done", flush=True)
from agents.evaluation.evaluate import eval_seeds
ev = fly_dataset("control_benchmark_v1", "nominal", new, eval_seeds(200), "runs/edge/new_eval.npz", progress=False)
b = json.load(open("studies/learned_select/library_bound_eval.json"))
F_old = np.array(b["feasible"]); F_new = ev["feasible"]
print("eval bound old", F_old.any(1).sum(), "new", (F_old.any(1) | F_new.any(1)).sum())
Ftr_old = d["feasible"]; Ftr_new = nd["feasible"]
tr = np.array(seeds) >= 60
print("train bound old", Ftr_old[tr].any(1).sum(), "new", (Ftr_old[tr].any(1) | Ftr_new[tr].any(1)).sum(), "of", tr.sum())
print("val bound old", Ftr_old[~tr].any(1).sum(), "new", (Ftr_old[~tr].any(1) | Ftr_new[~tr].any(1)).sum())
