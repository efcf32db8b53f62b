"""Checks of the symbolic dumbbell derivation (tether_env.physics.derivation.dumbbell_lagrange).

(a) the tether's gravity term is the exact potential of a uniform rod (quadrature), sign included;
(b) with Q = 0 the derived equations conserve the energy T + V, and (c) the angular momentum
p_theta = dL/dthetadot, along a 200 s DOP853 integration from a Mars-like state; plus checks that
the solved accelerations satisfy the Lagrange equations, that the potential's gradient equals the
generalized gravity forces by virtual work (eq. 8), and that the rigid variant is consistent.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad, solve_ivp

from tether_env.physics.derivation import dumbbell_lagrange as dl

# --- lambdified functions, built once per module (derive() itself is cached) -----------------
ACC = dl.accelerations_function(False)
ACC_RIGID = dl.accelerations_function(True)
ENERGY = dl.energy_function(False)
ENERGY_RIGID = dl.energy_function(True)
P_THETA = dl.angular_momentum_function(False)
P_THETA_RIGID = dl.angular_momentum_function(True)

MU_MARS = 42828.37e9
MARS = {"m1": 1000.0, "m2": 1000.0, "mt": 64.47, "mu": MU_MARS, "EA": 4.08e5, "Ls": 21046.0,
        "xi": 1.0e-5, "dT": 30.0}


def _symbol_args(d, extra=()):
    s = d["symbols"]
    return [s[n] for n in dl.PARAM_NAMES] + [s[n] for n in dl.COORD_NAMES] + list(extra)


@pytest.fixture(scope="module")
def derived():
    return dl.derive(False)


@pytest.fixture(scope="module")
def tether_term(derived):
    """V_t(params, R, alpha, l): the atanh term of the derived potential V, lambdified."""
    V = derived["potential"]
    terms = [t for t in sp.Add.make_args(V) if t.has(sp.atanh)]
    assert len(terms) == 1
    return sp.lambdify(_symbol_args(derived), terms[0], modules="numpy")


def _quad_rod(p, R, alpha, l):
    """-mu (mt/l) * integral_{-r1}^{r2} ds / sqrt(R^2 + s^2 + 2 R s cos alpha)."""
    m = p["m1"] + p["m2"] + p["mt"]
    r1, r2 = (p["m2"] + p["mt"] / 2) * l / m, (p["m1"] + p["mt"] / 2) * l / m
    c = math.cos(alpha)
    val, _ = quad(lambda s: 1.0 / math.sqrt(R * R + s * s + 2.0 * R * s * c), -r1, r2,
                  epsabs=0.0, epsrel=1e-13, limit=200)
    return -p["mu"] * p["mt"] / l * val


def _random_states(rng, n):
    alphas = list(rng.uniform(0.0, 2.0 * np.pi, n))
    alphas += [0.0, 1e-9, -1e-6, 1e-3, np.pi, np.pi - 1e-9, np.pi + 1e-6, np.pi - 1e-3, 2 * np.pi - 1e-7]
    out = []
    for a in alphas:
        p = {"m1": rng.uniform(10.0, 3000.0), "m2": rng.uniform(10.0, 3000.0),
             "mt": rng.uniform(1.0, 500.0), "mu": MU_MARS}
        l = rng.uniform(50.0, 5.0e4)
        R = rng.choice([rng.uniform(3.0 * l, 10.0 * l), rng.uniform(3.3e6, 2.0e7)])
        out.append((p, float(R), float(a), float(l)))
    return out


# --- (a) the tether's gravity term -------------------------------------------------------------
def test_tether_term_equals_uniform_rod_quadrature(tether_term):
    rng = np.random.default_rng(20240501)
    for p, R, alpha, l in _random_states(rng, 40):
        ref = _quad_rod(p, R, alpha, l)
        full = {**MARS, **p}
        args = [full[n] for n in dl.PARAM_NAMES] + [R, 0.0, alpha, l]
        val = tether_term(*args)
        assert ref < 0.0 and val < 0.0  # a potential well
        assert abs(val - ref) <= 1e-10 * abs(ref), (R, alpha, l, val, ref)
        assert abs(dl.tether_potential(p, R, alpha, l) - ref) <= 1e-10 * abs(ref)


def test_printed_eq1_sign_and_form_away_from_radial():
    """Eq. (1) as printed: L contains -mu (mt/l) ln[(R1 - r1 + R cos a)/(R2 + r2 + R cos a)], i.e.
    V_t = +mu (mt/l) ln[...] -- correct, but only well conditioned away from alpha = pi."""
    rng = np.random.default_rng(7)
    for p, R, alpha, l in _random_states(rng, 40):
        if abs(math.sin(alpha)) < 0.05 and math.cos(alpha) < 0.0:
            continue
        ref = _quad_rod(p, R, alpha, l)
        printed = dl.tether_potential(p, R, alpha, l, form="printed")
        assert abs(printed - ref) <= 1e-10 * abs(ref), (R, alpha, l, printed, ref)
        # the opposite sign would be wrong by 200 %
        assert abs(-printed - ref) > abs(ref)
    assert dl.verify_tether_potential() < 1e-10


def test_symbolic_identities():
    assert dl.verify_tether_identity() == 0
    assert dl.verify_inertia() == (0, 0)
    # focal and printed closed forms agree symbolically at a rational point
    R, a, l = sp.Integer(3_500_000), sp.Rational(7, 5), sp.Integer(20_000)
    subs = {dl.SYMBOLS["m1"]: 1000, dl.SYMBOLS["m2"]: 700, dl.SYMBOLS["mt"]: 60}
    diff = (dl.tether_log_printed(R, a, l) - dl.tether_log_focal(R, a, l)).xreplace(subs)
    assert abs(float(sp.N(diff, 50))) < 1e-40


# --- the solve, the gradients and the variants ----------------------------------------------------
def _random_full_state(rng):
    p = {"m1": rng.uniform(100.0, 3000.0), "m2": rng.uniform(100.0, 3000.0),
         "mt": rng.uniform(1.0, 300.0), "mu": MU_MARS, "EA": rng.uniform(1e4, 1e7),
         "Ls": rng.uniform(1e3, 3e4), "xi": 1e-5, "dT": rng.uniform(-100.0, 100.0)}
    q = np.array([rng.uniform(3.4e6, 8e6), rng.uniform(0, 6.3), rng.uniform(0, 6.3),
                  p["Ls"] * rng.uniform(0.95, 1.05)])
    qd = np.array([rng.uniform(-2e3, 2e3), rng.uniform(1e-4, 2e-3), rng.uniform(-0.05, 0.05),
                   rng.uniform(-5.0, 5.0)])
    Q = rng.normal(size=4) * np.array([1e3, 1e9, 1e6, 1e3])
    return p, q, qd, Q


def test_accelerations_satisfy_lagrange_equations(derived):
    s = derived["symbols"]
    qdd_syms = [s[n + "ddot"] for n in dl.COORD_NAMES]
    extra = [s[n + "dot"] for n in dl.COORD_NAMES] + qdd_syms + [s["Q_" + n] for n in dl.COORD_NAMES]
    resid = sp.lambdify(_symbol_args(derived, extra), [e.lhs - e.rhs for e in derived["equations"]])
    lhs_only = sp.lambdify(_symbol_args(derived, extra), [e.lhs for e in derived["equations"]])
    rng = np.random.default_rng(3)
    for _ in range(10):
        p, q, qd, Q = _random_full_state(rng)
        qdd = ACC(p, q, qd, Q)
        args = [p[n] for n in dl.PARAM_NAMES] + list(q) + list(qd) + list(qdd) + list(Q)
        r = np.array(resid(*args))
        scale = np.abs(np.array(lhs_only(*args))) + np.abs(Q) + 1e-300
        # the equations' terms are of size mu m / R^2 ~ 1e4 N: compare with their sum of magnitudes
        grav = MU_MARS * (p["m1"] + p["m2"] + p["mt"]) / q[0] ** 2 * np.array([1, q[0], q[3], 1])
        assert np.all(np.abs(r) <= 1e-9 * (scale + grav)), r


def test_compact_forms_match_full_expressions(derived):
    rng = np.random.default_rng(11)
    args_syms = _symbol_args(derived, [derived["symbols"][n + "dot"] for n in dl.COORD_NAMES]
                             + [derived["symbols"]["Q_" + n] for n in dl.COORD_NAMES])
    for a, e in derived["accelerations_abbreviated"].items():
        full = sp.lambdify(args_syms, dl.expand_abbreviations(e, derived))
        ref = sp.lambdify(args_syms, derived["accelerations"][a])
        for _ in range(3):
            p, q, qd, Q = _random_full_state(rng)
            args = [p[n] for n in dl.PARAM_NAMES] + list(q) + list(qd) + list(Q)
            assert full(*args) == pytest.approx(ref(*args), rel=1e-9, abs=1e-14)


def test_potential_gradient_equals_virtual_work_of_gravity(derived):
    """-dV/dq (no elastic part) = sum_j F_j . dR_j/dq (eq. 8) with Newtonian gravity on the end
    bodies and on the rod (quadrature), R_j = R e(theta) + s e(theta + alpha), s proportional to l."""
    s = derived["symbols"]
    V = derived["potential"]
    Vg = V.xreplace({s["EA"]: 0})
    grad = sp.lambdify(_symbol_args(derived), [sp.diff(Vg, s[n]) for n in dl.COORD_NAMES])
    p = {**MARS, "m1": 900.0, "m2": 1300.0, "mt": 80.0}
    m = p["m1"] + p["m2"] + p["mt"]
    for R, th, al, l in [(3.6e6, 0.4, 1.3, 2.1e4), (3.5e6, 2.0, math.pi - 1e-4, 2.0e4), (1e5, 0.0, 0.7, 3e4)]:
        e_r = np.array([math.cos(th), math.sin(th)])
        e_t = np.array([-math.sin(th), math.cos(th)])
        e_a = np.array([math.cos(th + al), math.sin(th + al)])
        e_an = np.array([-math.sin(th + al), math.cos(th + al)])
        r1, r2 = (p["m2"] + p["mt"] / 2) * l / m, (p["m1"] + p["mt"] / 2) * l / m

        def work(x, dm, R=R, l=l, e_r=e_r, e_t=e_t, e_a=e_a, e_an=e_an):
            pos = R * e_r + x * e_a
            F = -p["mu"] * dm * pos / np.linalg.norm(pos) ** 3
            # dR_j/dq for q = R, theta, alpha, l
            return np.array([F @ e_r, F @ (R * e_t + x * e_an), F @ (x * e_an), F @ (x / l * e_a)])

        Qg = work(-r1, p["m1"]) + work(r2, p["m2"])
        rho = p["mt"] / l
        scale = np.array([1.0, R, l, 1.0]) * p["mu"] * m / R**2
        for k in range(4):
            Qg[k] += quad(lambda x, k=k, rho=rho: work(x, rho)[k], -r1, r2, epsabs=1e-14 * scale[k],
                          epsrel=1e-13, limit=200)[0]
        g = -np.array(grad(*[p[n] for n in dl.PARAM_NAMES], R, th, al, l))
        assert np.all(np.abs(g - Qg) <= 1e-10 * scale), (g, Qg)


def test_generalized_forces_enter_through_the_mass_matrix():
    rng = np.random.default_rng(5)
    p, q, qd, Q = _random_full_state(rng)
    m = p["m1"] + p["m2"] + p["mt"]
    ms = (p["m1"] + p["mt"] / 2) * (p["m2"] + p["mt"] / 2) / m - p["mt"] / 6
    R, l = q[0], q[3]
    M = np.array([[m, 0, 0, 0], [0, m * R**2 + ms * l**2, ms * l**2, 0],
                  [0, ms * l**2, ms * l**2, 0], [0, 0, 0, ms]])
    dqdd = ACC(p, q, qd, Q) - ACC(p, q, qd, np.zeros(4))
    assert dqdd == pytest.approx(np.linalg.solve(M, Q), rel=1e-6, abs=1e-12)


def test_rigid_equals_extensible_at_zero_length_rate():
    rng = np.random.default_rng(9)
    for _ in range(5):
        p, q, qd, Q = _random_full_state(rng)
        qd[3] = 0.0
        ext = ACC(p, q, qd, Q)
        rig = ACC_RIGID({k: p[k] for k in ("m1", "m2", "mt", "mu")}, q, qd, Q)
        assert rig[3] == 0.0
        assert rig[:3] == pytest.approx(ext[:3], rel=1e-12, abs=1e-15)


def test_vectorised_call():
    rng = np.random.default_rng(1)
    p, q, qd, Q = _random_full_state(rng)
    many = ACC(p, np.tile(q[:, None], 3), np.tile(qd[:, None], 3), np.tile(Q[:, None], 3))
    assert many.shape == (4, 3)
    assert many[:, 1] == pytest.approx(ACC(p, q, qd, Q), rel=1e-15)


# --- (b), (c) conservation along a Mars-like trajectory ------------------------------------------
def _mars_initial_state():
    R = 3654e3
    a, e = -6099.3e3, 1.569
    h = math.sqrt(MU_MARS * a * (1.0 - e * e))
    v2 = MU_MARS * (2.0 / R - 1.0 / a)
    thd = h / R**2
    Rd = -math.sqrt(v2 - (h / R) ** 2)  # inbound
    q = np.array([R, 0.0, math.radians(280.7), 21046.0])
    qd = np.array([Rd, thd, -0.01703, 0.0])
    return q, qd


def _integrate(acc, params, q0, qd0, rigid):
    zero = np.zeros(4)

    def rhs(t, y):
        q, qd = y[:4], y[4:]
        return np.concatenate([qd, acc(params, q, qd, zero)])

    y0 = np.concatenate([q0, qd0])
    scale = np.array([q0[0], 1.0, 1.0, q0[3], abs(qd0[0]) + 1e3, abs(qd0[1]), 0.02, 1.0])
    if rigid:
        scale[7] = 1.0
    sol = solve_ivp(rhs, (0.0, 200.0), y0, method="DOP853", rtol=1e-12, atol=1e-13 * scale,
                    dense_output=False, t_eval=np.linspace(0.0, 200.0, 41))
    assert sol.success, sol.message
    return sol


@pytest.fixture(scope="module", params=[4.08e5, 4.08e7], ids=["EA=4.08e5", "EA=4.08e7"])
def mars_run(request):
    q0, qd0 = _mars_initial_state()
    params = {**MARS, "EA": request.param}
    return params, _integrate(ACC, params, q0, qd0, rigid=False)


def test_energy_conserved_extensible(mars_run):
    params, sol = mars_run
    E = np.array([ENERGY(params, y[:4], y[4:]) for y in sol.y.T])
    # the tether actually stretches and swings during the run
    assert np.ptp(sol.y[3]) > 0.1 and np.ptp(sol.y[2]) > 1.0
    assert np.max(np.abs(E - E[0])) <= 1e-10 * abs(E[0]), np.max(np.abs(E - E[0])) / abs(E[0])


def test_angular_momentum_conserved_extensible(mars_run):
    params, sol = mars_run
    P = np.array([P_THETA(params, y[:4], y[4:]) for y in sol.y.T])
    m = MARS["m1"] + MARS["m2"] + MARS["mt"]
    ms = (MARS["m1"] + MARS["mt"] / 2) * (MARS["m2"] + MARS["mt"] / 2) / m - MARS["mt"] / 6
    y = sol.y
    by_hand = m * y[0] ** 2 * y[5] + ms * y[3] ** 2 * (y[5] + y[6])
    assert P == pytest.approx(by_hand, rel=1e-14)
    assert np.max(np.abs(P - P[0])) <= 1e-10 * abs(P[0])


def test_conservation_rigid():
    q0, qd0 = _mars_initial_state()
    p = {k: MARS[k] for k in ("m1", "m2", "mt", "mu")}
    sol = _integrate(ACC_RIGID, p, q0, qd0, rigid=True)
    assert np.all(sol.y[3] == q0[3]) and np.all(sol.y[7] == 0.0)
    E = np.array([ENERGY_RIGID(p, y[:4], y[4:]) for y in sol.y.T])
    P = np.array([P_THETA_RIGID(p, y[:4], y[4:]) for y in sol.y.T])
    assert np.max(np.abs(E - E[0])) <= 1e-10 * abs(E[0])
    assert np.max(np.abs(P - P[0])) <= 1e-10 * abs(P[0])
