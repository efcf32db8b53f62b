"""The best single open-loop reel schedule for a dispersed benchmark: one schedule, optimised on
training seeds, then flown unchanged on the evaluation seeds.

    python -m agents.single_schedule --scenario control_benchmark_v1 --dispersions nominal \\
        [--train-seeds 40] [--generations 6] --out configs/policies/open_loop_v1.yaml

The benchmark's open-loop reference: what the best reel schedule that does not sense anything can
do against the dispersions. (The per-seed ceiling, :mod:`agents.evaluation.ceiling`, is what a schedule that
knows the draw can do.) The schedule has the ceiling's parametrisation (10 reel-speed knots, 0 to
450 s). The search, on training seeds 0 .. N-1 (never evaluation seeds):

1. the ceiling's 24 structured starts and a grid of "hold until t_on, ramp to +v over 50 s, hold"
   (t_on 100-250 s, v 0.2-1 of the top speed): the shape the benchmark issue's study found best;
2. CMA-ES from the best of them (population 8, ``--generations``).

Objective: minus the number of training seeds flown within every working limit, plus 0.2 x the mean
(capped) violation (:func:`agents.evaluation.ceiling.BatchFlyer`), so that ties break toward schedules closer
to feasible on the seeds they fail. Deterministic. The YAML it writes is a ``schedule:`` policy, with
the search and its training score in its comments; ``agents.evaluation.evaluate`` flies it on the evaluation
seeds.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from agents.common import model_choices
from agents.evaluation.ceiling import KNOT_TIMES, BatchFlyer, structured_starts


def family_grid() -> np.ndarray:
    """Hold until t_on, ramp to +v over 50 s, hold (knots in [-1, 1])."""
    out = []
    for t_on in (100.0, 150.0, 200.0, 250.0):
        for v in (0.2, 0.3, 0.4, 0.5, 0.7, 1.0):
            out.append(np.clip((KNOT_TIMES - t_on) / 50.0, 0.0, 1.0) * v)
    return np.array(out)


def score(flyer: BatchFlyer, x: np.ndarray, seeds: list[int]) -> tuple[float, int]:
    """(objective, seeds within limits) of schedule ``x`` flown on every seed (one lane each)."""
    res = flyer.fly(np.repeat(np.asarray(x)[None, :], len(seeds), axis=0), seeds)
    k = sum(r["feasible"] for r in res)
    return -k + 0.2 * float(np.mean([min(r["violation"], 1.0) for r in res])), k


def optimise(scenario: str, dispersions: str, train_seeds: list[int], generations: int = 6, model: str = "lumped",
             progress: bool = True) -> dict:
    import cma

    flyer = BatchFlyer(scenario, dispersions, model)
    vmax = flyer.cfg.command_range[1]
    cands = np.vstack([structured_starts(vmax), family_grid()])
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(cands) + 8 * generations, unit="schedule", desc="single schedule")
    scored = []
    for x in cands:
        scored.append((*score(flyer, x, train_seeds), x))
        if bar is not None:
            bar.update()
    best = min(scored, key=lambda s: s[0])
    n_start = len(scored)
    if generations > 0:
        es = cma.CMAEvolutionStrategy(best[2], 0.15, {"bounds": [-1.0, 1.0], "popsize": 8, "seed": 12345,
                                                      "verbose": -9})
        for _ in range(generations):
            X = np.asarray(es.ask())
            out = [(*score(flyer, x, train_seeds), x) for x in X]
            es.tell(list(X), [o[0] for o in out])
            scored += out
            if bar is not None:
                bar.update(len(X))
        best = min(scored, key=lambda s: s[0])
    if bar is not None:
        bar.close()
    return {"knots_m_s": [[float(t), float(v * vmax)] for t, v in zip(KNOT_TIMES, best[2], strict=True)],
            "train_within_limits": int(best[1]), "train_seeds": len(train_seeds), "candidates": len(scored),
            "start_candidates": n_start, "generations": generations}


def write_yaml(path: Path, result: dict, scenario: str, dispersions: str, wall_s: float, argv: list[str]) -> None:
    lines = [
        f"# Best single open-loop reel schedule for {scenario}, dispersions {dispersions!r}: optimised on training",
        f"# seeds 0..{result['train_seeds'] - 1} ({result['train_within_limits']} of {result['train_seeds']} "
        "within the working limits), never on evaluation seeds.",
        f"# Search: {result['start_candidates']} structured candidates, then CMA-ES, {result['generations']} "
        f"generations of 8 ({result['candidates']} schedules, {wall_s:.0f} s wall).",
        "# Regenerate: python -m agents.single_schedule " + " ".join(shlex.quote(a) for a in argv),
        "versus: time_s",
        "command: rate_m_s",
        "points:",
    ]
    lines += [f"  - [{t:.1f}, {v:.3f}]" for t, v in result["knots_m_s"]]
    Path(path).write_text("\n".join(lines) + "\n")


def build_parser() -> argparse.ArgumentParser:
    """The command's argument parser (the CLI reference is generated from it)."""
    from tether_env.dispersions import names as dispersion_names
    ap = argparse.ArgumentParser(prog="python -m agents.single_schedule", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="control_benchmark_v1")
    ap.add_argument("--dispersions", default="nominal", choices=tuple(dispersion_names()))
    ap.add_argument("--model", default="lumped", choices=model_choices())
    ap.add_argument("--train-seeds", type=int, default=40)
    ap.add_argument("--generations", type=int, default=6)
    ap.add_argument("--out", required=True, help="schedule YAML to write")
    ap.add_argument("--no-progress", action="store_true")
    return ap


def main(argv=None) -> int:

    argv = list(sys.argv[1:] if argv is None else argv)
    ap = build_parser()
    args = ap.parse_args(argv)
    try:  # an unknown scenario or a bad key: exit 2 with the message, before any episode
        from tether_env.envs.core import build_config

        build_config(scenario=args.scenario, model=args.model)
    except ValueError as exc:
        ap.error(str(exc))
    if args.train_seeds < 1:
        ap.error(f"--train-seeds {args.train_seeds}: must be >= 1")
    if args.generations < 0:
        ap.error(f"--generations {args.generations}: must be >= 0")
    from tether_env.envs import is_eval_seed

    seeds = list(range(args.train_seeds))
    assert not any(is_eval_seed(s) for s in seeds)
    t0 = time.perf_counter()
    res = optimise(args.scenario, args.dispersions, seeds, args.generations, args.model, not args.no_progress)
    write_yaml(Path(args.out), res, args.scenario, args.dispersions, time.perf_counter() - t0, argv)
    print(f"{res['train_within_limits']} of {res['train_seeds']} training seeds within limits; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
