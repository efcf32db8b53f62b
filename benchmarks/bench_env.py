"""Benchmark of the Gymnasium environments (a script, not a test): prints env steps per second.

    python benchmarks/bench_env.py [--quick] [--lanes 8 32 128] [--scenario control_benchmark]

Figures (wall clock, best of ``--repeats``):

* one ``TetherAerocapture-v0`` (lumped model) at ``ctrl_dt_s = 1`` made with ``gymnasium.make`` (with
  its wrappers), full episodes of the benchmark scenario, resets included;
* one ``TetherAerocaptureDumbbell-v0`` the same way;
* the native vector environment (``gymnasium.make_vec``, one ``prange`` kernel call per step) at
  8, 32 and 128 lanes, against a Python loop over as many single environments, for both ids.

* the first vector step in a fresh process (``--fresh``): the kernels loaded from the on-disk cache
  (:mod:`tether_env.physics._jit`), beside the same process with an empty cache (full compile).

Targets: one lumped env >= 2000 steps/s; the vector env at 32 lanes >= 1.5x the loop.
Actions are a fixed random sequence in [-0.3, 0.3] (a gentle reel that keeps episodes full length);
lanes autoreset. The development machine is shared: run it on an idle machine for the README, with
``NUMBA_NUM_THREADS`` at the cores you want to use.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402

import tether_env  # noqa: E402, F401  (registers the ids)

IDS = {"lumped": "TetherAerocapture-v0", "dumbbell": "TetherAerocaptureDumbbell-v0"}


def _actions(n_steps: int, n_lanes: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.3, 0.3, (n_steps, n_lanes, 1)).astype(np.float32)


EVERY_STAGE = {"integrator.thermal_dt_s": None}  # the baseline: the heat fluxes at every RK4 stage


def bench_single(env_id: str, n_steps: int, repeats: int, scenario: str, overrides: dict | None = None) -> float:
    env = gym.make(env_id, scenario=scenario, ctrl_dt_s=1.0, overrides=overrides)
    acts = _actions(n_steps, 1)
    env.reset(seed=0)
    for a in acts[:20]:  # compile and warm up
        env.step(a[0])
    best = np.inf
    for _ in range(repeats):
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in acts:
            _, _, term, trunc, _ = env.step(a[0])
            if term or trunc:
                env.reset()
        best = min(best, time.perf_counter() - t0)
    return n_steps / best


def bench_vector(env_id: str, n_lanes: int, n_steps: int, repeats: int, scenario: str,
                 overrides: dict | None = None, loop: bool = True) -> tuple[float, float]:
    """(vector env steps/s, loop-over-singles env steps/s or NaN without ``loop``), counting lane-steps."""
    acts = _actions(n_steps, n_lanes)
    venv = gym.make_vec(env_id, num_envs=n_lanes, scenario=scenario, ctrl_dt_s=1.0, overrides=overrides)
    venv.reset(seed=0)
    for a in acts[:5]:
        venv.step(a)
    best_v = np.inf
    for _ in range(repeats):
        venv.reset(seed=0)
        t0 = time.perf_counter()
        for a in acts:
            venv.step(a)
        best_v = min(best_v, time.perf_counter() - t0)
    venv.close()
    if not loop:
        return n_lanes * n_steps / best_v, float("nan")

    envs = [gym.make(env_id, scenario=scenario, ctrl_dt_s=1.0) for _ in range(n_lanes)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
        e.step(acts[0, i])
    best_l = np.inf
    for _ in range(repeats):
        for i, e in enumerate(envs):
            e.reset(seed=i)
        t0 = time.perf_counter()
        for a in acts:
            for i, e in enumerate(envs):
                _, _, term, trunc, _ = e.step(a[i])
                if term or trunc:
                    e.reset()
        best_l = min(best_l, time.perf_counter() - t0)
    return n_lanes * n_steps / best_v, n_lanes * n_steps / best_l


_FRESH = """
import time
t0 = time.perf_counter()
import gymnasium as gym, numpy as np
import tether_env
env = gym.make_vec({env_id!r}, num_envs=4, scenario={scenario!r}, ctrl_dt_s=1.0)
env.reset(seed=0)
t1 = time.perf_counter()
env.step(np.zeros((4, 1), dtype=np.float32))
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def bench_fresh_process(env_id: str, scenario: str, cache_dir: str | None) -> tuple[float, float]:
    """(import + make + reset, first step) wall seconds in a new Python process; ``cache_dir`` None
    uses the normal kernel cache, a folder gives the kernels an empty cache of their own."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["TETHER_AEROCAPTURE_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, "-c", _FRESH.format(env_id=env_id, scenario=scenario)], env=env,
                         check=True, capture_output=True, text=True).stdout.split()
    return float(out[-2]), float(out[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    ap.add_argument("--lanes", type=int, nargs="+", default=[8, 32, 128])
    ap.add_argument("--scenario", default="control_benchmark")
    ap.add_argument("--models", nargs="+", default=["lumped", "dumbbell"], choices=sorted(IDS))
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--fresh", action="store_true", help="only the first vector step in a fresh process")
    args = ap.parse_args(argv)
    repeats = args.repeats or (1 if args.quick else 3)
    n_single = 600 if args.quick else 2000
    n_vec = 60 if args.quick else 200

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__} "
          f"({numba.config.NUMBA_NUM_THREADS} threads), {platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {load:.2f}; scenario {args.scenario}, ctrl_dt_s = 1 s")
    targets = []
    for kind in args.models:
        env_id = IDS[kind]
        bench_fresh_process(env_id, args.scenario, None)  # make sure the cache is warm
        ready, first = bench_fresh_process(env_id, args.scenario, None)
        with tempfile.TemporaryDirectory() as empty:
            ready0, first0 = bench_fresh_process(env_id, args.scenario, empty)
        print(f"{env_id:30s} fresh process, 4 lanes: import+make+reset {ready:5.2f} s, first vector step "
              f"{first:5.2f} s (cached kernels); with an empty cache {ready0:5.2f} s + {first0:5.2f} s "
              f"({(ready0 + first0) / (ready + first):.1f}x)")
        if kind == "lumped":
            targets.append(f"first vector step in a fresh process < 1.5 s: {'met' if first < 1.5 else 'MISSED'} "
                           f"({first:.2f} s)")
    if args.fresh:
        print("targets: " + "; ".join(targets))
        return 0
    for kind in args.models:
        env_id = IDS[kind]
        probe = gym.make(env_id, scenario=args.scenario, ctrl_dt_s=1.0).unwrapped
        sps = bench_single(env_id, n_single, repeats, args.scenario)
        print(f"{env_id:30s} single env: {sps:8.0f} steps/s   ({probe.cfg.n_substeps} RK4 substeps of "
              f"{probe.cfg.sim_dt_s * 1e3:.2f} ms per step)")
        if kind == "lumped":
            targets.append(f"one lumped env >= 2000 steps/s: {'met' if sps >= 2000 else 'MISSED'} ({sps:.0f})")
        best = (0.0, 0)
        for n in args.lanes:
            v, loop = bench_vector(env_id, n, n_vec, repeats, args.scenario)
            best = max(best, (v, n))
            print(f"{env_id:30s} {n:4d} lanes: vector {v:8.0f} env-steps/s, loop over singles {loop:8.0f}, "
                  f"ratio {v / loop:5.2f}x")
            if n == 32 and kind == "lumped":
                targets.append(f"vector env at 32 lanes >= 1.5x the loop: {'met' if v >= 1.5 * loop else 'MISSED'} "
                               f"({v / loop:.2f}x)")
        if kind == "lumped":  # the thermal multirate default against the every-stage baseline, same run
            sps0 = bench_single(env_id, n_single, repeats, args.scenario, EVERY_STAGE)
            v0, _ = bench_vector(env_id, best[1], n_vec, repeats, args.scenario, EVERY_STAGE, loop=False)
            print(f"{env_id:30s} every-stage thermal baseline: single {sps0:8.0f} steps/s (default {sps / sps0:.2f}x), "
                  f"{best[1]} lanes {v0:8.0f} env-steps/s (default {best[0] / v0:.2f}x)")
            targets.append(f"vector env >= 40000 env-steps/s at its best lane count: "
                           f"{'met' if best[0] >= 40000 else 'MISSED'} ({best[0]:.0f} at {best[1]} lanes); "
                           f"single env not slower than the every-stage baseline: "
                           f"{'met' if sps >= sps0 else 'MISSED'} ({sps / sps0:.2f}x)")
    if targets:
        print("targets: " + "; ".join(targets))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
