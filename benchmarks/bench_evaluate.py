"""Benchmark of the evaluation's shared lanes (a script, not a test): prints CPU seconds and lane-steps.

    python benchmarks/bench_evaluate.py [--seeds 40] [--repeats 2] [--policy NAME ...] [--scenario control_benchmark_v1]

Both paths in one process, one numba thread (as in a worker of ``agents.evaluation.evaluate``), on the same
seeds of the main tier (``--seeds`` evaluation seeds: every fifth of the first five times as many,
to spread the draws):

* **apart**: each policy's seeds as the lanes of its own vector environment, one policy after the
  other (:func:`tether_env.envs.rollout.run_episodes`, the earlier evaluation path);
* **shared**: all the policies in one vector environment, each seed's policies on one lane while
  they command the same (:func:`tether_env.envs.rollout.run_shared`, the evaluation now).

Prints per path the CPU seconds (the best of ``--repeats`` alternating runs), the lane-steps the
physics flew and the ratio apart / shared, and checks that both gave the same rows. The default
policies are the main job's five. The machine's speed moves by 10-25 % between runs hours apart:
compare the ratio, which both paths share.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # agents/ from the checkout

import numba  # noqa: E402

from agents.evaluation.evaluate import eval_seeds  # noqa: E402
from agents.evaluation.registry import check_policy_spec, make_policy  # noqa: E402
from tether_env.cli import positive_int  # noqa: E402
from tether_env.envs.core import Batch  # noqa: E402
from tether_env.envs.rollout import run_episodes, run_shared  # noqa: E402
from tether_env.envs.vector import TetherAerocaptureVectorEnv  # noqa: E402

MAIN_JOB = ["passive", "schedule:configs/policies/open_loop_v1_late_optimum.yaml", "npc:configs/policies/npc_v1.yaml",
            "ppo:agents/pretrained/ppo_rate_residual_v1_lagrangian_stack4", "select:agents/pretrained/select_v1"]


class _LaneSteps:
    """Counts the lane-steps of every Batch.step (patched in for the run)."""

    def __init__(self):
        self.count = 0
        self._step = Batch.step

    def __enter__(self):
        real = self._step

        def step(batch, actions, active):
            self.count += int(active.sum())
            return real(batch, actions, active)

        Batch.step = step
        return self

    def __exit__(self, *exc):
        Batch.step = self._step


def _strip(r: dict) -> dict:
    return {k: v for k, v in r.items() if k != "trajectory"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=positive_int, default=40, help="evaluation seeds (every fifth of 5x as many)")
    ap.add_argument("--policy", nargs="+", default=MAIN_JOB)
    ap.add_argument("--scenario", default="control_benchmark_v1")
    ap.add_argument("--dispersions", default="nominal")
    ap.add_argument("--repeats", type=positive_int, default=2, help="alternating runs of both paths; the best of each")
    args = ap.parse_args(argv)
    try:
        for p in args.policy:
            check_policy_spec(p)
    except ValueError as exc:
        ap.error(str(exc))
    numba.set_num_threads(1)
    seeds = eval_seeds(5 * args.seeds)[::5]
    pols = {p: make_policy(p) for p in args.policy}
    kw = dict(scenario=args.scenario, dispersions=args.dispersions)
    modes = {pol.mode for pol in pols.values()}
    if len(modes) != 1:
        raise SystemExit("--policy: policies of one action mode (a shared vector environment has one)")
    mode = modes.pop()
    # every policy's kernels compiled or loaded outside the timing
    run_shared(TetherAerocaptureVectorEnv(num_envs=len(pols), action_mode=mode, **kw), list(pols.values()), seeds[:1])

    best_apart, best_shared = {p: float("inf") for p in pols}, float("inf")
    for rep in range(args.repeats):  # alternating, the best of each: the machine's load moves
        apart, steps_apart = {}, 0
        for p, pol in pols.items():
            venv = TetherAerocaptureVectorEnv(num_envs=len(seeds), action_mode=pol.mode, **kw)
            with _LaneSteps() as n:
                c = time.process_time()
                apart[p] = run_episodes(venv, pol, seeds)
                best_apart[p] = min(best_apart[p], time.process_time() - c)
            steps_apart += n.count
            if rep == 0:
                print(f"apart  {p:<66s} {n.count:8d} lane-steps")
        venv = TetherAerocaptureVectorEnv(num_envs=len(pols) * len(seeds), action_mode=mode, **kw)
        with _LaneSteps() as n:
            c = time.process_time()
            shared = run_shared(venv, list(pols.values()), seeds)
            best_shared = min(best_shared, time.process_time() - c)
        same = all([_strip(r) for r in res] == [_strip(r) for r in apart[p]]
                   for p, res in zip(pols, shared, strict=True))
        if not same:
            break
    for p in pols:
        print(f"apart  {p:<66s} {best_apart[p]:7.1f} CPU-s (best of {args.repeats})")
    cpu_apart = sum(best_apart.values())
    print(f"apart  {'all':<66s} {cpu_apart:7.1f} CPU-s {steps_apart:8d} lane-steps")
    print(f"shared {'all':<66s} {best_shared:7.1f} CPU-s {n.count:8d} lane-steps")
    print(f"ratio apart / shared: {cpu_apart / best_shared:.2f} in CPU, {steps_apart / n.count:.2f} in lane-steps; "
          f"{len(seeds)} seeds, numba {numba.__version__}, rows {'identical' if same else 'DIFFER'}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
