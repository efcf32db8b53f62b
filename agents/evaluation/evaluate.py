"""Evaluate policies on the same fixed seeds and print one comparison table.

    python -m agents.evaluate --policy passive npc:configs/policies/npc_v1.yaml select:agents/pretrained/select_v1 \\
        --scenario control_benchmark_v1 --dispersions nominal --episodes 200 [--model lumped] [--ctrl-dt 1]
        [--workers N] [--per-episode] [--sensor-noise flight [--sensor-noise-level X]] [--json] [--out DIR]

Episode k flies seed ``EVAL_SEED_BASE + k`` (:data:`tether_env.envs.EVAL_SEEDS` first, continued past
its 100 entries), the same for every policy, so the comparison is paired.

How the episodes run: the seeds are dealt into chunks, one per worker process (interleaved, so the
chunks cost about the same; one numba and one BLAS thread per worker: the processes are the
parallelism), and each chunk flies every policy (:func:`fly_chunk`). The policies that can fly as
lanes (:attr:`tether_env.policies.Policy.batchable`: passive, schedules, tension-setpoint, npc,
the learned selectors, deterministic PPO agents) fly together as the lanes of one native vector
environment per action mode (:func:`fly_shared`, :func:`tether_env.envs.rollout.run_shared`): one
batched kernel call per control step for all lanes, :meth:`~tether_env.policies.Policy.command_batch`
for their commands (a PPO agent one network call for its lanes due for an action), and each seed's
policies ride one lane for as long as they command the same float32 action, the lane copied
(:meth:`~tether_env.envs.core.Batch.copy_lane`) when one parts. The main job's passive tether,
late optimum, npc and selector all hold the reel until 150 s, so the approach is flown once per
seed instead of four times. The environment is deterministic and lane i gives bit for bit what the
single environment reset with the same seed gives (the ``gram`` set's Mars-GRAM profile
included), so the rows are those of the per-episode path. A policy that cannot fly as lanes (a
stochastic PPO agent, npc-identify-select) flies one episode at a time in its chunk's worker;
``--per-episode`` flies every policy so (the path before batching, the reference the tests compare
with). The example trajectories of ``--out`` are recorded in the same runs. Results are gathered in
seed order, so the table is identical for any number of workers and either path (the rows'
``wall_s``: the episode's own wall time, or for a batch its wall time over its episodes). Columns:

- *within limits*: captured into a bound orbit with zero constraint cost (never above the working
  tension or temperature limit, never slack; the tension as ``mission.tension_check`` reads it: v1
  the control step's peak over every integration step, v0 the control steps' ends), with its 95 % Wilson
  interval (JSON ``within_limits``, also as ``within_working_limits``: the mission's working limits,
  not ``simulate``'s ``within_hard_limits`` of strength and melting); *captured*: bound orbit inside
  the target band (``info["success"]``; outcomes and success: :mod:`tether_env.outcomes`);
- *apoapsis*: the apoapsis error relative to ``mission.target_apoapsis_km`` when set, else the
  apoapsis itself (km), median and 95th percentile over the captured episodes;
- *T/strength p95*, *temp p95*: 95th percentile of the peak tension over the breaking strength and
  of the peak temperature (K);
- *paired vs <first>*: against the first policy named, on the same seeds: ``+wins / -losses``
  (episodes within limits only with this policy / only with the first) and the exact two-sided
  McNemar p-value; the paired test is the sharper one, since the seeds (and so the dispersions) are
  shared;
- *failures*: count by outcome (``escaped``, ``tether_snapped``, ...), ``apoapsis_beyond_soi`` for
  e < 1 with the apoapsis outside the sphere of influence, and ``over_limits`` for captures that
  crossed a working limit.

- *share of ceiling*: where the benchmark's per-seed ceiling is known (:mod:`agents.evaluation.ceiling`, the
  committed file ``configs/ceiling/<scenario>-<dispersions>-<model>.json`` or ``--ceiling FILE``),
  the share of the seeds that some schedule can fly within limits which this policy does fly within
  limits; a **ceiling** row gives the ceiling's own rate (its failures: why the other seeds cannot be
  flown). A policy within limits on a seed the ceiling's search called infeasible is counted as
  ``beyond_ceiling`` (the search missed a schedule there).
- *share of held ceiling*: the same against the **held ceiling** (``agents.ceiling --hold-until-s
  150``, the committed ``...-held150.json`` or ``--held-ceiling FILE``): per seed, the best schedule
  with the draw known among those that hold the reel until 150 s, when the pass first shows the
  density (the energy it has taken differs by ~10 % per 10 % of density there, and by 0.004 J/kg per
  10 % at 50 s; agents.identifiability: with flight-like sensors the density is not known before
  ~125 s). The ceiling's own optima on the corridor's edges act from t = 0, before any measurement can
  tell a thin atmosphere from a thick one, so no policy that reads its measurements can be expected
  to reach them; the held ceiling is the bound for a policy that waits for the atmosphere to show
  (its row's *share of ceiling*: how much of the ceiling waiting keeps).

``--sensor-noise flight`` flies every policy with the flight-like sensor noise on what it reads
(:mod:`tether_env.envs.sensors`; ``--sensor-noise-level`` scales the sigmas): the verdicts still
read the truth, so the rows say how a policy does when its measurements are a spacecraft's. The
ceiling rows are unchanged by it (their schedules are open loop, flown with the draw known).

``--json`` prints the summary (and per-episode rows) as JSON instead; ``--out DIR`` writes
``results.json``, ``table.md`` and the plots ``distributions.png`` and ``trajectories.png``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

# numba's OpenMP threading layer (GNU libgomp here) beside other busy processes: with libgomp's
# default wait policy a thread that reaches a parallel region's barrier first spins for the others,
# burning a core another process needs. PASSIVE idle threads sleep (when the batches ran in this
# process beside a pool: the v1 main job 94 s wall and 186 CPU-s against 107 s and 215
# CPU-s). The pool's workers now run one thread each (_init_worker); an in-process evaluation
# (--workers 1) still runs parallel kernels. Read when libgomp loads (the first parallel kernel
# call, after this); the pool's workers inherit it; a value the user set stands.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402

from agents.common import CEILING_DIR, model_choices  # noqa: E402
from tether_env.dispersions import names as dispersion_names  # noqa: E402
from tether_env.envs.aerocapture import EVAL_SEED_BASE, EVAL_SEEDS  # noqa: E402

N_TRAJECTORIES = 3  # example trajectories recorded per policy (the first seeds)
MAX_LANES = 256  # lanes of one vector environment; more seeds fly as several batches in turn
MAX_SHARED_LANES = 1024  # lanes (policies x seeds) of one shared vector environment (fly_shared)


def ceiling_file(scenario: str, dispersions: str, model: str) -> Path:
    """Where the committed per-seed ceiling of a benchmark tier lives (it may not exist)."""
    return CEILING_DIR / f"{Path(str(scenario)).stem}-{dispersions}-{model}.json"


def held_ceiling_file(scenario: str, dispersions: str, model: str) -> Path:
    """Where the committed held ceiling of a tier lives (``agents.ceiling --hold-until-s 150``; it may
    not exist): per seed, the best schedule with the draw known that holds the reel until 150 s."""
    return CEILING_DIR / f"{Path(str(scenario)).stem}-{dispersions}-{model}-held150.json"


def ceiling_hold_s(path: str | Path) -> float:
    """The reel hold of a per-seed ceiling file (``summary.hold_until_s``; 0 for the ceiling itself)."""
    import json

    return float(json.loads(Path(path).read_text()).get("summary", {}).get("hold_until_s", 0.0) or 0.0)


def load_ceiling(path: str | Path) -> dict[int, dict]:
    """The per-seed ceiling rows of a file written by ``agents.ceiling --export`` (seed -> row)."""
    import json

    data = json.loads(Path(path).read_text())
    return {int(r["seed"]): r for r in data["rows"]}


def check_ceiling(path: str | Path, scenario: str, dispersions: str, model: str) -> None:
    """ValueError if the ceiling file at ``path`` was computed for another version of the benchmark
    (its fingerprint, :func:`agents.evaluation.ceiling.benchmark_fingerprint`: scenario keys, dispersion set,
    model); a file without one is taken as it is."""
    import json

    from agents.common import benchmark_fingerprint

    summary = json.loads(Path(path).read_text()).get("summary", {})
    have = summary.get("fingerprint")
    if have is None:
        return
    want = benchmark_fingerprint(scenario, dispersions, model)
    if have != want:
        raise ValueError(f"ceiling {path}: computed for another version of {Path(str(scenario)).stem} / {dispersions} "
                         f"/ {model} (fingerprint {have[:12]} against {want[:12]}: a scenario key, a dispersion "
                         f"width or the tension check changed); re-run agents.ceiling, or pass --ceiling none")


def ceiling_summary(ceiling: dict[int, dict], seeds: list[int]) -> dict:
    """The ceiling as a table row: feasible seeds within limits, infeasible ones by reason."""
    rows = [ceiling[s] for s in seeds]
    n, k = len(rows), sum(r["feasible"] for r in rows)
    reasons: dict[str, int] = {}
    for r in rows:
        if not r["feasible"]:
            reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
    return {"episodes": n, "within_limits": k, "within_limits_rate": k / n, "within_limits_ci95": wilson(k, n),
            "failures": dict(sorted(reasons.items())), "ceiling": True}


def ceiling_share(rows: list[dict], ceiling: dict[int, dict]) -> dict:
    """Share of the ceiling's feasible seeds that a policy flies within limits, and the seeds it flies
    within limits that the ceiling's search called infeasible."""
    feas = [r for r in rows if ceiling[r["seed"]]["feasible"]]
    got = sum(r["within_limits"] for r in feas)
    beyond = sum(r["within_limits"] and not ceiling[r["seed"]]["feasible"] for r in rows)
    return {"share": got / len(feas) if feas else 0.0, "achieved": got, "ceiling_feasible": len(feas),
            "beyond_ceiling": beyond}


def eval_seeds(n: int) -> list[int]:
    """The first ``n`` evaluation seeds (EVAL_SEEDS, then continued from EVAL_SEED_BASE + 100)."""
    if n <= len(EVAL_SEEDS):
        return list(EVAL_SEEDS[:n])
    return list(EVAL_SEEDS) + list(range(EVAL_SEED_BASE + len(EVAL_SEEDS), EVAL_SEED_BASE + n))


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


_CACHE: dict = {}


def episode_row(policy_name: str, seed: int, r: dict, scenario, wall_s: float) -> dict:
    """The evaluation's row of one episode from what :func:`~tether_env.envs.rollout.run_episode` (or
    a lane of :func:`~tether_env.envs.rollout.run_episodes`) returns; ``scenario``: the nominal one
    (its breaking strength scales the peak tension, the control step's peak ``tension_peak_N``)."""
    return {"policy": policy_name, "seed": int(seed), "outcome": r["outcome"], "captured": bool(r["success"]),
            "within_limits": bool(r["within_working_limits"]),
            "within_working_limits": bool(r["within_working_limits"]), "eccentricity": float(r["eccentricity"]),
            "apoapsis_km": float(r["apoapsis_m"]) * 1e-3 if r["success"] and math.isfinite(r["apoapsis_m"]) else None,
            "peak_tension_over_strength": float(r["max_tension_N"]) / scenario.tether.strength_N,
            "peak_temperature_K": r["max_temperature_K"], "total_cost_s": float(r["total_cost"]),
            "return": float(r["return"]), "wall_s": wall_s}


def sensor_kwargs(sensors) -> dict:
    """The environment arguments of ``sensors``: None (exact measurements) or a pair
    (``sensor_noise``, ``sensor_noise_level``) (:mod:`tether_env.envs.sensors`)."""
    if sensors is None:
        return {}
    noise, level = sensors
    return {"sensor_noise": noise, "sensor_noise_level": level}


def _worker(task: tuple, policy=None) -> list[dict]:
    """Fly ``policy`` on ``seeds`` one episode at a time (one process; env and policy cached per
    process; ``policy``: an already built one to fly instead, with its own environment). ``task``:
    (policy name, seeds, scenario, dispersions, model, ctrl_dt, record[, sensors])."""
    policy_name, seeds, scenario, dispersions, model, ctrl_dt, record, *rest = task
    sensors = rest[0] if rest else None
    from agents.evaluation.registry import make_policy
    from tether_env.envs.aerocapture import TetherAerocaptureEnv
    from tether_env.envs.rollout import run_episode

    def env_for(pol):
        return TetherAerocaptureEnv(scenario=scenario, model=model, action_mode=pol.mode, ctrl_dt_s=ctrl_dt,
                                    dispersions=dispersions, **sensor_kwargs(sensors))

    key = (policy_name, scenario, dispersions, model, ctrl_dt, repr(sensors))
    if policy is not None:
        pol, env = policy, env_for(policy)
    else:
        if key not in _CACHE:
            pol = make_policy(policy_name)
            _CACHE[key] = (pol, env_for(pol))
        pol, env = _CACHE[key]
    rows = []
    for seed in seeds:
        t0 = time.perf_counter()
        r = run_episode(env, pol, seed=seed, record=record)
        row = episode_row(policy_name, seed, r, env.unwrapped.cfg.scenario, time.perf_counter() - t0)
        if record:
            row["trajectory"] = {k: v.tolist() for k, v in r["trajectory"].items()}
        rows.append(row)
    return rows


def fly_batched(policy_name: str, policy, seeds: list[int], scenario, dispersions: str, model: str,
                ctrl_dt: float | None, max_lanes: int = MAX_LANES, sensors=None) -> list[dict]:
    """The rows of ``policy`` (built from ``policy_name``, batchable) on ``seeds``, flown as lanes of
    the vector environment (:func:`~tether_env.envs.rollout.run_episodes`, at most ``max_lanes`` at a
    time): the rows :func:`_worker` gives, but ``wall_s``, a batch's wall time over its lanes."""
    from tether_env.envs.rollout import run_episodes
    from tether_env.envs.vector import TetherAerocaptureVectorEnv

    if isinstance(max_lanes, bool) or not isinstance(max_lanes, int) or max_lanes < 1:
        raise ValueError(f"max_lanes: {max_lanes!r} must be an integer >= 1")
    rows: list[dict] = []
    envs: dict[int, TetherAerocaptureVectorEnv] = {}
    for j in range(0, len(seeds), max_lanes):
        chunk = [int(s) for s in seeds[j:j + max_lanes]]
        if len(chunk) not in envs:
            envs[len(chunk)] = TetherAerocaptureVectorEnv(num_envs=len(chunk), scenario=scenario, model=model,
                                                          action_mode=policy.mode, ctrl_dt_s=ctrl_dt,
                                                          dispersions=dispersions, **sensor_kwargs(sensors))
        venv = envs[len(chunk)]
        t0 = time.perf_counter()
        res = run_episodes(venv, policy, chunk)
        wall = (time.perf_counter() - t0) / len(chunk)
        rows += [episode_row(policy_name, s, r, venv.cfg.scenario, wall) for s, r in zip(chunk, res, strict=True)]
    return rows


def _chunk_worker(task: tuple) -> dict[str, list[dict]]:
    """:func:`fly_chunk` on a task tuple, in a pool worker or in this process."""
    names, seeds, scenario, dispersions, model, ctrl_dt, record, *rest = task
    return fly_chunk(names, seeds, scenario, dispersions, model, ctrl_dt, record, sensors=rest[0] if rest else None)


def fly_chunk(names: list[str], seeds: list[int], scenario, dispersions: str, model: str, ctrl_dt: float | None,
              record: int = 0, policies: dict | None = None, sensors=None) -> dict[str, list[dict]]:
    """The rows of every policy of ``names`` on ``seeds``: the batchable ones together on shared
    lanes (:func:`fly_shared`), the others one episode at a time (:func:`_worker`'s rows). The first
    ``record`` seeds' rows carry their ``"trajectory"``. ``policies``: already built ones by name
    (default: built here, once per worker process). ``sensors``: :func:`sensor_kwargs`'s."""
    from agents.evaluation.registry import make_policy

    built = {}
    for p in names:
        built[p] = (policies or {}).get(p)
        if built[p] is None:
            key = ("policy", p)
            if key not in _CACHE:
                _CACHE[key] = make_policy(p)
            built[p] = _CACHE[key]
    shared = [p for p in names if built[p].batchable]
    rows = fly_shared(shared, seeds, scenario, dispersions, model, ctrl_dt, record, policies=built,
                      sensors=sensors) if shared else {}
    for p in names:  # the others one episode at a time, the recorded seeds first
        if p not in shared:
            rows[p] = (_worker((p, seeds[:record], scenario, dispersions, model, ctrl_dt, True, sensors), built[p])
                       + _worker((p, seeds[record:], scenario, dispersions, model, ctrl_dt, False, sensors), built[p]))
    return {p: rows[p] for p in names}


def fly_shared(names: list[str], seeds: list[int], scenario, dispersions: str, model: str, ctrl_dt: float | None,
               record: int = 0, policies: dict | None = None, sensors=None) -> dict[str, list[dict]]:
    """The rows of the batchable policies ``names`` on ``seeds``: all of them flown as the lanes of
    one vector environment per action mode, each seed's policies sharing one lane for as long as
    they command the same (:func:`~tether_env.envs.rollout.run_shared`): the rows :func:`_worker`
    gives, but ``wall_s``, the batch's wall time over its episodes. ``record``: the first
    ``record`` seeds' rows carry their ``"trajectory"`` (as lists). ``policies``: already built
    ones by name (default: built here)."""
    from agents.evaluation.registry import make_policy
    from tether_env.envs.rollout import run_shared
    from tether_env.envs.vector import TetherAerocaptureVectorEnv

    built = {p: (policies or {}).get(p) or make_policy(p) for p in names}
    seeds = [int(s) for s in seeds]
    rows: dict[str, list[dict]] = {}
    for mode in dict.fromkeys(built[p].mode for p in names):  # one vector environment per action mode
        group = [p for p in names if built[p].mode == mode]
        venv = TetherAerocaptureVectorEnv(num_envs=len(group) * len(seeds), scenario=scenario, model=model,
                                          action_mode=mode, ctrl_dt_s=ctrl_dt, dispersions=dispersions,
                                          **sensor_kwargs(sensors))
        t0 = time.perf_counter()
        res = run_shared(venv, [built[p] for p in group], seeds, record=record)
        wall = (time.perf_counter() - t0) / (len(group) * len(seeds))
        for p, results in zip(group, res, strict=True):
            rows[p] = []
            for s, r in zip(seeds, results, strict=True):
                row = episode_row(p, s, r, venv.cfg.scenario, wall)
                if "trajectory" in r:
                    row["trajectory"] = {k: v.tolist() for k, v in r["trajectory"].items()}
                rows[p].append(row)
        venv.close()
    return {p: rows[p] for p in names}


def _init_worker() -> None:
    """A pool worker runs one thread of numba and of BLAS: the workers are the parallelism (one per
    core). With OpenBLAS's own threads the PPO agents' small matrix products spin-waited on the
    other worker's core: the v1 main job took 144 s and 268 CPU-s against 87 s and 162 CPU-s
    (2 cores)."""
    import numba
    from threadpoolctl import threadpool_limits

    numba.set_num_threads(1)
    threadpool_limits(limits=1)


def summarize(rows: list[dict], target_km: float | None) -> dict:
    n = len(rows)
    k_in = sum(r["within_limits"] for r in rows)
    k_cap = sum(r["captured"] for r in rows)
    apo = np.array([r["apoapsis_km"] for r in rows if r["apoapsis_km"] is not None], dtype=float)
    if target_km is not None:
        apo = np.abs(apo - target_km)
    tens = np.array([r["peak_tension_over_strength"] for r in rows])
    temps = np.array([r["peak_temperature_K"] for r in rows if r["peak_temperature_K"] is not None], dtype=float)
    fails: dict[str, int] = {}
    for r in rows:
        if not r["captured"]:
            # outcome "captured" without success: e < 1 but the apoapsis beyond the sphere of influence
            name = "apoapsis_beyond_soi" if r["outcome"] == "captured" else r["outcome"]
            fails[name] = fails.get(name, 0) + 1
        elif not r["within_limits"]:
            fails["over_limits"] = fails.get("over_limits", 0) + 1
    return {"episodes": n, "within_limits": k_in, "within_limits_rate": k_in / n if n else 0.0,
            "within_limits_ci95": wilson(k_in, n), "captured": k_cap, "capture_rate": k_cap / n if n else 0.0,
            "apoapsis_kind": "error_km" if target_km is not None else "apoapsis_km",
            "apoapsis_median_km": float(np.median(apo)) if apo.size else None,
            "apoapsis_p95_km": float(np.percentile(apo, 95)) if apo.size else None,
            "peak_tension_over_strength_p95": float(np.percentile(tens, 95)) if n else None,
            "peak_temperature_p95_K": float(np.percentile(temps, 95)) if temps.size else None,
            "failures": dict(sorted(fails.items())),
            "wall_s_per_episode": float(np.mean([r["wall_s"] for r in rows])) if n else None}


def paired(base: list[dict], other: list[dict]) -> dict:
    """Paired comparison of within-limits outcomes on the same seeds (rows in seed order): episodes
    only ``other`` flies within limits (wins), only ``base`` does (losses), and the exact two-sided
    McNemar p-value (binomial test on the discordant pairs, scipy.stats.binomtest)."""
    from scipy.stats import binomtest

    if [r["seed"] for r in base] != [r["seed"] for r in other]:
        raise ValueError("paired comparison needs the same seeds in the same order")
    wins = sum(1 for a, b in zip(base, other, strict=True) if b["within_limits"] and not a["within_limits"])
    losses = sum(1 for a, b in zip(base, other, strict=True) if a["within_limits"] and not b["within_limits"])
    p = binomtest(wins, wins + losses, 0.5).pvalue if wins + losses else 1.0
    return {"wins": wins, "losses": losses, "mcnemar_p": float(p)}


def table(summaries: dict[str, dict], target_km: float | None) -> str:
    apo = "apoapsis err (km) med / p95" if target_km is not None else "apoapsis (km) med / p95"
    first = next((k for k, v in summaries.items() if not v.get("ceiling")), None)
    share = any("ceiling_share" in v for v in summaries.values() if not v.get("ceiling"))
    held = any("held_ceiling_share" in v for v in summaries.values())
    head = ["policy", "N", "within limits [95% CI]", *(["share of ceiling"] if share else []),
            *(["share of held ceiling"] if held else []),
            f"paired vs {first}: +/- (McNemar p)", "captured", apo, "T/strength p95", "temp p95 (K)", "failures"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def shares(s: dict) -> list[str]:
        """The share columns of a row; a ceiling row is 1 of itself (the held one also has its share
        of the ceiling)."""
        own = None if not s.get("ceiling") else "held_ceiling_share" if s.get("hold_until_s") else "ceiling_share"
        out = []
        for on, key in ((share, "ceiling_share"), (held, "held_ceiling_share")):
            cs = s.get(key)
            if on:
                out.append("1.000" if key == own else "-" if cs is None else f"{cs['share']:.3f}" + (
                    f" (+{cs['beyond_ceiling']} beyond)" if cs["beyond_ceiling"] else ""))
        return out

    for name, s in summaries.items():
        lo, hi = s["within_limits_ci95"]
        fails = ", ".join(f"{k} {v}" for k, v in s["failures"].items()) or "none"
        if s.get("ceiling"):
            cells = [name, str(s["episodes"]), f"{s['within_limits_rate']:.3f} [{lo:.3f}, {hi:.3f}]",
                     *shares(s), "-", "-", "-", "-", "-", f"infeasible: {fails}"]
            lines.append("| " + " | ".join(cells) + " |")
            continue
        a = ("-" if s["apoapsis_median_km"] is None else f"{s['apoapsis_median_km']:.3g} / {s['apoapsis_p95_km']:.3g}")
        temp = "-" if s["peak_temperature_p95_K"] is None else f"{s['peak_temperature_p95_K']:.0f}"
        pv = s.get("paired")
        pcol = "-" if not pv else f"+{pv['wins']} / -{pv['losses']} ({pv['mcnemar_p']:.2g})"
        cells = [name, str(s["episodes"]), f"{s['within_limits_rate']:.3f} [{lo:.3f}, {hi:.3f}]", *shares(s), pcol,
                 f"{s['capture_rate']:.3f}", a, f"{s['peak_tension_over_strength_p95']:.3f}", temp, fails]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def evaluate(policies: list[str], scenario: str = "control_benchmark_v1", dispersions: str = "nominal",
             episodes: int = 100, model: str = "lumped", ctrl_dt: float | None = None, workers: int | None = None,
             record: bool = False, ceiling: str | Path | None = "auto", per_episode: bool = False,
             held_ceiling: str | Path | None = "auto", sensor_noise=None, sensor_noise_level: float = 1.0) -> dict:
    """Run every policy on the same seeds; returns {"summaries", "rows", "seeds", ...}. ``ceiling``:
    a per-seed ceiling file, "auto" (the committed file of this tier, if there is one) or None.
    ``held_ceiling``: the same for the held ceiling (:func:`held_ceiling_file`; the best with the draw
    known when the reel holds until the pass shows the density): a second ceiling row and, per
    policy, ``held_ceiling_share`` (the table's *share of held ceiling*).
    ``per_episode``: fly every policy one episode at a time in the process pool, the batchable ones
    too (module docstring; the rows are the same either way, but for ``wall_s``).
    ``sensor_noise``, ``sensor_noise_level``: the environment's (:mod:`tether_env.envs.sensors`;
    None: exact measurements), recorded in the result's ``sensor_noise``."""
    from tether_env.envs.core import build_config
    from tether_env.envs.sensors import resolve as resolve_sensors

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes: {episodes!r} must be an integer >= 1")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers: {workers!r} must be an integer >= 1 (or None: all cores)")
    if not isinstance(per_episode, (bool, np.bool_)):
        raise ValueError(f"per_episode: {per_episode!r} is not true or false")
    dup = sorted({p for p in policies if policies.count(p) > 1})
    if dup:
        raise ValueError(f"policies: {', '.join(dup)} named more than once")
    sensor_model = resolve_sensors(sensor_noise, sensor_noise_level)  # ValueError before any episode
    sensors = None if sensor_model is None else (sensor_noise, float(sensor_noise_level))
    seeds = eval_seeds(episodes)
    workers = workers or os.cpu_count() or 1
    n_rec = N_TRAJECTORIES if record else 0
    t0 = time.perf_counter()
    if not per_episode:
        # every policy on each chunk of seeds, the batchable ones sharing lanes while they agree
        # (fly_chunk): one chunk per worker, more if it would exceed MAX_SHARED_LANES lanes;
        # interleaved seeds, so that the chunks cost about the same
        per_chunk = max(1, MAX_SHARED_LANES // len(policies))  # seeds a chunk may hold
        n_chunks = min(len(seeds), max(workers, math.ceil(len(seeds) / per_chunk)))
        tasks = [(list(policies), seeds[i::n_chunks], scenario, dispersions, model, ctrl_dt,
                  sum(1 for s in seeds[i::n_chunks] if s in seeds[:n_rec]), sensors) for i in range(n_chunks)]
        run = _chunk_worker
    else:  # every policy one episode at a time, the trajectories as separate episodes
        n_chunks = max(1, min(len(seeds), 4 * workers))
        chunks = [seeds[i::n_chunks] for i in range(n_chunks)]
        tasks = [(p, c, scenario, dispersions, model, ctrl_dt, False, sensors) for p in policies for c in chunks]
        tasks += [(p, seeds[:n_rec], scenario, dispersions, model, ctrl_dt, True, sensors) for p in policies if n_rec]
        run = _worker
    if workers == 1 or len(tasks) == 1:  # in this process, with policies built afresh for this call
        from agents.evaluation.registry import make_policy

        built = {p: make_policy(p) for p in policies}
        if per_episode:
            results = [_worker(t, built[t[0]]) for t in tasks]
        else:
            results = [fly_chunk(*t[:-1], policies=built, sensors=t[-1]) for t in tasks]
    else:
        import multiprocessing as mp

        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                 initializer=_init_worker) as ex:
            results = list(ex.map(run, tasks))
    wall = time.perf_counter() - t0
    rows: dict[str, list] = {p: [] for p in policies}
    trajectories: dict[str, list] = {p: [] for p in policies}
    if per_episode:  # a task: one policy's episodes, recorded or not
        for task, res in zip(tasks, results, strict=True):
            (trajectories if task[6] else rows)[task[0]].extend(res)
    else:  # a task: every policy's rows on a chunk, the recorded seeds' with their trajectories
        for res in results:
            for p, rs in res.items():
                for r in rs:
                    if "trajectory" in r:
                        trajectories[p].append(dict(r))
                        del r["trajectory"]
                    rows[p].append(r)
    for p in policies:
        trajectories[p].sort(key=lambda r: r["seed"])
    for p in policies:
        rows[p].sort(key=lambda r: r["seed"])
    target = build_config(scenario=scenario, model=model).target_apoapsis_m
    target_km = None if target is None else target * 1e-3
    summaries = {p: summarize(rows[p], target_km) for p in policies}
    for p in policies[1:]:  # each against the first policy named (the baseline), same seeds
        summaries[p]["paired"] = {"vs": policies[0], **paired(rows[policies[0]], rows[p])}
    if ceiling == "auto":
        ceiling = ceiling_file(scenario, dispersions, model)
        ceiling = ceiling if ceiling.exists() else None
    if held_ceiling == "auto":
        held_ceiling = held_ceiling_file(scenario, dispersions, model)
        held_ceiling = held_ceiling if held_ceiling.exists() else None
    ceiling_rows: dict[str, dict] = {}
    ceiling_path = held_path = None
    free_table = None
    for kind, path in (("ceiling", ceiling), ("held", held_ceiling)):
        if path is None:
            continue
        check_ceiling(path, scenario, dispersions, model)
        hold = ceiling_hold_s(path)
        if kind == "ceiling" and hold:
            raise ValueError(f"ceiling {path}: a held ceiling (the reel held until {hold:g} s), not the ceiling; "
                             "pass it as the held ceiling (--held-ceiling)")
        if kind == "held" and not hold:
            raise ValueError(f"held ceiling {path}: holds the reel for 0 s (the ceiling itself); a held ceiling "
                             "is an agents.ceiling --hold-until-s run")
        table_ = load_ceiling(path)
        missing = [s for s in seeds if s not in table_]
        if missing:
            raise ValueError(f"{'held ceiling' if hold else 'ceiling'} {path}: no result for {len(missing)} of the "
                             f"{len(seeds)} seeds (first {missing[0]}); run agents.ceiling on them")
        key = "ceiling_share" if kind == "ceiling" else "held_ceiling_share"
        for p in policies:
            summaries[p][key] = ceiling_share(rows[p], table_)
        row = ceiling_summary(table_, seeds)
        if kind == "ceiling":
            free_table, ceiling_path = table_, str(path)
            ceiling_rows["ceiling"] = row
        else:
            held_path = str(path)
            row["hold_until_s"] = hold
            if free_table is not None:  # how much of the ceiling holding the reel keeps
                row["ceiling_share"] = ceiling_share([{"seed": s, "within_limits": table_[s]["feasible"]}
                                                      for s in seeds], free_table)
            ceiling_rows[f"ceiling, reel held to {hold:g} s"] = row
    summaries = {**ceiling_rows, **summaries}
    return {"scenario": scenario, "dispersions": dispersions, "model": model, "ctrl_dt_s": ctrl_dt,
            "sensor_noise": None if sensor_model is None else sensor_model.to_dict(),
            "seeds": [seeds[0], seeds[-1]], "episodes": len(seeds), "workers": workers, "wall_s": wall,
            "target_apoapsis_km": target_km, "ceiling_file": ceiling_path, "held_ceiling_file": held_path,
            "summaries": summaries, "rows": rows,
            "trajectories": trajectories}


def plot(result: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pols = list(result["rows"])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for p in pols:
        rows = result["rows"][p]
        e = [r["eccentricity"] for r in rows if math.isfinite(r["eccentricity"])]
        axes[0].hist(e, bins=30, histtype="step", label=p)
        axes[1].hist([r["peak_tension_over_strength"] for r in rows], bins=30, histtype="step", label=p)
        axes[2].hist([r["peak_temperature_K"] for r in rows if r["peak_temperature_K"] is not None], bins=30,
                     histtype="step", label=p)
    axes[0].axvline(1.0, color="k", lw=0.8)
    axes[0].set_xlabel("final eccentricity")
    axes[1].set_xlabel("peak tension / strength")
    axes[2].set_xlabel("peak temperature (K)")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{result['scenario']}, {result['dispersions']} dispersions, {result['episodes']} seeds")
    fig.tight_layout()
    fig.savefig(out / "distributions.png", dpi=100)
    plt.close(fig)
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    for i, p in enumerate(pols):
        for j, r in enumerate(result["trajectories"].get(p, [])):
            tr = r["trajectory"]
            kw = {"color": f"C{i}", "alpha": 1.0 - 0.3 * j, "label": p if j == 0 else None}
            axes[0].plot(tr["t_s"], np.array(tr["probe_altitude_m"]) * 1e-3, **kw)
            axes[1].plot(tr["t_s"], tr["reel_speed_m_s"], **kw)
            axes[2].plot(tr["t_s"], np.array(tr["tension_reel_N"]) * 1e-3, **kw)
    axes[0].set_ylabel("probe altitude (km)")
    axes[1].set_ylabel("reel speed (m/s)")
    axes[2].set_ylabel("tension at reel (kN)")
    axes[2].set_xlabel("time (s)")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"example trajectories (seeds {result['seeds'][0]} ...)")
    fig.tight_layout()
    fig.savefig(out / "trajectories.png", dpi=100)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    """The command's argument parser (the CLI reference is generated from it)."""
    from tether_env.cli import positive_int
    ap = argparse.ArgumentParser(prog="python -m agents.evaluate", description=__doc__.splitlines()[0])
    ap.add_argument("--policy", nargs="+", required=True,
                    help="passive | schedule:<yaml> | open-loop-optimized | tension-setpoint | npc | ppo:<run dir> "
                         "(each once)")
    ap.add_argument("--scenario", default="control_benchmark_v1",
                    help="benchmark scenario (a name in configs/scenarios or a YAML file; default the current benchmark, v1)")
    ap.add_argument("--dispersions", default="nominal", choices=tuple(dispersion_names()),
                    help="dispersion set (tether_env/dispersions.py; gram: evaluation seed k flies Mars-GRAM profile k)")
    ap.add_argument("--episodes", type=positive_int, default=100, help="episodes per policy, >= 1")
    ap.add_argument("--model", default="lumped", choices=model_choices(), help="the environment's model")
    ap.add_argument("--ctrl-dt", type=float, default=None, help="control step, s (default: the scenario's)")
    ap.add_argument("--workers", type=positive_int, default=None, help="processes, >= 1 (default: all cores)")
    ap.add_argument("--per-episode", action="store_true",
                    help="fly every policy one episode at a time in the process pool (default: the batchable "
                         "policies as shared lanes of a vector environment per chunk of seeds; the same rows)")
    ap.add_argument("--ceiling", default="auto",
                    help="per-seed ceiling file (default: configs/ceiling/<scenario>-<dispersions>-<model>.json "
                         "if it exists; 'none': no ceiling row)")
    ap.add_argument("--held-ceiling", default="auto",
                    help="per-seed held ceiling file (agents.ceiling --hold-until-s; default: configs/ceiling/"
                         "<scenario>-<dispersions>-<model>-held150.json if it exists; 'none': no such row)")
    ap.add_argument("--sensor-noise", default="none", choices=("none", "flight"),
                    help="noise on what the policies read (tether_env.envs.sensors; 'flight': the flight-like "
                         "one-sigmas); the verdicts read the truth")
    ap.add_argument("--sensor-noise-level", type=float, default=None,
                    help="multiplier of the sensor sigmas, >= 0 (with --sensor-noise flight; default 1)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of the table")
    ap.add_argument("--out", default=None, help="directory for results.json, table.md and plots")
    return ap


def main(argv=None) -> int:
    from agents.evaluation.registry import check_policy_spec
    from tether_env.cli import prepare_out_dir
    from tether_env.simulate import dumps_json

    ap = build_parser()
    args = ap.parse_args(argv)
    if args.sensor_noise_level is not None and args.sensor_noise == "none":
        ap.error("--sensor-noise-level: given without --sensor-noise flight")
    level = 1.0 if args.sensor_noise_level is None else args.sensor_noise_level
    dup = sorted({p for p in args.policy if args.policy.count(p) > 1})
    if dup:
        ap.error(f"--policy: {', '.join(dup)} given more than once (each policy is evaluated once)")
    try:  # usage errors before any episode: exit 2 with a message
        from tether_env.envs.sensors import resolve as resolve_sensors

        try:
            resolve_sensors(None if args.sensor_noise == "none" else args.sensor_noise, level)
        except ValueError as exc:
            raise ValueError(f"--sensor-noise-level: {exc}") from None
        for p in args.policy:
            check_policy_spec(p)
        if args.out:
            prepare_out_dir(args.out, "--out")
    except ValueError as exc:
        ap.error(str(exc))
    for flag, value in (("--ceiling", args.ceiling), ("--held-ceiling", args.held_ceiling)):
        if value not in ("auto", "none"):  # a named file: readable and per-seed, before any episode
            try:
                if any("feasible" not in r for r in load_ceiling(value).values()):
                    raise KeyError("feasible")
                ceiling_hold_s(value)
            except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
                ap.error(f"{flag} {value}: not a per-seed result file of agents.evaluation.ceiling ({exc!r})")
    try:
        res = evaluate(args.policy, args.scenario, args.dispersions, args.episodes, args.model, args.ctrl_dt,
                       args.workers, record=args.out is not None,
                       ceiling=None if args.ceiling == "none" else args.ceiling, per_episode=args.per_episode,
                       held_ceiling=None if args.held_ceiling == "none" else args.held_ceiling,
                       sensor_noise=None if args.sensor_noise == "none" else args.sensor_noise,
                       sensor_noise_level=level)
    except ValueError as exc:  # an invalid scenario or environment argument
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        return 2
    tab = table(res["summaries"], res["target_apoapsis_km"])
    header = (f"{res['scenario']}, {res['dispersions']} dispersions, {res['model']} model, seeds "
              f"{res['seeds'][0]}..{res['seeds'][1]} ({res['episodes']}), {res['workers']} workers, "
              f"{res['wall_s']:.0f} s wall")
    if res["sensor_noise"] is not None:
        sn = res["sensor_noise"]
        header += f", sensor noise {sn['name']} x {sn['level']:g}"
    if args.json:
        print(dumps_json({k: v for k, v in res.items() if k != "trajectories"}, indent=1))
    else:
        print(header)
        print(tab)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.json").write_text(dumps_json(res, indent=1) + "\n")
        (out / "table.md").write_text(header + "\n\n" + tab + "\n")
        plot(res, out)
        print(f"wrote {out}/results.json, table.md, distributions.png, trajectories.png", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
