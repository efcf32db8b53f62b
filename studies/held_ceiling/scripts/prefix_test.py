"""Working script: does a common early action (knots 0-150 s fixed to a prefix for every seed) leave more
training seeds flyable (suffix optimised per seed with the draw known) than holding the reel?"""
import json, sys, time
import numpy as np, cma
from agents.policies.flyer import KNOT_TIMES, POPSIZE, BatchFlyer, robust_score
from agents.evaluation.ceiling import structured_starts
prefix = np.array([float(v) for v in sys.argv[1].split(",")]) / 50.0   # m/s at 0, 50, 100, 150 s
budget = int(sys.argv[2])
d = np.load("runs/select/select_v1.npz"); s = d["seeds"]; F = d["feasible"]
unc = [int(x) for x, f in zip(s, F) if x >= 60 and not f.any()]
rng = np.random.default_rng(0)
cov = [int(x) for x in rng.choice([x for x, f in zip(s, F) if x >= 60 and f.any()], 40, replace=False)]
seeds = unc + cov
flyer = BatchFlyer("control_benchmark_v1", "nominal"); k = len(prefix)
starts = np.unique(structured_starts(50.0)[:, k:], axis=0)
tried = [[] for _ in seeds]
def fly(Zs):
    Z = np.concatenate(Zs); X = np.zeros((len(Z), len(KNOT_TIMES))); X[:, :k] = prefix; X[:, k:] = Z
    lane = [x for x, z in zip(seeds, Zs) for _ in range(len(z))]
    res = []
    for j in range(0, len(X), 240): res += flyer.fly(X[j:j + 240], lane[j:j + 240])
    out, at = [], 0
    for i, z in enumerate(Zs):
        out.append(res[at:at + len(z)]); tried[i].extend(zip(z, out[-1])); at += len(z)
    return out
t = time.time()
fly([starts] * len(seeds))
es = [cma.CMAEvolutionStrategy(min(tried[i], key=lambda q: robust_score(q[1]))[0], 0.2,
      {"bounds": [-1, 1], "popsize": POPSIZE, "seed": x + 1, "verbose": -9, "tolx": 1e-4}) for i, x in enumerate(seeds)]
for _ in range(max(0, (budget - len(starts)) // POPSIZE)):
    live = [i for i in range(len(seeds)) if not es[i].stop()]
    if not live: break
    Zs = [np.asarray(es[i].ask()) for i in live]
    for i, Z, res in zip(live, Zs, fly(Zs)): es[i].tell(list(Z), [robust_score(r) for r in res])
feas = [any(r["feasible"] for _, r in tr) for tr in tried]
print("prefix", sys.argv[1], "uncovered feasible", sum(feas[:len(unc)]), "/", len(unc), "covered kept", sum(feas[len(unc):]), "/", len(cov), round(time.time() - t), "s", flush=True)
json.dump({"prefix_m_s": sys.argv[1], "budget": budget, "seeds": seeds, "n_uncovered": len(unc), "feasible": feas}, open(f"runs/edge/prefix_{sys.argv[1].replace(',', '_')}.json", "w"))
