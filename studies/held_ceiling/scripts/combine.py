import json, numpy as np, yaml
from agents.training.select import library_members
from agents.policies.select_data import member_knots
old = np.load("runs/select/select_v1.npz"); new = np.load("runs/edge/new_train.npz")
assert np.array_equal(old["seeds"], new["seeds"]) and np.array_equal(old["records"], new["records"])
members = library_members({"_path": "configs/select/select_v1.yaml", "library": "configs/policies/npc_select_v1.yaml"})
nm = json.load(open("runs/edge/new_members.json"))
fam = [list(map(list, m)) for m in members] + nm["new"]
vmax = 50.0
X = np.array([member_knots(m, vmax) for m in fam])
assert np.array_equal(X[:40], old["knots"]) and np.array_equal(X[40:], new["knots"])
out = {k: old[k] for k in old.files}
out["knots"] = X
for f in ("score", "feasible", "violation", "margin_tension", "margin_temperature", "margin_apoapsis"):
    out[f] = np.concatenate([old[f], new[f]], axis=1)
np.savez_compressed("runs/select/select_v2.npz", **out)
json.dump({"note": "select_v2's library: npc_select_v1.yaml's 40 members (in its order), then held-150 optima of training seeds "
           + ", ".join(map(str, nm["from_seeds"])), "family": fam, "from_seeds": nm["from_seeds"]},
          open("configs/policies/select_v2_library.json", "w"), indent=0)
cfg = yaml.safe_load(open("configs/select/select_v1.yaml"))
cfg["library"] = "configs/policies/select_v2_library.json"
yaml.safe_dump(cfg, open("runs/edge/select_v2.yaml", "w"))
print("ok", X.shape)
