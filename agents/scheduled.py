"""``scheduled:<file.yaml>``: drag-scheduled schedule selection, a closed-loop classical baseline.

The policy flies a common prefix (the reel holds) until ``sense_time_s``, reads how much specific
orbital energy the pass has taken from the centre of mass so far (the orbiter's navigation: the
``specific_energy_J_kg`` measurement, an accelerometer-integrated quantity in flight), and picks one
reel schedule from a small family by that reading; it flies the pick open loop from then on, with a
load-cell limiter as the backstop. It is *gain-scheduled open-loop guidance*: what a flight
engineer builds when the dominant dispersion (the atmosphere's density, the drag coefficients) shows
up early in the pass as one number, the drag the vehicle has felt, and the corridor's answer to
that number has been tabulated beforehand with the full model.

Why this family (measured on training seeds 0-39, issue 14's notes): on the 14 seeds that no
hold-ramp-hold level (t_on 150 or 200 s) flies within limits, the per-seed optimum (the ceiling's
CMA-ES, 240 episodes) is within limits on 12 with the whole schedule free and on 11 with its first
100 s fixed at zero (the reel holds until the drag is sensed): acting late costs little. The late
optima have two shapes: a thin atmosphere wants a hard pay-out (35-50 m/s) through the drag pulse,
eased after it; a thick one wants the reel held through periapsis and paying out after it. The
family holds both (:func:`family_members`).

The file (written by ``python -m agents.scheduled --fit``)::

    sense_time_s: 150.0          # when the reading is taken
    family: [[[t_s, v_m_s], ...], ...]  # each member piecewise linear, 0 m/s before its first point
    table: [[ln_energy_lost, member index], ...]  # sorted; nearest reading below wins
    limiter_fraction: 0.9        # pay out above this fraction of the working tension limit
    limiter_gain_m_s: 100.0

``ln_energy_lost`` is ``ln(-(E(t_sense) - E(0)) / (1 J/kg))``; readings below the first entry take the
first member, above the last the last one.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tether_env.policies import Policy

from .common import command_range

FILE_KEYS = ("sense_time_s", "family", "table", "limiter_fraction", "limiter_gain_m_s", "fit")


class DragScheduled(Policy):
    """Hold, read the energy lost at ``sense_time_s``, fly the tabulated family member (module
    docstring). Per-lane state is two numbers, so the evaluation flies it as lanes (``batchable``)."""

    mode = "rate"
    name = "scheduled"
    batchable = True

    def __init__(self, family, table, sense_time_s: float = 150.0,
                 limiter_fraction: float = 0.9, limiter_gain_m_s: float = 100.0):
        fam = []
        for i, member in enumerate(family):
            pts = np.asarray(member, dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)) \
                    or np.any(np.diff(pts[:, 0]) <= 0):
                raise ValueError(f"family[{i}]: expected >= 2 [t_s, v_m_s] points with increasing times, got {member!r}")
            fam.append(pts)
        if not fam:
            raise ValueError("family: no member")
        tab = np.asarray(table, dtype=float)
        if tab.ndim != 2 or tab.shape[1] != 2 or len(tab) < 1:
            raise ValueError(f"table: expected a list of [ln_energy_lost, member] pairs, got shape {tab.shape}")
        if np.any(np.diff(tab[:, 0]) <= 0):
            raise ValueError("table: the readings (first column) must increase strictly")
        idx = tab[:, 1]
        if np.any(idx != np.round(idx)) or idx.min() < 0 or idx.max() >= len(fam):
            raise ValueError(f"table: member indices must be integers in [0, {len(fam) - 1}]")
        if not (math.isfinite(sense_time_s) and sense_time_s > 0.0):
            raise ValueError(f"sense_time_s: {sense_time_s!r} must be a finite number > 0")
        if any(pts[0, 0] < sense_time_s or pts[0, 1] != 0.0 for pts in fam):
            raise ValueError(f"family: every member must start at 0 m/s at or after sense_time_s ({sense_time_s}): "
                             "the reel holds until the pick")
        if not (0.0 < limiter_fraction <= 1.0):
            raise ValueError(f"limiter_fraction: {limiter_fraction!r} must lie in (0, 1]")
        self.family, self.table = fam, tab
        self.sense_t = float(sense_time_s)
        self.limiter_fraction, self.limiter_gain = float(limiter_fraction), float(limiter_gain_m_s)

    @classmethod
    def from_file(cls, path) -> DragScheduled:
        import yaml

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"scheduled:{path}: no such file")
        raw = yaml.safe_load(path.read_text())
        if not isinstance(raw, dict):
            raise ValueError(f"{path}: expected a mapping with keys {', '.join(FILE_KEYS)}")
        bad = [k for k in raw if k not in FILE_KEYS]
        if bad:
            raise ValueError(f"{path}: unknown key {bad[0]!r}; allowed: {', '.join(FILE_KEYS)}")
        for key in ("family", "table"):
            if key not in raw:
                raise ValueError(f"{path}: missing key {key!r}")
        kw = {k: raw[k] for k in ("sense_time_s", "limiter_fraction", "limiter_gain_m_s") if k in raw}
        for k, v in kw.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{path}: {k} must be a finite number, got {v!r}")
        try:
            pol = cls(raw["family"], raw["table"], **{k: float(v) for k, v in kw.items()})
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
        pol.name = f"scheduled:{path.name}"
        return pol

    def pick(self, energy_lost_J_kg: float) -> int:
        """The family member for an energy reading (J/kg lost, > 0)."""
        x = math.log(max(energy_lost_J_kg, 1e-300))
        k = int(np.searchsorted(self.table[:, 0], x, side="right")) - 1
        return int(self.table[max(k, 0), 1])

    def reset(self, scenario) -> None:
        self.lo, self.hi = command_range(scenario, "rate")
        self.t_work = scenario.mission.tension_limit_fraction * scenario.tether.strength_N
        self.e0 = None
        self.member = -1

    def rate(self, t: float) -> float:
        """The scheduled command at ``t`` (before the pick: the prefix, 0)."""
        if self.member < 0:
            return 0.0
        pts = self.family[self.member]
        return float(np.interp(t, pts[:, 0], pts[:, 1], left=0.0))

    def command(self, m: dict) -> float:
        t = m["t_s"]
        if self.e0 is None:
            self.e0 = m["specific_energy_J_kg"]
        if self.member < 0 and t >= self.sense_t - 1e-9:
            self.member = self.pick(self.e0 - m["specific_energy_J_kg"])
        cmd = min(max(self.rate(t), self.lo), self.hi)
        excess = m["tension_reel_N"] / (self.limiter_fraction * self.t_work) - 1.0
        if excess > 0.0:  # the load cell backs the table up: the reel yields before the tether does
            cmd = min(max(cmd, self.limiter_gain * excess), self.hi)
        return cmd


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

    from .ceiling import KNOT_TIMES, BatchFlyer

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
        "# Regenerate: python -m agents.scheduled " + shlex.join(argv) + (f" ({wall_s:.0f} s)" if wall_s > 60 else ""),
        "# (with --study FILE an existing study is refitted; without it, or naming a new file, the family is flown",
        "#  on the training seeds first: ~10 min on 2 cores)",
    ]
    body = {"sense_time_s": float(sense_time_s),
            "family": [[[float(a), float(b)] for a, b in m] for m in result["family"]],
            "table": [[round(float(x), 5), int(k)] for x, k in fitted["table"]],
            "limiter_fraction": 0.9, "limiter_gain_m_s": 100.0}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(head) + "\n" + yaml.safe_dump(body, sort_keys=False, default_flow_style=None))


def main(argv=None) -> int:
    import argparse
    import json
    import sys
    import time

    ap = argparse.ArgumentParser(prog="python -m agents.scheduled", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="control_benchmark_v1")
    ap.add_argument("--dispersions", default="nominal")
    ap.add_argument("--train-seeds", type=int, default=60, help="training seeds 0..N-1 (default 60)")
    ap.add_argument("--sense-time-s", type=float, default=150.0)
    ap.add_argument("--study", type=Path, default=None, help="reuse (or write) the family study JSON here")
    ap.add_argument("--out", type=Path, required=True, help="the policy file to write (YAML)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    argv = list(sys.argv[1:] if argv is None else argv)
    if args.train_seeds < 5:
        ap.error(f"--train-seeds: {args.train_seeds} must be >= 5")
    if not (math.isfinite(args.sense_time_s) and 0.0 < args.sense_time_s <= 150.0):
        ap.error(f"--sense-time-s: {args.sense_time_s} must lie in (0, 150] (the family's first t_on)")
    t0 = time.perf_counter()
    if args.study is not None and args.study.is_file():
        result = json.loads(args.study.read_text())
    else:
        result = study(list(range(args.train_seeds)), family_members(), args.sense_time_s, args.scenario,
                       args.dispersions, progress=not args.no_progress)
        if args.study is not None:
            args.study.write_text(json.dumps(result))
    fitted = fit(result)
    write_yaml(args.out, fitted, result, args.sense_time_s, argv, time.perf_counter() - t0)
    print(json.dumps({k: v for k, v in fitted.items() if k != "table"}, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
