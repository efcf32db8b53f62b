"""Reel policies and the deployer through simulate (dumbbell models; the lumped model's reel is
tested in tests/physics/test_deployer.py)."""

import math

import numpy as np
import pytest

from tether_env import policies
from tether_env.physics import deployer as dep
from tether_env.scenario import load_scenario
from tether_env.simulate import make_model, simulate

SPARE = {"model.kind": "dumbbell", "deployer.total_length_km": 30.0}


def test_spec_strings():
    assert isinstance(policies.from_spec(None), policies.Passive)
    assert isinstance(policies.from_spec("passive"), policies.Passive)
    assert policies.from_spec("rate:2.5").command({}) == 2.5
    t = policies.from_spec("tension:3000")
    assert t.mode == "tension" and t.command({}) == 3000.0
    for bad in ("rate:fast", "rate:nan", "spin:3", "schedule:", "tension"):
        with pytest.raises(ValueError):
            policies.from_spec(bad)


def test_schedule_interpolates_and_validates(tmp_path):
    s = policies.Schedule.from_file("configs/policies/payout_then_reel_in.yaml")
    assert s.mode == "rate"
    assert s.command({"t_s": 30.0}) == pytest.approx(5.0)
    assert s.command({"t_s": 280.0}) == pytest.approx(-5.0)
    assert s.command({"t_s": 1e4}) == 0.0
    length = policies.Schedule("probe_altitude_km", "length_km", [[50, 25], [150, 21]], 10.0)
    assert length.command({"probe_altitude_m": 100e3, "deployed_length_m": 23e3}) == pytest.approx(0.0)
    bad = tmp_path / "bad.yaml"
    for text, fragment in (("versus: time_s\ncommand: rate_m_s\npoints: [[1, 0], [0, 1]]\n", "increase"),
                           ("versus: colour\ncommand: rate_m_s\npoints: [[0, 0]]\n", "versus"),
                           ("versus: time_s\ncommand: rate_m_s\n", "points' is missing"),
                           ("versus: time_s\ncommand: rate_m_s\npoints: [[0, 0]]\nspeed: 3\n", "unknown key")):
        bad.write_text(text)
        with pytest.raises(ValueError, match=fragment):
            policies.Schedule.from_file(bad)


def test_passive_is_the_paper_case():
    a = simulate("paper_calibrated", {"model.kind": "rigid"}).summary
    b = simulate("paper_calibrated", {"model.kind": "rigid"}, policy="rate:0").summary
    assert a["e_final"] == b["e_final"] and a["tether_length_final_km"] == pytest.approx(21.046)
    assert a["max_reel_speed_m_s"] == 0.0 and a["deployer_work_J"] == 0.0 and a["policy"] == "passive"


@pytest.mark.parametrize("kind", ["rigid", "dumbbell"])
def test_commands_are_clipped_and_limits_never_exceeded(kind):
    scn = load_scenario("paper_calibrated", {**SPARE, "model.kind": kind})
    out = simulate(scn, policy="rate:100")
    s, series = out.summary, out.series
    assert s["commands_clipped"] > 0
    assert np.all(series["command"] <= scn.deployer.max_speed_m_s)
    assert np.max(np.abs(series["reel_speed_m_s"])) <= scn.deployer.max_speed_m_s + 1e-9
    assert np.max(series["deployed_length_m"]) <= 30e3
    assert s["tether_length_final_km"] == pytest.approx(30.0)
    reel_in = simulate(scn, policy="rate:-100").series
    assert np.min(reel_in["deployed_length_m"]) >= 2e3 - 1e-9


def test_reel_acceleration_is_limited():
    scn = load_scenario("paper_calibrated", SPARE)
    s = simulate(scn, policy="rate:20").series
    acc = np.diff(s["reel_speed_m_s"]) / np.diff(s["t_s"])
    assert np.max(np.abs(acc)) <= scn.deployer.max_acceleration_m_s2 * (1 + 1e-9)


def test_nan_commands_raise():
    model = make_model(load_scenario("paper_calibrated", SPARE))
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="finite"):
            model.set_command("rate", bad)
        with pytest.raises(ValueError, match="finite"):
            dep.clip_command(bad, -1.0, 1.0)
    with pytest.raises(ValueError, match="mode"):
        model.set_command("torque", 1.0)


def test_tension_mode_pays_out_above_and_reels_in_below_the_setpoint():
    """Tension mode: the reel pays out while the tether pulls harder than the command and reels in
    while it pulls less. Before the pass the spin tension is ~2.6 kN: a 2 kN command pays tether out
    (and the tension falls toward it, spin tension ~ 1/l^3 at constant angular momentum), a 3.5 kN
    command reels it in."""
    scn = load_scenario("paper_calibrated", SPARE)
    low = simulate(scn, policy="tension:2000").series
    high = simulate(scn, policy="tension:3500").series
    before, before_h = low["t_s"] < 150, high["t_s"] < 150
    assert np.all(low["reel_speed_m_s"][before] >= 0) and low["deployed_length_m"][before][-1] > 21100
    assert np.all(high["reel_speed_m_s"][before_h] <= 0) and high["deployed_length_m"][before_h][-1] < 21000
    err = np.abs(low["tension_reel_N"][before] - 2000.0)
    assert err[-1] < err[0]


def test_dumbbell_mass_is_conserved_while_reeling():
    from tether_env.physics import dumbbell as db

    model = make_model(load_scenario("paper_calibrated", SPARE))
    for L in (2e3, 21046.0, 25e3, 30e3):
        m1, m2, mt = db.mass_properties(L, model.p)[:3]
        assert m1 + m2 + mt == pytest.approx(model.p.m, rel=1e-15)


def test_dumbbell_reeling_changes_e_in_the_expected_direction():
    """Reeling in shortens the tether, which shifts the spin phase at periapsis here and captures
    deeper; paying out does the opposite. Recorded as the qualitative baseline the lumped model must
    share (tests/physics/test_deployer.py)."""
    base = simulate("paper_calibrated", SPARE).summary["e_final"]
    reel_in = simulate("paper_calibrated", SPARE, policy="rate:-5").summary["e_final"]
    pay_out = simulate("paper_calibrated", SPARE, policy="rate:5").summary["e_final"]
    assert reel_in < base < pay_out


def test_simulate_asks_a_constant_policy_once_and_records_it_every_step():
    """A policy marked ``constant`` (passive, rate:, tension:) is asked at t = 0 only; the recorded
    command column and the clipped count are those of asking it at every control step."""
    from tether_env import policies
    from tether_env.simulate import simulate

    class Counting(policies.ConstantRate):
        calls = 0
        constant = True  # said explicitly: a subclass with its own command() is not constant by default

        def command(self, measurements):
            Counting.calls += 1
            return super().command(measurements)

    class Asked(policies.ConstantRate):
        def command(self, measurements):  # its own command(): asked every control step
            return super().command(measurements)

    over = {"model.kind": "lumped", "run.max_time_s": 60.0}
    a = simulate("control_benchmark", overrides=over, policy=Counting(100.0))  # clipped to 20 m/s
    b = simulate("control_benchmark", overrides=over, policy=Asked(100.0))
    assert Counting.calls == 1
    assert np.array_equal(a.series["command"], b.series["command"])
    assert a.summary["commands_clipped"] == b.summary["commands_clipped"] > 1
    assert a.summary["e_final"] == b.summary["e_final"]
    assert not Asked.constant and policies.ConstantRate.constant and policies.Passive.constant
