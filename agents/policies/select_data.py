"""The training data of the learned selector (:mod:`agents.policies.learned_select`): per training seed, the
measurement record of the held reel up to the sensing time and every library member's verdict on
that seed's draw, flown on the simulator.

Why one record per seed serves every member: each member holds the reel (0 m/s) until the sensing
time (checked), so until then all of a seed's lanes fly the same commands from the same draw and
measure the same numbers; the record is flown once per seed, the members from t = 0 to the end of
the episode (:class:`agents.policies.flyer.BatchFlyer`, the per-seed optimum's flyer and objective).

The data is written chunk by chunk (``--data-out`` grows as it goes), so an interrupted run
resumes where it stopped; the seeds are training seeds (never the evaluation seeds,
:data:`tether_env.envs.aerocapture.EVAL_SEED_BASE` and up).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from agents.policies.flyer import KNOT_TIMES, BatchFlyer, robust_score
from tether_env.envs.wrappers import HISTORY_KEYS

#: the measurements a record keeps (tether_env.policies.MEASUREMENTS keys), those the identify-and-
#: select fit uses (agents.policies.npc_select.MEASUREMENT_SIGMAS): the environment's one table of them,
#: which its measurement-history observation records too
RECORD_KEYS = HISTORY_KEYS


def member_knots(member, vmax: float) -> np.ndarray:
    """A member ``[[t_s, v_m_s], ...]`` as the flyer flies it: its rate at :data:`KNOT_TIMES` as a
    fraction of the top speed ``vmax`` (agents.policies.npc_select does the same)."""
    m = np.asarray(member, dtype=float)
    return np.clip(np.interp(KNOT_TIMES, m[:, 0], m[:, 1], left=0.0) / vmax, -1.0, 1.0)


def check_holds(members, sense_time_s: float) -> None:
    """ValueError unless every member holds (0 m/s) until ``sense_time_s``, as flown: its knots at
    :data:`KNOT_TIMES` up to the first at or after ``sense_time_s`` are 0 (a knot's ramp starts at
    the knot before it)."""
    k = int(np.searchsorted(KNOT_TIMES, sense_time_s - 1e-9, side="left")) + 1
    for i, m in enumerate(members):
        m = np.asarray(m, dtype=float)
        if m.ndim != 2 or m.shape[1] != 2 or len(m) < 1 or not np.all(np.isfinite(m)) or np.any(np.diff(m[:, 0]) <= 0):
            raise ValueError(f"library member {i}: expected [[time_s, rate_m_s], ...] with increasing finite times")
        early = np.interp(np.arange(0.0, sense_time_s + 0.5), m[:, 0], m[:, 1], left=0.0)
        knots = np.interp(KNOT_TIMES[:k], m[:, 0], m[:, 1], left=0.0)
        if np.any(early != 0.0) or np.any(knots != 0.0):
            raise ValueError(f"library member {i}: must hold (0 m/s) until the sensing time ({sense_time_s:g} s), "
                             f"at the flown knots too (through {KNOT_TIMES[min(k, len(KNOT_TIMES)) - 1]:g} s)")


def held_records(scenario, dispersions: str, seeds: list[int], sense_time_s: float, model: str = "lumped",
                 keys=RECORD_KEYS, env=None) -> np.ndarray:
    """The measurement records of ``seeds`` flown with the reel held: shape (seeds, steps, keys), the
    measurements after control steps 1 .. sense_time_s / ctrl_dt (what a policy is handed at t > 0
    before it acts at the sensing time); NaN after a lane's episode ended (an impact)."""
    from tether_env.envs.vector import TetherAerocaptureVectorEnv

    if env is None:
        env = TetherAerocaptureVectorEnv(num_envs=len(seeds), scenario=scenario, model=model, action_mode="rate",
                                         dispersions=dispersions)
    n = env.num_envs
    if n != len(seeds):
        raise ValueError(f"seeds: {len(seeds)} for a vector environment of {n} lanes")
    env.reset(seed=[int(s) for s in seeds])
    # the policy picks at the first control step at or after sense_time_s: the record it then holds
    return fly_held(env, int(math.ceil(sense_time_s / env.cfg.ctrl_dt_s - 1e-9)), keys)


def fly_held(env, n_steps: int, keys) -> np.ndarray:
    """Step every lane of the vector environment ``env`` (already reset) ``n_steps`` control steps
    with the reel held and record ``keys`` of its measurements after each: shape (lanes, n_steps,
    keys), NaN after a lane's episode ended (it is not reset)."""
    from tether_env.envs.core import lanes_measurements

    n = env.num_envs
    env.clear_autoreset()
    H = np.full((n, n_steps, len(keys)), np.nan)
    hold = np.zeros((n, 1), np.float32)
    alive = np.ones(n, dtype=bool)
    for k in range(n_steps):
        _, _, term, trunc, _ = env.step(hold)
        env.clear_autoreset()
        lanes = np.flatnonzero(alive)
        for i, m in zip(lanes, lanes_measurements(env.batch, lanes), strict=True):
            H[i, k] = [m[key] for key in keys]
        alive &= ~(np.asarray(term) | np.asarray(trunc))
        if not alive.any():
            break
    return H


def fly_dataset(scenario: str, dispersions: str, members: list, seeds: list[int], out: str | Path,
                sense_time_s: float = 150.0, model: str = "lumped", seeds_per_batch: int = 6,
                progress: bool = True) -> dict:
    """Fly ``members`` on every seed of ``seeds`` and their held records; saved to ``out`` (.npz)
    after every batch of ``seeds_per_batch`` seeds, resumed from it when it exists (same members,
    same seeds' prefix; a file of more seeds gives its first ones without flying). Returns the
    arrays: ``seeds``, ``records`` (seeds, steps, keys), ``score``
    (seeds, members: :func:`agents.policies.flyer.robust_score`), ``feasible``, ``violation``, ``margin_*``."""
    check_holds(members, sense_time_s)
    out = Path(out)
    flyer = BatchFlyer(scenario, dispersions, model)
    vmax = flyer.cfg.command_range[1]
    X = np.array([member_knots(m, vmax) for m in members])
    n_m = len(X)
    fields = ("score", "feasible", "violation", "margin_tension", "margin_temperature", "margin_apoapsis")
    have: dict[str, list] = {"seeds": [], "records": [], **{f: [] for f in fields}}
    meta = {"scenario": str(scenario), "dispersions": str(dispersions), "model": str(model),
            "sense_time_s": float(sense_time_s), "record_keys": list(RECORD_KEYS)}
    if out.exists():
        old = np.load(out)
        # a cache of other flights is an error, never silently reused or overwritten (it holds
        # tens of minutes of flying)
        old_meta = json.loads(str(old["meta"])) if "meta" in old.files else None
        why = None
        if old_meta != meta:
            diff = [k for k in meta if old_meta is None or old_meta.get(k) != meta[k]]
            why = "it records no flight settings" if old_meta is None else f"its {', '.join(diff)} differ"
        elif old["knots"].shape != X.shape or not np.array_equal(old["knots"], X):
            why = "its members differ"
        m = min(len(old["seeds"]), len(seeds))  # the common prefix: resumed, or a longer file's first seeds
        if why is None and [int(s) for s in old["seeds"][:m]] != [int(s) for s in seeds[:m]]:
            why = "its seeds are not a prefix of these (or these of its)"
        if why is not None:
            raise ValueError(f"data cache {out}: {why}; remove it or name another file (--data)")
        have = {k: list(old[k][:m]) for k in have}
    todo = [int(s) for s in seeds[len(have["seeds"]):]]
    from tqdm import tqdm

    bar = tqdm(total=len(seeds), initial=len(have["seeds"]), desc="seeds flown", unit="seed", disable=not progress)
    rec_envs: dict = {}
    for j in range(0, len(todo), seeds_per_batch):
        chunk = todo[j:j + seeds_per_batch]
        if len(chunk) not in rec_envs:
            from tether_env.envs.vector import TetherAerocaptureVectorEnv

            rec_envs[len(chunk)] = TetherAerocaptureVectorEnv(num_envs=len(chunk), scenario=scenario, model=model,
                                                              action_mode="rate", dispersions=dispersions)
        H = held_records(scenario, dispersions, chunk, sense_time_s, model, env=rec_envs[len(chunk)])
        res = flyer.fly(np.tile(X, (len(chunk), 1)), [s for s in chunk for _ in range(n_m)])
        for a, s in enumerate(chunk):
            rows = res[a * n_m:(a + 1) * n_m]
            have["seeds"].append(s)
            have["records"].append(H[a])
            have["score"].append([robust_score(r) for r in rows])
            have["feasible"].append([bool(r["feasible"]) for r in rows])
            have["violation"].append([float(r["violation"]) for r in rows])
            for f in fields[3:]:
                have[f].append([math.nan if r[f] is None else float(r[f]) for r in rows])
        arrays = {k: np.asarray(v) for k, v in have.items()}
        tmp = out.with_suffix(".tmp.npz")
        np.savez_compressed(tmp, knots=X, sense_time_s=sense_time_s, record_keys=np.array(RECORD_KEYS),
                            meta=json.dumps(meta), **arrays)
        tmp.replace(out)
        bar.update(len(chunk))
    bar.close()
    return {"knots": X, "sense_time_s": np.asarray(sense_time_s), "record_keys": np.array(RECORD_KEYS),
            **{k: np.asarray(v) for k, v in have.items()}}
