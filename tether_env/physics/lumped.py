"""The 3-D lumped-mass thermo-elastic tether of section III.B (``model.kind = "lumped"``).

The tether is ``n`` point masses (beads) joined by ``n - 1`` massless, tension-only springs, which
are also the ``n - 1`` thermal elements of section IV. Bead 0 is the probe (the paper's mass 1),
bead ``n - 1`` the orbiter (mass n). Each bead carries half of each adjacent segment's mass; the
end bodies carry their own mass plus half a segment (physics.md, "Lumped-mass model").

Equations of motion
-------------------
The paper writes Kane's equations (17) with relative coordinates (10)-(16) (each bead relative to
the next one, the orbiter relative to the planet) and the inertial velocity components of the beads
as generalized speeds (14). With those speeds the partial velocities are unit vectors, so eq. (17)
is Newton's second law for each bead. Here the generalized coordinates are the beads' **absolute**
inertial positions instead of the relative ones: the coordinates are a linear, invertible map of the
paper's (``r_j = R + sum_k p_k``, eqs. 12-13), the generalized speeds are the same, and so are the
dynamics. For bead j::

    m_j dv_j/dt = F_j^g + F_j^s + F_j^drag                                        eq. (17)
    F_j^g    = -mu m_j R_j / |R_j|^3                                              eq. (18)
    F_j^s    = T_j e_j - T_{j-1} e_{j-1}                                          eqs. (19)-(21)
    T_j      = max(0, EA/L_j (|p_j| - L_j (1 + xi (T_j - T_ref))) [+ c d|p_j|/dt])
    F_j^drag = -1/2 C_D A |v_j^rel| v_j^rel                       (end bodies)     eq. (22)
             = -1/2 C_Dt rho_j |v_j^rel| v_j^rel
               x [d |p_{j-1}| |sin th_{j-1}| / 2 + d |p_j| |sin th_j| / 2]  (inner beads) eq. (23)

with ``p_j = r_{j+1} - r_j`` the segment vector (bead j to bead j+1), ``e_j = p_j / |p_j|``,
``L_j`` the segment's rest length at ``T_ref``, ``EA = E pi d^2 / 4``, ``v^rel = v - omega x r``
(the atmosphere co-rotates with the planet about +Z), ``rho_j`` the density at bead j and
``th_j`` the angle between ``p_j`` and the segment's mean relative velocity. A tether cannot push:
a segment shorter than its rest length carries exactly zero tension. The optional viscous axial
damping (``tether.damping_ratio`` = zeta) acts on the rate of change of ``|p_j|`` with the
coefficient ``c = zeta 2 sqrt(k m_b) = 2 zeta sqrt(EA rho_lin)`` (``k = EA/L_j`` and
``m_b = rho_lin L_j``, one segment's mass, so ``c`` does not depend on the segment length); it acts
only on a taut segment, and the total tension is clipped at zero.

Thermal model (``thermal.enabled``): element j's centre is the midpoint of its two beads, its
relative velocity the mean of theirs and its density the density at the centre; the fluxes come
from :func:`tether_env.physics.thermal.element_fluxes_scalar` (inlined) and :func:`~tether_env.physics.thermal.
conduction`, and eq. (25): ``dT_j/dt = (Q_solar + Q_IR + Q_albedo + Q_aero + Q_cond - Q_rad) /
(rho_lin c_m)``. The temperature enters the spring's rest length (thermal strain, eqs. 19-21).
With the thermal model off the temperatures are constant (``dT/dt = 0``) and cause no strain.

State vector (flat float64, length ``7 n - 1``)::

    y = [r_0 .. r_{n-1} (n x 3, m, inertial from the planet's centre),
         v_0 .. v_{n-1} (n x 3, m/s, inertial),
         T_0 .. T_{n-2} (n - 1, K, element temperatures)]

Kernels
-------
:func:`rhs_kernel` (and :func:`rhs_core`, the same with caller-provided scratch), :func:`advance_kernel`
(fixed-step RK4 with a non-finite guard) and :func:`rhs_numpy` (the same right-hand side in plain
numpy, vectorised over the beads: the reference for tests and the benchmark). All take the kernel
parameters :class:`LumpedParams`, :class:`~tether_env.physics.atmosphere.AtmosphereParams` and
:class:`~tether_env.physics.thermal.ThermalParams`, built once by :class:`LumpedModel`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit

from tether_env.physics import atmosphere as atm_mod
from tether_env.physics import thermal as th
from tether_env.physics.model import TetherModel
from tether_env.physics.orbit import hyperbola_state

#: RK4's stability limit on the imaginary axis: |lambda dt| <= 2 sqrt(2).
RK4_IMAG_LIMIT = 2.0 * math.sqrt(2.0)

# The atmosphere's and the thermal model's own kernels, compiled from their own source for
# numba-IR inlining into rhs_core (the physics is not copied): a call to the shared dispatchers
# reference-counts the array arguments (the atmosphere table, the element vectors) on every bead
# and element, which costs about 10 % of the RHS. Same operations, bit-identical results.
_density = njit(inline="always")(atm_mod.density.py_func)


class LumpedParams(NamedTuple):
    """Kernel-side lumped-model parameters (SI). Built once by :class:`LumpedModel`."""

    n: int  # number of beads, probe (0) and orbiter (n - 1) included
    mu: float  # gravitational parameter, m^3/s^2
    mass: np.ndarray  # (n,) bead masses, kg
    inv_mass: np.ndarray  # (n,) 1 / mass, 1/kg
    rest_len: np.ndarray  # (n - 1,) segment rest lengths L_j at T_ref, m (a deployer may change them)
    ea: float  # axial stiffness EA = E pi d^2 / 4, N
    damping_c: float  # viscous axial damping coefficient 2 zeta sqrt(EA rho_lin), N s/m
    cda_probe: float  # probe C_D * area, m^2
    cda_orbiter: float  # orbiter C_D * area, m^2
    cd_tether: float  # tether drag coefficient C_Dt
    diameter: float  # tether diameter d, m
    end_tether_drag: bool  # end bodies also get half of their segment's drag
    thermal: bool  # thermal model on (temperatures evolve and strain the springs)
    xi: float  # coefficient of thermal expansion used in the rest length (0 when thermal is off), 1/K
    t_ref: float  # reference temperature of the rest lengths, K
    heat_capacity_per_m: float  # rho_lin * c_m, J/(m K)


class RhsScratch(NamedTuple):
    """Scratch arrays of :func:`rhs_core`, allocated once (:func:`make_scratch`)."""

    bead: np.ndarray  # (6, n): v_rel x, y, z (m/s), |v_rel| (m/s), density (kg/m^3), -mu/|r|^3 (1/s^2)
    seg: np.ndarray  # (5, n - 1): tension force T p/|p| x, y, z (N), projected length |p||sin th| (m),
    #                  length |p| (m)


class Rk4Work(NamedTuple):
    """Work arrays of :func:`advance_kernel`, allocated once (:func:`make_work`)."""

    stages: np.ndarray  # (4, 7n - 1): start of step, stage state, weighted sum, stage derivative
    tension: np.ndarray  # (n - 1,)
    fluxes: np.ndarray  # (n - 1, 6)
    scratch: RhsScratch


def n_state(n: int) -> int:
    """Length of the state vector of an ``n``-bead tether: positions, velocities, temperatures."""
    return 6 * n + (n - 1)


def make_scratch(n: int) -> RhsScratch:
    """The scratch arrays :func:`rhs_core` needs for an ``n``-bead tether."""
    return RhsScratch(np.zeros((6, n)), np.zeros((5, n - 1)))


def make_work(n: int) -> Rk4Work:
    """The preallocated work arrays of :func:`advance_kernel` for an ``n``-bead tether."""
    return Rk4Work(np.zeros((4, n_state(n))), np.zeros(n - 1), np.zeros((n - 1, 6)), make_scratch(n))


# ------------------------------------------------------------------------------------------------
# kernels
# ------------------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def rhs_core(y, p, atm, tp, dydt, tension, fluxes, ws):
    """dy/dt of the lumped tether (eqs. 17-23 and 25), with caller-provided scratch ``ws``.

    Three passes over the beads and segments (kinematics, gravity and per-bead flow; spring
    forces and projected lengths per segment; assembly per bead), then the thermal elements.
    Density is evaluated once per bead (drag) and once per element centre (heating).

    Parameters
    ----------
    y : (7n - 1,) state (module docstring), SI
    p : LumpedParams
    atm : AtmosphereParams
    tp : ThermalParams
    dydt : (7n - 1,) float64, written: the state derivative
    tension : (n - 1,) float64, written: segment tensions, N
    fluxes : (n - 1, 6) float64, written: element heat fluxes per unit length, W/m, in the order of
        :data:`tether_env.physics.thermal.FLUX_NAMES` (zeros when the thermal model is off)
    ws : RhsScratch from :func:`make_scratch`, overwritten
    """
    n = p.n
    nseg = n - 1
    iv = 3 * n  # first velocity component
    it = 6 * n  # first temperature
    mu = p.mu
    w = atm.omega_rad_s
    bead = ws.bead
    seg = ws.seg
    rest_len = p.rest_len
    inv_mass = p.inv_mass

    # pass 1, per bead: dr/dt = v; gravity factor, eq. (18); v_rel = v - omega x r (omega along +Z);
    # density once per bead
    drag_on = False
    for k in range(n):
        b = 3 * k
        x = y[b]
        yy = y[b + 1]
        z = y[b + 2]
        vx = y[iv + b]
        vy = y[iv + b + 1]
        vz = y[iv + b + 2]
        dydt[b] = vx
        dydt[b + 1] = vy
        dydt[b + 2] = vz
        r2 = x * x + yy * yy + z * z
        r = math.sqrt(r2)
        bead[5, k] = -mu / (r2 * r)
        wx = vx + w * yy
        wy = vy - w * x
        bead[0, k] = wx
        bead[1, k] = wy
        bead[2, k] = vz
        bead[3, k] = math.sqrt(wx * wx + wy * wy + vz * vz)
        rho = _density(r, atm)
        bead[4, k] = rho
        if rho != 0.0:
            drag_on = True

    # pass 2, per segment: tension-only springs, eqs. (19)-(21), with thermal strain and optional
    # viscous damping; the segment's projected length normal to its mean relative flow, eq. (23)
    for j in range(nseg):
        a = 3 * j
        c = a + 3
        px = y[c] - y[a]
        py = y[c + 1] - y[a + 1]
        pz = y[c + 2] - y[a + 2]
        length = math.sqrt(px * px + py * py + pz * pz)
        rest = rest_len[j]
        if p.xi != 0.0:
            rest = rest * (1.0 + p.xi * (y[it + j] - p.t_ref))
        stretch = length - rest
        ten = 0.0
        if stretch > 0.0:
            ten = p.ea / rest_len[j] * stretch
            if p.damping_c != 0.0:
                rate = (px * (y[iv + c] - y[iv + a]) + py * (y[iv + c + 1] - y[iv + a + 1])
                        + pz * (y[iv + c + 2] - y[iv + a + 2])) / length
                ten += p.damping_c * rate
                if ten < 0.0:
                    ten = 0.0
        tension[j] = ten
        f = ten / length
        seg[0, j] = f * px
        seg[1, j] = f * py
        seg[2, j] = f * pz
        proj = 0.0
        if drag_on:
            mx = bead[0, j] + bead[0, j + 1]  # twice the mean relative velocity (the scale cancels)
            my = bead[1, j] + bead[1, j + 1]
            mz = bead[2, j] + bead[2, j + 1]
            m2 = mx * mx + my * my + mz * mz
            if m2 > 0.0:
                # |p| |sin th| = |p x v_m| / |v_m|
                qx = py * mz - pz * my
                qy = pz * mx - px * mz
                qz = px * my - py * mx
                proj = math.sqrt((qx * qx + qy * qy + qz * qz) / m2)
        seg[3, j] = proj
        seg[4, j] = length

    # pass 3, per bead: acceleration = gravity + (spring + drag forces) / m, eq. (17).
    # Drag coefficient x area: eq. (22) for the end bodies, eq. (23) for inner beads (half of each
    # adjacent segment's projected area; end bodies too if end_tether_drag).
    half_cd_d = 0.25 * p.cd_tether * p.diameter  # 1/2 C_Dt x d/2
    for k in range(n):
        b = iv + 3 * k
        fx = 0.0
        fy = 0.0
        fz = 0.0
        area = 0.0
        if k < nseg:
            fx += seg[0, k]
            fy += seg[1, k]
            fz += seg[2, k]
            area += seg[3, k]
        if k > 0:
            fx -= seg[0, k - 1]
            fy -= seg[1, k - 1]
            fz -= seg[2, k - 1]
            area += seg[3, k - 1]
        if drag_on:
            if k == 0:
                cda = 0.5 * p.cda_probe + (half_cd_d * area if p.end_tether_drag else 0.0)
            elif k == nseg:
                cda = 0.5 * p.cda_orbiter + (half_cd_d * area if p.end_tether_drag else 0.0)
            else:
                cda = half_cd_d * area
            dr = cda * bead[4, k] * bead[3, k]
            fx -= dr * bead[0, k]
            fy -= dr * bead[1, k]
            fz -= dr * bead[2, k]
        g = bead[5, k]
        im = inv_mass[k]
        dydt[b] = g * y[3 * k] + fx * im
        dydt[b + 1] = g * y[3 * k + 1] + fy * im
        dydt[b + 2] = g * y[3 * k + 2] + fz * im

    # thermal elements, eq. (25): centre = midpoint, v_rel = mean of the two beads', rho at the centre
    if p.thermal:
        for j in range(nseg):
            a = 3 * j
            c = a + 3
            cx = 0.5 * (y[a] + y[c])
            cy = 0.5 * (y[a + 1] + y[c + 1])
            cz = 0.5 * (y[a + 2] + y[c + 2])
            rho_c = _density(math.sqrt(cx * cx + cy * cy + cz * cz), atm)
            solar, ir, albedo, aero, rad = th.element_fluxes_scalar(
                cx, cy, cz, y[c] - y[a], y[c + 1] - y[a + 1], y[c + 2] - y[a + 2], seg[4, j],
                0.5 * (bead[0, j] + bead[0, j + 1]), 0.5 * (bead[1, j] + bead[1, j + 1]),
                0.5 * (bead[2, j] + bead[2, j + 1]), rho_c, y[it + j], tp)
            fluxes[j, th.SOLAR] = solar
            fluxes[j, th.IR] = ir
            fluxes[j, th.ALBEDO] = albedo
            fluxes[j, th.AERO] = aero
            fluxes[j, th.RAD] = rad
        cond = dydt[it:]
        th.conduction(y[it:], rest_len, tp, cond)  # W/m, written in place, then converted
        inv_c = 1.0 / p.heat_capacity_per_m
        for j in range(nseg):
            fluxes[j, th.COND] = cond[j]
            dydt[it + j] = (fluxes[j, th.SOLAR] + fluxes[j, th.IR] + fluxes[j, th.ALBEDO]
                            + fluxes[j, th.AERO] + fluxes[j, th.COND] - fluxes[j, th.RAD]) * inv_c
    else:
        for j in range(nseg):
            dydt[it + j] = 0.0
            for q in range(6):
                fluxes[j, q] = 0.0


@njit(cache=True, error_model="numpy")
def rhs_kernel(y, p, atm, tp, dydt, tension, fluxes):
    """dy/dt of the lumped tether: :func:`rhs_core` with its scratch allocated here.

    Parameters
    ----------
    y : (7n - 1,) state, SI
    p, atm, tp : LumpedParams, AtmosphereParams, ThermalParams
    dydt : (7n - 1,) float64, written
    tension : (n - 1,) float64, written: segment tensions, N
    fluxes : (n - 1, 6) float64, written: element heat fluxes, W/m (zeros when thermal is off)
    """
    n = p.n
    ws = RhsScratch(np.empty((6, n)), np.empty((5, n - 1)))
    rhs_core(y, p, atm, tp, dydt, tension, fluxes, ws)


@njit(cache=True, error_model="numpy")
def advance_kernel(y, dt, n_steps, p, atm, tp, work):
    """Classical RK4 for ``n_steps`` steps of ``dt`` (s), in place on ``y``.

    Parameters
    ----------
    y : (7n - 1,) state, updated in place
    dt : step, s
    n_steps : number of steps
    p, atm, tp : LumpedParams, AtmosphereParams, ThermalParams
    work : Rk4Work from :func:`make_work`, overwritten

    Returns
    -------
    status : 0 if every step stayed finite; 1 if a step produced a non-finite state, in which case
        ``y`` is left at the last finite state (the start of that step)
    """
    ns = y.shape[0]
    st = work.stages
    tension = work.tension
    fluxes = work.fluxes
    ws = work.scratch
    y0 = st[0]
    yt = st[1]
    acc = st[2]
    k = st[3]
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for _ in range(n_steps):
        for i in range(ns):
            y0[i] = y[i]
        rhs_core(y0, p, atm, tp, k, tension, fluxes, ws)
        for i in range(ns):
            acc[i] = k[i]
            yt[i] = y0[i] + h2 * k[i]
        rhs_core(yt, p, atm, tp, k, tension, fluxes, ws)
        for i in range(ns):
            acc[i] += 2.0 * k[i]
            yt[i] = y0[i] + h2 * k[i]
        rhs_core(yt, p, atm, tp, k, tension, fluxes, ws)
        for i in range(ns):
            acc[i] += 2.0 * k[i]
            yt[i] = y0[i] + dt * k[i]
        rhs_core(yt, p, atm, tp, k, tension, fluxes, ws)
        total = 0.0
        for i in range(ns):
            v = y0[i] + h6 * (acc[i] + k[i])
            y[i] = v
            total += v
        # a NaN or an infinity anywhere makes the sum non-finite
        if not math.isfinite(total):
            for i in range(ns):
                y[i] = y0[i]
            return 1
    return 0


# ------------------------------------------------------------------------------------------------
# numpy reference
# ------------------------------------------------------------------------------------------------
def _density_numpy(r, atm):
    """:func:`tether_env.physics.atmosphere.density` vectorised over ``r`` (m), kg/m^3."""
    r = np.asarray(r, dtype=np.float64)
    if atm.density_scale == 0.0:
        return np.zeros_like(r)
    if atm.kind == atm_mod.EXPONENTIAL:
        return atm.density_scale * atm.rho0_kg_m3 * np.exp(-(r - atm.r0_m) / atm.scale_height_m)
    rr, lr = atm.table_r_m, atm.table_log_rho
    i = np.clip(np.searchsorted(rr, r) - 1, 0, rr.shape[0] - 2)
    wgt = (r - rr[i]) / (rr[i + 1] - rr[i])
    return atm.density_scale * np.exp(lr[i] + wgt * (lr[i + 1] - lr[i]))


def rhs_numpy(y, p, atm, tp):
    """The right-hand side of :func:`rhs_kernel` in plain numpy, vectorised over the beads.

    The reference for equivalence tests and the benchmark. The thermal element fluxes are
    evaluated element by element with :func:`tether_env.physics.thermal.element_fluxes` (the
    thermal module offers no vectorised form), conduction with
    :func:`~tether_env.physics.thermal.conduction`.

    Returns
    -------
    (dydt (7n - 1,), tension (n - 1,) N, fluxes (n - 1, 6) W/m)
    """
    n = p.n
    pos = y[:3 * n].reshape(n, 3)
    vel = y[3 * n:6 * n].reshape(n, 3)
    temp = y[6 * n:]
    rn = np.sqrt(np.einsum("ij,ij->i", pos, pos))
    acc = -p.mu * pos / (rn**3)[:, None]  # eq. (18)

    # springs, eqs. (19)-(21), tension-only
    seg = pos[1:] - pos[:-1]
    length = np.sqrt(np.einsum("ij,ij->i", seg, seg))
    rest = p.rest_len * (1.0 + p.xi * (temp - p.t_ref)) if p.xi != 0.0 else p.rest_len
    stretch = length - rest
    ten = np.where(stretch > 0.0, p.ea / p.rest_len * stretch, 0.0)
    if p.damping_c != 0.0:
        rate = np.einsum("ij,ij->i", seg, vel[1:] - vel[:-1]) / length
        ten = np.where(stretch > 0.0, np.maximum(ten + p.damping_c * rate, 0.0), 0.0)
    fseg = (ten / length)[:, None] * seg
    force = np.zeros((n, 3))
    force[:-1] += fseg
    force[1:] -= fseg

    # drag, eqs. (22)-(23)
    w = atm.omega_rad_s
    vrel = vel - w * np.column_stack([-pos[:, 1], pos[:, 0], np.zeros(n)])
    speed = np.sqrt(np.einsum("ij,ij->i", vrel, vrel))
    rho = _density_numpy(rn, atm)
    vm = 0.5 * (vrel[1:] + vrel[:-1])
    vm2 = np.einsum("ij,ij->i", vm, vm)
    cross = np.cross(seg, vm)
    with np.errstate(divide="ignore", invalid="ignore"):
        proj = np.where(vm2 > 0.0, np.sqrt(np.einsum("ij,ij->i", cross, cross) / vm2), 0.0)
    half = 0.5 * proj  # half of each segment's projected length goes to each of its beads
    area_len = np.zeros(n)
    area_len[:-1] += half
    area_len[1:] += half
    if not p.end_tether_drag:
        area_len[0] = 0.0
        area_len[-1] = 0.0
    cda = 0.5 * p.cd_tether * p.diameter * area_len
    cda[0] += 0.5 * p.cda_probe
    cda[-1] += 0.5 * p.cda_orbiter
    force -= (cda * rho * speed)[:, None] * vrel

    acc = acc + force / p.mass[:, None]

    # eq. (25)
    fluxes = np.zeros((n - 1, 6))
    dT = np.zeros(n - 1)
    if p.thermal:
        center = 0.5 * (pos[1:] + pos[:-1])
        rho_c = _density_numpy(np.sqrt(np.einsum("ij,ij->i", center, center)), atm)
        for j in range(n - 1):  # scalar loop: element_fluxes works on one element
            th.element_fluxes(center[j], seg[j], vm[j], rho_c[j], temp[j], tp, fluxes[j])
        cond = np.zeros(n - 1)
        th.conduction(temp, p.rest_len, tp, cond)
        fluxes[:, th.COND] = cond
        dT = (fluxes[:, :5].sum(axis=1) - fluxes[:, th.RAD]) / p.heat_capacity_per_m
    return np.concatenate([vel.ravel(), acc.ravel(), dT]), ten, fluxes


# ------------------------------------------------------------------------------------------------
# the model
# ------------------------------------------------------------------------------------------------
class LumpedModel(TetherModel):
    """The 3-D lumped-mass thermo-elastic tether (section III.B; ``model.kind = "lumped"``).

    Parameters
    ----------
    scenario : Scenario. Uses ``model.n_masses`` (beads incl. probe and orbiter),
        ``model.end_body_tether_drag``, the tether, end bodies, thermal and atmosphere sections,
        ``approach`` (the centre of mass starts on the hyperbola, inbound) and
        ``tether.initial_stretch`` / ``out_of_plane_deg`` / ``damping_ratio``.

    Attributes
    ----------
    p : LumpedParams, atm : AtmosphereParams, tp : ThermalParams (kernel parameters)
    n : number of beads; n_state : length of the state vector
    """

    kind = "lumped"

    def __init__(self, scenario):
        super().__init__(scenario)
        scn = scenario
        tet, mod = scn.tether, scn.model
        n = int(mod.n_masses)
        self.n = n
        self.n_state = n_state(n)
        L = tet.length_m
        rest = np.full(n - 1, L / (n - 1))
        rho_lin = tet.linear_density_kg_m
        seg_mass = rho_lin * rest
        mass = np.zeros(n)
        mass[:-1] += 0.5 * seg_mass
        mass[1:] += 0.5 * seg_mass
        mass[0] += scn.probe.mass_kg
        mass[-1] += scn.orbiter.mass_kg

        ap = scn.approach
        self._r_cm0, self._v_cm0, self._nu0 = hyperbola_state(
            self.mu, ap.semi_major_axis_m, ap.eccentricity, ap.initial_radius_m, ap.inclination_rad)
        # orbit-plane basis: periapsis direction P (+X), Q (in-plane, 90 deg ahead), normal N
        ci, si = math.cos(ap.inclination_rad), math.sin(ap.inclination_rad)
        self.plane_P = np.array([1.0, 0.0, 0.0])
        self.plane_Q = np.array([0.0, ci, si])
        self.plane_N = np.array([0.0, -si, ci])

        self.tp = th.params_from_scenario(scn, self._r_cm0)
        base_dir = Path(scn.source).parent if scn.source and not scn.source.startswith("<") else None
        self.atm = atm_mod.from_config(scn.atmosphere, scn.planet, base_dir)
        thermal_on = bool(scn.thermal.enabled)
        self.p = LumpedParams(
            n=n,
            mu=float(self.mu),
            mass=mass,
            inv_mass=1.0 / mass,
            rest_len=rest,
            ea=float(tet.axial_stiffness_N),
            damping_c=float(2.0 * tet.damping_ratio * math.sqrt(tet.axial_stiffness_N * rho_lin)),
            cda_probe=float(scn.probe.drag_coefficient * scn.probe.area_m2),
            cda_orbiter=float(scn.orbiter.drag_coefficient * scn.orbiter.area_m2),
            cd_tether=float(tet.drag_coefficient),
            diameter=float(tet.diameter_m),
            end_tether_drag=bool(mod.end_body_tether_drag),
            thermal=thermal_on,
            xi=float(scn.thermal.expansion_coefficient_per_K) if thermal_on else 0.0,
            t_ref=float(self.tp.reference_temperature_K),
            heat_capacity_per_m=float(rho_lin * scn.thermal.specific_heat_J_kg_K),
        )
        self.T0 = th.initial_temperature(scn, self.tp)
        self._work = make_work(n)
        #: reel command [mode, value]: this model has no reel yet (fixed deployed length)
        self.cmd = np.zeros(2)
        self._dt_cache: tuple[bytes, float] | None = None

    # --- state -------------------------------------------------------------------------------
    def _slices(self, y):
        n = self.n
        return y[:3 * n].reshape(n, 3), y[3 * n:6 * n].reshape(n, 3), y[6 * n:]

    def initial_state(self) -> np.ndarray:
        """The state at t = 0 (physics.md, "Initial state").

        The centre of mass is on the approach hyperbola, inbound. The tether is straight along the
        unit chord ``e = cos(beta) u + sin(beta) N`` with ``u = cos(th + alpha0) P + sin(th + alpha0) Q``
        (eq. 7: alpha from the local vertical, positive with the true anomaly th; P, Q the orbit-plane
        basis, N its normal, beta = ``tether.out_of_plane_deg``), the probe at the negative end. It
        spins rigidly about the centre of mass at ``w = (thdot + alphadot0) N``:
        ``v_j = v_cm + w x (r_j - r_cm)``.

        ``initial_stretch``: ``unstretched`` puts every segment at its rest length;
        ``equilibrium`` stretches segment j by its quasi-static tension in that rigid spin,
        ``T_j = sum_{k <= j} m_k [-w^2 s_k (1 - (N.e)^2) - (g_k - a_cm).e]`` (s_k the signed
        distance of bead k from the centre of mass along e, g_k the point-mass gravity at bead k,
        a_cm the mass-weighted mean gravity; ``1 - (N.e)^2`` is the chord component of the
        centripetal acceleration, 1 in plane), iterated with the bead positions to a fixed point.
        """
        scn = self.scenario
        tet = scn.tether
        p = self.p
        n = self.n
        r_cm, v_cm, nu = self._r_cm0, self._v_cm0, self._nu0
        N = self.plane_N
        h = np.cross(r_cm, v_cm)
        thdot = float(np.linalg.norm(h) / np.dot(r_cm, r_cm))
        ang = nu + tet.alpha0_rad
        u = math.cos(ang) * self.plane_P + math.sin(ang) * self.plane_Q
        beta = tet.out_of_plane_rad
        e = math.cos(beta) * u + math.sin(beta) * N
        wvec = (thdot + tet.alphadot0_rad_s) * N
        w2 = float(np.dot(wvec, wvec))
        chord = 1.0 - float(np.dot(N, e)) ** 2

        T0 = np.full(n - 1, self.T0)
        rest = p.rest_len * (1.0 + p.xi * (T0 - p.t_ref))  # rest lengths at the initial temperature
        m = p.mass
        M = m.sum()

        def place(seg_len):
            s = np.concatenate([[0.0], np.cumsum(seg_len)])
            return s - np.dot(m, s) / M

        seg_len = rest.copy()
        s = place(seg_len)
        if tet.initial_stretch == "equilibrium":
            for _ in range(200):
                ten = self.equilibrium_tension(s, e, w2 * chord)
                new = rest + np.maximum(ten, 0.0) * p.rest_len / p.ea
                done = np.max(np.abs(new - seg_len)) <= 1e-13 * p.rest_len.max()
                seg_len = new
                s = place(seg_len)
                if done:
                    break
            else:  # pragma: no cover - the map contracts by T/EA ~ 1e-2
                raise RuntimeError("lumped initial_state: equilibrium stretch did not converge")
        pos = r_cm[None, :] + s[:, None] * e[None, :]
        vel = v_cm[None, :] + np.cross(wvec[None, :], s[:, None] * e[None, :])
        return np.concatenate([pos.ravel(), vel.ravel(), T0])

    def equilibrium_tension(self, s, e, w2c):
        """Quasi-static segment tensions of a straight tether in rigid spin, N.

        ``T_j = sum_{k <= j} m_k [-w2c s_k - (g_k - a_cm).e]`` for beads at ``r_cm + s_k e``
        (``r_cm`` the initial centre of mass), ``w2c`` the squared spin rate times the chord
        component of the centripetal acceleration. Positive on the probe side of the centre of
        mass and zero in sum over all beads (``sum m_k s_k = 0``).
        """
        m = self.p.mass
        pos = self._r_cm0[None, :] + s[:, None] * e[None, :]
        rn = np.linalg.norm(pos, axis=1)
        g = -self.mu * pos / (rn**3)[:, None]
        a_cm = (m[:, None] * g).sum(axis=0) / m.sum()
        f = m * (-w2c * s - (g - a_cm) @ e)
        return np.cumsum(f)[:-1]

    def state_scale(self) -> np.ndarray:
        """Scales for DOP853's absolute tolerance: the scale of the tether's internal motion.

        Positions: the segment rest length; velocities: that length times the initial spin rate
        (the speed of one bead relative to its neighbour); temperatures: T_ref. (The positions'
        own magnitude, ~ the orbit radius, would make ``atol`` dominate ``rtol`` and leave the
        segment stretch, ~ T/k, under-resolved.)
        """
        n = self.n
        tet = self.scenario.tether
        h = np.cross(self._r_cm0, self._v_cm0)
        w0 = abs(float(np.linalg.norm(h) / np.dot(self._r_cm0, self._r_cm0)) + tet.alphadot0_rad_s)
        ls = float(self.p.rest_len.mean())
        return np.concatenate([
            np.full(3 * n, ls),
            np.full(3 * n, ls * max(w0, 1e-3)),
            np.full(n - 1, float(max(self.p.t_ref, 1.0))),
        ])

    # --- time stepping -------------------------------------------------------------------------
    @property
    def dt_stability_s(self) -> float:
        """RK4 stability limit of the linearized axial chain, s.

        Undamped (the default): ``2 sqrt(2) / omega_max`` with ``omega_max^2`` the largest
        eigenvalue of ``M^-1/2 K M^-1/2``, K the free-free tridiagonal stiffness of the springs
        ``EA / L_j`` and M the bead masses (the highest mode is about ``2 sqrt(k / m_bead)``).

        With viscous damping the eigenvalues ``lambda`` of ``[[0, I], [-M^-1 K, -M^-1 C]]`` (C the
        dashpots' tridiagonal matrix) leave the imaginary axis, and the limit is the largest step
        that keeps every ``lambda dt`` inside RK4's stability region ``|R(z)| <= 1``: damping
        ratios above about 0.6 make the highest mode overdamped and lower the limit (by ~3.7x at
        ratio 1).
        """
        key = self.p.rest_len.tobytes()
        if self._dt_cache is None or self._dt_cache[0] != key:
            self._dt_cache = (key, self._stability_limit())
        return self._dt_cache[1]

    def _stability_limit(self) -> float:
        n = self.n
        idx = np.arange(n - 1)

        def chain(weights):
            A = np.zeros((n, n))
            A[idx, idx] += weights
            A[idx + 1, idx + 1] += weights
            A[idx, idx + 1] -= weights
            A[idx + 1, idx] -= weights
            return A

        K = chain(self.p.ea / self.p.rest_len)
        s = 1.0 / np.sqrt(self.p.mass)
        w2 = np.linalg.eigvalsh(s[:, None] * K * s[None, :])
        undamped = RK4_IMAG_LIMIT / math.sqrt(float(w2.max()))
        if self.p.damping_c == 0.0:
            return undamped
        C = chain(np.full(n - 1, self.p.damping_c))
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -K / self.p.mass[:, None]
        A[n:, n:] = -C / self.p.mass[:, None]
        lam = np.linalg.eigvals(A)
        lam = lam[np.abs(lam) > 1e-9 * np.abs(lam).max()]  # drop the rigid-body (zero) modes

        def stable(h):
            z = lam * h
            return np.abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))) <= 1.0 + 1e-12

        lo, hi = 0.0, 4.0 / float(np.abs(lam).max())  # RK4's region lies within |z| < 3
        for _ in range(100):  # bisection on the first loss of stability along each ray
            mid = 0.5 * (lo + hi)
            if np.all(stable(mid)):
                lo = mid
            else:
                hi = mid
        return min(lo, undamped)

    def default_dt(self) -> float:
        """``integrator.step_fraction`` x the stability limit, capped by ``integrator.max_dt_s``
        (an accuracy cap through the drag pulse; it binds only for very coarse chains)."""
        cap = getattr(self.scenario.integrator, "max_dt_s", None)
        dt = super().default_dt()
        return min(dt, cap) if cap else dt

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """dy/dt (allocates; for scipy's solve_ivp). The system is autonomous: ``t`` is unused."""
        out = np.empty(self.n_state)
        rhs_kernel(np.ascontiguousarray(y, dtype=np.float64), self.p, self.atm, self.tp, out,
                   np.empty(self.n - 1), np.empty((self.n - 1, 6)))
        return out

    def advance(self, y: np.ndarray, t: float, dt: float, n_steps: int) -> bool:
        """``n_steps`` RK4 steps of ``dt`` (s) in place on ``y`` (C-contiguous float64).

        Returns False if a step went non-finite; ``y`` is then the last finite state.
        Raises ValueError for a step above the stability limit.
        """
        self.check_dt(dt)
        return advance_kernel(y, float(dt), int(n_steps), self.p, self.atm, self.tp, self._work) == 0

    # --- deployer ----------------------------------------------------------------------------
    def set_command(self, mode: str, value: float) -> None:
        """The lumped model has no reel yet: its deployed length is fixed, so only a zero reel
        speed (``"rate"``, 0 m/s) is accepted; any other command raises."""
        if mode == "rate" and value == 0.0:
            return
        raise NotImplementedError(
            f"deployer command {mode}={value!r}: the lumped model has no reel yet (fixed deployed "
            f"length {float(self.p.rest_len.sum()):.6g} m); use model.kind=dumbbell or rigid")

    def deployer_state(self, y: np.ndarray) -> tuple[float, float, float]:
        """(deployed rest length m, reel speed m/s, reel work J): the fixed tether, no reel."""
        return float(self.p.rest_len.sum()), 0.0, 0.0

    # --- outputs -----------------------------------------------------------------------------
    def _evaluate(self, y):
        n = self.n
        dydt = np.empty(self.n_state)
        ten = np.empty(n - 1)
        flux = np.empty((n - 1, 6))
        rhs_kernel(np.ascontiguousarray(y, dtype=np.float64), self.p, self.atm, self.tp, dydt, ten, flux)
        return dydt, ten, flux

    def segment_tensions(self, y: np.ndarray) -> np.ndarray:
        """Tension of each segment, probe end first, N, shape (n - 1,)."""
        return self._evaluate(y)[1]

    def cm_state(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pos, vel, _ = self._slices(y)
        m = self.p.mass
        M = m.sum()
        return m @ pos / M, m @ vel / M

    def energy(self, y: np.ndarray) -> float:
        """Kinetic + gravitational (``-mu m_j / |r_j|``) + elastic (``1/2 EA/L_j stretch^2`` of the
        taut segments), J."""
        p = self.p
        pos, vel, temp = self._slices(y)
        kin = 0.5 * float(np.dot(p.mass, np.einsum("ij,ij->i", vel, vel)))
        pot = -p.mu * float(np.sum(p.mass / np.linalg.norm(pos, axis=1)))
        rest = p.rest_len * (1.0 + p.xi * (temp - p.t_ref))
        stretch = np.maximum(np.linalg.norm(np.diff(pos, axis=0), axis=1) - rest, 0.0)
        ela = 0.5 * float(np.sum(p.ea / p.rest_len * stretch**2))
        return kin + pot + ela

    def angular_momentum(self, y: np.ndarray) -> np.ndarray:
        pos, vel, _ = self._slices(y)
        return (self.p.mass[:, None] * np.cross(pos, vel)).sum(axis=0)

    def diagnostics(self, t: float, y: np.ndarray) -> dict:
        """:data:`~tether_env.physics.model.COMMON_DIAGNOSTICS` plus profiles.

        ``alpha_rad`` is the probe-to-orbiter chord's in-plane angle from the local vertical of the
        centre of mass (eq. 7 convention), wrapped to [0, 2 pi). Profiles: ``tension_profile_N``
        (n - 1, probe end first), ``temperature_profile_K`` (n - 1, also when thermal is off),
        ``flux_probe_W_m`` (6, the probe-end element's fluxes in
        :data:`~tether_env.physics.thermal.FLUX_NAMES` order; zeros when thermal is off),
        ``lateral_displacement_m`` (n, each bead's signed in-plane distance from the chord, positive
        toward ``N x chord``: the paper's Fig. 11) and ``out_of_plane_m`` (n, each bead's signed
        distance from the initial orbit plane, along its normal N).
        """
        _, ten, flux = self._evaluate(y)
        pos, _, temp = self._slices(y)
        R = self.scenario.planet.radius_m
        r_cm, _ = self.cm_state(y)
        P, Q, N = self.plane_P, self.plane_Q, self.plane_N
        chord = pos[-1] - pos[0]
        length = float(np.linalg.norm(chord))
        phi = math.atan2(float(chord @ Q), float(chord @ P))
        theta = math.atan2(float(r_cm @ Q), float(r_cm @ P))
        alpha = (phi - theta) % (2.0 * math.pi)
        c_hat = chord / length
        lat_dir = np.cross(N, c_hat)
        nrm = float(np.linalg.norm(lat_dir))
        lat_dir = lat_dir / nrm if nrm > 0.0 else lat_dir
        rel = pos - pos[0]
        perp = rel - np.outer(rel @ c_hat, c_hat)
        thermal_on = self.p.thermal
        return {
            "tension_orbiter_N": float(ten[-1]),
            "tension_probe_N": float(ten[0]),
            "tension_max_N": float(ten.max()),
            "temperature_max_K": float(temp.max()) if thermal_on else math.nan,
            "temperature_mean_K": float(temp.mean()) if thermal_on else math.nan,
            "probe_altitude_m": float(np.linalg.norm(pos[0])) - R,
            "orbiter_altitude_m": float(np.linalg.norm(pos[-1])) - R,
            "alpha_rad": float(alpha),
            "length_m": length,
            "tension_profile_N": ten.copy(),
            "temperature_profile_K": temp.copy(),
            "flux_probe_W_m": flux[0].copy(),
            "lateral_displacement_m": perp @ lat_dir,
            "out_of_plane_m": pos @ N,
            "deployed_length_m": float(self.p.rest_len.sum()),
            "reel_speed_m_s": 0.0,
            "reel_work_J": 0.0,
        }
