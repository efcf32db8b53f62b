"""Benchmark of ``simulate()`` against its own kernel for the same pass (a script, not a test).

    python benchmarks/bench_simulate.py [--quick] [SCENARIO ...]     (default: paper_thermal)

For each scenario, all measured in the same process, interleaved, best of several repeats:

* **kernel**: the model's ``advance`` over the pass in one call (the steps ``simulate`` takes, from
  the same initial state: the physics alone, nothing recorded);
* **kernel, interval by interval**: the same steps as one compiled kernel call per output interval,
  from a jitted loop (no Python between them): the physics ``simulate`` computes, which with the
  thermal multirate scheme includes closing the thermal macro step at every interval's end
  (``docs/physics.md`` section 7) - the baseline of the target;
* **simulate(scenario)**: the whole call with the scenario already loaded (model built, every
  diagnostic recorded each ``run.output_dt_s``, the policy asked every control step, the summary);
* **simulate("name")**: the same call from the scenario's name (adds reading the YAML files);
* **per-sample Python recording**: the same call with the model's compiled kernels taken away, so
  ``simulate`` records one sample at a time through ``model.diagnostics`` (the recording before
  and the path of models without kernels).

Each figure is printed beside the kernel's (ratio) with its multiple of real time. Target:
``simulate`` within 1.2x of the kernel for ``paper_thermal`` (checked against the interval-by-interval
kernel, the same physics; the one-call ratio is printed beside it). CPU (process) time is printed beside
wall time because the development machine is shared. Run with OPENBLAS_NUM_THREADS=1 and
NUMBA_NUM_THREADS=1 to keep idle threads from competing with the measured one.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from tether_env.physics.registry import make_model  # noqa: E402
from tether_env.scenario import load_scenario  # noqa: E402
from tether_env.simulate import simulate  # noqa: E402

TARGET = 1.2


@njit(cache=True)
def _intervals(advance, y, dt, steps_per_interval, n_intervals, cmd, args):
    """The model's compiled ``advance`` once per output interval (a jitted loop: no Python between)."""
    for _ in range(n_intervals):
        advance(y, dt, steps_per_interval, cmd, args)


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def bench(name: str, repeats: int) -> float:
    """Print the figures of one scenario; returns simulate(scenario)'s wall-time ratio to the kernel."""
    scn = load_scenario(name)
    ref = simulate(scn)  # compiles or loads the kernels
    n_samples = len(ref.series["t_s"])
    sim_time = ref.summary["sim_time_s"]
    model = make_model(scn)
    cls = type(model)
    dt = ref.summary["dt_s"]
    n_steps = int(round(sim_time / dt))
    if abs(n_steps * dt - sim_time) > 1e-9 * sim_time:
        raise SystemExit(f"{name}: the pass is not a whole number of steps of {dt:g} s (integrator.dt_s set?)")
    y0 = model.initial_state()
    model.advance(y0.copy(), 0.0, dt, 2)

    def python_path():
        kernels = cls.kernels
        cls.kernels = None
        try:
            simulate(scn)
        finally:
            cls.kernels = kernels

    per = int(round(scn.run.output_dt_s / dt))
    n_int = n_steps // per
    kern = model.kernels
    args = model.lane_args()
    runs = {
        "kernel (advance, one call)": lambda: model.advance(y0.copy(), 0.0, dt, n_steps),
    }
    if kern is not None and n_int * per == n_steps:
        _intervals(kern.advance, y0.copy(), dt, per, 1, model.cmd, args)
        runs["kernel, interval by interval"] = lambda: _intervals(kern.advance, y0.copy(), dt, per, n_int, model.cmd,
                                                                  args)
    runs.update({
        "simulate(scenario)": lambda: simulate(scn),
        f'simulate("{name}")': lambda: simulate(name),
        "per-sample Python recording": python_path,
    })
    best = {k: [np.inf, np.inf] for k in runs}
    for _ in range(repeats):
        for key, fn in runs.items():
            w, c = _timed(fn)
            best[key] = [min(best[key][0], w), min(best[key][1], c)]
    kw, kc = best["kernel (advance, one call)"]
    print(f"{name} ({scn.model.kind}): {n_steps} steps of {dt:.5f} s, {sim_time:g} s simulated, {n_samples} samples "
          f"recorded, best of {repeats}")
    for key, (w, c) in best.items():
        print(f"  {key:<30s} wall {w * 1e3:8.1f} ms = {w / kw:5.2f}x kernel ({sim_time / w:6.0f}x real time)   "
              f"CPU {c * 1e3:8.1f} ms = {c / kc:5.2f}x")
    base = best.get("kernel, interval by interval", best["kernel (advance, one call)"])[0]
    return best["simulate(scenario)"][0] / base, best[f'simulate("{name}")'][0] / base


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=["paper_thermal"])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args()
    cpu = platform.processor() or platform.machine()
    print(f"python {platform.python_version()}, numpy {np.__version__}, {cpu}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f}")
    repeats = 3 if args.quick else 20
    for name in args.scenarios:
        loaded, by_name = bench(name, repeats)
        if name == "paper_thermal":
            print(f"target: simulate <= {TARGET:g}x the kernel interval by interval (wall): "
                  f"{'met' if loaded <= TARGET else 'MISSED'} ({loaded:.2f}x; {by_name:.2f}x with the YAML read)")


if __name__ == "__main__":
    main()
