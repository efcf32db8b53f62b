"""Evaluate policies on the same fixed seeds and print one comparison table.

    python -m agents.evaluate --policy passive npc:configs/policies/npc_v1.yaml select:agents/pretrained/select_v1 \\
        --scenario control_benchmark_v1 --dispersions nominal --episodes 200 [--model lumped] [--ctrl-dt 1]
        [--workers N] [--per-episode] [--sensor-noise flight [--sensor-noise-level X]] [--json]
        [--out DIR [--overwrite | --resume]] [--no-progress]

Episode k flies seed ``EVAL_SEED_BASE + k`` (:data:`tether_env.envs.EVAL_SEEDS` first, continued past
its 100 entries), the same for every policy, so the comparison is paired.

How the episodes run: the seeds are dealt into chunks, :data:`CHUNKS_PER_WORKER` per worker process
(of :data:`MIN_CHUNK_SEEDS` seeds at least; interleaved, so the chunks cost about the same; one numba
and one BLAS thread per worker: the processes are the parallelism), and each chunk flies every policy
(:func:`fly_chunk`). The policies that can fly as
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
  crossed a working limit;
- *limits crossed*: which limits decided: the episodes that crossed each of
  :data:`tether_env.outcomes.LIMIT_NAMES` (the environment's ``info["limits_crossed"]``: above the
  working tension or temperature limit, slack, snapped, melted, not captured into the band; an
  episode may cross several), the non-zero counts only (``none``: every episode within limits).
  The JSON rows carry each episode's ``limits_crossed`` (a list of those names, in that order,
  empty exactly when ``within_limits``), the summaries the count of every name.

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
``results.json``, ``table.md`` and the plots ``distributions.png`` and ``trajectories.png`` into a
new or empty folder (``--overwrite`` replaces these files in one that is not). A progress bar over
the episodes of all workers goes to stderr (none under ``--json`` or with ``--no-progress``).

Every argument is checked before the first episode (one line naming the flag, exit 2): the policy
names (:func:`agents.evaluation.registry.check_policy_spec`), the scenario and control step (at most
:data:`MAX_CONTROL_STEPS` steps an episode), the ceiling files, ``--out``, and what the run would
take: ``--episodes`` while its rows fit in half the available memory (:data:`ROW_BYTES` a row), at
most 200 with ``gram`` (its Mars-GRAM profiles; past them seed k would re-fly profile k mod 200), and
``--workers`` capped at the cores this process may use (with a note). A ceiling file that covers
only some of the seeds gives its shares over those, and says so (``seeds_covered`` of ``seeds``,
the table's "over k of n seeds").

Interrupted: SIGINT (Ctrl-C) or SIGTERM stops the pool's workers (which also end by themselves when
this process dies, however: :func:`exit_with_parent`), writes the rows of the seeds every policy
finished (the finished chunks) to ``--out``'s ``results.json`` marked ``partial`` (and its table to
``table.md``), says so in one line and exits 130 / 143. The same command with ``--resume`` keeps
those seeds and flies the others, to the rows of an uninterrupted run (the non-finite values that
``results.json`` writes as null are restored from ``partial.nonfinite``). A partial file whose rows
lack ``limits_crossed`` (written before the rows carried it) is refused: start it again with
``--overwrite``.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import time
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
from tether_env.outcomes import LIMIT_NAMES  # noqa: E402

N_TRAJECTORIES = 3  # example trajectories recorded per policy (the first seeds)
MAX_LANES = 256  # lanes of one vector environment; more seeds fly as several batches in turn
MAX_SHARED_LANES = 1024  # lanes (policies x seeds) of one shared vector environment (fly_shared)
#: chunks of seeds per worker (fly_chunk), and the fewest seeds a chunk holds: a finished chunk is what
#: an interrupted run keeps (and what the progress bar counts), while each chunk costs a vector
#: environment's set-up (~0.5 CPU-s; 24 seeds of the main job's policies: 25.9 CPU-s as one chunk,
#: 27.4 as four)
CHUNKS_PER_WORKER = 4
MIN_CHUNK_SEEDS = 5
#: memory an episode row takes while an evaluation runs (the row, its copy from the worker, its
#: JSON text), bytes: what --episodes is checked against before the first episode
ROW_BYTES = 4096
#: control steps an episode may take at most (--ctrl-dt >= run.max_time_s / this): a finer step would
#: fly each episode for hours
MAX_CONTROL_STEPS = 100_000
#: the files ``--out`` writes (``--overwrite`` replaces these, and only these)
OUT_FILES = ("results.json", "table.md", "distributions.png", "trajectories.png")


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
    within limits that the ceiling's search called infeasible; over the seeds of ``rows`` that the
    ceiling covers (when that is not all of them: ``seeds_covered`` of ``seeds``)."""
    covered = [r for r in rows if r["seed"] in ceiling]
    feas = [r for r in covered if ceiling[r["seed"]]["feasible"]]
    got = sum(r["within_limits"] for r in feas)
    beyond = sum(r["within_limits"] and not ceiling[r["seed"]]["feasible"] for r in covered)
    out = {"share": got / len(feas) if feas else 0.0, "achieved": got, "ceiling_feasible": len(feas),
           "beyond_ceiling": beyond}
    if len(covered) < len(rows):
        out.update(seeds_covered=len(covered), seeds=len(rows))
    return out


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
            "return": float(r["return"]), "wall_s": wall_s,
            "limits_crossed": limits_list(r["limits_crossed"])}


def limits_list(names) -> list[str]:
    """An episode's ``limits_crossed`` as the rows carry it: a list of names of
    :data:`~tether_env.outcomes.LIMIT_NAMES`, in that order (ValueError for another name)."""
    names = list(names)
    unknown = [n for n in names if n not in LIMIT_NAMES]
    if unknown:
        raise ValueError(f"limits_crossed: {unknown!r} not among {', '.join(LIMIT_NAMES)}")
    return [n for n in LIMIT_NAMES if n in names]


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


def _init_worker(parent_pid: int | None = None, single_thread: bool = True) -> None:
    """A pool worker: it ends with its parent (:func:`exit_with_parent`), leaves Ctrl-C to the
    parent (which stops the pool) and runs one thread of numba and of BLAS (``single_thread``): the
    workers are the parallelism (one per core). With OpenBLAS's own threads the PPO agents' small
    matrix products spin-waited on the other worker's core: the v1 main job took 144 s and 268 CPU-s
    against 87 s and 162 CPU-s (2 cores)."""
    exit_with_parent(parent_pid)
    if single_thread:
        import numba
        from threadpoolctl import threadpool_limits

        numba.set_num_threads(1)
        threadpool_limits(limits=1)


def exit_with_parent(parent_pid: int | None) -> None:
    """Make this (pool worker) process end when ``parent_pid``, its parent, does, however that ends
    (SIGKILL included): on Linux the kernel sends it SIGTERM (``prctl(PR_SET_PDEATHSIG)``), elsewhere
    a daemon thread polls the parent's id. SIGTERM ends it at once (the default action, whatever
    was inherited); SIGINT is ignored: a Ctrl-C reaches the whole process group, and it is the
    parent's to handle, by stopping the pool. A parent already gone: exit now."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if parent_pid is None:
        return
    watched = False
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            watched = libc.prctl(1, int(signal.SIGTERM), 0, 0, 0) == 0  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            watched = False
    if os.getppid() != parent_pid:  # the parent ended before the line above
        os._exit(1)
    if not watched:
        import threading

        def watch() -> None:
            while os.getppid() == parent_pid:
                time.sleep(0.5)
            os._exit(1)

        threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


class Stop(BaseException):
    """Raised in the main thread by :func:`stop_on_sigterm`'s handler (a BaseException, as
    KeyboardInterrupt is, so that no ``except Exception`` on the way swallows it)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = int(signum)


class EvaluationInterrupted(Exception):
    """An evaluation stopped by SIGINT or SIGTERM: ``result``, the result over the seeds every
    policy finished (``result["partial"]`` says how many; ``--resume`` flies the rest)."""

    def __init__(self, signum: int, result: dict):
        self.signum, self.result = int(signum), result
        part = result["partial"]
        super().__init__(f"interrupted by {signal.Signals(self.signum).name}: {part['episodes_finished']} of "
                         f"{part['episodes']} episodes of each policy finished")


@contextlib.contextmanager
def stop_on_sigterm():
    """Within: SIGTERM raises :class:`Stop` in the main thread (elsewhere nothing changes), so that
    a ``finally`` stops the pool's workers and the finished work is kept."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_term(signum, frame):
        raise Stop(signum)

    prev = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, prev)


@contextlib.contextmanager
def signals_held():
    """Within: SIGINT and SIGTERM are ignored (in the main thread), e.g. while the workers are being
    stopped or the finished rows written, so that a second signal cannot cut that short."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    prev = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in prev.items():
            signal.signal(s, h)


def _call_indexed(task: tuple) -> tuple[int, object]:
    fn, i, job = task
    return i, fn(job)


def run_pool(fn, tasks: list, workers: int, on_result, single_thread: bool = True) -> None:
    """``fn`` over ``tasks`` in a pool of ``workers`` spawned processes (at most one per task);
    ``on_result(i, result)`` in the main process as each task finishes (completion order). The
    workers end with this process (:func:`exit_with_parent`); on any exit from here (an error, a
    KeyboardInterrupt, :class:`Stop`) they are terminated and joined before it propagates."""
    import multiprocessing as mp

    pool = mp.get_context("spawn").Pool(processes=max(1, min(workers, len(tasks))), initializer=_init_worker,
                                        initargs=(os.getpid(), single_thread))
    try:
        for i, res in pool.imap_unordered(_call_indexed, [(fn, i, t) for i, t in enumerate(tasks)]):
            on_result(i, res)
    finally:
        with signals_held():
            pool.terminate()
            pool.join()


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the platform tells, else all)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}" if n < 1e21 else f"{n:.2e} {unit}"
        n /= 1000
    return f"{n:.3g} PB"


def memory_problem(count: int, bytes_each: int, what: str) -> str | None:
    """Why ``count`` items (``what``: their name, e.g. "episodes of 3 policies") of ``bytes_each``
    bytes each cannot be held in memory here (more than half of what is available), with the
    estimate and the largest count that fits; None when they fit or the memory is unknown."""
    from tether_env.simulate import available_memory_bytes  # the one reading of the machine's memory

    mem = available_memory_bytes()
    avail = None if mem is None else int(mem)
    need = int(count) * int(bytes_each)
    if avail is None or need <= avail // 2:
        return None
    return (f"{count} {what} would take about {_size(need)} of memory ({bytes_each} bytes each), more than half "
            f"of the {_size(avail)} available here; at most {avail // 2 // int(bytes_each)} fit")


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
            "limits_crossed": {name: sum(name in r["limits_crossed"] for r in rows) for name in LIMIT_NAMES},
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
            f"paired vs {first}: +/- (McNemar p)", "captured", apo, "T/strength p95", "temp p95 (K)", "failures",
            "limits crossed"]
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
                    f" (+{cs['beyond_ceiling']} beyond)" if cs["beyond_ceiling"] else "") + (
                    f" (over {cs['seeds_covered']} of {cs['seeds']} seeds)" if "seeds_covered" in cs else ""))
        return out

    for name, s in summaries.items():
        lo, hi = s["within_limits_ci95"]
        fails = ", ".join(f"{k} {v}" for k, v in s["failures"].items()) or "none"
        if s.get("ceiling"):
            cells = [name, str(s["episodes"]), f"{s['within_limits_rate']:.3f} [{lo:.3f}, {hi:.3f}]",
                     *shares(s), "-", "-", "-", "-", "-", f"infeasible: {fails}", "-"]
            lines.append("| " + " | ".join(cells) + " |")
            continue
        a = ("-" if s["apoapsis_median_km"] is None else f"{s['apoapsis_median_km']:.3g} / {s['apoapsis_p95_km']:.3g}")
        temp = "-" if s["peak_temperature_p95_K"] is None else f"{s['peak_temperature_p95_K']:.0f}"
        pv = s.get("paired")
        pcol = "-" if not pv else f"+{pv['wins']} / -{pv['losses']} ({pv['mcnemar_p']:.2g})"
        cells = [name, str(s["episodes"]), f"{s['within_limits_rate']:.3f} [{lo:.3f}, {hi:.3f}]", *shares(s), pcol,
                 f"{s['capture_rate']:.3f}", a, f"{s['peak_tension_over_strength_p95']:.3f}", temp, fails,
                 limits_cell(s.get("limits_crossed"))]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def limits_cell(counts: dict | None) -> str:
    """The table's *limits crossed* cell of a summary's ``limits_crossed`` counts: the non-zero ones
    in :data:`~tether_env.outcomes.LIMIT_NAMES` order, ``none`` when every count is 0, ``-`` without
    counts (a results file written before the summaries carried them)."""
    if counts is None:
        return "-"
    return ", ".join(f"{k} {v}" for k, v in counts.items() if v) or "none"


def _ceilings(ceiling, held_ceiling, scenario: str, dispersions: str, model: str, seeds: list[int]) -> list:
    """The ceiling files to read, checked before any episode: ``[(kind, path, table, hold_s)]``
    (kind "ceiling" or "held"; "auto": the committed file of the tier if there is one). ValueError
    for a file of another benchmark version, a held file as the ceiling or a free one as the held
    ceiling, and a file that covers none of ``seeds`` (one that covers some: its shares are over
    those, :func:`ceiling_share`)."""
    if ceiling == "auto":
        ceiling = ceiling_file(scenario, dispersions, model)
        ceiling = ceiling if ceiling.exists() else None
    if held_ceiling == "auto":
        held_ceiling = held_ceiling_file(scenario, dispersions, model)
        held_ceiling = held_ceiling if held_ceiling.exists() else None
    out = []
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
        if not any(s in table_ for s in seeds):
            raise ValueError(f"{'held ceiling' if hold else 'ceiling'} {path}: no result for any of the "
                             f"{len(seeds)} seeds (first {seeds[0]}); run agents.ceiling on them, or pass "
                             f"{'--held-ceiling' if hold else '--ceiling'} none")
        out.append((kind, path, table_, hold))
    return out


def _ceiling_rows(ceilings: list, rows: dict[str, list], seeds: list[int]) -> tuple[dict, dict, str | None,
                                                                                      str | None]:
    """The ceiling rows of the table and, per policy, its share columns, over ``seeds`` (those
    every policy has a row for): ``(ceiling rows, {policy: {key: share}}, ceiling file, held file)``."""
    ceiling_rows: dict[str, dict] = {}
    shares: dict[str, dict] = {p: {} for p in rows}
    ceiling_path = held_path = None
    free_table = None
    for kind, path, table_, hold in ceilings:
        covered = [s for s in seeds if s in table_]
        if kind == "ceiling":
            ceiling_path = str(path)
        else:
            held_path = str(path)
        if not covered:  # an interrupted run's finished seeds, none of them covered
            continue
        key = "ceiling_share" if kind == "ceiling" else "held_ceiling_share"
        for p in rows:
            shares[p][key] = ceiling_share(rows[p], table_)
        row = ceiling_summary(table_, covered)
        if len(covered) < len(seeds):
            row.update(seeds_covered=len(covered), seeds=len(seeds))
        if kind == "ceiling":
            free_table = table_
            ceiling_rows["ceiling"] = row
        else:
            row["hold_until_s"] = hold
            if free_table is not None:  # how much of the ceiling holding the reel keeps
                row["ceiling_share"] = ceiling_share([{"seed": s, "within_limits": table_[s]["feasible"]}
                                                      for s in covered], free_table)
            ceiling_rows[f"ceiling, reel held to {hold:g} s"] = row
    return ceiling_rows, shares, ceiling_path, held_path


#: the row fields that are always numbers (a null in a results.json written by dumps_json was a NaN)
_NUMBER_FIELDS = ("eccentricity", "peak_tension_over_strength", "total_cost_s", "return", "wall_s")


def _nonfinite_cells(rows: dict[str, list]) -> list[list]:
    """``[policy, seed, field, "nan" | "inf" | "-inf"]`` for each row value that is not finite:
    results.json writes them as null (valid JSON), and a resumed run restores them from this list."""
    out = []
    for p, rs in rows.items():
        for r in rs:
            for k, v in r.items():
                if isinstance(v, float) and not math.isfinite(v):
                    out.append([p, r["seed"], k, repr(v)])
    return out


def load_results(path: str | Path) -> dict:
    """An earlier ``results.json`` (of ``--out``), as :func:`evaluate` takes it to go on from
    (``keep``): its rows with the non-finite values restored (``partial.nonfinite``) and its
    trajectories' nulls back to NaN. ValueError if it is not a results file of this command."""
    import json

    path = Path(path)
    try:
        data = json.loads(path.read_text())
        rows, trajectories = data["rows"], data.get("trajectories") or {}
        if not isinstance(rows, dict) or not all(isinstance(v, list) for v in rows.values()):
            raise TypeError("rows is not a mapping of policy to rows")
        for rs in rows.values():
            for r in rs:
                int(r["seed"])
        for key in ("scenario", "dispersions", "model", "episodes"):
            data[key]  # noqa: B018 - present, or KeyError
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path}: not a results file of agents.evaluate ({exc!r})") from None
    cells = {(p, int(seed), k): float(v) for p, seed, k, v in (data.get("partial") or {}).get("nonfinite", [])}
    for p, rs in rows.items():
        for r in rs:
            for k in _NUMBER_FIELDS:
                if r.get(k, 0.0) is None:
                    r[k] = math.nan
            for k in list(r):
                if (p, int(r["seed"]), k) in cells:
                    r[k] = cells[(p, int(r["seed"]), k)]
    for rs in trajectories.values():
        for r in rs:
            for k, v in r.get("trajectory", {}).items():
                r["trajectory"][k] = [math.nan if x is None else x for x in v]
    data["trajectories"] = trajectories
    return data


class ResumeMismatch(ValueError):
    """The earlier results given to go on from (``keep``, ``--resume``) are of another evaluation."""


def _kept(keep: dict | None, settings: dict, policies: list[str], seeds: list[int], n_rec: int,
          fingerprint: str) -> tuple[dict, dict]:
    """The rows and trajectories an earlier run of the same evaluation finished (``keep``: what
    :func:`load_results` read), by policy: only the seeds every policy finished. ValueError when
    ``keep`` is another evaluation (its settings, policies or benchmark fingerprint differ)."""
    rows: dict[str, dict[int, dict]] = {p: {} for p in policies}
    traj: dict[str, dict[int, dict]] = {p: {} for p in policies}
    if keep is None:
        return rows, traj
    have = {k: keep.get(k) for k in settings}
    if have != settings or list(keep["rows"]) != list(policies):
        diff = [f"{k} {have[k]!r}, not {settings[k]!r}" for k in settings if have[k] != settings[k]]
        if list(keep["rows"]) != list(policies):
            diff.append(f"policies {list(keep['rows'])}, not {list(policies)}")
        raise ResumeMismatch(f"the earlier results hold another evaluation ({'; '.join(diff)}); rerun with its "
                         "arguments, or choose another --out")
    old = (keep.get("partial") or {}).get("fingerprint")
    if old is not None and old != fingerprint:
        raise ResumeMismatch(f"the earlier results were flown on another version of the benchmark (fingerprint "
                         f"{old[:12]} against {fingerprint[:12]}); start again with --overwrite")
    old_rows = [(p, r) for p in policies for r in [*keep["rows"][p], *keep["trajectories"].get(p, [])]]
    lacking = [(p, int(r["seed"])) for p, r in old_rows if "limits_crossed" not in r]
    if lacking:
        p, seed = lacking[0]
        raise ResumeMismatch(f"{len(lacking)} earlier rows lack limits_crossed (first: {p}, seed {seed}; written "
                             "before the rows carried it); start again with --overwrite")
    wanted = set(seeds)
    done = None
    for p in policies:
        have_p = {int(r["seed"]) for r in keep["rows"][p]} & wanted
        done = have_p if done is None else done & have_p
    for p in policies:
        rows[p] = {int(r["seed"]): r for r in keep["rows"][p] if int(r["seed"]) in done}
        traj[p] = {int(r["seed"]): r for r in keep["trajectories"].get(p, []) if int(r["seed"]) in seeds[:n_rec]}
    return rows, traj


def evaluate(policies: list[str], scenario: str = "control_benchmark_v1", dispersions: str = "nominal",
             episodes: int = 100, model: str = "lumped", ctrl_dt: float | None = None, workers: int | None = None,
             record: bool = False, ceiling: str | Path | None = "auto", per_episode: bool = False,
             held_ceiling: str | Path | None = "auto", sensor_noise=None, sensor_noise_level: float = 1.0,
             progress: bool = False, keep: dict | None = None) -> dict:
    """Run every policy on the same seeds; returns {"summaries", "rows", "seeds", ...}. ``ceiling``:
    a per-seed ceiling file, "auto" (the committed file of this tier, if there is one) or None.
    ``held_ceiling``: the same for the held ceiling (:func:`held_ceiling_file`; the best with the draw
    known when the reel holds until the pass shows the density): a second ceiling row and, per
    policy, ``held_ceiling_share`` (the table's *share of held ceiling*).
    ``per_episode``: fly every policy one episode at a time in the process pool, the batchable ones
    too (module docstring; the rows are the same either way, but for ``wall_s``).
    ``sensor_noise``, ``sensor_noise_level``: the environment's (:mod:`tether_env.envs.sensors`;
    None: exact measurements), recorded in the result's ``sensor_noise``. ``workers``: processes, at
    most (and by default) the cores this process may use (the result's ``workers``: those used).

    Every argument (the ceiling files included) is checked before the first episode (ValueError).
    ``progress``: a progress bar over the episodes on stderr. ``keep``: an earlier, interrupted run
    of the same evaluation (:func:`load_results`): its finished seeds are kept and only the others
    flown, to the rows an uninterrupted run gives. SIGINT or SIGTERM stops the workers and raises
    :class:`EvaluationInterrupted` with the result over the finished seeds (``partial``)."""
    from agents.common import benchmark_fingerprint
    from tether_env.dispersions import N_GRAM_PROFILES
    from tether_env.envs.core import build_config
    from tether_env.envs.sensors import resolve as resolve_sensors

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes: {episodes!r} must be an integer >= 1")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers: {workers!r} must be an integer >= 1 (or None: all cores)")
    if not isinstance(per_episode, (bool, np.bool_)):
        raise ValueError(f"per_episode: {per_episode!r} is not true or false")
    policies = [str(p).strip() for p in policies]
    if not policies or not all(policies):
        raise ValueError(f"policies: {policies!r}: expected one or more policy names")
    dup = sorted({p for p in policies if policies.count(p) > 1})
    if dup:
        raise ValueError(f"policies: {', '.join(dup)} named more than once")
    if dispersions == "gram" and episodes > N_GRAM_PROFILES:
        raise ValueError(f"episodes: {episodes} with the gram set, which has {N_GRAM_PROFILES} Mars-GRAM profiles "
                         f"(evaluation seed k flies profile k; past {N_GRAM_PROFILES} they would repeat): at most "
                         f"{N_GRAM_PROFILES}")
    problem = memory_problem(episodes, ROW_BYTES * len(policies), f"episodes of {len(policies)} policies")
    if problem:
        raise ValueError(f"episodes: {problem}")
    # the environment's arguments (scenario, model, control step, dispersions, sensors): ValueError
    # here, before any episode
    cfg = build_config(scenario=scenario, model=model, ctrl_dt_s=ctrl_dt, dispersions=dispersions,
                       sensor_noise=sensor_noise, sensor_noise_level=sensor_noise_level)
    sensor_model = resolve_sensors(sensor_noise, sensor_noise_level)
    sensors = None if sensor_model is None else (sensor_noise, float(sensor_noise_level))
    seeds = eval_seeds(episodes)
    ceilings = _ceilings(ceiling, held_ceiling, scenario, dispersions, model, seeds)
    workers = min(workers or usable_cores(), usable_cores())  # more processes would only share the cores
    n_rec = N_TRAJECTORIES if record else 0
    target = cfg.target_apoapsis_m
    target_km = None if target is None else target * 1e-3
    fingerprint = benchmark_fingerprint(scenario, dispersions, model)
    settings = {"scenario": scenario, "dispersions": dispersions, "model": model, "ctrl_dt_s": ctrl_dt,
                "sensor_noise": None if sensor_model is None else sensor_model.to_dict(), "episodes": len(seeds)}
    if keep is not None:  # JSON's view of the settings (a tuple as a list)
        import json

        settings = json.loads(json.dumps(settings))
    rows, trajectories = _kept(keep, settings, policies, seeds, n_rec, fingerprint)
    kept = len(rows[policies[0]])
    todo = [s for s in seeds if s not in rows[policies[0]]]
    rec = [s for s in seeds[:n_rec] if s in todo]
    t0 = time.perf_counter()
    if not per_episode:
        # every policy on each chunk of seeds, the batchable ones sharing lanes while they agree
        # (fly_chunk): CHUNKS_PER_WORKER chunks per worker (fewer for a short run: MIN_CHUNK_SEEDS
        # seeds each at least), more if one would exceed MAX_SHARED_LANES lanes; interleaved seeds,
        # so that the chunks cost about the same; the recorded seeds lead their chunks
        per_chunk = max(1, MAX_SHARED_LANES // len(policies))  # seeds a chunk may hold
        n_chunks = min(len(todo), max(workers, math.ceil(len(todo) / per_chunk),
                                      min(CHUNKS_PER_WORKER * workers, len(todo) // MIN_CHUNK_SEEDS)))
        tasks = [(list(policies), todo[i::n_chunks], scenario, dispersions, model, ctrl_dt,
                  sum(1 for s in todo[i::n_chunks] if s in rec), sensors) for i in range(n_chunks)]
        run = _chunk_worker
    else:  # every policy one episode at a time, the trajectories as separate episodes
        n_chunks = max(1, min(len(todo), 4 * workers))
        chunks = [todo[i::n_chunks] for i in range(n_chunks)] if todo else []
        tasks = [(p, c, scenario, dispersions, model, ctrl_dt, False, sensors) for p in policies for c in chunks]
        tasks += [(p, [s for s in seeds[:n_rec] if s not in trajectories[p]], scenario, dispersions, model, ctrl_dt,
                   True, sensors) for p in policies if len(trajectories[p]) < n_rec]
        run = _worker
    fresh: dict[str, dict[int, dict]] = {p: {} for p in policies}  # this run's rows, by seed

    def collect(i: int, res) -> None:
        task = tasks[i]
        if per_episode:  # a task: one policy's episodes, recorded or not
            for r in res:
                (trajectories if task[6] else fresh)[task[0]][r["seed"]] = r
            if not task[6]:
                bar.update(len(res))
            return
        for p, rs in res.items():  # a task: every policy's rows on a chunk, the recorded seeds' with trajectories
            for r in rs:
                if "trajectory" in r:
                    trajectories[p][r["seed"]] = dict(r)
                    del r["trajectory"]
                fresh[p][r["seed"]] = r
        bar.update(len(task[1]) * len(policies))

    from tqdm import tqdm

    bar = tqdm(total=len(seeds) * len(policies), initial=kept * len(policies), unit="episode", desc="evaluate",
               disable=not progress, file=sys.stderr, mininterval=0, miniters=1, smoothing=0)
    try:
        with stop_on_sigterm():
            if not tasks:
                pass
            elif workers == 1 or len(tasks) == 1:  # in this process, with policies built afresh for this call
                from agents.evaluation.registry import make_policy

                built = {p: make_policy(p) for p in policies}
                for i, t in enumerate(tasks):
                    collect(i, _worker(t, built[t[0]]) if per_episode else
                            fly_chunk(*t[:-1], policies=built, sensors=t[-1]))
            else:
                run_pool(run, tasks, workers, collect)
    except (KeyboardInterrupt, Stop) as exc:
        with signals_held():
            bar.close()
            signum = exc.signum if isinstance(exc, Stop) else int(signal.SIGINT)
            done = [s for s in seeds if all(s in rows[p] or s in fresh[p] for p in policies)]
            res = _assemble(policies, seeds, done, rows, fresh, trajectories, ceilings, settings, workers,
                            time.perf_counter() - t0, target_km)
            res["partial"] = {"signal": signal.Signals(signum).name, "episodes_finished": len(done),
                              "episodes": len(seeds), "fingerprint": fingerprint,
                              "nonfinite": _nonfinite_cells(res["rows"])}
        raise EvaluationInterrupted(signum, res) from None
    bar.close()
    res = _assemble(policies, seeds, seeds, rows, fresh, trajectories, ceilings, settings, workers,
                    time.perf_counter() - t0, target_km)
    if kept:
        res["resumed"] = {"episodes_kept": kept}
    return res


def _assemble(policies, seeds, done, rows, fresh, trajectories, ceilings, settings, workers, wall,
              target_km) -> dict:
    """The result over the seeds ``done`` (every policy's rows kept or flown there): summaries,
    the paired comparisons and the ceiling rows; the example trajectories of those seeds."""
    done_set = set(done)
    merged = {p: {**rows[p], **fresh[p]} for p in policies}
    by_policy = {p: [merged[p][s] for s in done] for p in policies}
    traj = {p: [trajectories[p][s] for s in sorted(trajectories[p]) if s in done_set] for p in policies}
    summaries = {p: summarize(by_policy[p], target_km) for p in policies}
    for p in policies[1:]:  # each against the first policy named (the baseline), same seeds
        summaries[p]["paired"] = {"vs": policies[0], **paired(by_policy[policies[0]], by_policy[p])}
    ceiling_rows, shares, ceiling_path, held_path = _ceiling_rows(ceilings, by_policy, list(done))
    for p in policies:
        summaries[p].update(shares[p])
    summaries = {**ceiling_rows, **summaries}
    return {"scenario": settings["scenario"], "dispersions": settings["dispersions"], "model": settings["model"],
            "ctrl_dt_s": settings["ctrl_dt_s"], "sensor_noise": settings["sensor_noise"],
            "seeds": [seeds[0], seeds[-1]], "episodes": len(seeds), "workers": workers, "wall_s": wall,
            "target_apoapsis_km": target_km, "ceiling_file": ceiling_path, "held_ceiling_file": held_path,
            "summaries": summaries, "rows": by_policy, "trajectories": traj}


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
                    help="passive | rate:<m/s> | tension:<N> | schedule:<yaml> | open-loop-optimized | "
                         "tension-setpoint | npc | npc:<yaml> | scheduled:<yaml> | ppo:<run dir> | select:<run dir> "
                         "(each once; agents.evaluation.registry)")
    ap.add_argument("--scenario", default="control_benchmark_v1",
                    help="benchmark scenario (a name in configs/scenarios or a YAML file; default the current benchmark, v1)")
    ap.add_argument("--dispersions", default="nominal", choices=tuple(dispersion_names()),
                    help="dispersion set (tether_env/dispersions.py; gram: evaluation seed k flies Mars-GRAM profile k, "
                         "so at most 200 episodes)")
    ap.add_argument("--episodes", type=positive_int, default=100,
                    help="episodes per policy, >= 1 (as many as their rows fit in memory)")
    ap.add_argument("--model", default="lumped", choices=model_choices(), help="the environment's model")
    ap.add_argument("--ctrl-dt", type=float, default=None,
                    help=f"control step, s (default: the scenario's; at most {MAX_CONTROL_STEPS} steps an episode)")
    ap.add_argument("--workers", type=positive_int, default=None,
                    help="processes, >= 1 (default, and at most: the cores this process may use)")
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
    ap.add_argument("--json", action="store_true", help="print JSON instead of the table (and no progress bar)")
    ap.add_argument("--out", default=None,
                    help="directory for results.json, table.md and plots (a new or empty one, unless --overwrite "
                         "or --resume); an interrupted run writes the finished seeds' rows there (partial)")
    ap.add_argument("--overwrite", action="store_true",
                    help="with --out: replace this command's files in a folder that is not empty")
    ap.add_argument("--resume", action="store_true",
                    help="with --out: keep the seeds an interrupted run of the same command finished there and "
                         "fly the others (the rows of an uninterrupted run)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar (it is on stderr)")
    return ap


def _write(res: dict, out: Path, header: str, tab: str | None, plots: bool = True) -> list[str]:
    """Write results.json, table.md and (``plots``) the plots of ``res`` into ``out``; the names."""
    from tether_env.simulate import dumps_json

    out.mkdir(parents=True, exist_ok=True)
    tmp = out / "results.json.tmp"
    tmp.write_text(dumps_json(res, indent=1) + "\n")
    tmp.replace(out / "results.json")  # atomic: a run stopped while writing leaves the earlier file
    names = ["results.json"]
    if tab is not None:
        (out / "table.md").write_text(header + "\n\n" + tab + "\n")
        names.append("table.md")
    if plots:
        plot(res, out)
        names += ["distributions.png", "trajectories.png"]
    return names


def _header(res: dict) -> str:
    header = (f"{res['scenario']}, {res['dispersions']} dispersions, {res['model']} model, seeds "
              f"{res['seeds'][0]}..{res['seeds'][1]} ({res['episodes']}), {res['workers']} workers, "
              f"{res['wall_s']:.0f} s wall")
    if res["sensor_noise"] is not None:
        sn = res["sensor_noise"]
        header += f", sensor noise {sn['name']} x {sn['level']:g}"
    part = res.get("partial")
    if part:
        header += (f"; PARTIAL: stopped by {part['signal']} after {part['episodes_finished']} of {part['episodes']} "
                   "episodes of each policy (--resume finishes it)")
    return header


def main(argv=None) -> int:
    from agents.evaluation.registry import check_policy_spec
    from tether_env.cli import prepare_out_dir
    from tether_env.dispersions import N_GRAM_PROFILES
    from tether_env.simulate import dumps_json

    ap = build_parser()
    args = ap.parse_args(argv)
    if args.sensor_noise_level is not None and args.sensor_noise == "none":
        ap.error("--sensor-noise-level: given without --sensor-noise flight")
    level = 1.0 if args.sensor_noise_level is None else args.sensor_noise_level
    policies = [p.strip() for p in args.policy]
    if not all(policies):
        ap.error(f"--policy: an empty name among {args.policy}")
    dup = sorted({p for p in policies if policies.count(p) > 1})
    if dup:
        ap.error(f"--policy: {', '.join(dup)} given more than once (each policy is evaluated once)")
    if args.dispersions == "gram" and args.episodes > N_GRAM_PROFILES:
        ap.error(f"--episodes {args.episodes}: at most {N_GRAM_PROFILES} with --dispersions gram (evaluation seed k "
                 f"flies Mars-GRAM profile k, and there are {N_GRAM_PROFILES} profiles)")
    problem = memory_problem(args.episodes, ROW_BYTES * len(policies), f"episodes of {len(policies)} policies")
    if problem:
        ap.error(f"--episodes {args.episodes}: {problem}")
    cores = usable_cores()
    workers = args.workers
    if workers is not None and workers > cores:
        print(f"{ap.prog}: note: --workers {workers}: capped at {cores}, the cores this process may use "
              "(more processes would only share them)", file=sys.stderr)
        workers = cores
    if args.out is not None and not args.out.strip():
        ap.error("--out: an empty path; name a folder")
    if args.out is None and (args.overwrite or args.resume):
        ap.error(f"{'--overwrite' if args.overwrite else '--resume'}: needs --out (the folder of the run)")
    if args.overwrite and args.resume:
        ap.error("--overwrite and --resume: choose one (--resume keeps the folder's finished seeds, --overwrite "
                 "starts again)")
    for flag, value in (("--ceiling", args.ceiling), ("--held-ceiling", args.held_ceiling)):
        if value not in ("auto", "none"):  # a named file: readable and per-seed, before any episode
            try:
                if any("feasible" not in r for r in load_ceiling(value).values()):
                    raise KeyError("feasible")
                ceiling_hold_s(value)
            except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
                ap.error(f"{flag} {value}: not a per-seed result file of agents.evaluation.ceiling ({exc!r})")
    keep = None
    try:  # usage errors before any episode: exit 2 with a message
        from tether_env.envs.sensors import resolve as resolve_sensors

        try:
            resolve_sensors(None if args.sensor_noise == "none" else args.sensor_noise, level)
        except ValueError as exc:
            raise ValueError(f"--sensor-noise-level: {exc}") from None
        from tether_env.envs.core import build_config

        try:
            build_config(scenario=args.scenario, model=args.model, dispersions=args.dispersions)
        except ValueError as exc:
            raise ValueError(f"--scenario: {exc}") from None
        if args.ctrl_dt is not None:
            try:
                cfg = build_config(scenario=args.scenario, model=args.model, ctrl_dt_s=args.ctrl_dt)
            except ValueError as exc:
                raise ValueError(f"--ctrl-dt {args.ctrl_dt:g}: {exc}") from None
            if cfg.max_steps > MAX_CONTROL_STEPS:
                t = cfg.scenario.run.max_time_s
                raise ValueError(f"--ctrl-dt {args.ctrl_dt:g}: {cfg.max_steps} control steps an episode (run.max_time_s "
                                 f"{t:g} s); at most {MAX_CONTROL_STEPS}, a control step >= {t / MAX_CONTROL_STEPS:g} s")
        for p in policies:
            check_policy_spec(p)
        if args.out:
            earlier = Path(args.out) / "results.json"
            if args.resume and earlier.is_file():
                try:
                    keep = load_results(earlier)
                except ValueError as exc:
                    raise ValueError(f"--resume: {exc}") from None
                prepare_out_dir(args.out, "--out")
            else:
                prepare_out_dir(args.out, "--out", owned=OUT_FILES, overwrite=args.overwrite)
    except ValueError as exc:
        ap.error(str(exc))
    if keep is not None and not keep.get("partial"):  # a finished run: its table, nothing to fly
        print(f"{ap.prog}: --resume: {args.out}/results.json is of a finished run; nothing to fly "
              "(--overwrite flies it again)", file=sys.stderr)
        if args.json:
            print(dumps_json({k: v for k, v in keep.items() if k != "trajectories"}, indent=1))
        else:
            print(_header(keep))
            print(table(keep["summaries"], keep["target_apoapsis_km"]))
        return 0
    try:
        res = evaluate(policies, args.scenario, args.dispersions, args.episodes, args.model, args.ctrl_dt,
                       workers, record=args.out is not None,
                       ceiling=None if args.ceiling == "none" else args.ceiling, per_episode=args.per_episode,
                       held_ceiling=None if args.held_ceiling == "none" else args.held_ceiling,
                       sensor_noise=None if args.sensor_noise == "none" else args.sensor_noise,
                       sensor_noise_level=level, progress=not (args.json or args.no_progress), keep=keep)
    except EvaluationInterrupted as exc:
        with signals_held():
            res = exc.result
            where = "nothing written (no --out)"
            if args.out:
                done = res["partial"]["episodes_finished"]
                tab = table(res["summaries"], res["target_apoapsis_km"]) if done else None
                _write(res, Path(args.out), _header(res), tab, plots=False)
                where = f"their rows are in {args.out}/results.json (partial); rerun with --resume to finish"
            print(f"{ap.prog}: {exc}; {where}", file=sys.stderr)
        return 128 + exc.signum
    except ResumeMismatch as exc:  # found before any episode
        ap.error(f"--resume {args.out}/results.json: {exc}")
    except ValueError as exc:  # an invalid scenario or environment argument
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        return 2
    with signals_held():  # the run is done: a signal now cannot lose it
        tab = table(res["summaries"], res["target_apoapsis_km"])
        header = _header(res)
        if args.json:
            print(dumps_json({k: v for k, v in res.items() if k != "trajectories"}, indent=1))
        else:
            print(header)
            print(tab)
        if args.out:
            names = _write(res, Path(args.out), header, tab)
            print(f"wrote {args.out}/{', '.join(names)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
