"""Benchmark v1 (configs/scenarios/control_benchmark_v1.yaml): its constraint does not depend on the
integrator step, and the ceiling tool's search is deterministic and finds what it should.

The working tension limit is what a policy is scored on. Two things can make it depend on the
integrator step: RK4 near its stability limit damps the tether's highest axial modes and
under-reads the peaks, and a tension read only at the control steps misses the spikes between
them (by up to 6 % on the ceiling's optima: the limit is checked on every integration step's
tension, ``info["tension_peak_N"]``). At v1's step (integrator.step_fraction 0.125) the
environment's peak tension must be within 0.5 % of the converged value (step_fraction 0.03125) on
the kinds of schedules the benchmark is about: passive, the best single schedule's shape (hold,
then ramp to a pay-out), pay out then reel in through the pulse, reel reversals at the
acceleration limit, and the per-seed optima of the committed ceiling that sit closest to the limit."""

from __future__ import annotations

import numpy as np
import pytest

from agents.evaluation.ceiling import BatchFlyer, optimize_seed, structured_starts
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.open_loop import fly

V = 50.0  # the v1 reel's top speed, m/s
SCHEDULES = {
    "passive": ((0.0, 0.0),),
    "hold_then_pay_out": ((0.0, 0.0), (150.0, 0.0), (200.0, 25.0), (1200.0, 25.0)),
    # the shape of the optima that read 1.8 % low at step_fraction 0.25: hold, then full pay-out
    "hold_then_full_pay_out": ((0.0, 0.0), (150.0, 0.0), (200.0, V), (1200.0, V)),
    "pay_out_then_reel_in": ((0.0, 0.0), (150.0, 0.0), (200.0, V), (260.0, V), (300.0, -V), (400.0, -V),
                             (420.0, 0.0), (1200.0, 0.0)),
    # commanded reversals every 20 s through the pulse: the reel runs at its 0.5 m/s^2 limit throughout
    "reversals": tuple((float(t), (V if (t // 20) % 2 == 0 else -V) if 150 <= t <= 400 else 0.0)
                       for t in range(0, 1201, 10)),
}


FINE = 0.03125  # the converged step fraction (0.0625 and 0.03125 agree to ~0.1 %)


@pytest.fixture(scope="module")
def envs():
    return (TetherAerocaptureEnv(scenario="control_benchmark_v1"),
            TetherAerocaptureEnv(scenario="control_benchmark_v1", overrides={"integrator.step_fraction": FINE}))


def test_v1_steps_at_the_converged_step(envs):
    env, fine = envs
    assert env.unwrapped.cfg.scenario.integrator.step_fraction == 0.125
    assert fine.unwrapped.cfg.n_substeps > 3.6 * env.unwrapped.cfg.n_substeps  # 236 against 59 substeps


def test_the_limits_see_every_integration_step():
    """The control step's tension peak (``info["tension_peak_N"]``, what the working limit and the
    snap check read) is the largest tension at any integration step of the control step (the window
    (t_k, t_k+1]): the same pass flown with one integration step per control step reads, as the
    largest of its end-of-step tensions over those substeps, the same number."""
    # the every-stage thermal scheme: the multirate one closes its macro step at each call's end, so
    # one call of n steps and n calls of one step differ in the temperatures' rounding (~1e-9)
    every = {"integrator.thermal_dt_s": None}
    coarse = TetherAerocaptureEnv(scenario="control_benchmark_v1", overrides=every)
    n = coarse.unwrapped.cfg.n_substeps
    fine = TetherAerocaptureEnv(scenario="control_benchmark_v1", ctrl_dt_s=coarse.unwrapped.cfg.sim_dt_s,
                                overrides=every)
    assert fine.unwrapped.cfg.n_substeps == 1
    coarse.reset(seed=0)
    fine.reset(seed=0)
    zero_c, zero_f = coarse.unwrapped.command_to_action(0.0), fine.unwrapped.command_to_action(0.0)
    spread = []
    for _ in range(200):  # through the start of the drag pulse
        _, _, _, _, ic = coarse.step(zero_c)
        samples = []
        for _ in range(n):
            _, _, _, _, fi = fine.step(zero_f)
            samples.append(fi["tension_max_N"])
            assert fi["tension_peak_N"] == fi["tension_max_N"]  # one step: its end is its only sample
        assert ic["tension_peak_N"] == pytest.approx(max(samples), rel=1e-9)
        assert ic["tension_peak_N"] >= ic["tension_max_N"]
        spread.append(max(samples) - ic["tension_max_N"])
    assert max(spread) > 0.0  # the peak is not merely the end-of-step value


@pytest.mark.parametrize("name", list(SCHEDULES))
def test_peak_tension_is_converged_at_the_default_step(envs, name):
    env, fine = envs
    a, b = fly(env, SCHEDULES[name]), fly(fine, SCHEDULES[name])
    assert abs(a["max_tension_N"] / b["max_tension_N"] - 1.0) < 5e-3, (a["max_tension_N"], b["max_tension_N"])
    assert a["outcome"] == b["outcome"]
    assert abs(a["eccentricity"] - b["eccentricity"]) < 1e-4


def test_the_committed_optima_closest_to_the_limit_are_converged(envs):
    """The per-seed optima of the committed ceiling with the smallest tension margins (the ones an
    optimiser pushed onto the limit) read the same peak at the fine step, within 0.5 %."""
    import json

    from agents.evaluation.evaluate import ceiling_file

    rows = json.loads(ceiling_file("control_benchmark_v1", "nominal", "lumped").read_text())["rows"]
    picks = sorted((r for r in rows if r["feasible"]), key=lambda r: r["best"]["margin_tension"])[:3]
    fine = TetherAerocaptureEnv(scenario="control_benchmark_v1", dispersions="nominal",
                                overrides={"integrator.step_fraction": FINE})
    for r in picks:
        sched = tuple((float(t), float(v)) for t, v in r["schedule_knots_m_s"])
        b = fly(fine, sched, seed=r["seed"])
        assert abs(r["best"]["max_tension_N"] / b["max_tension_N"] - 1.0) < 5e-3, (r["seed"], b["max_tension_N"])


def test_the_project_default_step_would_not_be_converged():
    """Why v1 sets the step: at the project default (0.75, capped at 0.1 s) the hold-then-pay-out
    schedule's peak reads more than 0.5 % low against the converged value (at 0.25, 0.8 %)."""
    coarse = TetherAerocaptureEnv(scenario="control_benchmark_v1", overrides={"integrator.step_fraction": 0.75})
    fine = TetherAerocaptureEnv(scenario="control_benchmark_v1", overrides={"integrator.step_fraction": FINE})
    s = SCHEDULES["hold_then_pay_out"]
    assert fly(coarse, s)["max_tension_N"] < 0.995 * fly(fine, s)["max_tension_N"]


def test_batch_flyer_lanes_equal_single_episodes(envs):
    """A lane of the ceiling's batch equals the single environment flown with the same schedule and seed."""
    env, _ = envs
    flyer = BatchFlyer("control_benchmark_v1", "nominal")
    X = structured_starts(V)[[0, 14]]  # hold; hold then ramp to 0.5 of the top speed
    seed = 1_000_000_003
    res = flyer.fly(X, [seed, seed])
    knots = np.arange(0.0, 451.0, 50.0)
    single = TetherAerocaptureEnv(scenario="control_benchmark_v1", dispersions="nominal")
    for x, r in zip(X, res, strict=True):
        sched = tuple((float(t), float(v * V)) for t, v in zip(knots, x, strict=True))
        s = fly(single, sched, seed=seed)
        assert r["outcome"] == s["outcome"] and r["eccentricity"] == s["eccentricity"]
        assert r["max_tension_N"] == s["max_tension_N"] and r["feasible"] == (s["success"] and s["total_cost"] == 0)


@pytest.mark.slow
def test_ceiling_search_is_deterministic_and_classifies_a_thin_atmosphere():
    """The same seed and budget give the same result; a draw with a very thin atmosphere escapes
    however the reel is flown, and is called so."""
    flyer = BatchFlyer("control_benchmark_v1", "none", overrides={"atmosphere.density_scale": 0.4})
    a = optimize_seed(flyer, 7, budget=36, verify_step_fraction=None)
    b = optimize_seed(flyer, 7, budget=36, verify_step_fraction=None)
    assert {k: v for k, v in a.items() if k != "wall_s"} == {k: v for k, v in b.items() if k != "wall_s"}
    assert not a["feasible"] and a["reason"] == "escapes_however_flown" and a["episodes"] == 36


def test_the_committed_ceiling_still_holds():
    """configs/ceiling/ records, per evaluation seed, the best schedule found with the draw known. If
    the physics or the benchmark changes, those results go stale: re-flying a few recorded optima
    must reproduce their recorded peak tension and verdict exactly (else rerun agents.ceiling)."""
    import json

    from agents.evaluation.evaluate import ceiling_file

    path = ceiling_file("control_benchmark_v1", "nominal", "lumped")
    rows = json.loads(path.read_text())["rows"]
    picks = [r for r in rows if r["feasible"]][:2] + [r for r in rows if not r["feasible"]][:1]
    flyer = BatchFlyer("control_benchmark_v1", "nominal")
    X = np.array([[v / V for _, v in r["schedule_knots_m_s"]] for r in picks])
    res = flyer.fly(X, [r["seed"] for r in picks])
    for r, got in zip(picks, res, strict=True):
        assert got["feasible"] == r["feasible"], r["seed"]
        assert got["max_tension_N"] == pytest.approx(r["best"]["max_tension_N"], rel=1e-9), r["seed"]


@pytest.mark.slow
def test_a_warm_start_that_holds_ends_the_search_and_one_that_fails_changes_nothing():
    """``--warm-start``: a recorded schedule still within limits costs one episode; one that is not
    only adds itself to the candidates (the search and its answer are otherwise the same)."""
    flyer = BatchFlyer("control_benchmark_v1", "none")
    cold = optimize_seed(flyer, 7, budget=36, verify_step_fraction=None)
    assert cold["feasible"]
    held = optimize_seed(flyer, 7, budget=36, verify_step_fraction=None, warm=np.zeros(10))
    assert held["feasible"] and held["episodes"] == 1
    failing = optimize_seed(flyer, 7, budget=36, verify_step_fraction=None, warm=np.full(10, -1.0))
    assert failing["episodes"] == cold["episodes"] + 1
    assert failing["schedule_knots_m_s"] == cold["schedule_knots_m_s"] and failing["best"] == cold["best"]
    # on a draw no start flies within limits, the warm episode is not taken from the search's budget
    thin = BatchFlyer("control_benchmark_v1", "none", overrides={"atmosphere.density_scale": 0.4})
    a = optimize_seed(thin, 7, budget=36, verify_step_fraction=None, warm=np.full(10, -1.0))
    assert not a["feasible"] and a["episodes"] == 37


def test_v0_keeps_its_end_of_step_tension_check():
    """v0 (control_benchmark, ``mission.tension_check: control_step``) reads the tension at the
    control steps' ends, as it always did; v1 reads the peak over the step."""
    v0 = TetherAerocaptureEnv(scenario="control_benchmark")
    v1 = TetherAerocaptureEnv(scenario="control_benchmark_v1")
    assert v0.unwrapped.cfg.limits.tension_check == "control_step" and v1.unwrapped.cfg.limits.tension_check == "peak"
    v0.reset(seed=0)
    v1.reset(seed=0)
    a0, a1 = v0.unwrapped.command_to_action(0.0), v1.unwrapped.command_to_action(0.0)
    above = 0
    for _ in range(260):
        _, _, _, _, i0 = v0.step(a0)
        _, _, _, _, i1 = v1.step(a1)
        assert i0["tension_peak_N"] == i0["tension_max_N"]
        assert i1["tension_peak_N"] >= i1["tension_max_N"]
        above += i1["tension_peak_N"] > i1["tension_max_N"]
    assert above > 0


def test_a_stale_ceiling_file_is_refused(tmp_path):
    """A ceiling computed for another version of the benchmark (another density width, tension check
    or scenario key) would compare policies with feasibility on other draws: agents.evaluation.evaluate refuses it."""
    import json

    from agents.evaluation.ceiling import benchmark_fingerprint
    from agents.evaluation.evaluate import ceiling_file, check_ceiling

    path = ceiling_file("control_benchmark_v1", "nominal", "lumped")
    check_ceiling(path, "control_benchmark_v1", "nominal", "lumped")  # the committed file is current
    data = json.loads(path.read_text())
    assert data["summary"]["fingerprint"] == benchmark_fingerprint("control_benchmark_v1", "nominal", "lumped")
    data["summary"]["fingerprint"] = "0" * 64
    stale = tmp_path / "stale.json"
    stale.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="another version"):
        check_ceiling(stale, "control_benchmark_v1", "nominal", "lumped")
    assert benchmark_fingerprint("control_benchmark_v1", "hard", "lumped") != data["summary"]["fingerprint"]


@pytest.mark.slow
def test_revalidate_restamps_only_when_no_verdict_changes(tmp_path):
    """agents.ceiling --revalidate: a file whose recorded schedules keep their verdicts under the
    benchmark as it is gets the current fingerprint, snapshot, fine-step re-check and a record; one
    where a verdict would change (a feasible seed recorded as infeasible), a draw differs, or a key
    outside integrator.* changed is left as it was, with the reason named."""
    import copy
    import json

    from agents.common import benchmark_fingerprint, benchmark_snapshot
    from agents.evaluation.ceiling import revalidate
    from agents.evaluation.evaluate import ceiling_file

    data = json.loads(ceiling_file("control_benchmark_v1", "nominal", "lumped").read_text())
    feasible = [r for r in data["rows"] if r["feasible"]][:2]
    infeasible = [r for r in data["rows"] if not r["feasible"]][:1]
    data["rows"] = feasible + infeasible
    data["summary"]["fingerprint"] = "stale"
    snap = benchmark_snapshot("control_benchmark_v1", "nominal", "lumped")
    data["summary"]["benchmark"] = copy.deepcopy(snap)
    data["summary"]["benchmark"]["scenario"]["integrator"]["thermal_dt_s"] = None  # a numerics change: allowed
    good = tmp_path / "good.json"
    good.write_text(json.dumps(data))
    rec = revalidate(good, "test")
    out = json.loads(good.read_text())
    assert out["summary"]["fingerprint"] == benchmark_fingerprint("control_benchmark_v1", "nominal", "lumped")
    assert out["summary"]["benchmark"] == snap
    assert out["summary"]["revalidations"][-1]["previous_fingerprint"] == "stale"
    assert rec["changed_keys"] == ["scenario.integrator.thermal_dt_s"]
    assert rec["verdicts_changed"] == 0 and rec["seeds"] == 3 and rec["infeasible_smallest_violation"] > 0.0
    assert rec["fine_step_check"]["n"] == 2 and out["rows"][0]["fine_step"]["step_fraction"] == 0.03125
    lo, hi = rec["peak_tension_ratio_range"]
    assert 0.999 < lo <= hi < 1.001

    def refused(mutate, match):
        bad_data = copy.deepcopy(data)
        mutate(bad_data)
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps(bad_data))
        before = bad.read_text()
        with pytest.raises(ValueError, match=match):
            revalidate(bad, "test")
        assert bad.read_text() == before

    seed0 = str(data["rows"][0]["seed"])
    refused(lambda d: d["rows"][0].update(feasible=False), seed0)
    refused(lambda d: d["rows"][0]["dispersion"].update({"atmosphere.density_scale": 1.0}), "other dispersions")
    refused(lambda d: d["summary"]["benchmark"]["scenario"]["mission"].update(tension_limit_fraction=0.8),
            "mission.tension_limit_fraction")


@pytest.mark.slow
def test_the_held_ceiling_never_flies_the_reel_before_its_hold_time():
    """``--hold-until-s``: every schedule the search tries is zero at the knots up to the hold time
    (the structured starts zeroed, CMA-ES on the free knots), its row says so, a warm schedule that
    does not hold is not flown, and a hold that is not a knot time is refused with the allowed ones."""
    from agents.evaluation.ceiling import held_knots

    thin = BatchFlyer("control_benchmark_v1", "none", overrides={"atmosphere.density_scale": 0.4})
    flown = []
    real = thin.fly

    def spy(X, seeds, lane_overrides=None):
        flown.append(np.array(X))
        return real(X, seeds, lane_overrides)

    thin.fly = spy
    row = optimize_seed(thin, 7, budget=48, verify_step_fraction=None, warm=np.full(10, 0.5), hold_until_s=150.0)
    X = np.concatenate(flown)
    assert held_knots(150.0) == 4 and np.all(X[:, :4] == 0.0) and np.any(X[:, 4:] != 0.0)
    assert len(X) == row["episodes"] > 24 - 10  # the zeroed starts, deduplicated, then CMA-ES generations
    assert row.get("warm_ignored") and all(v == 0.0 for t, v in row["schedule_knots_m_s"] if t <= 150.0)
    assert not row["feasible"] and row["reason"] == "escapes_however_flown"
    assert held_knots(0.0) == 0
    for bad in (120.0, 450.0, -50.0, float("nan")):
        with pytest.raises(ValueError, match="hold_until_s: .* a knot time before the last"):
            held_knots(bad)


def test_the_committed_held_ceiling_holds_the_reel_and_still_holds():
    """configs/ceiling/...-held150.json (``agents.ceiling --hold-until-s 150``): every recorded
    schedule is zero at the knots up to 150 s, the file is for the benchmark as it is, a few feasible
    optima re-fly to their recorded peak tension, and no seed is feasible held that the free
    ceiling calls infeasible (a held schedule is a schedule)."""
    import json

    from agents.evaluation.evaluate import ceiling_file, ceiling_hold_s, check_ceiling, held_ceiling_file

    path = held_ceiling_file("control_benchmark_v1", "nominal", "lumped")
    check_ceiling(path, "control_benchmark_v1", "nominal", "lumped")
    assert ceiling_hold_s(path) == 150.0
    rows = json.loads(path.read_text())["rows"]
    free = {r["seed"]: r["feasible"] for r in json.loads(ceiling_file("control_benchmark_v1", "nominal",
                                                                      "lumped").read_text())["rows"]}
    assert len(rows) == 200 and all(free[r["seed"]] for r in rows if r["feasible"])
    assert all(v == 0.0 for r in rows for t, v in r["schedule_knots_m_s"] if t <= 150.0)
    picks = [r for r in rows if r["feasible"]][:2]
    X = np.array([[v / V for _, v in r["schedule_knots_m_s"]] for r in picks])
    res = BatchFlyer("control_benchmark_v1", "nominal").fly(X, [r["seed"] for r in picks])
    for r, got in zip(picks, res, strict=True):
        assert got["feasible"] and got["max_tension_N"] == pytest.approx(r["best"]["max_tension_N"], rel=1e-9)
