import json, numpy as np
d=json.load(open("studies/learned_select/library_bound_eval.json"))
F=np.array(d["feasible"]); seeds=d["seeds"]
c=json.load(open("configs/ceiling/control_benchmark_v1-nominal-lumped.json"))["rows"]
cf={r["seed"]:r["feasible"] for r in c}
unc=[s for s,f in zip(seeds,F) if cf[s] and not f.any()]
print(len(unc)); json.dump(unc, open("runs/edge/uncovered.json","w"))
