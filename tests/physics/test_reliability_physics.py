"""Reliability of the physics: a small structural damping keeps the lumped step;
legal starts never crash the start-state solvers."""

import math

import gymnasium as gym
import numpy as np
import pytest

import tether_env  # noqa: F401 - registers the ids
from tether_env.cli import main
from tether_env.physics import dumbbell as db
from tether_env.scenario import ScenarioError, load_scenario
from tether_env.simulate import make_model, simulate


def _lumped(**over):
    return make_model(load_scenario("paper_table1", {"model.kind": "lumped", **over}))


@pytest.mark.parametrize("ratio", [1e-6, 1e-4, 1e-3, 1e-2, 0.1])
def test_small_damping_keeps_the_undamped_step(ratio):
    """A light dashpot barely moves the chain's eigenvalues off the imaginary axis, so RK4's limit is
    the undamped one; the rigid-body translation (a double zero eigenvalue) must not bound it."""
    undamped = _lumped()
    damped = _lumped(**{"tether.damping_ratio": ratio})
    assert damped.default_dt() == pytest.approx(undamped.default_dt(), rel=1e-3)
    assert damped.dt_stability_s == pytest.approx(undamped.dt_stability_s, rel=1e-3)


def test_moderate_damping_lowers_the_step_a_little_and_heavy_damping_more():
    """Damping ratio 0.3 stays within 10 % of the undamped step; ratio 1 (overdamped highest mode)
    lowers it several times, as the docstring says (~3.7x)."""
    dt0 = _lumped().dt_stability_initial_s
    assert 0.9 * dt0 <= _lumped(**{"tether.damping_ratio": 0.3}).dt_stability_initial_s <= dt0
    assert 3.0 < dt0 / _lumped(**{"tether.damping_ratio": 1.0}).dt_stability_initial_s < 4.5


def test_damped_lumped_run_at_the_default_step_stays_finite():
    """The issue's case (damping 0.1, lumped): at the default step the run is stable and fast."""
    res = simulate("paper_table1", {"model.kind": "lumped", "tether.damping_ratio": 0.1, "run.max_time_s": 30.0})
    assert res.summary["outcome"] == "max_time"
    assert res.summary["dt_s"] > 0.05
    assert np.all(np.isfinite(res.final_state))


FAST_SPIN = {"tether.alphadot0_rad_s": 0.2}
SOFT = {"tether.youngs_modulus_GPa": 1.5}


@pytest.mark.parametrize("kind", ["lumped", "dumbbell"])
@pytest.mark.parametrize("over", [FAST_SPIN, SOFT, {"tether.alphadot0_rad_s": -0.3}])
def test_a_spin_too_fast_for_the_tether_is_a_scenario_error_naming_the_keys(kind, over):
    scn = load_scenario("paper_table1", {"model.kind": kind, **over})
    with pytest.raises(ScenarioError) as exc:
        make_model(scn).initial_state()
    msg = str(exc.value)
    assert "too fast for the tether to hold" in msg
    assert "tether.alphadot0_rad_s" in msg and "tether.youngs_modulus_GPa" in msg and "rad/s" in msg
    # the limit quoted is the dumbbell's exact one sqrt(EA / (L m*)), which the spin exceeds
    tet = scn.tether
    m_star = db.mass_properties(tet.length_m, make_model(scn.replace(**{"model.kind": "dumbbell"})).p)[5]
    w_max = math.sqrt(tet.axial_stiffness_N / (tet.length_m * m_star))
    assert f"{w_max:.4g}" in msg
    # an unstretched start of the same tether is a legal run start
    make_model(scn.replace(**{"tether.initial_stretch": "unstretched"})).initial_state()


@pytest.mark.parametrize("kind", ["lumped", "dumbbell"])
def test_cli_and_gym_make_report_it(kind, capsys):
    rc = main(["simulate", "paper_table1", "--set", f"model.kind={kind}", "--set", "tether.alphadot0_rad_s=0.2",
               "--json"])
    err = capsys.readouterr().err
    assert rc == 2 and "too fast" in err and "Traceback" not in err
    env_id = {"lumped": "TetherAerocapture-v0", "dumbbell": "TetherAerocaptureDumbbell-v0"}[kind]
    with pytest.raises(ValueError, match="too fast"):
        gym.make(env_id, scenario="paper_table1", overrides={"tether.alphadot0_rad_s": 0.2})


def test_fast_but_holdable_spins_are_solved():
    """Below the limit the equilibrium exists (the old solvers gave up on it): the dumbbell's
    stretched length balances spring, centrifugal and gravity-gradient tension; the lumped chain's
    segments satisfy the stretch law T_j / EA = (l_j - l_rest) / l_rest."""
    scn = load_scenario("paper_table1", {"model.kind": "dumbbell", "tether.alphadot0_rad_s": 0.19})
    model = make_model(scn)
    y = model.initial_state()
    l0, R, alpha, phid = y[db.I_L], y[db.I_R], y[db.I_AL], y[db.I_THD] + y[db.I_ALD]
    L = scn.tether.length_m
    mstar = db.mass_properties(L, model.p)[5]
    spring = db.spring_tension(l0, y[db.I_T], L, model.p)
    assert l0 > 1.5 * L  # beyond the old bracket
    assert spring == pytest.approx(mstar * l0 * phid**2 + db.gravity_forces(R, alpha, l0, L, model.p)[2], rel=1e-9)

    lumped = make_model(load_scenario("paper_table1", {"model.kind": "lumped", "tether.alphadot0_rad_s": 0.17}))
    y = lumped.initial_state()
    n = lumped.n
    pos = y[:3 * n].reshape(n, 3)
    seg = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    rest = lumped.rest_lengths(y)
    assert seg.sum() > 2.0 * rest.sum()
    e = (pos[-1] - pos[0]) / np.linalg.norm(pos[-1] - pos[0])
    s = np.concatenate([[0.0], np.cumsum(seg)])
    m = lumped.masses(y)
    s -= np.dot(m, s) / m.sum()
    h = np.cross(lumped._r_cm0, lumped._v_cm0)
    w = np.linalg.norm(h) / np.dot(lumped._r_cm0, lumped._r_cm0) + 0.17
    ten = lumped.equilibrium_tension(s, e, w * w, m)
    assert np.allclose(seg, rest + np.maximum(ten, 0.0) * rest / lumped.p.ea, rtol=1e-8)
