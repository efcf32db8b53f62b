"""Optimise the open-loop reel schedule on the nominal benchmark and write it as YAML.

    python -m agents.optimize_open_loop [--maxfev 300] [--out configs/policies/open_loop_optimized.yaml]

Derivative-free (scipy ``minimize(method="Nelder-Mead")``) over the reel speeds of 10 knots every
50 s (time_s 0..450, each in [-max_speed, +max_speed], linear between knots, held after the last),
started from the benchmark's differential-evolution schedule
(:data:`tether_env.envs.open_loop.CONTROL_BENCHMARK_SCHEDULE`), on the nominal scenario with the
environment of ``--model`` (control step ``--ctrl-dt`` s). The default is the lumped model: a
schedule optimised on the fast dumbbell (``--model dumbbell``, 3x cheaper) captured there within the
limits (peak 6555 N) but peaked at 7713 N on the lumped tether, above the 6810 N working limit: the
dumbbell misses the tension spikes of reeling in through the pulse. Objective::

    J = e_final + 10 max(T_peak / (margin T_work) - 1, 0) + 10 max(theta_peak / theta_work - 1, 0)
        + 1 (if not captured)

with ``margin`` (default 0.97) a safety factor on the working tension limit: the optimum of the
unconstrained problem sits right on the limit, where any dispersion breaks it. The result is then
flown on the lumped environment (the model it is evaluated on) and both outcomes are written as a
comment in the YAML.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from agents.common import OPEN_LOOP_OPTIMIZED, model_choices
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.open_loop import CONTROL_BENCHMARK_SCHEDULE
from tether_env.envs.rollout import run_episode
from tether_env.policies import Schedule

KNOT_TIMES = tuple(float(t) for t, _ in CONTROL_BENCHMARK_SCHEDULE)


def schedule_from(x) -> Schedule:
    pts = [[t, float(v)] for t, v in zip(KNOT_TIMES, x, strict=True)]
    return Schedule("time_s", "rate_m_s", pts, source="open_loop_optimized")


def objective(x, env, margin: float) -> float:
    u = env.unwrapped
    vmax = u.cfg.command_range[1]
    x = np.clip(x, -vmax, vmax)
    r = run_episode(env, schedule_from(x))
    j = r["eccentricity"] if np.isfinite(r["eccentricity"]) else 2.0
    j += 10.0 * max(r["max_tension_N"] / (margin * u.cfg.tension_limit_N) - 1.0, 0.0)
    if r["max_temperature_K"] is not None:
        j += 10.0 * max(r["max_temperature_K"] / u.cfg.temperature_limit_K - 1.0, 0.0)
    if not r["success"]:
        j += 1.0
    return float(j)


def optimize(maxfev: int = 300, ctrl_dt: float = 2.0, margin: float = 0.97, verbose: bool = True,
             model: str = "lumped"):
    env = TetherAerocaptureEnv(model=model, ctrl_dt_s=ctrl_dt)
    x0 = np.array([v for _, v in CONTROL_BENCHMARK_SCHEDULE])
    vmax = env.cfg.command_range[1]
    n = [0]

    def f(x):
        n[0] += 1
        j = objective(x, env, margin)
        if verbose and n[0] % 25 == 0:
            print(f"  eval {n[0]}: J = {j:.5f}", flush=True)
        return j

    simplex = np.vstack([x0] + [x0 + np.eye(len(x0))[i] * (-4.0 if x0[i] > 0 else 4.0) for i in range(len(x0))])
    res = minimize(f, x0, method="Nelder-Mead",
                   options={"maxfev": maxfev, "initial_simplex": simplex, "xatol": 0.05, "fatol": 1e-5})
    x = np.round(np.clip(res.x, -vmax, vmax), 2)
    return x, float(res.fun), objective(x0, env, margin), n[0]


def build_parser() -> argparse.ArgumentParser:
    """The command's argument parser (the CLI reference is generated from it)."""
    ap = argparse.ArgumentParser(prog="python -m agents.optimize_open_loop", description=__doc__.splitlines()[0])
    ap.add_argument("--maxfev", type=int, default=300, help="objective evaluations (Nelder-Mead)")
    ap.add_argument("--ctrl-dt", type=float, default=2.0, help="control step of the dumbbell env, s")
    ap.add_argument("--margin", type=float, default=0.97, help="fraction of the working tension limit to stay under")
    ap.add_argument("--model", default="lumped", choices=model_choices(), help="model optimised on")
    ap.add_argument("--out", default=str(OPEN_LOOP_OPTIMIZED))
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    x, j, j0, nfev = optimize(args.maxfev, args.ctrl_dt, args.margin, model=args.model)
    wall = time.perf_counter() - t0
    pol = schedule_from(x)
    checks = {}
    for kind in ("dumbbell", "lumped"):
        r = run_episode(TetherAerocaptureEnv(model=kind), pol)
        checks[kind] = (f"{kind} (ctrl 1 s): {r['outcome']}, e_final {r['eccentricity']:.4f}, peak tension "
                        f"{r['max_tension_N']:.0f} N, peak temperature {r['max_temperature_K']:.0f} K, "
                        f"within limits {r['within_limits']}")
        print(checks[kind])
    cmd = shlex.join(["python", "-m", "agents.optimize_open_loop", *(sys.argv[1:] if argv is None else argv)])
    lines = [
        f"# Open-loop reel schedule optimised on the nominal control_benchmark ({args.model}, ctrl {args.ctrl_dt} s, "
        "Nelder-Mead,",
        f"# {nfev} evaluations, {wall:.0f} s wall), started from tether_env.envs.open_loop.CONTROL_BENCHMARK_SCHEDULE",
        f"# (objective {j0:.5f} -> {j:.5f}; objective in agents/optimize_open_loop.py, tension margin {args.margin}).",
        f"# Regenerate: {cmd}",
        "# Nominal checks (no dispersions):",
        *[f"#   {c}" for c in checks.values()],
        "versus: time_s",
        "command: rate_m_s",
        "points:",
        *[f"  - [{t:.1f}, {v:.2f}]" for t, v in zip(KNOT_TIMES, x, strict=True)],
    ]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
