"""Open-loop reel schedules for the benchmark: the baseline that closed-loop control must beat.

:data:`CONTROL_BENCHMARK_SCHEDULE` is the reel-speed schedule found for
``configs/scenarios/control_benchmark.yaml`` by differential evolution (scipy, 10 knots every 50 s,
each in [-20, 20] m/s, 40 generations of 80, minimising the final eccentricity of the lumped model
plus penalties above 97 % of the working tension limit and above the working temperature limit):
pay out, reel in before the pass (which spins the tether up and shifts the probe's dip), pay out
through the drag pulse (the probe goes deeper while it is there), reel in after it. Speeds are
linear between knots and held after the last one; the reel servo applies its own acceleration
limit. On the nominal case (lumped) it captures with e = 0.9849 (apoapsis 4.6e5 km) at a peak
tension of 6.59 kN (6.69 kN with a converged step; limit 6.81 kN) and 1443 K (limit 1500 K).
"""

from __future__ import annotations

import numpy as np

from tether_env.envs.rollout import run_episode
from tether_env.policies import Policy

#: (time s, commanded reel speed m/s, + pays out)
CONTROL_BENCHMARK_SCHEDULE = (
    (0.0, 19.89), (50.0, -16.48), (100.0, -12.66), (150.0, 15.21), (200.0, 16.46), (250.0, 19.89),
    (300.0, 16.19), (350.0, -4.84), (400.0, -4.28), (450.0, -14.99),
)


def schedule_command(schedule, t_s: float) -> float:
    """The schedule's command at time ``t_s`` (piecewise linear, held outside the knots)."""
    pts = np.asarray(schedule, dtype=float)
    return float(np.interp(t_s, pts[:, 0], pts[:, 1]))


class _ScheduleRates(Policy):
    """A (time s, reel speed m/s) knot table as a rate policy."""

    mode = "rate"
    name = "schedule"

    def __init__(self, schedule):
        self.schedule = schedule

    def command(self, measurements: dict) -> float:
        return schedule_command(self.schedule, measurements["t_s"])


def fly(env, schedule=CONTROL_BENCHMARK_SCHEDULE, seed: int | None = None, options: dict | None = None) -> dict:
    """Fly one episode of ``env`` (an :class:`~tether_env.envs.TetherAerocaptureEnv` in
    ``action_mode="rate"``) open loop with ``schedule``; returns the last step's info plus the
    episode's ``return``, ``max_tension_N``, ``max_temperature_K`` and ``total_cost``."""
    if env.unwrapped.cfg.action_mode != "rate":
        raise ValueError("fly: the schedule commands reel speeds; use action_mode='rate'")
    out = run_episode(env, _ScheduleRates(schedule), seed=seed, options=options)
    if out["max_temperature_K"] is None:
        out["max_temperature_K"] = 0.0
    return out
