"""The drag-scheduled policy (agents/scheduled.py): the prefix, the pick at the sensing time, the
table's lookup, the fit's leave-one-out choice, and clear errors for a bad file."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from agents.design.fit_scheduled import fit
from agents.policies.scheduled import DragScheduled
from tether_env.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]

FAMILY = [[[150.0, 0.0], [200.0, 40.0]], [[150.0, 0.0], [200.0, 25.0]], [[300.0, 0.0], [350.0, 25.0]]]
TABLE = [[math.log(1000.0), 0], [math.log(4000.0), 1], [math.log(6000.0), 2]]


def _m(t, e, tension=0.0):
    return {"t_s": t, "specific_energy_J_kg": e, "tension_reel_N": tension}


@pytest.fixture
def scn():
    return load_scenario("control_benchmark_v1")


def test_prefix_then_the_tabulated_member(scn):
    pol = DragScheduled(FAMILY, TABLE)
    pol.reset(scn)
    assert pol.command(_m(0.0, 1e6)) == 0.0
    assert pol.command(_m(149.0, 1e6 - 3000.0)) == 0.0  # still the prefix: nothing picked
    # 4500 J/kg lost at 150 s: between the second and third entries -> member 1 (150 s, 25 m/s)
    assert pol.command(_m(150.0, 1e6 - 4500.0)) == 0.0  # its ramp starts now
    assert pol.member == 1
    assert pol.command(_m(175.0, 0.0)) == pytest.approx(12.5)  # the pick is held whatever follows
    assert pol.command(_m(400.0, 0.0)) == pytest.approx(25.0)


@pytest.mark.parametrize(("lost", "member"), [(10.0, 0), (1000.0, 0), (3999.0, 0), (4000.0, 1), (5999.0, 1),
                                              (6000.0, 2), (1e9, 2)])
def test_lookup_takes_the_entry_at_or_below_the_reading(lost, member):
    assert DragScheduled(FAMILY, TABLE).pick(lost) == member


def test_the_limiter_pays_out_above_its_fraction(scn):
    pol = DragScheduled(FAMILY, TABLE, limiter_fraction=0.9, limiter_gain_m_s=100.0)
    pol.reset(scn)
    t_lim = 0.9 * scn.mission.tension_limit_fraction * scn.tether.strength_N
    assert pol.command(_m(0.0, 0.0, 0.99 * t_lim)) == 0.0
    assert pol.command(_m(1.0, 0.0, 1.1 * t_lim)) == pytest.approx(10.0)


def test_fit_recovers_a_separable_table():
    """Seeds whose reading is below 3000 J/kg fly only member 0, above only member 2: the fitted
    table picks 0 low and 2 high, and leave-one-out gets every seed."""
    lost = np.r_[np.linspace(1000.0, 2500.0, 10), np.linspace(3500.0, 6000.0, 10)]
    F = np.zeros((20, 3), dtype=bool)
    F[:10, 0] = True
    F[10:, 2] = True
    fitted = fit({"energy_lost_J_kg": lost.tolist(), "feasible": F.tolist(), "violation": (~F * 0.5).tolist()})
    pol = DragScheduled(FAMILY, fitted["table"])
    assert [pol.pick(x) for x in lost] == [0] * 10 + [2] * 10
    assert fitted["loo_best"] == 20 and fitted["any_member"] == 20 and fitted["best_single"] == 10


@pytest.mark.parametrize(("kw", "match"), [
    (dict(family=[[[100.0, 0.0], [150.0, 25.0]]], table=[[0.0, 0]]), "sense_time_s"),
    (dict(family=[[[150.0, 0.0]]], table=[[0.0, 0]]), "points"),
    (dict(family=FAMILY, table=[[1.0, 0], [0.5, 1]]), "increase"),
    (dict(family=FAMILY, table=[[0.0, 3]]), "member indices"),
    (dict(family=FAMILY, table=TABLE, limiter_fraction=0.0), "limiter_fraction"),
])
def test_bad_parameters_are_named(kw, match):
    with pytest.raises(ValueError, match=match):
        DragScheduled(**kw)


def test_bad_file_names_the_key(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("family: [[[150.0, 0.0], [200.0, 25.0]]]\ntable: [[0.0, 0]]\nsense_time: 150\n")
    with pytest.raises(ValueError, match="unknown key 'sense_time'"):
        DragScheduled.from_file(path)
    with pytest.raises(ValueError, match="no such parameter file"):
        DragScheduled.from_file(tmp_path / "missing.yaml")


def test_the_shipped_table_is_the_fit_of_its_stored_study():
    """configs/policies/scheduled_v1.yaml is what agents.policies.scheduled's fit makes of the study stored
    beside it (training seeds 0-59): the table is reproducible without re-flying the family."""
    import json

    result = json.loads((ROOT / "configs/policies/scheduled_v1_study.json").read_text())
    shipped = DragScheduled.from_file(ROOT / "configs/policies/scheduled_v1.yaml")
    fitted = fit(result)
    assert np.allclose(shipped.table, np.round(np.asarray(fitted["table"], dtype=float), 5), rtol=0, atol=0)
    assert [p.tolist() for p in shipped.family] == result["family"]
    assert fitted["loo_best"] == 43 and fitted["n"] == 60


def test_robust_score_orders_infeasible_above_feasible_and_feasible_by_smallest_margin():
    from agents.design.fit_scheduled import MARGIN_SCALES, robust_score

    bad = {"feasible": False, "violation": 0.02}
    near = {"feasible": True, "violation": 0.0, "margin_tension": 0.01, "margin_apoapsis": 0.6, "margin_temperature": 0.05}
    far = {**near, "margin_tension": 0.04}
    assert robust_score(bad) == 0.02
    assert robust_score(near) == -0.01 / MARGIN_SCALES["margin_tension"]
    assert robust_score(far) < robust_score(near) < 0.0 < robust_score(bad)


@pytest.mark.slow
def test_a_per_seed_late_optimum_holds_until_the_sensing_time_and_flies_as_a_family_member():
    """optimum_members: the member starts at (sense time, 0 m/s), so DragScheduled accepts it, and
    flown back through the study (extend_study) it is what the search found on its own seed."""
    from agents.design.fit_scheduled import extend_study, optimum_members, study

    opt = optimum_members([3], 150.0, budget=21, progress=False)[0]  # the structured starts only
    assert opt["member"][0] == [150.0, 0.0] and opt["episodes"] == 21
    DragScheduled([opt["member"]], [[0.0, 0]], sense_time_s=150.0)
    base = study([3, 4], [[[150.0, 0.0], [200.0, 25.0]]], 150.0, progress=False)
    ext = extend_study(base, [opt["member"]], progress=False)
    assert len(ext["family"]) == 2 and ext["family"][1] == opt["member"]
    assert ext["feasible"][0][1] == opt["feasible"]
    assert ext["feasible"][0][0] == base["feasible"][0][0]


def test_the_shipped_late_optimum_schedule_is_the_best_member_of_its_stored_study(tmp_path):
    """configs/policies/open_loop_v1_late_optimum.yaml is the member of the stored optima study flown
    within limits on the most training seeds, written as a schedule that holds until its first point."""
    import json

    from agents.design.fit_scheduled import best_member, write_best_member
    from tether_env.policies import Schedule

    result = json.loads((ROOT / "configs/policies/scheduled_optima_study.json").read_text())
    j, k = best_member(result)
    F = np.asarray(result["feasible"])
    assert k == F[:, j].sum() == F.sum(axis=0).max() == 42 and F.any(axis=1).sum() == 51
    assert len(result["optima"]) == 60 and j >= 60  # an optimum, not a hand-made member
    shipped = Schedule.from_file(ROOT / "configs/policies/open_loop_v1_late_optimum.yaml")
    pts = np.asarray(result["family"][j])
    assert np.array_equal(shipped.x[-len(pts):], pts[:, 0]) and np.array_equal(shipped.values[-len(pts):], pts[:, 1])
    assert np.all(shipped.values[:-len(pts)] == 0.0)
    write_best_member(tmp_path / "b.yaml", result, ["--x"])
    again = Schedule.from_file(tmp_path / "b.yaml")
    assert np.array_equal(again.x, shipped.x) and np.array_equal(again.values, shipped.values)


@pytest.mark.parametrize("args, match", [
    (["--optima-budget", "5", "--out", "t.yaml"], "--out would be ignored"),
    (["--optima-budget", "0"], "--optima-budget: 0 must be >= 1"),
    (["--optima-budget", "5", "--sense-time-s", "nan"], "--sense-time-s: nan must lie in"),
    (["--optima-budget", "5", "--sense-time-s", "151"], "must lie in \\[0, 150\\]"),
])
def test_optima_only_refuses_what_it_would_ignore_or_cannot_do(tmp_path, capsys, args, match):
    """--optima-only: bad flags end in a usage error naming the flag before any episode is flown."""
    from agents.design.fit_scheduled import main

    with pytest.raises(SystemExit) as exc:
        main(["--optima-only", str(tmp_path / "o.json"), *args])
    assert exc.value.code == 2
    assert re.search(match, capsys.readouterr().err)


def test_optima_only_refuses_a_directory(tmp_path, capsys):
    from agents.design.fit_scheduled import main

    with pytest.raises(SystemExit):
        main(["--optima-only", str(tmp_path), "--optima-budget", "5"])
    assert "is a directory" in capsys.readouterr().err
