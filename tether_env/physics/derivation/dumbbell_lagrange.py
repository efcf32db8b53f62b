r"""Reproducible symbolic derivation of the dumbbell tether equations of motion (paper eqs. 1-5).

The paper (section III.A) gives the Lagrangian of the in-plane, extensible, massive dumbbell but
omits the equations of motion.  This module rebuilds eq. (1) with sympy in the generalized
coordinates ``q = (R, theta, alpha, l)``, applies Lagrange's equations (5) with the generalized
forces ``Q_q`` of eq. (8) left as symbols, and solves the linear system for the accelerations.
Run ``python -m tether_env.physics.derivation.dumbbell_lagrange`` to print the result.

Model (with the OCR fixes of ``docs``/``physics.md``)
-----------------------------------------------------
``m = m1 + m2 + mt``; ``r1 = (m2 + mt/2) l / m`` and ``r2 = (m1 + mt/2) l / m`` put mass 1 (the
probe) at ``s = -r1`` and mass 2 (the orbiter) at ``s = +r2`` along the tether axis, measured
from the centre of mass (``r1 + r2 = l``; the uniform rod from ``-r1`` to ``r2`` has its own centre
at ``(r2 - r1)/2``, which puts the system's centre of mass at ``s = 0``).  ``alpha`` is the angle
from the local vertical (the unit vector of ``R``) to the tether axis, ``theta`` the orbital
anomaly of the centre of mass.

    T = 1/2 m (Rdot^2 + R^2 thetadot^2) + 1/2 m* ldot^2 + 1/2 m* l^2 (thetadot + alphadot)^2
    m* = (m1 + mt/2)(m2 + mt/2)/m - mt/6                                             (eq. 2)
    V = 1/2 EA/Ls (l - Ls (1 + xi dT))^2 - mu m1/R1 - mu m2/R2 + V_t
    R1 = sqrt(R^2 + r1^2 - 2 R r1 cos alpha),  R2 = sqrt(R^2 + r2^2 + 2 R r2 cos alpha)  (3, 4)

``m* l^2`` is the moment of inertia about the centre of mass (checked symbolically by
:func:`verify_inertia`), and ``dT = T - T_ref`` is a given parameter, not a coordinate.

The tether's gravity term: sign and form
----------------------------------------
A uniform rod of linear density ``mt/l`` between ``s = -r1`` and ``s = r2`` has the exact potential

    V_t = -mu (mt/l) * Integral_{-r1}^{r2} ds / sqrt(R^2 + s^2 + 2 R s cos alpha).

The antiderivative is ``ln(s + R cos alpha + sqrt(R^2 + s^2 + 2 R s cos alpha))``, whose values at
the ends are ``ln(R2 + r2 + R cos alpha)`` and ``ln(R1 - r1 + R cos alpha)``, so

    V_t = +mu (mt/l) ln[(R1 - r1 + R cos alpha) / (R2 + r2 + R cos alpha)]   (a negative number)

and the Lagrangian ``L = T - V`` contains ``-mu (mt/l) ln[(R1 - r1 + R cos alpha)/(R2 + r2 + R cos
alpha)]``: **the printed eq. (1) has the correct sign and form** (only its ``r1``/``r2``
definitions are OCR-garbled).  :func:`verify_tether_potential` checks this against
``scipy.integrate.quad`` (relative error ~1e-16), and ``tests/physics/test_dumbbell_derivation.py``
does so at random states.

The printed form is, however, numerically poor near a radial tether: at ``alpha = pi`` both the
numerator and the denominator vanish (0/0), and close to it they are small differences of numbers of
size ``R`` (about 1e-10 relative error at ``|sin alpha| = 1e-3``).  The derivation therefore uses the
equivalent focal form (the equipotentials of a segment are ellipses with foci at its ends)

    (R1 - r1 + R cos alpha)/(R2 + r2 + R cos alpha) = (R1 + R2 - l)/(R1 + R2 + l),
    V_t = -mu (mt/l) ln[(R1 + R2 + l)/(R1 + R2 - l)] = -2 mu (mt/l) atanh(l / (R1 + R2)),

which is exact for every ``alpha`` and well conditioned whenever the planet's centre is off the
tether (``R1 + R2 > l``).  :func:`verify_tether_identity` proves the identity symbolically.

The rigid variant drops the ``l`` equation: ``l`` becomes a constant parameter, ``ldot = 0`` and the
(then constant) elastic energy is left out.  Because the mass matrix is block diagonal in
``(R), (theta, alpha), (l)``, the rigid accelerations equal the extensible ones at ``ldot = 0``.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np
import sympy as sp

PARAM_NAMES = ("m1", "m2", "mt", "mu", "EA", "Ls", "xi", "dT")
COORD_NAMES = ("R", "theta", "alpha", "l")

# --- symbols ----------------------------------------------------------------------------------
_m1, _m2, _mt, _mu, _EA, _Ls = sp.symbols("m1 m2 m_t mu EA L_s", positive=True)
_xi, _dT = sp.symbols("xi DeltaT", real=True)
_R, _l = sp.symbols("R l", positive=True)
_theta, _alpha = sp.symbols("theta alpha", real=True)
_Rd, _thd, _ald, _ld = sp.symbols("Rdot thetadot alphadot ldot", real=True)
_Rdd, _thdd, _aldd, _ldd = sp.symbols("Rddot thetaddot alphaddot lddot", real=True)
_QR, _Qth, _Qal, _Ql = sp.symbols("Q_R Q_theta Q_alpha Q_l", real=True)

_PARAMS = (_m1, _m2, _mt, _mu, _EA, _Ls, _xi, _dT)
_Q = (_R, _theta, _alpha, _l)
_QD = (_Rd, _thd, _ald, _ld)
_QDD = (_Rdd, _thdd, _aldd, _ldd)
_GF = (_QR, _Qth, _Qal, _Ql)

SYMBOLS = {
    **dict(zip(PARAM_NAMES, _PARAMS, strict=True)),
    **dict(zip(COORD_NAMES, _Q, strict=True)),
    **{n + "dot": s for n, s in zip(COORD_NAMES, _QD, strict=True)},
    **{n + "ddot": s for n, s in zip(COORD_NAMES, _QDD, strict=True)},
    **{"Q_" + n: s for n, s in zip(COORD_NAMES, _GF, strict=True)},
}


def _geometry(R, alpha, l):
    """Total mass, m*, r1, r2, R1, R2 (sympy) for the given coordinate expressions."""
    m = _m1 + _m2 + _mt
    mstar = (_m1 + _mt / 2) * (_m2 + _mt / 2) / m - _mt / 6
    r1 = (_m2 + _mt / 2) * l / m
    r2 = (_m1 + _mt / 2) * l / m
    R1 = sp.sqrt(R**2 + r1**2 - 2 * R * r1 * sp.cos(alpha))
    R2 = sp.sqrt(R**2 + r2**2 + 2 * R * r2 * sp.cos(alpha))
    return m, mstar, r1, r2, R1, R2


def tether_log_printed(R=_R, alpha=_alpha, l=_l):
    """``ln[(R1 - r1 + R cos alpha)/(R2 + r2 + R cos alpha)]`` exactly as printed in eq. (1)."""
    _, _, r1, r2, R1, R2 = _geometry(R, alpha, l)
    c = R * sp.cos(alpha)
    return sp.log((R1 - r1 + c) / (R2 + r2 + c))


def tether_log_focal(R=_R, alpha=_alpha, l=_l):
    """The same quantity in the well-conditioned focal form ``-2 atanh(l / (R1 + R2))``."""
    _, _, _, _, R1, R2 = _geometry(R, alpha, l)
    return -2 * sp.atanh(l / (R1 + R2))


def _kinetic(R, alpha, l, Rd, thd, ald, ld):
    m, mstar, *_ = _geometry(R, alpha, l)
    return (m * (Rd**2 + R**2 * thd**2) / 2 + mstar * ld**2 / 2
            + mstar * l**2 * (thd + ald) ** 2 / 2)


def _potential(R, alpha, l, rigid):
    """V = elastic + gravity of the end bodies + gravity of the uniform rod (focal form)."""
    _, _, _, _, R1, R2 = _geometry(R, alpha, l)
    V = -_mu * _m1 / R1 - _mu * _m2 / R2 + _mu * (_mt / l) * tether_log_focal(R, alpha, l)
    if not rigid:
        V += _EA / (2 * _Ls) * (l - _Ls * (1 + _xi * _dT)) ** 2
    return V


def _derive(rigid: bool):
    t0 = time.perf_counter()
    n = 3 if rigid else 4
    q, qd, qdd, gf = _Q[:n], _QD[:n], _QDD[:n], _GF[:n]
    ld = sp.Integer(0) if rigid else _ld
    T = _kinetic(_R, _alpha, _l, _Rd, _thd, _ald, ld)
    V = _potential(_R, _alpha, _l, rigid)
    L = T - V

    # Lagrange's equations with q(t) as functions of time, then back to plain symbols.
    t = sp.Symbol("t")
    funcs = [sp.Function(s.name)(t) for s in q]
    to_t = {**dict(zip(q, funcs, strict=True)),
            **{d: f.diff(t) for d, f in zip(qd, funcs, strict=True)}}
    back = {**{f.diff(t, 2): a for f, a in zip(funcs, qdd, strict=True)},
            **{f.diff(t): d for f, d in zip(funcs, qd, strict=True)},
            **dict(zip(funcs, q, strict=True))}
    Lt = L.xreplace(to_t)
    equations = []
    for f in funcs:
        lhs = sp.diff(Lt, f.diff(t)).diff(t) - sp.diff(Lt, f)
        equations.append(lhs.xreplace(back))
    equations = [sp.Eq(e, g) for e, g in zip(equations, gf, strict=True)]

    # Linear in the accelerations: M qdd + h = Q  ->  qdd = M^-1 (Q - h).
    lhs = sp.Matrix([e.lhs for e in equations])
    M = lhs.jacobian(qdd).applyfunc(sp.factor)
    h = lhs.xreplace(dict.fromkeys(qdd, 0))
    Minv = M.inv().applyfunc(sp.factor)
    b = sp.Matrix(gf) - h
    acc = {a: sp.expand(sum(Minv[i, k] * b[k] for k in range(n)), deep=False)
           for i, a in enumerate(qdd)}
    # Tidy the velocity (inertial) part, leave the long potential gradients unexpanded.
    acc = {a: sp.collect(e, list(gf), sp.factor) for a, e in acc.items()}
    symbols = dict(SYMBOLS)
    if rigid:
        for k in ("ldot", "lddot", "Q_l"):
            symbols.pop(k)
    return {
        "lagrangian": L,
        "kinetic": T,
        "potential": V,
        "equations": equations,
        "mass_matrix": M,
        "accelerations": acc,
        "coordinates": list(q),
        "symbols": symbols,
        "rigid": rigid,
        "seconds": time.perf_counter() - t0,
    }


@functools.lru_cache(maxsize=2)
def _derive_cached(rigid: bool):
    return _derive(rigid)


def derive(rigid: bool = False) -> dict:
    """The derivation as sympy expressions (cached).

    Returns a dict with ``"lagrangian"`` (L = T - V, tether term in the focal form, identical to
    eq. 1), ``"kinetic"``, ``"potential"``, ``"equations"`` (the Lagrange equations as
    ``sympy.Eq(d/dt dL/dqdot - dL/dq, Q_q)``), ``"mass_matrix"``, ``"accelerations"`` (dict
    acceleration symbol -> expression in q, qdot, the parameters and the Q_q), ``"coordinates"``,
    ``"symbols"`` (name -> symbol: the ``PARAM_NAMES``, ``R theta alpha l``, ``Rdot ...``,
    ``Rddot ...``, ``Q_R ...``) and ``"seconds"`` (wall time of the first, uncached derivation).
    With ``rigid=True`` the coordinates are ``(R, theta, alpha)``, ``l`` is a parameter.
    """
    d = _derive_cached(bool(rigid))
    return {k: (list(v) if isinstance(v, list) else dict(v) if isinstance(v, dict) else v)
            for k, v in d.items()}


def _param_values(params, rigid):
    vals = []
    for name in PARAM_NAMES:
        if name in ("xi", "dT"):
            vals.append(float(params.get(name, 0.0)))
        elif rigid and name in ("EA", "Ls"):
            vals.append(float(params.get(name, 0.0)))
        else:
            vals.append(float(params[name]))
    return vals


@functools.lru_cache(maxsize=2)
def accelerations_function(rigid: bool = False):
    """A numpy function ``f(params, q, qd, Q) -> array([Rddot, thetaddot, alphaddot, lddot])``.

    ``params``: dict with keys ``PARAM_NAMES`` (SI; ``xi`` and ``dT`` default to 0, and the rigid
    variant ignores ``EA``, ``Ls``, ``xi``, ``dT``); ``q = (R, theta, alpha, l)``,
    ``qd`` their rates and ``Q = (Q_R, Q_theta, Q_alpha, Q_l)`` the generalized forces (N, N m,
    N m, N).  Rigid: ``l = q[3]`` is held fixed, ``qd[3]`` and ``Q[3]`` are ignored and
    ``lddot = 0``.  Components of ``q``, ``qd`` and ``Q`` may be arrays of one shape.
    """
    d = derive(rigid)
    n = 3 if rigid else 4
    args = list(_PARAMS) + list(_Q) + list(_QD[:n]) + list(_GF[:n])
    exprs = [d["accelerations"][a] for a in _QDD[:n]]
    fn = sp.lambdify(args, exprs, modules="numpy", cse=True)

    def f(params, q, qd, Q):
        p = _param_values(params, rigid)
        out = fn(*p, *q[:4], *qd[:n], *Q[:n])
        if rigid:
            out = list(out) + [0.0]
        return np.array(np.broadcast_arrays(*out), dtype=float)

    f.__doc__ = accelerations_function.__doc__
    return f


@functools.lru_cache(maxsize=2)
def energy_function(rigid: bool = False):
    """A numpy function ``E(params, q, qd) -> T + V`` (J), V = minus the potential part of L.

    Rigid: ``ldot`` is taken as 0 and the constant elastic energy is left out.
    """
    d = derive(rigid)
    n = 3 if rigid else 4
    args = list(_PARAMS) + list(_Q) + list(_QD[:n])
    fn = sp.lambdify(args, d["kinetic"] + d["potential"], modules="numpy", cse=True)

    def E(params, q, qd):
        return fn(*_param_values(params, rigid), *q[:4], *qd[:n])

    return E


@functools.lru_cache(maxsize=2)
def angular_momentum_function(rigid: bool = False):
    """A numpy function ``p_theta(params, q, qd) = dL/dthetadot
    = m R^2 thetadot + m* l^2 (thetadot + alphadot)`` (kg m^2/s), conserved when Q_theta = 0."""
    d = derive(rigid)
    n = 3 if rigid else 4
    args = list(_PARAMS) + list(_Q) + list(_QD[:n])
    fn = sp.lambdify(args, sp.diff(d["lagrangian"], _thd), modules="numpy", cse=True)

    def p(params, q, qd):
        return fn(*_param_values(params, rigid), *q[:4], *qd[:n])

    return p


# --- numerical forms of the tether's gravity potential (for checks) ---------------------------
def _r12(params, l):
    m1, m2, mt = params["m1"], params["m2"], params["mt"]
    m = m1 + m2 + mt
    return (m2 + mt / 2) * l / m, (m1 + mt / 2) * l / m


def tether_potential(params, R, alpha, l, form: str = "focal"):
    """The tether's gravitational potential energy V_t (J), i.e. minus its term in L.

    ``form="focal"``: ``-2 mu (mt/l) atanh(l/(R1 + R2))`` (used by the derivation);
    ``form="printed"``: ``+mu (mt/l) ln[(R1 - r1 + R cos alpha)/(R2 + r2 + R cos alpha)]`` as in
    eq. (1) (ill-conditioned near ``alpha = pi``).
    """
    mu, mt = params["mu"], params["mt"]
    r1, r2 = _r12(params, l)
    c = np.cos(alpha)
    R1 = np.sqrt(R**2 + r1**2 - 2 * R * r1 * c)
    R2 = np.sqrt(R**2 + r2**2 + 2 * R * r2 * c)
    if form == "focal":
        return -2.0 * mu * mt / l * np.arctanh(l / (R1 + R2))
    if form == "printed":
        return mu * mt / l * np.log((R1 - r1 + R * c) / (R2 + r2 + R * c))
    raise ValueError(f"form: {form!r} must be 'focal' or 'printed'")


def tether_potential_quadrature(params, R, alpha, l):
    """V_t by direct quadrature over the uniform rod (scipy.integrate.quad)."""
    from scipy.integrate import quad

    mu, mt = params["mu"], params["mt"]
    r1, r2 = _r12(params, l)
    c = math.cos(alpha)
    val, _ = quad(lambda s: 1.0 / math.sqrt(R * R + s * s + 2.0 * R * s * c), -r1, r2,
                  epsabs=0.0, epsrel=1e-14, limit=200)
    return -mu * mt / l * val


def verify_tether_potential(params=None, states=None) -> float:
    """Largest relative difference between the focal/printed closed forms and the quadrature of
    the uniform rod over a few states ``(R, alpha, l)``; also asserts the printed sign."""
    if params is None:
        params = {"m1": 1000.0, "m2": 1000.0, "mt": 64.47, "mu": 42828.37e9}
    if states is None:
        states = [(3654e3, math.radians(280.7), 21046.0), (3.5e6, 0.3, 2.0e4),
                  (3.5e6, 2.9, 2.0e4), (5.0e4, 1.0, 2.0e4), (3.4e6, 1e-6, 2.0e4)]
    worst = 0.0
    for R, alpha, l in states:
        ref = tether_potential_quadrature(params, R, alpha, l)
        for form in ("focal", "printed"):
            val = tether_potential(params, R, alpha, l, form)
            if np.sign(val) != np.sign(ref):
                raise AssertionError(f"{form} form has the wrong sign at {(R, alpha, l)}")
            worst = max(worst, abs(val - ref) / abs(ref))
    return worst


def verify_tether_identity() -> sp.Expr:
    """Symbolic proof that (R1 - r1 + R c)(R1 + R2 + l) - (R2 + r2 + R c)(R1 + R2 - l) = 0
    given R1^2 = R^2 + r1^2 - 2 R r1 c, R2^2 = R^2 + r2^2 + 2 R r2 c and l = r1 + r2.
    Returns the residual (0)."""
    R, c, r1, r2, R1, R2 = sp.symbols("R c r1 r2 R1 R2", positive=True)
    l = r1 + r2
    expr = sp.expand((R1 - r1 + R * c) * (R1 + R2 + l) - (R2 + r2 + R * c) * (R1 + R2 - l))
    expr = expr.subs({R1**2: R**2 + r1**2 - 2 * R * r1 * c, R2**2: R**2 + r2**2 + 2 * R * r2 * c})
    return sp.simplify(sp.expand(expr))


def verify_inertia() -> sp.Expr:
    """Symbolic check that m* l^2 is the moment of inertia of the bodies and the uniform rod about
    the centre of mass, and that the centre of mass is at s = 0.  Returns (I - m* l^2, s_cm)."""
    s = sp.Symbol("s", real=True)
    m, mstar, r1, r2, _, _ = _geometry(_R, _alpha, _l)
    rho = _mt / _l
    inertia = _m1 * r1**2 + _m2 * r2**2 + sp.integrate(rho * s**2, (s, -r1, r2))
    first = -_m1 * r1 + _m2 * r2 + sp.integrate(rho * s, (s, -r1, r2))
    return sp.simplify(inertia - mstar * _l**2), sp.simplify(first)


def _abbreviated(d):
    """Accelerations with the potential gradients written as dV/dq symbols (for printing)."""
    n = len(d["coordinates"])
    V = d["potential"]
    grads = {sp.Symbol(f"V_{q.name}"): sp.diff(V, q) for q in d["coordinates"]}
    lhs = sp.Matrix([e.lhs for e in d["equations"]])
    M = d["mass_matrix"]
    h = lhs.xreplace(dict.fromkeys(_QDD[:n], 0))
    # h = (inertial part) + dV/dq; swap the gradient for its symbol.
    h = sp.Matrix([sp.expand(h[i] - g) + sym for i, (sym, g) in enumerate(grads.items())])
    b = sp.Matrix(_GF[:n]) - h
    acc = (M.inv() * b).applyfunc(sp.factor)
    return {a: acc[i] for i, a in enumerate(_QDD[:n])}, grads


def main() -> None:
    t0 = time.perf_counter()
    print(__doc__.split("\n\n")[0])
    print("\nTether gravity term: |closed form - quadrature| / |quadrature| = "
          f"{verify_tether_potential():.2e}  (printed eq. 1 sign is correct)")
    print("Focal-form identity residual:", verify_tether_identity())
    print("Inertia check (I - m* l^2, centre of mass):", verify_inertia())
    for rigid in (False, True):
        d = derive(rigid)
        name = "RIGID (l constant)" if rigid else "EXTENSIBLE"
        print(f"\n{'=' * 30} {name} dumbbell, derived in {d['seconds']:.2f} s {'=' * 30}")
        print("\nLagrangian L = T - V:")
        sp.pprint(d["lagrangian"], use_unicode=True, wrap_line=False)
        print("\nMass matrix:")
        sp.pprint(d["mass_matrix"], use_unicode=True)
        acc, grads = _abbreviated(d)
        print("\nAccelerations (V_q = dV/dq):")
        for a, e in acc.items():
            sp.pprint(sp.Eq(a, e), use_unicode=True, wrap_line=False)
        if not rigid:
            print("\nPotential gradients:")
            for sym, g in grads.items():
                sp.pprint(sp.Eq(sym, g), use_unicode=True, wrap_line=False)
    print(f"\nTotal {time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    main()
