"""Benchmark of the lumped-mass tether kernels (a script, not a test): prints figures.

    python benchmarks/bench_lumped.py [--quick] [--step-fraction F]

Figures, for the paper's 30 masses at a state near periapsis (t = 280 s, drag active):

* ns per RHS call, thermal off (paper_calibrated, lumped) and on (paper_thermal), timed inside a
  jitted loop (the kernel alone) and from Python (``rhs_kernel`` called per call: what scipy pays);
* ns per RK4 step and per bead-step (step time / n);
* the numpy RHS (``rhs_numpy``) in the same run, and the ratio numpy / jitted;
* wall and CPU time of advancing paper_thermal (lumped) from t = 0 to 600 s at the default step
  in one ``advance`` call, and its multiple of real time (paper_calibrated too, for comparison);
  ``--step-fraction`` overrides ``integrator.step_fraction`` to time a proposed default step.

The pass is timed by each scheme in the same run: the default thermal multirate RK4
(``integrator.thermal_dt_s``), the every-stage RK4 (``thermal_dt_s: null``, the baseline) and
velocity Verlet (``integrator.method: verlet``).

Acceptance targets: jitted RHS >= 50x faster than numpy; the 600 s paper_thermal pass >= 12000x real
time at the default settings (the accuracy is asserted by tests/physics/test_integrators.py).
Every time is the best of several repeats; CPU (process) time is reported beside wall time because
the development machine is shared. Run with OPENBLAS_NUM_THREADS=1 to keep numpy's BLAS
threads from spinning beside the kernel.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from tether_env.physics import lumped as lm  # noqa: E402
from tether_env.scenario import load_scenario  # noqa: E402


@njit(cache=True)
def _rhs_loop(y, p, atm, tp, dp, cmd, dydt, tension, fluxes, ws, n_calls):
    for _ in range(n_calls):
        lm.rhs_core(y, p, atm, tp, dp, cmd, dydt, tension, fluxes, ws)


def _best(fn, repeats):
    """Best (wall, cpu) seconds of ``repeats`` calls of ``fn``."""
    wall = cpu = np.inf
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def _state_near_periapsis(model, t=280.0):
    y = model.initial_state()
    dt = model.default_dt()
    n = int(round(t / dt))
    model.advance(y, 0.0, dt, n)
    return y


def bench_rhs(name, model, quick):
    y = _state_near_periapsis(model)
    n, nm = model.n, model.n_max
    p, atm, tp, dp, cmd = model.p, model.atm, model.tp, model.dp, model.cmd
    dydt, ten, flux = np.zeros(model.n_state), np.empty(nm - 1), np.empty((nm - 1, 6))
    ws = lm.make_workspace(nm)
    calls = 20_000 if quick else 200_000
    _rhs_loop(y, p, atm, tp, dp, cmd, dydt, ten, flux, ws, 10)  # compile / warm up
    w, c = _best(lambda: _rhs_loop(y, p, atm, tp, dp, cmd, dydt, ten, flux, ws, calls), 5)
    kern = c / calls

    py_calls = 2_000 if quick else 20_000

    def from_python():
        for _ in range(py_calls):
            lm.rhs_kernel(y, p, atm, tp, dp, cmd, dydt, ten, flux)

    lm.rhs_kernel(y, p, atm, tp, dp, cmd, dydt, ten, flux)
    _, cpy = _best(from_python, 3)
    disp = cpy / py_calls

    np_calls = 200 if quick else 2_000

    def numpy_loop():
        for _ in range(np_calls):
            lm.rhs_numpy(y, p, atm, tp, dp, cmd)

    numpy_loop()
    _, cnp = _best(numpy_loop, 3)
    tnp = cnp / np_calls

    steps = 2_000 if quick else 20_000
    work = lm.make_work(nm)
    dt = model.default_dt()
    yy = y.copy()
    lm.advance_kernel(yy, dt, 2, p, atm, tp, dp, cmd, work)
    _, cst = _best(lambda: lm.advance_kernel(y.copy(), dt, steps, p, atm, tp, dp, cmd, work), 3)
    step = cst / steps
    print(f"{name:<32s} RHS (jitted loop) {kern * 1e9:8.0f} ns   from Python {disp * 1e9:8.0f} ns   "
          f"numpy {tnp * 1e6:8.1f} us   numpy/jitted {tnp / kern:6.0f}x   "
          f"RK4 step {step * 1e6:6.2f} us = {step / n * 1e9:5.0f} ns per bead-step")
    return kern, tnp


def bench_pass(name, model, t_end=600.0):
    y0 = model.initial_state()
    dt = model.default_dt()
    n_steps = int(round(t_end / dt))
    model.advance(y0.copy(), 0.0, dt, 2)  # compile / warm up
    w, c = _best(lambda: model.advance(y0.copy(), 0.0, dt, n_steps), 3)
    print(f"{name:<32s} 0 -> {t_end:g} s, dt {dt:.5f} s, {n_steps} steps in one advance call: "
          f"wall {w:.3f} s ({t_end / w:6.0f}x real time), CPU {c:.3f} s ({t_end / c:6.0f}x real time)")
    return t_end / c


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    ap.add_argument("--step-fraction", type=float, default=None,
                    help="override integrator.step_fraction (default: the scenarios' own)")
    args = ap.parse_args()
    cpu = platform.processor() or platform.machine()
    print(f"python {platform.python_version()}, numpy {np.__version__}, {cpu}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f}")
    step = {} if args.step_fraction is None else {"integrator.step_fraction": args.step_fraction}
    cold = lm.LumpedModel(load_scenario("paper_calibrated", {"model.kind": "lumped", **step}))
    hot = lm.LumpedModel(load_scenario("paper_thermal", step))
    every = lm.LumpedModel(load_scenario("paper_thermal", {**step, "integrator.thermal_dt_s": None}))
    verlet = lm.LumpedModel(load_scenario("paper_thermal", {**step, "integrator.method": "verlet"}))
    print(f"n = {cold.n} masses; default dt = {cold.default_dt():.5f} s "
          f"(step_fraction {cold.scenario.integrator.step_fraction:g} x the chain's stability limit "
          f"{cold.dt_stability_initial_s:.5f} s; worst case over the reel's range {cold.dt_stability_s:.5f} s)")
    k0, n0 = bench_rhs("paper_calibrated (thermal off)", cold, args.quick)
    k1, n1 = bench_rhs("paper_thermal (thermal on)", hot, args.quick)
    x0 = bench_pass("paper_calibrated (thermal off)", cold)
    th = hot.scenario.integrator.thermal_dt_s
    x1 = bench_pass(f"paper_thermal, multirate {th:g} s", hot)
    xe = bench_pass("paper_thermal, every stage", every)
    xv = bench_pass("paper_thermal, verlet", verlet)
    print(f"paper_thermal pass: the default thermal multirate scheme is {x1 / xe:.2f}x the every-stage scheme "
          f"(the baseline, same run); velocity Verlet at its default step {xv / xe:.2f}x")
    print("targets: RHS >= 50x numpy: "
          f"{'met' if min(n0 / k0, n1 / k1) >= 50 else 'MISSED'} ({n0 / k0:.0f}x off, {n1 / k1:.0f}x on); "
          f"paper_thermal pass >= 12000x real time: {'met' if x1 >= 12000 else 'MISSED'} "
          f"({x1:.0f}x; every stage {xe:.0f}x; thermal off {x0:.0f}x)")


if __name__ == "__main__":
    main()
