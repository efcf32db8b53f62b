"""How a pass ends, compiled: the outcome codes and the checks after each sample (a body at the
surface, the exit from the atmosphere, the end of the pass).

:mod:`tether_env.outcomes` is the vocabulary (names, aliases, the rules in words) and re-exports
these; they live here because the physics' own sampling loop (``simulate``'s, the models'
``sample`` kernels) checks them too, and the physics imports nothing above it.
"""

from __future__ import annotations

import math

from tether_env.physics._jit import njit

RUNNING, CAPTURED, ESCAPED, SNAPPED, MELTED, IMPACT, NUMERICAL_FAILURE, TIME_LIMIT = range(8)


@njit(cache=True)
def is_impact(probe_altitude_m, orbiter_altitude_m):
    """A body at or below the surface."""
    return probe_altitude_m <= 0.0 or orbiter_altitude_m <= 0.0


@njit(cache=True)
def track_exit(passed, t_exit, t, radial_velocity_m_s, radius_m, r_start_m):
    """(passed, t_exit) after the sample at time ``t``: periapsis is passed once the centre of mass
    moves outbound; the exit time is the first sample after that at or beyond the initial radius
    (NaN until then)."""
    p = passed or radial_velocity_m_s > 0.0
    te = t_exit
    if math.isnan(te) and p and radius_m >= r_start_m:
        te = t
    return p, te


@njit(cache=True)
def pass_over(t, t_exit, settle_time_s):
    """Whether the pass is over at ``t``: ``run.settle_time_s`` after the exit time."""
    return (not math.isnan(t_exit)) and t >= t_exit + settle_time_s - 1e-9
