"""Tests of the 3-D lumped-mass tether (tether_env.physics.lumped); each states the physics it checks.

The numba kernels compile once (cache=True); the models are module-scoped fixtures.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tether_env.physics import lumped as lm
from tether_env.physics.model import COMMON_DIAGNOSTICS
from tether_env.physics.orbit import eccentricity
from tether_env.scenario import load_scenario

LUMPED = {"model.kind": "lumped"}
VACUUM = {"model.kind": "lumped", "atmosphere.density_scale": 0}


def _model(name="paper_calibrated", **overrides):
    return lm.LumpedModel(load_scenario(name, {**LUMPED, **overrides}))


def _run(model, y, t_end, dt=None):
    """Advance ``y`` in place to ``t_end`` (from 0) with a step that divides it exactly."""
    dt = model.default_dt() if dt is None else dt
    n = int(math.ceil(t_end / dt - 1e-9))
    assert model.advance(y, 0.0, t_end / n, n)
    return y


@pytest.fixture(scope="module")
def vac():
    """paper_calibrated, lumped, 30 masses, in vacuum (density_scale 0)."""
    return _model(**{"atmosphere.density_scale": 0})


@pytest.fixture(scope="module")
def air():
    """paper_calibrated, lumped, 30 masses, with the atmosphere; thermal off."""
    return _model()


@pytest.fixture(scope="module")
def hot():
    """paper_thermal: lumped, thermal on, xi = 1e-5."""
    return _model("paper_thermal")


def test_vacuum_conserves_energy_and_angular_momentum(vac):
    """Conservative system (gravity + springs, no drag): RK4 at the default step keeps the total
    energy (kinetic - mu m/r + elastic) and the angular momentum to 1e-9 relative over 2000 s."""
    y = vac.initial_state()
    e0, h0 = vac.energy(y), vac.angular_momentum(y)
    _run(vac, y, 2000.0)
    assert abs(vac.energy(y) - e0) / abs(e0) < 1e-9
    assert np.linalg.norm(vac.angular_momentum(y) - h0) / np.linalg.norm(h0) < 1e-9


def test_slack_segment_carries_exactly_zero_tension(air):
    """A tether cannot push: a segment shorter than its rest length has tension 0.0 exactly, in
    the kernel and the numpy reference, even with viscous damping and the segment lengthening."""
    damped = _model(**{"tether.damping_ratio": 0.5})
    for model in (air, damped):
        y = model.initial_state()
        pos, vel, _ = model._slices(y)  # views into y
        j = 10  # segment j joins beads j and j + 1: move bead j + 1 half-way toward bead j
        pos[j + 1] = pos[j] + 0.5 * (pos[j + 1] - pos[j])
        vel[j + 1] = vel[j] + 5.0 * (pos[j + 1] - pos[j]) / np.linalg.norm(pos[j + 1] - pos[j])
        ten = model.segment_tensions(y)
        assert ten[j] == 0.0
        assert ten[j + 1] > 0.0 and ten[j - 1] > 0.0
        assert lm.rhs_numpy(y, model.p, model.atm, model.tp, model.dp, model.cmd)[1][j] == 0.0


def test_equilibrium_start_does_not_ring(vac):
    """`initial_stretch: equilibrium` pre-stretches each segment to its quasi-static spin tension,
    so in vacuum the orbiter-end tension only follows the slow gravity-gradient change (< 3 % over
    300 s); `unstretched` starts slack at rest length and rings by tens of percent."""
    def orbiter_tension_history(model):
        y = model.initial_state()
        dt = model.default_dt()
        per = int(round(0.5 / dt))
        out = [model.segment_tensions(y)[-1]]
        for _ in range(600):
            assert model.advance(y, 0.0, dt, per)
            out.append(model.segment_tensions(y)[-1])
        return np.array(out)

    t_eq = orbiter_tension_history(vac)
    assert np.max(np.abs(t_eq - t_eq[0])) / t_eq[0] < 0.03
    t_un = orbiter_tension_history(_model(**{"atmosphere.density_scale": 0,
                                             "tether.initial_stretch": "unstretched"}))
    assert t_un[0] < 1e-5  # every segment at its rest length (to round-off in the positions)
    assert (t_un.max() - t_un.min()) / t_eq[0] > 0.10


@pytest.mark.parametrize("which", ["air", "hot"])
def test_jitted_rhs_equals_py_func_and_numpy(which, request):
    """The jitted RHS, its pure-Python .py_func and the vectorised numpy version agree to
    round-off at t = 280 s, near periapsis with the probe in the atmosphere (drag and, for
    paper_thermal, aerodynamic heating active)."""
    model = request.getfixturevalue(which)
    y = _run(model, model.initial_state(), 280.0)
    d = model.diagnostics(280.0, y)
    assert d["probe_altitude_m"] < 110e3  # in the atmosphere
    a, b, c = rhs_three_ways(model, y)
    n = model.n
    temps = slice(6 * model.n_max, 6 * model.n_max + n - 1)
    if which == "hot":
        assert a[2][:, 3].max() > 1.0  # aerodynamic heating, W/m, is on
        assert np.abs(a[0][temps]).max() > 0.0
    else:
        assert not a[2].any() and not a[0][temps].any()
    # the same state with the drag area from the stretched segment lengths (model.tether_drag_length)
    assert model.p.drag_unstrained  # the default
    model.p = model.p._replace(drag_unstrained=False)
    try:
        a2 = rhs_three_ways(model, y)[0]
    finally:
        model.p = model.p._replace(drag_unstrained=True)
    acc = slice(3 * model.n_max, 6 * model.n_max)
    assert np.abs(a2[0][acc] - a[0][acc]).max() > 0.0  # a stretched tether has more area than unstrained


def rhs_three_ways(model, y):
    """The jitted RHS, its .py_func and the numpy reference at ``y`` (with the model's reel
    command), checked to agree to round-off; returns them as (dydt, tension, fluxes) each, over
    the active beads."""
    nm = model.n_max
    n = model.n_active(y)
    args = (y, model.p, model.atm, model.tp, model.dp, model.cmd)

    def jit():
        out = (np.zeros(model.n_state), np.empty(nm - 1), np.empty((nm - 1, 6)))
        lm.rhs_kernel(*args, *out)
        return out[0], out[1][:n - 1], out[2][:n - 1]

    def py():
        out = (np.zeros(model.n_state), np.empty(nm - 1), np.empty((nm - 1, 6)))
        lm.rhs_core.py_func(*args, *out, lm.make_workspace(nm))
        return out[0], out[1][:n - 1], out[2][:n - 1]

    a, b, c = jit(), py(), lm.rhs_numpy(*args)
    acc = slice(3 * nm, 6 * nm)
    rest = slice(6 * nm, None)  # temperatures and the reel
    for other in (b, c):
        np.testing.assert_array_equal(other[0][:3 * nm], a[0][:3 * nm])  # dr/dt = v
        # accelerations: round-off relative to the largest (gravity, ~3 m/s^2)
        np.testing.assert_allclose(other[0][acc], a[0][acc], rtol=1e-12,
                                   atol=1e-14 * np.abs(a[0][acc]).max())
        np.testing.assert_allclose(other[0][rest], a[0][rest], rtol=1e-11,
                                   atol=1e-12 * max(1.0, np.abs(a[0][rest]).max()))
        np.testing.assert_allclose(other[1], a[1], rtol=1e-12)
        np.testing.assert_allclose(other[2], a[2], rtol=1e-12, atol=1e-12 * max(np.abs(a[2]).max(), 1e-300))
    return a, b, c


def _kepler_position(mu, a, e, nu0, t):
    """Position on the hyperbola (a < 0, periapsis +X, plane X-Y) at time t after true anomaly nu0."""
    nmot = math.sqrt(mu / (-a) ** 3)
    H0 = 2.0 * math.atanh(math.sqrt((e - 1.0) / (e + 1.0)) * math.tan(nu0 / 2.0))
    M = e * math.sinh(H0) - H0 + nmot * t
    H = H0
    for _ in range(60):  # Newton on e sinh H - H = M
        H -= (e * math.sinh(H) - H - M) / (e * math.cosh(H) - 1.0)
    nu = 2.0 * math.atan(math.sqrt((e + 1.0) / (e - 1.0)) * math.tanh(H / 2.0))
    r = a * (1.0 - e * math.cosh(H))
    return r * np.array([math.cos(nu), math.sin(nu), 0.0])


def test_short_stiff_tether_centre_of_mass_follows_kepler():
    """Point-mass limit: three masses on a 100 m tether in vacuum. The tidal coupling of the CM
    is of order g (L/r)^2 ~ 1e-9 m/s^2, so the CM must follow the analytic Kepler hyperbola of
    Table 1 (eccentric anomaly propagation) to within a centimetre over 1000 s, through periapsis,
    with its osculating eccentricity constant to 1e-10."""
    scn = load_scenario("paper_calibrated", {**VACUUM, "model.n_masses": 3, "tether.length_km": 0.1,
                                             "tether.mass_kg": 64.47 * 0.1 / 21.046})
    model = lm.LumpedModel(scn)
    y = model.initial_state()
    ap = scn.approach
    r0, v0 = model.cm_state(y)
    np.testing.assert_allclose(r0, model._r_cm0, rtol=0, atol=1e-8)  # CM exactly on the hyperbola
    np.testing.assert_allclose(v0, model._v_cm0, rtol=0, atol=1e-10)
    _run(model, y, 1000.0)
    r, v = model.cm_state(y)
    ref = _kepler_position(model.mu, ap.semi_major_axis_m, ap.eccentricity, model._nu0, 1000.0)
    assert np.linalg.norm(r - ref) < 1e-2
    assert abs(eccentricity(model.mu, r, v) - ap.eccentricity) < 1e-10


def test_step_above_stability_limit_is_refused(vac):
    """The RK4 limit 2 sqrt(2)/omega_max of the axial chain (omega_max ~ 2 sqrt(k/m_bead) for the
    inner beads) is enforced with the limit in the message; above it the highest mode grows."""
    limit = vac.dt_stability_s  # the worst case over the shapes the reel can reach (test_deployer)
    k = vac.p.ea / vac.p.seg_len
    m_bead = vac.p.m_inner
    uniform = vac.dt_stability_initial_s
    assert uniform == pytest.approx(2.0 * math.sqrt(2.0) / (2.0 * math.sqrt(k / m_bead)), rel=0.01)
    assert 0.9 * uniform < limit < uniform  # the short orbiter-side segment lowers it by ~7 %
    assert vac.default_dt() == pytest.approx(vac.scenario.integrator.step_fraction * uniform)
    y = vac.initial_state()
    with pytest.raises(ValueError, match=f"{limit:.6g}"):
        vac.advance(y, 0.0, 1.01 * limit, 1)
    with pytest.raises(ValueError, match=f"{limit:.6g}"):
        vac.check_dt(1.01 * limit)
    vac.check_dt(limit)
    # the limit is real: the kernel itself, at 1.5x, rings the tether up by orders of magnitude
    # (or blows up, reporting it and keeping the last finite state); at 0.9x it does not
    bad = y.copy()
    status = lm.advance_kernel(bad, 1.5 * limit, 3000, vac.p, vac.atm, vac.tp, vac.dp, vac.cmd,
                               lm.make_work(vac.n_max))
    assert np.all(np.isfinite(bad))
    assert status == 1 or vac.segment_tensions(bad).max() > 10 * vac.segment_tensions(y).max()
    good = y.copy()
    assert lm.advance_kernel(good, 0.9 * limit, 3000, vac.p, vac.atm, vac.tp, vac.dp, vac.cmd,
                             lm.make_work(vac.n_max)) == 0
    assert vac.segment_tensions(good).max() < 1.2 * vac.segment_tensions(y).max()


def test_viscous_damping_dissipates_and_lowers_the_stability_limit():
    """Axial dashpots (damping_ratio 1: the segment-scale modes are overdamped) only remove
    energy (monotone decrease in vacuum); they move the highest mode's eigenvalue onto the negative
    real axis, so the RK4 limit drops below the undamped 2 sqrt(2)/omega_max, and that lower limit
    is real: below it neighbouring tensions stay smooth, above it the highest mode rings up."""
    model = _model(**{"atmosphere.density_scale": 0, "tether.damping_ratio": 1.0})
    undamped = _model(**{"atmosphere.density_scale": 0})
    assert model.dt_stability_s < 0.5 * undamped.dt_stability_s
    y = _model(**{"atmosphere.density_scale": 0, "tether.damping_ratio": 1.0,
                  "tether.initial_stretch": "unstretched"}).initial_state()
    energies = [model.energy(y)]
    for _ in range(50):
        assert model.advance(y, 0.0, model.default_dt(), 40)
        energies.append(model.energy(y))
    assert np.all(np.diff(energies) < 0.0)
    limit = model.dt_stability_s
    y0 = model.initial_state()
    jump0 = np.abs(np.diff(model.segment_tensions(y0))).max()
    for factor, ok in ((0.9, True), (1.5, False)):
        y = y0.copy()
        lm.advance_kernel(y, factor * limit, 20000, model.p, model.atm, model.tp, model.dp, model.cmd,
                          lm.make_work(model.n_max))
        jump = np.abs(np.diff(model.segment_tensions(y))).max()
        assert (jump < 2.0 * jump0) == ok


def test_out_of_plane_tilt_moves_out_of_plane_and_conserves_angular_momentum():
    """3-D motion: a tether tilted 5 deg out of the orbit plane has beads out of the plane (ends at
    about +-(L/2) sin 5 deg), keeps moving out of plane, and in vacuum conserves the (now tilted)
    angular momentum vector to 1e-9 relative and the energy too, over 1000 s."""
    model = _model(**{"atmosphere.density_scale": 0, "tether.out_of_plane_deg": 5.0})
    y = model.initial_state()
    h0, e0 = model.angular_momentum(y), model.energy(y)
    oop0 = model.diagnostics(0.0, y)["out_of_plane_m"]
    half = 0.5 * model.scenario.tether.length_m * math.sin(math.radians(5.0))
    assert abs(oop0[0]) == pytest.approx(half, rel=0.02) and oop0[0] * oop0[-1] < 0.0
    assert abs(h0[0]) + abs(h0[1]) > 0.0  # a tilted rod spun about N: H leaves the normal
    _run(model, y, 1000.0)
    oop = model.diagnostics(1000.0, y)["out_of_plane_m"]
    assert np.abs(oop).max() > 100.0
    assert np.linalg.norm(model.angular_momentum(y) - h0) / np.linalg.norm(h0) < 1e-9
    assert abs(model.energy(y) - e0) / abs(e0) < 1e-9


def test_equilibrium_tension_profile_is_the_hanging_chain_formula(vac):
    """At t = 0 each segment carries the quasi-static load of the beads on its probe side:
    T_j = sum_{k<=j} m_k [-w^2 s_k - (g_k - a_cm).e] (centrifugal plus gravity gradient, s_k the
    signed distance from the CM along the chord e), recomputed here from the state itself. The
    profile rises from the probe end to the centre of mass (each inner bead adds its load)."""
    y = vac.initial_state()
    pos, _, _ = vac._slices(y)
    m = vac.masses(y)
    r_cm, v_cm = vac.cm_state(y)
    e = (pos[-1] - pos[0]) / np.linalg.norm(pos[-1] - pos[0])
    s = (pos - r_cm) @ e
    tet = vac.scenario.tether
    thdot = np.linalg.norm(np.cross(r_cm, v_cm)) / np.dot(r_cm, r_cm)
    w = thdot + tet.alphadot0_rad_s
    g = -vac.mu * pos / np.linalg.norm(pos, axis=1)[:, None] ** 3
    a_cm = (m[:, None] * g).sum(axis=0) / m.sum()
    formula = np.cumsum(m * (-w * w * s - (g - a_cm) @ e))[:-1]
    ten = vac.segment_tensions(y)
    np.testing.assert_allclose(ten, formula, rtol=1e-9)
    mid = int(np.argmin(np.abs(s)))
    assert np.all(np.diff(ten[:mid]) > 0.0)
    assert ten[0] > 2000.0  # ~ m_probe w^2 L/2 = 2.6 kN
    # and the tether is straight: every bead on the chord
    lat = vac.diagnostics(0.0, y)["lateral_displacement_m"]
    assert np.abs(lat).max() < 1e-6


def test_diagnostics_and_thermal_state(hot, air):
    """Diagnostics carry every common key and the profiles; the thermal state starts at T_ref
    (no strain at t = 0) and stays constant when the thermal model is off."""
    for model in (hot, air):
        y = model.initial_state()
        d = model.diagnostics(0.0, y)
        assert set(COMMON_DIAGNOSTICS) <= set(d)
        n = model.n
        assert d["tension_profile_N"].shape == (n - 1,)
        assert d["temperature_profile_K"].shape == (n - 1,)
        assert np.all(np.isfinite(d["temperature_profile_K"]))
        assert d["flux_probe_W_m"].shape == (6,)
        assert d["lateral_displacement_m"].shape == (n,) and d["out_of_plane_m"].shape == (n,)
        assert d["alpha_rad"] == pytest.approx(model.scenario.tether.alpha0_rad % (2 * math.pi),
                                               abs=1e-9)
        np.testing.assert_allclose(d["temperature_profile_K"], model.p.t_ref)
    assert math.isnan(air.diagnostics(0.0, air.initial_state())["temperature_max_K"])
    assert not air.diagnostics(0.0, air.initial_state())["flux_probe_W_m"].any()
    assert hot.diagnostics(0.0, hot.initial_state())["flux_probe_W_m"][5] > 0.0  # emission
    # the reel starts at rest with the whole tether deployed
    y = air.initial_state()
    assert air.deployer_state(y) == (air.scenario.tether.length_m, 0.0, 0.0)
    d = air.diagnostics(0.0, y)
    assert d["n_beads"] == air.n and d["tension_reel_N"] == d["tension_orbiter_N"]
    assert d["deployed_length_m"] == air.scenario.tether.length_m


def test_passive_run_leaves_the_reel_untouched():
    """With the reel holding (policy passive, no stowed tether) the deployer changes nothing: the
    deployed length stays exactly L, the reel at rest, no work, no bead added or removed, and the
    orbiter-side segment keeps exactly the nominal rest length (so the passive lumped model is the
    fixed-length model of section III.B)."""
    from tether_env.simulate import simulate

    res = simulate("paper_calibrated", LUMPED)
    s = res.series
    L = res.scenario.tether.length_m
    assert np.all(s["deployed_length_m"] == L)
    assert np.all(s["reel_speed_m_s"] == 0.0) and np.all(s["reel_work_J"] == 0.0)
    assert np.all(s["n_beads"] == res.scenario.model.n_masses)
    assert res.model.remesh_events == (0, 0)
    rest = res.model.rest_lengths(res.final_state)
    assert np.all(rest == rest[0])
