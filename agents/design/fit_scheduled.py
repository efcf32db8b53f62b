"""``python -m agents.fit_scheduled``: the drag-scheduled policy's table (:mod:`agents.policies.scheduled`),
fitted on training seeds.

    python -m agents.fit_scheduled --train-seeds 60 [--study STUDY.json] --out configs/policies/scheduled_v1.yaml
    python -m agents.fit_scheduled --train-seeds 60 --study configs/policies/scheduled_v1_study.json \
        --optima-budget 93 --study-out configs/policies/scheduled_v2_study.json --out configs/policies/scheduled_v2.yaml

It flies the family (:func:`family_members`) on every training seed as lanes of the vector
environment, reads each seed's energy lost at the sensing time under the common prefix, and picks,
for each reading, the member flown within limits on the most nearby training seeds (a Gaussian kernel
in ln energy lost, its bandwidth by leave-one-out). With ``--optima-budget N`` the family grows by
one member per training seed: that seed's best late-acting schedule with its draw known
(:func:`optimum_members`, N episodes each), flown on every training seed like the others
(:func:`extend_study`); the table then picks among hand-made and per-seed-optimal members alike.
Kept apart from the policy so that the registry
(policy) does not import the ceiling's flyer (the fit).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from agents.policies.flyer import MARGIN_SCALES, robust_score  # noqa: F401  (re-exported: they moved here from this module)


# --- the fit: the family flown on training seeds, the table chosen by leave-one-out -----------------
def family_members() -> list[list[list[float]]]:
    """The family (points [t_s, v_m_s]): hold until t_on, ramp to v over 50 s, hold (t_on 150-300 s,
    v 0-50 m/s; v >= 0: a thick atmosphere is answered by waiting, not by reeling in, which the
    study found over the tension limit); and a hard pay-out, 35-50 m/s from t_on 150 or 200 s, eased
    to 25 or 10 m/s over 300-350 s (the shape of the late-acting per-seed optima of thin
    atmospheres: a hard pay-out held to the end runs the tether slack or over-brakes)."""
    out = [[[t, 0.0], [t + 50.0, float(v)]] for t in (150.0, 200.0, 250.0, 300.0) for v in range(0, 51, 5)]
    out += [[[t, 0.0], [t + 50.0, float(v)], [300.0, float(v)], [350.0, float(w)]]
            for t in (150.0, 200.0) for v in (35, 40, 45, 50) for w in (25, 10)]
    return out


def study(seeds: list[int], family, sense_time_s: float, scenario: str = "control_benchmark_v1",
          dispersions: str = "nominal", progress: bool = True) -> dict:
    """Fly every family member on every seed (one vector-env batch per seed) and read each seed's
    energy lost by ``sense_time_s`` under the common prefix; deterministic."""
    from tqdm import tqdm

    from agents.evaluation.ceiling import KNOT_TIMES, BatchFlyer

    flyer = BatchFlyer(scenario, dispersions, "lumped")
    vmax = flyer.cfg.command_range[1]
    ctrl = flyer.cfg.ctrl_dt_s
    # the family as knot schedules of the ceiling's flyer (exact: every point is a knot time)
    knots = set(KNOT_TIMES.tolist())
    for member in family:
        if any(t not in knots for t, _ in member):
            raise ValueError(f"family: member {member}: every point's time must be a knot time {sorted(knots)}")
    X = np.array([np.interp(KNOT_TIMES, [t for t, _ in m], [v for _, v in m], left=0.0) / vmax for m in family])
    env = flyer._env(len(seeds))
    _, info = env.reset(seed=[int(s) for s in seeds])
    e0 = np.asarray(info["specific_energy_J_kg"], dtype=float).copy()
    for _ in range(int(round(sense_time_s / ctrl))):
        _, _, _, _, info = env.step(np.zeros((len(seeds), 1), np.float32))
    lost = e0 - np.asarray(info["specific_energy_J_kg"], dtype=float)
    feasible = np.zeros((len(seeds), len(family)), dtype=bool)
    violation = np.zeros((len(seeds), len(family)))
    for i, s in enumerate(tqdm(seeds, desc="family x seeds", disable=not progress)):
        res = flyer.fly(X, [int(s)] * len(X))
        feasible[i] = [r["feasible"] for r in res]
        violation[i] = [r["violation"] for r in res]
    return {"seeds": [int(s) for s in seeds], "family": [[list(p) for p in m] for m in family], "energy_lost_J_kg": lost.tolist(),
            "feasible": feasible.tolist(), "violation": violation.tolist()}




def optimum_members(seeds: list[int], sense_time_s: float, budget: int = 96, scenario: str = "control_benchmark_v1",
                    dispersions: str = "nominal", progress: bool = True) -> list[dict]:
    """Per training seed, the best knot schedule with its draw known and the reel held until
    ``sense_time_s`` (the knots up to it fixed at 0): CMA-ES (pycma, population 12) on
    :func:`robust_score` from the best of the ceiling's structured starts, ``budget`` episodes per
    seed. The seeds' searches run in lockstep, every generation of all of them one vector-env batch
    (lanes are independent, so this is what one search per seed gives); deterministic."""
    import cma
    from tqdm import tqdm

    from agents.evaluation.ceiling import KNOT_TIMES, POPSIZE, BatchFlyer, structured_starts

    flyer = BatchFlyer(scenario, dispersions, "lumped")
    vmax = flyer.cfg.command_range[1]
    k = int(np.searchsorted(KNOT_TIMES, sense_time_s, side="right"))
    starts = np.unique(structured_starts(vmax)[:, k:], axis=0)
    seeds = [int(s) for s in seeds]
    tried: list[list[tuple[np.ndarray, dict]]] = [[] for _ in seeds]

    def fly(Zs: list[np.ndarray]) -> list[list[dict]]:
        Z = np.concatenate(Zs)
        X = np.zeros((len(Z), len(KNOT_TIMES)))
        X[:, k:] = Z
        lane_seeds = [s for s, z in zip(seeds, Zs, strict=True) for _ in range(len(z))]
        res = []
        for j in range(0, len(X), 240):  # batches of lanes
            res += flyer.fly(X[j:j + 240], lane_seeds[j:j + 240])
        out, at = [], 0
        for i, z in enumerate(Zs):
            out.append(res[at:at + len(z)])
            tried[i].extend(zip(z, out[-1], strict=True))
            at += len(z)
        return out

    fly([starts] * len(seeds))
    es = []
    for i, s in enumerate(seeds):
        best = min(tried[i], key=lambda t: robust_score(t[1]))
        es.append(cma.CMAEvolutionStrategy(best[0], 0.2, {"bounds": [-1.0, 1.0], "popsize": POPSIZE, "seed": s + 1,
                                                          "verbose": -9, "tolx": 1e-4}))
    n_gen = max(0, (budget - len(starts)) // POPSIZE)
    for _ in tqdm(range(n_gen), desc="per-seed optima, generations", disable=not progress):
        live = [i for i in range(len(seeds)) if not es[i].stop()]
        if not live:
            break
        Zs = [np.asarray(es[i].ask()) for i in live]
        for i, Z, res in zip(live, Zs, fly(Zs), strict=True):
            es[i].tell(list(Z), [robust_score(r) for r in res])
    out = []
    for i, s in enumerate(seeds):
        z, r = min(tried[i], key=lambda t: robust_score(t[1]))
        knots = np.r_[np.zeros(k), z] * vmax
        member = [[float(t), float(v)] for t, v in zip(KNOT_TIMES[k - 1:], knots[k - 1:], strict=True)]
        out.append({"seed": s, "member": member, "feasible": bool(r["feasible"]), "score": robust_score(r),
                    "episodes": len(tried[i])})
    return out


def extend_study(result: dict, members, scenario: str = "control_benchmark_v1", dispersions: str = "nominal",
                 progress: bool = True) -> dict:
    """``result`` (a :func:`study`) with ``members`` appended to its family and flown on its seeds."""
    sense = min(m[0][0] for m in members)
    new = study(result["seeds"], members, sense, scenario, dispersions, progress)
    if not np.allclose(new["energy_lost_J_kg"], result["energy_lost_J_kg"], rtol=0, atol=1e-9):
        raise ValueError("extend_study: the new members' flights read other energies than the study's (another sensing time?)")
    out = dict(result)
    out["family"] = result["family"] + new["family"]
    out["feasible"] = [a + b for a, b in zip(result["feasible"], new["feasible"], strict=True)]
    out["violation"] = [a + b for a, b in zip(result["violation"], new["violation"], strict=True)]
    return out


def _choose(x: float, xs: np.ndarray, F: np.ndarray, V: np.ndarray, h: float, skip: int = -1) -> int:
    w = np.exp(-0.5 * ((xs - x) / h) ** 2)
    if skip >= 0:
        w[skip] = 0.0
    # kernel-weighted share of neighbours flown within limits; ties to the smaller capped violation
    score = w @ F - 1e-3 * (w @ np.minimum(V, 1.0))
    return int(np.argmax(score))


def fit(result: dict, bandwidths=(0.03, 0.05, 0.08, 0.12, 0.2, 0.3)) -> dict:
    """The table from a :func:`study`: for each reading, the member flown within limits on the most
    training seeds near it (a Gaussian kernel in ln energy lost); the bandwidth by leave-one-out."""
    xs = np.log(np.maximum(np.asarray(result["energy_lost_J_kg"]), 1e-300))
    F = np.asarray(result["feasible"], dtype=float)
    V = np.asarray(result["violation"], dtype=float)
    loo = {}
    for h in bandwidths:
        loo[h] = int(sum(F[i, _choose(xs[i], xs, F, V, h, skip=i)] for i in range(len(xs))))
    h = max(bandwidths, key=lambda b: (loo[b], b))
    grid = np.linspace(xs.min() - 0.1, xs.max() + 0.1, 241)
    picks = [_choose(g, xs, F, V, h) for g in grid]
    table = [[float(grid[0]), picks[0]]]
    for g0, g1, a, b in zip(grid[:-1], grid[1:], picks[:-1], picks[1:], strict=True):
        if b != a:
            table.append([float(0.5 * (g0 + g1)), b])
    in_sample = int(sum(F[i, _choose(xs[i], xs, F, V, h)] for i in range(len(xs))))
    return {"bandwidth": h, "loo": {str(k): v for k, v in loo.items()}, "loo_best": loo[h], "in_sample": in_sample,
            "any_member": int(F.any(axis=1).sum()), "best_single": int(F.sum(axis=0).max()),
            "n": len(xs), "table": table}


def write_yaml(path: Path, fitted: dict, result: dict, sense_time_s: float, argv: list[str],
               wall_s: float) -> None:
    import shlex

    import yaml

    n = fitted["n"]
    head = [
        "# Drag-scheduled schedule selection for control_benchmark_v1 (agents/scheduled.py): hold until",
        f"# {sense_time_s:g} s, read the specific energy lost, fly the tabulated member of the family.",
        f"# Fitted on training seeds {result['seeds'][0]}..{result['seeds'][-1]} ({n}; never evaluation seeds):",
        f"#   some member within limits: {fitted['any_member']}/{n}; the best single member: {fitted['best_single']}/{n};",
        f"#   this table, leave-one-out: {fitted['loo_best']}/{n} (in sample {fitted['in_sample']}/{n});",
        f"#   kernel bandwidth {fitted['bandwidth']} in ln(energy lost), by leave-one-out over {fitted['loo']}.",
        "# Regenerate: python -m agents.fit_scheduled " + shlex.join(argv) + (f" ({wall_s:.0f} s)" if wall_s > 60 else ""),
        "# (with --study FILE an existing study is refitted; without it, or naming a new file, the family is flown",
        "#  on the training seeds first: ~10 min on 2 cores)",
    ]
    body = {"sense_time_s": float(sense_time_s),
            "family": [[[float(a), float(b)] for a, b in m] for m in result["family"]],
            "table": [[round(float(x), 5), int(k)] for x, k in fitted["table"]],
            "limiter_fraction": 0.9, "limiter_gain_m_s": 100.0}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(head) + "\n" + yaml.safe_dump(body, sort_keys=False, default_flow_style=None))


def best_member(result: dict) -> tuple[int, int]:
    """(index, training seeds within limits) of the family member that flies the most training seeds
    of a study (the first such member on ties)."""
    counts = np.asarray(result["feasible"], dtype=int).sum(axis=0)
    j = int(np.argmax(counts))
    return j, int(counts[j])


def write_best_member(path: Path, result: dict, argv: list[str]) -> None:
    """:func:`best_member` as a rate schedule file (``schedule:<file>``): the reel holds until the
    member's first point, then follows it."""
    import shlex

    j, k = best_member(result)
    pts = result["family"][j]
    n = len(result["seeds"])
    first_optimum = len(result["family"]) - len(result.get("optima", []))
    src = (f"the late-acting optimum of training seed {result['optima'][j - first_optimum]['seed']}"
           if j >= first_optimum else "a hand-made member")
    head = [
        "# The best single open-loop schedule of a drag-scheduled study (agents/fit_scheduled.py): of its "
        f"{len(result['family'])} members,",
        f"# the one flown within limits on the most training seeds: {k}/{n} (seeds {result['seeds'][0]}..{result['seeds'][-1]},"
        " never evaluation seeds);",
        f"# member {j}, {src}.",
        "# Regenerate: python -m agents.fit_scheduled " + shlex.join(argv),
        "versus: time_s",
        "command: rate_m_s",
        "points:",
    ]
    t0 = pts[0][0]
    body = [f"  - [{float(t)!r}, 0.0]" for t in np.arange(0.0, t0, 50.0)]
    body += [f"  - [{float(t)!r}, {float(v)!r}]" for t, v in pts]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(head + body) + "\n")


def build_parser():
    """The command's argument parser (an :class:`argparse.ArgumentParser`; the CLI reference is generated from it)."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m agents.fit_scheduled", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="control_benchmark_v1")
    ap.add_argument("--dispersions", default="nominal")
    ap.add_argument("--train-seeds", type=int, default=60, help="training seeds 0..N-1 (default 60)")
    ap.add_argument("--sense-time-s", type=float, default=150.0)
    ap.add_argument("--study", type=Path, default=None, help="reuse (or write) the family study JSON here")
    ap.add_argument("--optima-budget", type=int, default=0,
                    help="add each training seed's late-acting optimum to the family, N episodes per seed (0: no)")
    ap.add_argument("--study-out", type=Path, default=None,
                    help="write the (extended) study here (default: --study when it is written fresh)")
    ap.add_argument("--best-member-out", type=Path, default=None,
                    help="also write the family member flown within limits on the most training seeds, as an "
                         "open-loop schedule (schedule:<file>)")
    ap.add_argument("--out", type=Path, default=None, help="the policy file to write (YAML)")
    ap.add_argument("--optima-only", type=Path, default=None,
                    help="only the per-seed optima (--optima-budget episodes per seed, the reel held until "
                         "--sense-time-s, which may be 0 here: the whole schedule free), written as JSON here; "
                         "no family, no table")
    ap.add_argument("--no-progress", action="store_true")
    return ap


def main(argv=None) -> int:
    import json
    import shlex
    import sys
    import time

    ap = build_parser()
    args = ap.parse_args(argv)
    argv = list(sys.argv[1:] if argv is None else argv)
    if args.train_seeds < 5:
        ap.error(f"--train-seeds: {args.train_seeds} must be >= 5")
    if args.optima_only is not None:
        others = [flag for flag, v in (("--out", args.out), ("--best-member-out", args.best_member_out),
                                       ("--study", args.study), ("--study-out", args.study_out)) if v is not None]
        if others:
            ap.error(f"--optima-only writes the per-seed optima only; {', '.join(others)} would be ignored: drop it")
        if not (math.isfinite(args.sense_time_s) and 0.0 <= args.sense_time_s <= 150.0):
            ap.error(f"--sense-time-s: {args.sense_time_s} must lie in [0, 150] with --optima-only")
        if args.optima_budget < 1:
            ap.error(f"--optima-budget: {args.optima_budget} must be >= 1 with --optima-only")
        if not args.optima_only.name or args.optima_only.is_dir():
            ap.error(f"--optima-only: {str(args.optima_only)!r} is a directory; give the JSON file to write")
        t0 = time.perf_counter()
        optima = optimum_members(list(range(args.train_seeds)), args.sense_time_s, args.optima_budget,
                                 args.scenario, args.dispersions, progress=not args.no_progress)
        n_ok = sum(o["feasible"] for o in optima)
        out = {"command": "python -m agents.fit_scheduled " + shlex.join(argv), "sense_time_s": args.sense_time_s,
               "budget": args.optima_budget, "feasible": n_ok, "seeds": args.train_seeds, "optima": optima,
               "wall_s": time.perf_counter() - t0}
        args.optima_only.parent.mkdir(parents=True, exist_ok=True)
        args.optima_only.write_text(json.dumps(out, indent=1))
        print(f"own-seed optimum within limits on {n_ok}/{args.train_seeds} (reel held until {args.sense_time_s:g} s); "
              f"wrote {args.optima_only}")
        return 0
    if not (math.isfinite(args.sense_time_s) and 0.0 < args.sense_time_s <= 150.0):
        ap.error(f"--sense-time-s: {args.sense_time_s} must lie in (0, 150] (the family's first t_on)")
    if args.out is None and args.best_member_out is None:
        ap.error("give --out (the policy's table) and/or --best-member-out (the best single member)")
    if args.optima_budget < 0:
        ap.error(f"--optima-budget: {args.optima_budget} must be >= 0")
    t0 = time.perf_counter()
    seeds = list(range(args.train_seeds))
    if args.study is not None and args.study.is_file():
        result = json.loads(args.study.read_text())
        if result["seeds"][:len(seeds)] != seeds:
            ap.error(f"--study {args.study}: its seeds {result['seeds'][0]}..{result['seeds'][-1]} do not start with "
                     f"the training seeds 0..{args.train_seeds - 1}")
        n = len(seeds)
        result = {**result, "seeds": seeds, "energy_lost_J_kg": result["energy_lost_J_kg"][:n],
                  "feasible": result["feasible"][:n], "violation": result["violation"][:n]}
    else:
        result = study(seeds, family_members(), args.sense_time_s, args.scenario,
                       args.dispersions, progress=not args.no_progress)
        if args.study is not None and args.study_out is None:
            args.study.write_text(json.dumps(result))
    if args.optima_budget:
        optima = optimum_members(seeds, args.sense_time_s, args.optima_budget, args.scenario, args.dispersions,
                                 progress=not args.no_progress)
        result = extend_study(result, [o["member"] for o in optima], args.scenario, args.dispersions,
                              progress=not args.no_progress)
        result["optima"] = optima
    if args.study_out is not None:
        args.study_out.write_text(json.dumps(result))
    fitted = fit(result)
    if args.best_member_out is not None:
        write_best_member(args.best_member_out, result, argv)
    print(json.dumps({k: v for k, v in fitted.items() if k != "table"}, indent=1))
    if args.out is not None:
        write_yaml(args.out, fitted, result, args.sense_time_s, argv, time.perf_counter() - t0)
        print(f"wrote {args.out}")
    if args.best_member_out is not None:
        print(f"wrote {args.best_member_out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
