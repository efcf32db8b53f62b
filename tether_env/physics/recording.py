"""What ``simulate`` records, compiled: the shared pieces of the models' recording kernels.

``simulate`` records one row per output interval (``run.output_dt_s``): the time, the centre of
mass's orbit and the model's :meth:`~tether_env.physics.model.TetherModel.diagnostics`. Done in
Python, that row cost more than the physics between two rows (about 50 small numpy calls per
sample against ~15 RK4 steps of the 30-mass chain). A model with compiled kernels therefore also
offers ``record`` (one row from a state) and ``sample`` (simulate's sampling loop as a numba
generator, :class:`~tether_env.physics.model.ModelKernels`): Python is entered once per control
step (the policy's command) instead of once per sample and per numpy call.

The compiled row is the Python row **bit for bit**, so a run records the same numbers either
way (``tests/test_simulate_recording.py`` flies both). That fixes how each number is computed:

* a dot product or a matrix-vector product that numpy computes with BLAS (``a @ b``,
  ``np.dot``, ``np.linalg.norm`` = ``sqrt(a @ a)``) is computed with ``np.dot`` / ``@`` in the
  kernel too: numba calls the same BLAS routine (OpenBLAS's ``ddot`` / ``dgemv`` through scipy),
  whose rounding (fused multiply-adds, blocking) a hand-written loop would not reproduce;
* a numpy sum or mean (``ndarray.sum``, ``ndarray.mean``) is :func:`pairwise_sum`, numpy's own
  pairwise summation (numba's ``sum`` adds in order, which rounds differently for 8 or more terms);
* a maximum propagates NaN as numpy's does (:func:`nan_max`);
* the libm functions (``math.sqrt``, ``math.atan2``, ``%``) are the same calls. Python's ``x**2``
  is C ``pow(x, 2.0)``, which glibc does not always round like ``x * x``; numba folds a constant
  exponent into ``x * x``, so :func:`c_pow` hides the exponent from the optimiser.

Row layout (float64): :data:`ORBIT_KEYS` in columns 0-5 (``t_s`` and the centre of mass's orbit,
:func:`orbit_columns`), then the model's diagnostics in the order of its ``diagnostics`` dict
(profiles as consecutive columns; :meth:`~tether_env.physics.model.TetherModel.record_layout`),
then the reel command (the last column). :func:`steps_to` is simulate's RK4 step count per
output interval (``tether_env.simulate.Integrator.step_to``).
"""

from __future__ import annotations

import math

import numpy as np

from tether_env.physics._jit import njit
from tether_env.physics.orbit import eccentricity

#: the first columns of every recorded row, in order (simulate's series keys)
ORBIT_KEYS = ("t_s", "cm_radius_m", "cm_altitude_m", "eccentricity", "specific_energy_J_kg", "radial_velocity_m_s")
C_T, C_RADIUS, C_ALTITUDE, C_ECCENTRICITY, C_ENERGY, C_RADIAL_VELOCITY = range(6)
#: the first diagnostic column
C_DIAG = 6

#: what a ``sample`` generator yields first in its (code, row, samples) tuple, besides the outcome
#: codes of :mod:`tether_env.outcomes` that end the run (RUNNING: the pass is over): a control step
#: (the policy's command goes into ``cmd`` and the row's command column), and a full row buffer
#: (copy the rows out; the generator then writes from row 0 again)
SAMPLE_CONTROL = -1
SAMPLE_FULL = -2


@njit(cache=True)
def _block_sum(a, lo, n):
    """numpy's ``pairwise_sum`` of up to 128 terms: in order below 8 terms, else 8 interleaved
    partial sums (without the reduction's initial 0.0)."""
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0 = a[lo]
    r1 = a[lo + 1]
    r2 = a[lo + 2]
    r3 = a[lo + 3]
    r4 = a[lo + 4]
    r5 = a[lo + 5]
    r6 = a[lo + 6]
    r7 = a[lo + 7]
    i = 8
    while i < n - (n % 8):
        b = lo + i
        r0 += a[b]
        r1 += a[b + 1]
        r2 += a[b + 2]
        r3 += a[b + 3]
        r4 += a[b + 4]
        r5 += a[b + 5]
        r6 += a[b + 6]
        r7 += a[b + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True)
def pairwise_sum(a, lo, n):
    """``a[lo:lo + n].sum()`` as numpy computes it (the ``pairwise_sum`` of numpy's ``add``
    reduction, from the initial 0.0: :func:`_block_sum` up to 128 terms, longer ranges halved at a
    multiple of 8, recursively), so the result is numpy's bit for bit. ``a`` 1-D float64.

    numpy's recursion is walked with an explicit stack: numba cannot cache a function that calls a
    self-recursive one (the cached caller calls a null pointer when loaded, numba 0.68)."""
    if n <= 128:
        return 0.0 + _block_sum(a, lo, n)
    depth = 64  # halving from n > 128 to blocks of <= 128 terms: log2(n / 64) levels
    start = np.empty(depth, np.int64)
    size = np.empty(depth, np.int64)
    left = np.empty(depth)
    has_left = np.zeros(depth, np.bool_)
    sp = 0
    start[0] = lo
    size[0] = n
    while True:
        m = size[sp]
        if m > 128:  # descend into the left half
            h = m // 2
            h -= h % 8
            sp += 1
            start[sp] = start[sp - 1]
            size[sp] = h
            has_left[sp] = False
            continue
        val = _block_sum(a, start[sp], m)
        while True:  # climb: add to a finished left half, or descend into the pending right half
            sp -= 1
            if sp < 0:
                return 0.0 + val
            if has_left[sp]:
                val = left[sp] + val
                continue
            left[sp] = val
            has_left[sp] = True
            h = size[sp] // 2
            h -= h % 8
            sp += 1
            start[sp] = start[sp - 1] + h
            size[sp] = size[sp - 1] - h
            has_left[sp] = False
            break


@njit(cache=True)
def nan_max(a, lo, n):
    """``a[lo:lo + n].max()`` with numpy's NaN propagation (``n >= 1``)."""
    best = a[lo]
    for i in range(lo + 1, lo + n):
        v = a[i]
        if not (best >= v or best != best):
            best = v
    return best


@njit(cache=True)
def c_pow(x, y):
    """C ``pow(x, y)`` (what Python's ``x**y`` computes), with ``y`` hidden from the optimiser,
    which would fold ``pow(x, 2.0)`` into ``x * x`` (not always glibc's rounding). ``x`` finite."""
    return math.pow(x, y + 0.0 * x)


@njit(cache=True)
def orbit_columns(row, t, mu, r_planet, r, v):
    """Columns 0-5 of a row: ``t_s`` and the centre of mass's radius, altitude, eccentricity
    (eq. 24), specific energy and radial velocity from its position ``r`` (m) and velocity ``v``
    (m/s), computed as ``simulate`` computes them in Python (``np.linalg.norm(r)`` is
    ``sqrt(r @ r)``; :func:`tether_env.physics.orbit.orbit_elements`)."""
    rn = math.sqrt(np.dot(r, r))
    row[C_T] = t
    row[C_RADIUS] = rn
    row[C_ALTITUDE] = rn - r_planet
    row[C_ECCENTRICITY] = eccentricity(mu, r, v)
    row[C_ENERGY] = 0.5 * np.dot(v, v) - mu / rn
    row[C_RADIAL_VELOCITY] = np.dot(r, v) / rn


@njit(cache=True)
def steps_to(t, t_next, dt):
    """(n, rest): ``n`` whole RK4 steps of ``dt`` from ``t`` toward ``t_next``, then one of ``rest``
    if ``rest > 1e-12 dt``, so that the output grid is hit exactly (``Integrator.step_to``)."""
    n = int(math.floor((t_next - t) / dt * (1.0 + 1e-12)))
    rest = t_next - (t + n * dt)
    return n, rest
