"""The misfit of npc_select_v1_flight.yaml's fit alone on training seeds with the flight-like sensors
(the reel held 150 s): what its gate (max_misfit_rms) must separate. Writes /tmp/gate/TIER.json.

    PYTHONPATH=. python studies/flight_sensors/misfit.py nominal|gram N_SEEDS
"""
import json
import os
import sys

import numpy as np

from agents.evaluation.registry import make_policy
from agents.policies.select_data import fly_held
from tether_env.envs.vector import TetherAerocaptureVectorEnv

tier, seeds = sys.argv[1], [int(s) for s in sys.argv[2].split(",")] if "," in sys.argv[2] else list(range(int(sys.argv[2])))
pol = make_policy("npc:configs/policies/npc_select_v1_flight.yaml")
env = TetherAerocaptureVectorEnv(num_envs=len(seeds), scenario="control_benchmark_v1", dispersions=tier,
                                 action_mode="rate", sensor_noise="flight")
env.reset(seed=seeds)
H = fly_held(env, 150, pol.m_keys)
out = []
for i, s in enumerate(seeds):
    pol.reset(env.cfg.scenario)
    pol.history = [row for row in H[i]]
    pol.identify()
    out.append(pol.misfit_rms)
    print(tier, s, round(pol.misfit_rms, 3), flush=True)
os.makedirs("/tmp/gate", exist_ok=True)
json.dump({"tier": tier, "seeds": seeds, "misfit": out}, open(f"/tmp/gate/{tier}.json", "w"))
print(tier, "quantiles", np.quantile(out, [0, .1, .5, .9, 1]).round(3))
