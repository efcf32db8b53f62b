"""Tests of the deployer (the reel on the orbiter) in the lumped and dumbbell models; each states
the physics it checks. The acceptance criteria are quoted in the
docstrings. Measured residuals are printed (``pytest -s``) and recorded with ``record_property``
(they appear in a JUnit XML report).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_lumped import rhs_three_ways  # tests/physics is on sys.path (pytest's rootdir-less test dirs)

from tether_env.physics import deployer as dep
from tether_env.physics import lumped as lm
from tether_env.physics.dumbbell import DumbbellModel, mass_properties
from tether_env.scenario import load_scenario
from tether_env.simulate import simulate

#: paper_calibrated with 9 km of tether stowed on the reel (30 km in all)
REEL = {"deployer.total_length_km": 30}
LUMPED = {"model.kind": "lumped", **REEL}
#: no drag (and so no heating); gravity is switched off in the kernel parameters (mu = 0)
FREE = {**LUMPED, "atmosphere.density_scale": 0}


def _lumped(**overrides):
    return lm.LumpedModel(load_scenario("paper_calibrated", {**LUMPED, **overrides}))


def _free_model(winding_tension_N=0.0):
    """The lumped tether in free space: no drag, and gravity off by constructing the kernel
    parameters with mu = 0 (the initial state is built with gravity, so the start carries the
    gravity-gradient part of the tension, which is harmless here)."""
    model = lm.LumpedModel(load_scenario("paper_calibrated", {**FREE, "deployer.winding_tension_N": winding_tension_N}))
    y = model.initial_state()
    model.default_dt()  # the stability limits, from the model as built (cached)
    model.p = model.p._replace(mu=0.0)
    return model, y


def _fly(model, y, schedule, t_end, every=1.0):
    """Advance ``y`` in place with reel-speed commands ``schedule`` = [(t_start, m/s), ...];
    yields (t, y) every ``every`` seconds."""
    dt = model.default_dt()
    per = int(round(every / dt))
    t = 0.0
    while t < t_end - 1e-9:
        model.set_command("rate", [v for t0, v in schedule if t >= t0 - 1e-9][-1])
        assert model.advance(y, t, dt, per)
        t += per * dt
        yield t, y


PAY_OUT_AND_IN = [(0.0, 10.0), (200.0, -10.0), (700.0, 0.0)]


# ------------------------------------------------------------------------------------------------
# conservation
# ------------------------------------------------------------------------------------------------
def test_total_mass_is_conserved_exactly_while_reeling(record_property):
    """Issue: "Total mass (orbiter + stowed + deployed + probe) is conserved exactly while reeling".
    Paying out 2 km and reeling in 5 km at 10 m/s (three splits and seven merges of the
    orbiter-side segment), the sum of the bead masses stays ``m_probe + m_orbiter + rho L_total``
    to round-off in the sum: at most 2 ulp of the total (the bead masses are recomputed from
    ``L_d`` each time, so each is exact up to its own rounding; nothing accumulates)."""
    model, y = _free_model()
    p = model.p
    expected = p.m_probe + p.m_orbiter + p.rho_lin * p.length_total
    ulp = math.ulp(expected)
    worst = abs(model.total_mass(y) - expected)
    counts = set()
    for _, state in _fly(model, y, PAY_OUT_AND_IN, 800.0):
        worst = max(worst, abs(model.total_mass(state) - expected))
        counts.add(model.n_active(state))
    splits, merges = model.remesh_events
    print(f"\nmass: worst |M - M0| = {worst:.3e} kg = {worst / ulp:.1f} ulp of {expected:.3f} kg; "
          f"{splits} splits, {merges} merges, bead counts {min(counts)}..{max(counts)}")
    record_property("mass_error_ulp", worst / ulp)
    assert splits >= 3 and merges >= 5
    assert worst <= 2 * ulp


@pytest.mark.parametrize("winding_tension_N", [0.0, 2500.0])
def test_free_tether_conserves_momentum_and_closes_the_energy_balance(winding_tension_N, record_property):
    """Issue: "With gravity, drag and heating off, total linear momentum is conserved to 1e-10
    (relative) while reeling out and in; the mechanical energy balance (kinetic + elastic, stowed
    tether included) against the work done at the reel (the integral of tension times reel speed)
    closes to within 0.1 % of that work, and the residual is reported by a test".

    Momentum: ``sum m v`` is exact by construction (the reel's mass arrives with the velocity it
    had): the change is round-off, here relative both to the total momentum and to the internal
    momentum scale ``sum m |v - v_cm|``.

    Energy (:mod:`tether_env.physics.deployer`): ``W_reel`` = -int T x (capstan surface speed) dt.
    The exact balance is ``d(KE + E_el + E_stowed) = W_reel - creep - mass transfer`` plus the small
    inelastic jumps of the splits and merges; the creep loss where the tether's strain changes on
    the capstan is ``EA (eps - eps_w)^2 / 2`` per metre, both ways. Stowed unstrained (T_w = 0) the
    creep is ``T eps / 2`` per metre, ~0.7 % of the reel work here (the residual against the work
    alone, reported); wound at 2500 N, near the 1.8-4 kN it runs at, it is ~0.03 % and the literal
    balance closes inside 0.1 %. With every term the balance closes to the integration error.
    """
    model, y = _free_model(winding_tension_N)
    p_remesh = model.p
    # step without remeshing, then remesh here, to measure each remeshing's energy jump
    model.p = p_remesh._replace(split_len=math.inf, merge_len=-math.inf)
    ix = lm.state_index(model.n_max)
    dt = model.default_dt()
    rho = model.p.rho_lin
    ea = model.dp.ea_N
    eps_w = model.dp.winding_tension_N / ea

    def mech(y):
        return model.kinetic_energy(y) + model.elastic_energy(y) + model.stowed_elastic_energy(y)

    def rates(y):
        """(creep loss rate, mass-transfer loss rate |mdot| |dv|^2 / 2), W."""
        pos, vel, _ = model._slices(y)
        lam = model.rest_lengths(y)[-1]
        eps = max(np.linalg.norm(pos[-1] - pos[-2]) - lam, 0.0) / lam
        v = y[ix["v_reel"]]
        creep = 0.5 * ea * (eps - eps_w) ** 2 * abs(v)
        return creep, 0.25 * rho * abs(v) * float(np.sum((vel[-1] - vel[-2]) ** 2))

    e0, p0 = mech(y), model.momentum(y)
    _, vel0, _ = model._slices(y)
    internal = float(model.masses(y) @ np.linalg.norm(vel0 - model.cm_state(y)[1], axis=1))
    creep = loss = jumps = 0.0
    dp_max = 0.0
    prev = rates(y)
    t = 0.0
    events = 0
    step = 0
    while t < 800.0 - 1e-9:
        model.set_command("rate", [v for t0, v in PAY_OUT_AND_IN if t >= t0 - 1e-9][-1])
        assert model.advance(y, t, dt, 1)
        t += dt
        step += 1
        lam = lm.last_rest_length(y[ix["L_d"]], model.n_active(y), p_remesh)
        if not p_remesh.merge_len <= lam <= p_remesh.split_len:
            before = mech(y)
            assert lm.remesh(y, p_remesh) != 0
            jumps += mech(y) - before
            events += 1
        cur = rates(y)
        creep += 0.5 * dt * (prev[0] + cur[0])
        loss += 0.5 * dt * (prev[1] + cur[1])
        prev = cur
        if step % 16 == 0 or events:
            dp_max = max(dp_max, float(np.linalg.norm(model.momentum(y) - p0)))
    work = y[ix["W_reel"]]
    d_mech = mech(y) - e0
    raw = (d_mech - work) / abs(work)
    with_creep = (d_mech - work + creep) / abs(work)
    full = (d_mech - work + creep + loss - jumps) / abs(work)
    dp_rel = dp_max / float(np.linalg.norm(p0))
    print(f"\nwinding tension {winding_tension_N:g} N: momentum: max |P - P0| = {dp_max:.3e} kg m/s = {dp_rel:.2e} of |P|, "
          f"{dp_max / internal:.2e} of the internal momentum {internal:.4g} kg m/s")
    print(f"energy: W_reel = {work:.6e} J, d(KE + E_el + E_stowed) = {d_mech:.6e} J over {events} remeshings; "
          f"residual vs W_reel {raw:+.3e}; creep loss {creep / abs(work):.3e}, "
          f"mass-transfer loss {loss / abs(work):.3e}, remeshing jumps {jumps / abs(work):+.3e} of W; "
          f"residual with the creep loss {with_creep:+.3e}; with every term {full:+.2e}")
    for name, value in (("momentum_rel", dp_rel), ("momentum_rel_internal", dp_max / internal),
                        ("energy_residual_vs_reel_work", raw), ("energy_residual_with_creep", with_creep),
                        ("energy_residual_all_terms", full)):
        record_property(name, value)
    assert events >= 8 and abs(work) > 1e6
    assert dp_rel < 1e-10 and dp_max / internal < 1e-10
    assert abs(with_creep) < 1e-3
    assert abs(full) < 1e-4
    if winding_tension_N > 0:
        assert abs(raw) < 1e-3  # the balance, literally: wound near its running tension
    else:
        assert abs(raw + creep / abs(work)) < 1e-3  # what the reel work alone misses is the creep


# ------------------------------------------------------------------------------------------------
# the reel's scheme, piece by piece
# ------------------------------------------------------------------------------------------------
def _straight_state(model, lam_fraction):
    """A straight, uniformly strained (0.5 %), rigidly spinning chain with the orbiter-side
    segment at ``lam_fraction`` x l_s, in the lumped layout."""
    p = model.p
    n = model.n
    y = np.zeros(model.n_state)
    ix = lm.state_index(model.n_max)
    y[ix["L_d"]] = (n - 2) * p.seg_len + lam_fraction * p.seg_len
    y[ix["N"]] = n
    rest = model.rest_lengths(y)
    s = np.concatenate([[0.0], np.cumsum(rest * 1.005)])
    e = np.array([0.6, 0.8, 0.0])
    w = np.array([0.0, 0.0, 0.017])
    pos, vel, temp = model._slices(y)
    pos[:] = np.array([3.6e6, 1.0e5, 0.0]) + s[:, None] * e
    vel[:] = np.array([-300.0, 4500.0, 0.0]) + np.cross(w, s[:, None] * e)
    temp[:] = np.linspace(200.0, 300.0, n - 1)
    return y


def test_split_conserves_mass_momentum_centre_of_mass_and_elastic_energy():
    """A split inserts a bead on the chord at l_s from bead N - 2, interpolating position and
    velocity: mass, momentum and the centre of mass are conserved (to round-off), and so, for this
    straight uniformly strained segment, is the elastic energy; both halves keep its temperature.
    The kinetic energy drops by the inelastic averaging, ``m_a m_c / (m_a + m_c) |dv|^2 / 2``."""
    model = _lumped()
    y = _straight_state(model, 1.52)
    m0, p0, (r0, _), e0 = model.total_mass(y), model.momentum(y), model.cm_state(y), model.elastic_energy(y)
    ke0, t_last = model.kinetic_energy(y), model._slices(y)[2][-1]
    assert lm.remesh(y, model.p) == 1
    assert model.n_active(y) == model.n + 1
    np.testing.assert_allclose(model.rest_lengths(y)[-2:], [model.p.seg_len, 0.52 * model.p.seg_len], rtol=1e-12)
    assert model.total_mass(y) == pytest.approx(m0, rel=1e-15)
    np.testing.assert_allclose(model.momentum(y), p0, rtol=1e-15, atol=1e-15 * np.abs(p0).max())
    np.testing.assert_allclose(model.cm_state(y)[0], r0, rtol=0, atol=1e-8)
    assert model.elastic_energy(y) == pytest.approx(e0, rel=1e-9)
    np.testing.assert_array_equal(model._slices(y)[2][-2:], [t_last, t_last])
    p = model.p
    m_a, m_c = 0.5 * p.rho_lin * 0.52 * p.seg_len, 0.5 * p.rho_lin * p.seg_len
    dv = 0.017 * 1.52 * 1.005 * p.seg_len
    assert ke0 - model.kinetic_energy(y) == pytest.approx(0.5 * m_a * m_c / (m_a + m_c) * dv * dv, rel=1e-3)


def test_merge_conserves_mass_momentum_and_heat():
    """A merge removes bead N - 2 and gives its mass (rho lam / 2 to bead N - 3, rho l_s / 2 to the
    orbiter) with its momentum: mass and momentum are conserved, and for a straight uniformly
    strained chain the centre of mass and the elastic energy too; the merged element's temperature
    is the length-weighted mean (heat conserved)."""
    model = _lumped()
    y = _straight_state(model, 0.48)
    m0, p0, (r0, _), e0 = model.total_mass(y), model.momentum(y), model.cm_state(y), model.elastic_energy(y)
    temp = model._slices(y)[2].copy()
    assert lm.remesh(y, model.p) == -1
    assert model.n_active(y) == model.n - 1
    ls = model.p.seg_len
    assert model.rest_lengths(y)[-1] == pytest.approx(1.48 * ls, rel=1e-12)
    assert model.total_mass(y) == pytest.approx(m0, rel=1e-15)
    np.testing.assert_allclose(model.momentum(y), p0, rtol=1e-15, atol=1e-15 * np.abs(p0).max())
    np.testing.assert_allclose(model.cm_state(y)[0], r0, rtol=0, atol=1e-8)
    assert model.elastic_energy(y) == pytest.approx(e0, rel=1e-9)
    assert model._slices(y)[2][-1] == pytest.approx((ls * temp[-2] + 0.48 * ls * temp[-1]) / (1.48 * ls))
    # the vacated slot is inactive and zero
    nm = model.n_max
    assert not y[3 * (model.n - 1):3 * nm].any() and not y[3 * nm + 3 * (model.n - 1):6 * nm].any()


@pytest.mark.parametrize("speed", [8.0, -8.0])
def test_reeling_rhs_matches_numpy_and_mass_transfer_terms(speed):
    """While reeling (thermal on, bead count changed by remeshing) the jitted RHS, its .py_func
    and the numpy reference agree, and the reel's terms are exactly those derived: paying out,
    bead N - 2 gets ``mdot (v_o - v_b) / m_b`` and the last element ``v (T_reel - T) / lam``;
    reeling in, the orbiter gets ``|mdot| (v_b - v_o) / m_o``; no other bead is affected."""
    model = _lumped(**{"thermal.enabled": True, "deployer.reel_temperature_K": 150.0})
    y = model.initial_state()
    model.set_command("rate", speed)
    for _ in _fly(model, y, [(0.0, speed)], 150.0, every=10.0):
        pass  # y advances in place
    assert model.n_active(y) != model.n
    v = y[lm.state_index(model.n_max)["v_reel"]]
    assert v == pytest.approx(speed, rel=1e-6)
    with_reel = rhs_three_ways(model, y)[0][0]
    still = y.copy()
    still[lm.state_index(model.n_max)["v_reel"]] = 0.0
    without = rhs_three_ways(model, still)[0][0]
    nm, n = model.n_max, model.n_active(y)
    diff = (with_reel - without)[3 * nm:6 * nm].reshape(nm, 3)
    _, vel, temp = model._slices(y)
    m = model.masses(y)
    mdot = 0.5 * model.p.rho_lin * v
    lam = model.rest_lengths(y)[-1]
    expected = np.zeros((nm, 3))
    if v > 0:
        expected[n - 2] = mdot * (vel[-1] - vel[-2]) / m[-2]
    else:
        expected[n - 1] = -mdot * (vel[-2] - vel[-1]) / m[-1]
    np.testing.assert_allclose(diff, expected, rtol=1e-9, atol=1e-15)
    d_temp = (with_reel - without)[6 * nm:6 * nm + n - 1]
    expected_t = np.zeros(n - 1)
    if v > 0:
        expected_t[-1] = v * (150.0 - temp[-1]) / lam
    np.testing.assert_allclose(d_temp, expected_t, rtol=1e-9, atol=1e-15)


def test_stability_limit_covers_the_shortest_orbiter_side_segment():
    """The orbiter-side segment can shrink to 0.5 l_s before it merges: a stiffer spring on a
    lighter bead, whose axial mode limits RK4 ~7 % below the uniform chain (30 masses). The model's
    ``dt_stability_s`` is that worst case, and it is real: with the last segment at 0.52 l_s a step
    at 1.03 x the uniform chain's limit rings the tether up (several times the tension, slack
    segments), while 0.97 x dt_stability_s does not."""
    model = _lumped(**{"atmosphere.density_scale": 0})
    uniform = model.dt_stability_initial_s
    worst = model.dt_stability_s
    assert 0.9 * uniform < worst < 0.95 * uniform
    # the shortest last segment, built by moving the orbiter along the chord (a straight chain)
    y0 = model.initial_state()
    pos, vel, _ = model._slices(y0)
    ix = lm.state_index(model.n_max)
    f = 0.52
    y0[ix["L_d"]] -= (1.0 - f) * model.p.seg_len
    pos[-1] = pos[-2] + f * (pos[-1] - pos[-2])
    vel[-1] = vel[-2] + f * (vel[-1] - vel[-2])
    frozen = model.p._replace(split_len=math.inf, merge_len=-math.inf)  # keep the shape
    t0 = model.segment_tensions(y0).max()
    for factor, step, ok in ((0.97, worst, True), (1.03, uniform, False)):
        y = y0.copy()
        work = lm.make_work(model.n_max)
        peak = 0.0
        for _ in range(40):  # the unstable mode saturates (segments go slack), so watch the peak
            status = lm.advance_kernel(y, factor * step, 100, frozen, model.atm, model.tp, model.dp, model.cmd,
                                       work)
            peak = max(peak, model.segment_tensions(y).max() / t0)
            if status:
                peak = math.inf
                break
        assert (peak < 1.2) == ok, (factor, peak)


# ------------------------------------------------------------------------------------------------
# commands, limits and the drivers
# ------------------------------------------------------------------------------------------------
def test_commands_outside_the_limits_are_clipped_never_exceeded():
    """Issue: "Commands outside the limits are clipped (and the clipping is reported), never
    exceeded; NaN or infinite commands raise a clear error". Commanding 100 m/s (limit 20 m/s) on a
    30 km reel: the driver clips and counts every command, the reel never exceeds its speed limit
    and the deployed length never exceeds 30 km (it comes to the stop and stays there). The profiles
    of a run whose bead count changes are padded with NaN to n_max, so its rows stack."""
    r = simulate("paper_calibrated", LUMPED, policy="rate:100")
    s, ser = r.summary, r.series
    assert s["commands_clipped"] > 0 and s["commands_clipped"] == len(ser["t_s"]) - 1
    assert s["max_reel_speed_m_s"] <= 20.0
    assert ser["deployed_length_m"].max() <= 30e3
    assert ser["deployed_length_m"][-1] == pytest.approx(30e3, abs=1e-3)  # at the stop (approached smoothly)
    assert np.all(np.diff(ser["n_beads"]) >= 0) and ser["n_beads"][-1] > ser["n_beads"][0]
    n_max = lm.LumpedModel(r.scenario).n_max
    assert ser["tension_profile_N"].shape == (len(ser["t_s"]), n_max - 1)
    np.testing.assert_array_equal(np.sum(~np.isnan(ser["tension_profile_N"]), axis=1), ser["n_beads"] - 1)
    np.testing.assert_array_equal(np.sum(~np.isnan(ser["lateral_displacement_m"]), axis=1), ser["n_beads"])

    model = _lumped()
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match="not a finite number"):
            model.set_command("rate", bad)
        with pytest.raises(ValueError, match="not a finite number"):
            model.set_command("tension", bad)
        with pytest.raises(ValueError, match="not a finite number"):
            dep.clip_command(bad, -20.0, 20.0)
    with pytest.raises(ValueError, match="not one of"):
        model.set_command("torque", 1.0)


def test_reel_in_stops_at_the_minimum_length():
    """Reeling in at full speed: the deployed length never goes below ``deployer.min_length_km``
    (here 15 km), the reel comes to rest at the stop, and the lumped chain has merged beads on the
    way (the orbiter-side segment stays within its band)."""
    r = simulate("paper_calibrated", {**LUMPED, "deployer.min_length_km": 15}, policy="rate:-20")
    ser = r.series
    assert ser["deployed_length_m"].min() >= 15e3
    assert ser["deployed_length_m"][-1] == pytest.approx(15e3, abs=1e-6)
    assert abs(ser["reel_speed_m_s"][-1]) < 1e-6
    assert ser["n_beads"][-1] < ser["n_beads"][0]
    model = lm.LumpedModel(r.scenario)
    lam = model.rest_lengths(r.final_state)[-1]
    assert 0.5 * model.p.seg_len <= lam <= 1.5 * model.p.seg_len


def test_lumped_and_dumbbell_agree_on_the_sign_of_the_reel_effect(record_property):
    """Issue: "The lumped and dumbbell models agree qualitatively under the same deploy schedule
    (same sign of the change in final eccentricity)". paper_calibrated with a 30 km reel, constant
    reel speeds of +5 and -5 m/s against the passive reel: paying out during the pass raises the
    final eccentricity and reeling in lowers it, in both models (reeling in spins the tether up and
    brings the probe's drag pulse on earlier and deeper)."""
    e = {}
    for kind in ("dumbbell", "lumped"):
        for pol in ("passive", "rate:5", "rate:-5"):
            e[kind, pol] = simulate("paper_calibrated", {"model.kind": kind, **REEL}, policy=pol).summary["e_final"]
    lines = []
    for kind in ("dumbbell", "lumped"):
        for pol in ("rate:5", "rate:-5"):
            d = e[kind, pol] - e[kind, "passive"]
            lines.append(f"{kind} {pol}: e_final {e[kind, pol]:.6f}, change {d:+.5f}")
            record_property(f"de_{kind}_{pol}", d)
    print("\n" + "\n".join(lines))
    for pol, sign in (("rate:5", 1.0), ("rate:-5", -1.0)):
        d_db = e["dumbbell", pol] - e["dumbbell", "passive"]
        d_lm = e["lumped", pol] - e["lumped", "passive"]
        assert np.sign(d_db) == np.sign(d_lm) == sign
        assert abs(d_db) > 1e-3 and abs(d_lm) > 1e-3


# ------------------------------------------------------------------------------------------------
# the dumbbell's reel
# ------------------------------------------------------------------------------------------------
def test_dumbbell_mass_properties_conserve_total_mass():
    """Dumbbell: probe + orbiter (with its stowed tether) + deployed tether is the constant total
    ``p.m`` at every deployed length (to round-off), and the centre-of-mass fractions
    ``r1/l + r2/l = 1``."""
    model = DumbbellModel(load_scenario("paper_calibrated", {"model.kind": "dumbbell", **REEL}))
    p = model.p
    for length in np.linspace(model.dp.min_length_m, model.dp.total_length_m, 17):
        m1, m2, mt, c1, c2, mstar = mass_properties(length, p)
        assert m1 + m2 + mt == pytest.approx(p.m, rel=2e-16)
        assert c1 + c2 == pytest.approx(1.0, rel=2e-16)
        assert 0.0 < mstar < p.m


@pytest.mark.parametrize("speed, key, stop", [(100.0, "total_length_km", 30.0), (-100.0, "min_length_km", 18.0)])
def test_dumbbell_reel_respects_the_end_stops(speed, key, stop):
    """Dumbbell: at a commanded 100 m/s the reel is held to 20 m/s and stops at the end of its
    travel (30 km out or the 18 km minimum in), never beyond it."""
    r = simulate("paper_calibrated", {"model.kind": "dumbbell", **REEL, f"deployer.{key}": stop},
                 policy=f"rate:{speed:g}")
    ser = r.series
    assert r.summary["commands_clipped"] > 0
    assert np.abs(ser["reel_speed_m_s"]).max() <= 20.0
    assert 18e3 - 1e-6 <= ser["deployed_length_m"].min() and ser["deployed_length_m"].max() <= 30e3 + 1e-6
    assert ser["deployed_length_m"][-1] == pytest.approx(stop * 1e3, abs=1e-6)


@pytest.mark.parametrize("kind, winding_tension_N", [("rigid", 0.0), ("dumbbell", 0.0), ("dumbbell", 2500.0)])
@pytest.mark.parametrize("gravity", [False, True])
def test_dumbbell_reel_energy_balance_and_momentum(kind, winding_tension_N, gravity, record_property):
    """Dumbbell: with drag and heating off the mechanical energy (kinetic + gravity + elastic,
    the stowed tether riding in the orbiter) changes by the reel's work ``W = -int T v dt``, T the
    tension at the ORBITER END (the massive tether's end load, from the orbiter's equation of
    motion). With m* varying while reeling, the Lagrange equations give exactly
    ``d(KE + V)/dt = dW/dt - T eps |v| / 2`` (the second term only for the extensible tether: the
    creep loss of the unstrained store, :mod:`tether_env.physics.deployer`, as in the lumped model). The
    spring's mean tension would overstate the work by ~1 % (its difference from the end load).
    Rigid: closes to round-off; extensible: closes once the creep loss is counted. Without
    gravity the centre of mass moves on a straight line at constant speed (linear momentum)."""
    from tether_env.physics.dumbbell import I_L, I_LDEP, I_R, I_RD, I_T, I_TH, I_THD, I_VREEL, I_WREEL, spring_tension

    model = DumbbellModel(load_scenario("paper_calibrated", {"model.kind": kind, **REEL, "atmosphere.density_scale": 0,
                                                             "deployer.winding_tension_N": winding_tension_N}))
    eps_w = model.dp.winding_tension_N / model.dp.ea_N
    y = model.initial_state()
    if not gravity:
        model.p = model.p._replace(mu=0.0)
    dt = 0.05

    def strain_rate(y):
        if kind == "rigid":
            return 0.0
        tension = spring_tension(y[I_L], y[I_T], y[I_LDEP], model.p)
        return 0.5 * model.p.ea * (tension / model.p.ea - eps_w) ** 2 * abs(y[I_VREEL])  # creep loss

    def momentum(y):
        c, s = math.cos(y[I_TH]), math.sin(y[I_TH])
        vr, vt = y[I_RD], y[I_R] * y[I_THD]
        return model.p.m * np.array([vr * c - vt * s, vr * s + vt * c])

    def mech(y):
        return model.energy(y) + model.stowed_elastic_energy(y)

    e0, p0 = mech(y), momentum(y)
    strain, prev, t, dp_max = 0.0, strain_rate(y), 0.0, 0.0
    while t < 800.0 - 1e-9:
        model.set_command("rate", [v for t0, v in PAY_OUT_AND_IN if t >= t0 - 1e-9][-1])
        assert model.advance(y, t, dt, 1)
        t += dt
        cur = strain_rate(y)
        strain += 0.5 * dt * (prev + cur)
        prev = cur
        dp_max = max(dp_max, float(np.linalg.norm(momentum(y) - p0)))
    work = y[I_WREEL]
    d_mech = mech(y) - e0
    raw = (d_mech - work) / abs(work)
    closed = (d_mech - work + strain) / abs(work)
    print(f"\n{kind}, wound at {winding_tension_N:g} N, gravity {gravity}: W_reel = {work:.6e} J, d(KE + V + E_stowed) = "
          f"{d_mech:.6e} J, residual vs W {raw:+.3e}, creep loss {strain / abs(work):+.3e} of W, residual with it {closed:+.3e}; "
          f"|dP|/|P| = {dp_max / np.linalg.norm(p0):.1e}")
    record_property("energy_residual_vs_reel_work", raw)
    record_property("energy_residual_with_strain", closed)
    assert abs(work) > 1e6 and 18.0e3 < y[I_LDEP] < 18.5e3  # 21.05 km + 2 km out - 5 km in
    assert abs(closed) < (1e-8 if kind == "rigid" else 2e-4)
    if kind == "rigid":
        assert abs(raw) < 1e-8
    if winding_tension_N > 0:
        assert abs(raw) < 1e-3  # the balance, literally: wound near the tension it runs at
    if not gravity:
        assert dp_max / np.linalg.norm(p0) < 1e-10
