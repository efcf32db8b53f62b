"""Warm starts for the held ceiling (``agents.ceiling --hold-until-s 150 --warm-start``): per
evaluation seed, a schedule that holds the reel until 150 s and that earlier measurements found
within limits with the seed's draw known, so the search can stop after one episode there.

    PYTHONPATH=. python studies/held_ceiling/witnesses.py   # writes witnesses.json beside it

Sources, both measurements with the draw known (never training data of any policy):
* ``studies/learned_select/library_bound_eval.json``: the 40 members of
  ``configs/policies/npc_select_v1.yaml`` flown on every evaluation seed; the first member within
  limits is the seed's witness (168 seeds);
* ``lockstep_optima_150.json`` (beside this file): agents.design.fit_scheduled.optimum_members (CMA-ES on
  the robust score, 240 episodes per seed, reel held until 150 s) on the 19 seeds the free ceiling
  flies within limits and no member does; its feasible optima are witnesses too.
A seed without a witness gets the full search. The ceiling re-flies every witness (nothing is taken
on trust)."""

import json
from pathlib import Path

import numpy as np

from agents.policies.flyer import KNOT_TIMES
from agents.policies.select_data import member_knots
from agents.training.select import library_members
from tether_env.envs.core import build_config

HERE = Path(__file__).parent
ROOT = HERE.resolve().parents[1]

vmax = build_config(scenario="control_benchmark_v1", model="lumped").command_range[1]
bound = json.loads((ROOT / "studies/learned_select/library_bound_eval.json").read_text())
members = library_members({"_path": str(ROOT / "configs/select/select_v1.yaml"),
                           "library": "configs/policies/npc_select_v1.yaml"})
assert len(members) == len(bound["members"]) == 40
rows = {}
for seed, feas in zip(bound["seeds"], bound["feasible"], strict=True):
    if any(feas):
        knots = member_knots(members[int(np.argmax(feas))], vmax) * vmax
        rows[int(seed)] = {"seed": int(seed), "source": "library member", "schedule_knots_m_s":
                           [[float(t), float(v)] for t, v in zip(KNOT_TIMES, knots, strict=True)]}
opt = json.loads((HERE / "lockstep_optima_150.json").read_text())
for o in opt["optima"]:
    if o["feasible"] and o["seed"] not in rows:
        knots = member_knots(o["member"], vmax) * vmax
        rows[int(o["seed"])] = {"seed": int(o["seed"]), "source": "lockstep optimum", "schedule_knots_m_s":
                                [[float(t), float(v)] for t, v in zip(KNOT_TIMES, knots, strict=True)]}
out = {"note": __doc__.split("\n\n")[0], "rows": [rows[s] for s in sorted(rows)]}
(HERE / "witnesses.json").write_text(json.dumps(out, indent=0) + "\n")
print(f"{len(rows)} witnesses -> {HERE / 'witnesses.json'}")
