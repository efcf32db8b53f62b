"""The lumped model's time integration: the thermal multirate RK4 (the default) against
the every-stage scheme and DOP853, and the velocity-Verlet option. Each test states what must hold.

Accuracy bounds (the issue's): final eccentricity within 1e-7 of DOP853 (rtol 1e-10), peak
temperature within 0.5 K, peak tension within 0.1 %, on the paper_thermal pass and on reeling passes
(the benchmark's aggressive schedules, against the every-stage scheme at the same step: DOP853
cannot remesh)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.open_loop import fly
from tether_env.physics import lumped as lm
from tether_env.scenario import load_scenario
from tether_env.simulate import simulate

EVERY_STAGE = {"integrator.thermal_dt_s": None}
V = 50.0  # the v1 reel's top speed, m/s
REELING = {
    "hold_then_full_pay_out": ((0.0, 0.0), (150.0, 0.0), (200.0, V), (1200.0, V)),
    "pay_out_then_reel_in": ((0.0, 0.0), (150.0, 0.0), (200.0, V), (260.0, V), (300.0, -V), (400.0, -V),
                             (420.0, 0.0), (1200.0, 0.0)),
    "reversals": tuple((float(t), (V if (t // 20) % 2 == 0 else -V) if 150 <= t <= 400 else 0.0)
                       for t in range(0, 1201, 10)),
}


def _close(a, b):
    """The issue's bounds between two summaries (simulate's keys)."""
    assert abs(a["e_final"] - b["e_final"]) < 1e-7, (a["e_final"], b["e_final"])
    assert abs(a["max_temperature_K"] - b["max_temperature_K"]) < 0.5
    assert abs(a["max_tension_N"] / b["max_tension_N"] - 1.0) < 1e-3


@pytest.fixture(scope="module")
def thermal_pass():
    """paper_thermal (lumped, 30 masses, thermal on) by the default scheme, every stage and DOP853."""
    return {name: simulate("paper_thermal", overrides=ov).summary
            for name, ov in (("default", {}), ("every_stage", EVERY_STAGE),
                             ("dop853", {"integrator.method": "dop853"}))}


def test_the_default_is_the_thermal_multirate_scheme():
    ig = load_scenario("paper_thermal").integrator
    assert ig.method == "rk4" and ig.thermal_dt_s == 0.25
    model = lm.LumpedModel(load_scenario("paper_thermal"))
    assert model.p.thermal_dt == 0.25 and model.p.scheme == lm.SCHEME_RK4
    assert lm.LumpedModel(load_scenario("paper_thermal", EVERY_STAGE)).p.thermal_dt == 0.0


def test_thermal_pass_meets_the_accuracy_bounds_against_dop853(thermal_pass):
    """The default scheme (fluxes once per 0.25 s) on the paper_thermal pass, against DOP853."""
    _close(thermal_pass["default"], thermal_pass["dop853"])
    _close(thermal_pass["every_stage"], thermal_pass["dop853"])
    assert thermal_pass["default"]["outcome"] == thermal_pass["dop853"]["outcome"]


def test_multirate_error_shrinks_as_its_step_shrinks(thermal_pass):
    """Heun's scheme over the thermal macro step is second order: the peak temperature's and final
    eccentricity's departure from the every-stage scheme shrink with the macro step (whole RK4 steps
    of 0.0667 s: 1.0 and 0.5 s are 15 and 7 steps, 1.0 and 0.467 s; measured 0.296 -> 0.049 K, 6.1x,
    and 1.45e-7 -> 4.5e-8, 3.2x, against 4.6x for an exact second order)."""
    ref = thermal_pass["every_stage"]
    errs = []
    for h in (1.0, 0.5):
        s = simulate("paper_thermal", overrides={"integrator.thermal_dt_s": h}).summary
        errs.append((abs(s["max_temperature_K"] - ref["max_temperature_K"]), abs(s["e_final"] - ref["e_final"])))
    (t1, e1), (t2, e2) = errs
    assert t1 > 2.5 * t2 > 0.0
    assert e1 > 2.5 * e2 > 0.0


@pytest.mark.parametrize("name", list(REELING))
def test_reeling_passes_meet_the_accuracy_bounds(name):
    """Benchmark v1's aggressive schedules (full pay-out, pay-out then reel-in through the pulse,
    reversals at the acceleration limit; remeshing throughout): the default scheme against the
    every-stage one at v1's step, on what the benchmark scores (peak tension at every integration
    step, peak temperature, final eccentricity) and its outcome."""
    a = fly(TetherAerocaptureEnv(scenario="control_benchmark_v1"), REELING[name])
    b = fly(TetherAerocaptureEnv(scenario="control_benchmark_v1", overrides=EVERY_STAGE), REELING[name])
    assert a["outcome"] == b["outcome"]
    assert abs(a["eccentricity"] - b["eccentricity"]) < 1e-7
    assert abs(a["max_temperature_K"] - b["max_temperature_K"]) < 0.5
    assert abs(a["max_tension_N"] / b["max_tension_N"] - 1.0) < 1e-3


def test_multirate_macro_step_closes_at_the_call_end_and_before_a_remesh():
    """A call depends on the state alone: one call of 2n steps equals two calls of n (the macro step
    closes at each call's end, so the two-call path has one more correction; within the bounds), and
    a reel-out pass that splits segments matches the every-stage scheme on its temperatures."""
    scn = load_scenario("control_benchmark_v1", {"model.kind": "lumped"})
    model = lm.LumpedModel(scn)
    y0 = model.initial_state()
    model.set_command("rate", V)
    dt = model.default_dt()
    one, two = y0.copy(), y0.copy()
    assert model.advance(one, 0.0, dt, 4000)
    assert model.advance(two, 0.0, dt, 2000) and model.advance(two, 0.0, dt, 2000)
    ix = model._ix
    assert one[ix["N"]] > y0[ix["N"]]  # it split
    ref = y0.copy()
    every = lm.LumpedModel(load_scenario("control_benchmark_v1", {"model.kind": "lumped", **EVERY_STAGE}))
    every.set_command("rate", V)
    assert every.advance(ref, 0.0, dt, 4000)
    n = int(ref[ix["N"]])
    assert one[ix["N"]] == n
    t_one, t_two, t_ref = (u[ix["T"]:ix["T"] + n - 1] for u in (one, two, ref))
    assert np.max(np.abs(t_one - t_ref)) < 0.05
    assert np.max(np.abs(t_two - t_ref)) < 0.05
    assert np.allclose(one[:ix["T"]], ref[:ix["T"]], rtol=0, atol=1e-3)  # positions, velocities



def test_rk4_kernel_equals_full_state_rk4_through_splits_and_merges():
    """The kernel's stage evaluations leave the inactive beads' and elements' derivatives as the last
    full evaluation wrote them (zeros: one opens every thermal macro step, and a remeshing only follows
    a macro step's close), and the inner segments' stiffness is computed once per evaluation. That
    must leave every bit as classical RK4 over the whole state gives it: a pass that pays out
    (splits) then reels in (merges), against RK4 written out in numpy on :meth:`LumpedModel.rhs`
    with the kernel's own end stops and remeshing after each step."""
    from tether_env.physics import deployer as dep

    scn = load_scenario("control_benchmark_v1", {"model.kind": "lumped", "thermal.enabled": False})
    model = lm.LumpedModel(scn)
    ix = model._ix
    dt = model.default_dt()
    y = model.initial_state()
    ref = y.copy()
    counts = []
    for v, n_steps in ((V, 9000), (-V, 15000)):  # the reel's 0.5 m/s^2 takes 100 s to 50 m/s
        model.set_command("rate", v)
        for _ in range(n_steps // 500):
            assert model.advance(y, 0.0, dt, 500)
            for _ in range(500):
                k1 = model.rhs(0.0, ref)
                k2 = model.rhs(0.0, ref + 0.5 * dt * k1)
                k3 = model.rhs(0.0, ref + 0.5 * dt * k2)
                k4 = model.rhs(0.0, ref + dt * k3)
                ref = ref + dt / 6.0 * ((k1 + 2.0 * k2 + 2.0 * k3) + k4)
                ref[ix["L_d"]], ref[ix["v_reel"]] = dep.clamp(ref[ix["L_d"]], ref[ix["v_reel"]], model.dp)
                lm.remesh(ref, model.p)
            assert np.array_equal(y, ref)
            counts.append(int(y[ix["N"]]))
    n0 = int(model.initial_state()[ix["N"]])
    assert max(counts) > n0 and counts[-1] < max(counts) - 1, counts  # it split, then merged


def test_multirate_stages_leave_the_inactive_entries_alone():
    """With the thermal multirate step (the stage evaluations do not rewrite the inactive entries'
    derivatives), a pass that splits and merges leaves every inactive entry at its initial value or
    at the zero a merge wrote: no stale derivative from a removed bead moves it."""
    scn = load_scenario("control_benchmark_v1", {"model.kind": "lumped"})
    model = lm.LumpedModel(scn)
    ix = model._ix
    nm = model.n_max
    dt = model.default_dt()
    y = model.initial_state()
    y_init = y.copy()
    counts = []
    for v, n_steps in ((V, 9000), (-V, 15000)):
        model.set_command("rate", v)
        for _ in range(n_steps // 250):
            assert model.advance(y, 0.0, dt, 250)
            n = int(y[ix["N"]])
            counts.append(n)
            inactive = np.r_[np.arange(3 * n, 3 * nm), ix["v"] + np.arange(3 * n, 3 * nm),
                             ix["T"] + np.arange(n - 1, nm - 1)]
            assert np.all((y[inactive] == y_init[inactive]) | (y[inactive] == 0.0))
    assert max(counts) > int(y_init[ix["N"]]) and counts[-1] < max(counts) - 1, counts  # split, then merged

def test_thermal_off_ignores_the_thermal_step():
    """With the thermal model off the multirate key changes nothing, bit for bit."""
    a = simulate("paper_calibrated", overrides={"model.kind": "lumped"}).summary
    b = simulate("paper_calibrated", overrides={"model.kind": "lumped", **EVERY_STAGE}).summary
    assert a["e_final"] == b["e_final"] and a["max_tension_N"] == b["max_tension_N"]


# --- velocity Verlet (integrator.method: verlet) -----------------------------------------------

VERLET = {"model.kind": "lumped", "integrator.method": "verlet"}


def test_verlet_stability_limit_is_two_over_omega():
    """Velocity Verlet is stable for omega dt < 2: its limit is 1/sqrt(2) of RK4's 2 sqrt(2)/omega."""
    rk4 = lm.LumpedModel(load_scenario("paper_calibrated", {"model.kind": "lumped"}))
    vv = lm.LumpedModel(load_scenario("paper_calibrated", VERLET))
    assert vv.dt_stability_s == pytest.approx(rk4.dt_stability_s / math.sqrt(2.0), rel=1e-12)
    assert vv.p.scheme == lm.SCHEME_VERLET


def test_verlet_keeps_the_axial_wave_that_rk4_damps():
    """No numerical damping: in vacuum without gravity, a tether released with a zig-zag stretch
    (every other bead moved +-0.5 m along it: the highest axial mode) still rings after 10,000 steps (470 s) under
    Verlet at 0.75 of its stability limit, while under RK4 at 0.75 of its own limit the mode is
    gone (RK4's amplification there is |R(2.1 i)| = 0.67 per step). Measured by the neighbouring
    segments' tension difference (zero in the smooth profile), largest over the last 10 samples."""
    ring = {}
    for method in ("verlet", "rk4"):
        model = lm.LumpedModel(load_scenario("paper_calibrated", {
            "model.kind": "lumped", "atmosphere.density_scale": 0, "integrator.method": method}))
        model.p = model.p._replace(mu=0.0)
        y = model.initial_state()
        n = model.n
        axis = (y[3 * (n - 1):3 * n] - y[0:3]) / np.linalg.norm(y[3 * (n - 1):3 * n] - y[0:3])
        for k in range(1, n - 1):
            y[3 * k:3 * k + 3] += (0.5 if k % 2 else -0.5) * axis

        def zigzag(u, model=model):
            return np.abs(np.diff(model.segment_tensions(u))).max()

        z0 = zigzag(y)
        e0 = model.energy(y)
        out, energy = [], []
        for _ in range(40):
            assert model.advance(y, 0.0, model.default_dt(), 250)
            out.append(zigzag(y))
            energy.append(model.energy(y))
        ring[method] = max(out[-10:]) / z0
        if method == "verlet":  # and its energy stays bounded (symplectic)
            assert np.max(np.abs(np.array(energy) - e0)) / abs(e0) < 1e-3
    assert ring["verlet"] > 0.3, ring
    assert ring["rk4"] < 0.03, ring


def test_verlet_conserves_angular_momentum_and_bounds_energy_in_vacuum():
    """Gravity and springs, no drag: Verlet conserves angular momentum to rounding (each kick is
    central or along a segment) and keeps the energy error bounded over 2000 s."""
    model = lm.LumpedModel(load_scenario("paper_calibrated", {**VERLET, "atmosphere.density_scale": 0}))
    y = model.initial_state()
    e0, h0 = model.energy(y), model.angular_momentum(y)
    errs = []
    for _ in range(20):
        assert model.advance(y, 0.0, model.default_dt(), 1500)
        errs.append(abs(model.energy(y) - e0) / abs(e0))
    assert np.linalg.norm(model.angular_momentum(y) - h0) / np.linalg.norm(h0) < 1e-10
    assert max(errs) < 1e-6


def test_verlet_pass_agrees_with_dop853():
    """The paper's thermal pass by Verlet at its default step: within the issue's bounds of DOP853."""
    a = simulate("paper_thermal", overrides={"integrator.method": "verlet"}).summary
    b = simulate("paper_thermal", overrides={"integrator.method": "dop853"}).summary
    _close(a, b)


def test_verlet_is_second_order():
    """Halving the step divides the eccentricity error against a fine RK4 run by about 4."""
    scn = "paper_calibrated"
    ref = simulate(scn, overrides={"model.kind": "lumped", "integrator.step_fraction": 0.1}).summary["e_final"]
    errs = [abs(simulate(scn, overrides={**VERLET, "integrator.step_fraction": f}).summary["e_final"] - ref)
            for f in (0.8, 0.4)]
    assert 2.5 < errs[0] / errs[1] < 6.0, errs


def test_verlet_is_refused_where_it_does_not_apply():
    from tether_env.physics.dumbbell import DumbbellModel

    with pytest.raises(ValueError, match="integrator.method.*verlet.*dumbbell"):
        DumbbellModel(load_scenario("paper_calibrated", {"integrator.method": "verlet"}))
    with pytest.raises(ValueError, match="tether.damping_ratio"):
        lm.LumpedModel(load_scenario("paper_calibrated", {**VERLET, "tether.damping_ratio": 0.1}))


def test_multirate_keeps_the_last_finite_state_on_a_blow_up():
    """A thermal correction that goes non-finite (here a state with absurd temperatures) fails the
    call and leaves the state at the last finite one, as the every-stage scheme does."""
    for over in ({}, EVERY_STAGE):
        model = lm.LumpedModel(load_scenario("paper_thermal", {"model.n_masses": 10,
                                                               "thermal.expansion_coefficient_per_K": 0.0, **over}))
        y = model.initial_state()
        it = model._ix["T"]
        y[it:it + model.n - 1] = 1e23
        before = y.copy()
        assert not model.advance(y, 0.0, model.default_dt(), 1)
        assert np.array_equal(y, before)


def test_verlet_reel_length_converges_at_second_order():
    """The deployed length drifts with the reel's own speed, as the beads with theirs (it had used the
    previous evaluation's predicted speed: 1.3e-3 m off after 19 s of reeling in at 3 m/s). Against
    fine RK4 the length's error is below 5e-4 m at Verlet's default step and falls about 3x when the
    step halves (measured 3.0e-4 -> 9.9e-5 m)."""
    over = {"deployer.total_length_km": 30.0}
    t_end = 19.0
    ref = lm.LumpedModel(load_scenario("paper_calibrated", {"model.kind": "lumped", "integrator.step_fraction": 0.05,
                                                            **over}))
    ref.set_command("rate", -3.0)
    i = ref._ix["L_d"]
    y = ref.initial_state()
    n = int(math.ceil(t_end / ref.default_dt()))
    assert ref.advance(y, 0.0, t_end / n, n)
    errs = []
    for f in (0.75, 0.375):
        m = lm.LumpedModel(load_scenario("paper_calibrated", {**VERLET, "integrator.step_fraction": f, **over}))
        m.set_command("rate", -3.0)
        u = m.initial_state()
        k = int(math.ceil(t_end / m.default_dt()))
        assert m.advance(u, 0.0, t_end / k, k)
        errs.append(abs(u[i] - y[i]))
    assert y[i] < ref.initial_state()[i] - 5.0  # it reeled in
    assert errs[0] < 5e-4 and errs[0] > 2.5 * errs[1], errs
