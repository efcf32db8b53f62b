"""Reliability of the scenario layer, the CLI and the studies: every item's reproduction
from the issue, now with the right behaviour. The env items are in tests/envs/test_reliability_env.py,
the physics items in tests/physics/test_reliability_physics.py, the fuzz test in tests/test_fuzz_cli.py."""

import csv
import importlib
import json
import math
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import run_cli, strict_json

from tether_env import studies
from tether_env.policies import Schedule
from tether_env.scenario import SCENARIO_DIR, ScenarioError, load_scenario
from tether_env.simulate import RecordingSizeWarning, dumps_json, expected_pass_time_s, simulate

FAST = ["model.kind=rigid", "model.n_elements=5"]
ROOT = Path(__file__).resolve().parents[1]
simulate_mod = importlib.import_module("tether_env.simulate")  # the module (tether_env.simulate is also the function)






# --- studies never lose finished work -----------------------------------------------------------------
def test_sweep_records_failed_points_as_rows_and_keeps_the_others(tmp_path, capsys):
    """A grid point whose start cannot be built (a spin too fast for the tether) is a row with its
    error; the other points still run and every row is in the CSV."""
    rc, out, err = run_cli(capsys, ["sweep", "paper_calibrated", "--param", "tether.alphadot0_rad_s=-0.017:0.3:2",
                                 "--executor", "serial", "--out", str(tmp_path), "--json",
                                 "--set", "model.kind=dumbbell", "--set", "model.n_elements=5"])
    assert rc == 0, err
    rows = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    assert [r["tether.alphadot0_rad_s"] for r in rows] == ["-0.017", "0.3"]
    assert rows[0]["outcome"] in ("captured", "escaped") and rows[0]["error"] == ""
    assert rows[1]["outcome"] == "invalid" and "too fast" in rows[1]["error"]
    assert "tether.alphadot0_rad_s" in rows[1]["error"]
    assert len(strict_json(out)) == 2


def test_sweep_checks_out_before_running(tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")

    def never(*a, **k):
        raise AssertionError("simulated before checking --out")

    monkeypatch.setattr(simulate_mod, "simulate", never)
    rc, _, err = run_cli(capsys, ["sweep", "paper_calibrated", "--param", "approach.initial_radius_km=3650:3660:3",
                               "--executor", "serial", "--out", str(blocker / "sub"), *sum([["--set", s] for s in FAST], [])])
    assert rc == 2 and "--out" in err and "Traceback" not in err


def test_simulate_and_evaluate_check_out_before_computing(tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")

    def never(*a, **k):
        raise AssertionError("computed before checking --out")

    monkeypatch.setattr(simulate_mod, "simulate", never)
    rc, _, err = run_cli(capsys, ["simulate", "paper_calibrated", "--out", str(blocker / "sub")])
    assert rc == 2 and "--out" in err
    import agents.evaluation.evaluate as ev

    monkeypatch.setattr(ev, "evaluate", never)
    with pytest.raises(SystemExit) as exc:
        ev.main(["--policy", "passive", "--out", str(blocker / "sub"), "--episodes", "1"])
    assert exc.value.code == 2 and "--out" in capsys.readouterr().err


def test_sweep_resume_runs_only_the_missing_rows(tmp_path, monkeypatch):
    axes = ["approach.initial_radius_km=3650:3660:3"]
    path = tmp_path / "sweep.csv"
    full = studies.sweep("paper_calibrated", axes, executor="serial", overrides=FAST, csv_path=path)
    lines = path.read_text().splitlines()
    assert len(lines) == 4
    path.write_text("\n".join(lines[:3]) + "\n")  # as if interrupted after two runs
    calls = []
    real = simulate_mod.simulate

    def counting(scn, overrides=None, **kw):
        calls.append(overrides)
        return real(scn, overrides, **kw)

    monkeypatch.setattr(simulate_mod, "simulate", counting)
    resumed = studies.sweep("paper_calibrated", axes, executor="serial", overrides=FAST, csv_path=path,
                            resume=True)
    assert calls == [{"approach.initial_radius_km": 3660.0}]
    assert [r["e_final"] for r in resumed] == [r["e_final"] for r in full]
    assert len(path.read_text().splitlines()) == 4
    with pytest.raises(ValueError, match="columns"):  # another sweep's CSV is not resumed into
        studies.sweep("paper_calibrated", ["tether.alpha0_deg=279:281:2"], executor="serial", overrides=FAST,
                      csv_path=path, resume=True)


def _sweep_cmd(out, workers):
    return [sys.executable, "-m", "tether_env.cli", "sweep", "paper_calibrated",
            "--param", "approach.initial_radius_km=3650:3670:400", "--out", str(out), "--json",
            "--executor", "process" if workers > 1 else "serial", "--workers", str(workers),
            *sum([["--set", s] for s in FAST], [])]


def _wait_rows(path, n, proc, timeout=120.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.is_file() and len(path.read_text().splitlines()) > n:
            return
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.05)
    raise AssertionError("no rows appeared")


@pytest.mark.slow
@pytest.mark.parametrize("workers, signum", [(1, signal.SIGTERM), (2, signal.SIGTERM), (2, signal.SIGINT)])
def test_sigterm_keeps_finished_rows_and_stops_the_workers(tmp_path, workers, signum):
    """SIGTERM (or SIGINT) mid-sweep: the finished rows are in sweep.csv, the command says how to
    resume and exits 128 + the signal, and no pool worker is left running."""
    psutil = pytest.importorskip("psutil")
    path = tmp_path / "sweep.csv"
    # the child starts with SIGINT's default disposition: under a non-interactive shell's `cmd &` the
    # test run itself (and so, through exec, every child) has SIGINT ignored, and an ignored signal
    # stays ignored, as it should for a sweep a user started that way
    proc = subprocess.Popen(_sweep_cmd(tmp_path, workers), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        _wait_rows(path, 2, proc)
        children = psutil.Process(proc.pid).children(recursive=True)
        assert len(children) >= (workers if workers > 1 else 0)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signum, err
    assert "--resume" in err and "Traceback" not in err
    rows = list(csv.DictReader(path.open()))
    assert 2 <= len(rows) < 400 and all(r["outcome"] in ("captured", "escaped") for r in rows)
    _, alive = psutil.wait_procs(children, timeout=10)
    assert not alive, alive


# --- corridor -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("tol", ["0", "-1", "nan", "inf"])
def test_corridor_tol_must_be_positive_finite(tol, capsys):
    rc, _, err = run_cli(capsys, ["corridor", "paper_calibrated", "--range", "3650", "3670", "--tol", tol])
    assert rc == 2 and "--tol" in err and "> 0" in err


def test_corridor_api_rejects_bad_tol_and_bisection_is_bounded(monkeypatch):
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="--tol"):
            studies.corridor("paper_calibrated", "approach.initial_radius_km", 3650.0, 3670.0, tol=bad)
    calls = []

    class Fake:
        def __init__(self, r0):
            self.summary = {"captured_within_limits": 3655.0 <= r0 <= 3662.0}

    def fake(scn, overrides=None, **kw):
        calls.append(1)
        return Fake(scn.approach.initial_radius_m / 1e3)

    monkeypatch.setattr(simulate_mod, "simulate", fake)
    old = signal.signal(signal.SIGALRM, lambda *a: (_ for _ in ()).throw(TimeoutError("bisection never ends")))
    signal.alarm(60)
    try:  # a tolerance below the float spacing: the old loop never ended
        res = studies.corridor("paper_calibrated", "approach.initial_radius_km", 3650.0, 3670.0, n_scan=5,
                               tol=1e-300)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert len(calls) <= 5 + 2 * studies.MAX_BISECTIONS
    assert res.lower == pytest.approx(3655.0, abs=1e-9) and res.upper == pytest.approx(3662.0, abs=1e-9)


# --- starts below the surface, JSON, within limits ----------------------------------------------------
def test_start_inside_the_planet_is_rejected(capsys):
    with pytest.raises(ScenarioError, match="approach.initial_radius_km.*surface"):
        load_scenario("paper_table1", {"approach.eccentricity": 1.5, "approach.initial_radius_km": 3200})
    rc, _, err = run_cli(capsys, ["simulate", "paper_table1", "--set", "approach.eccentricity=1.5",
                               "--set", "approach.initial_radius_km=3200", "--json"])
    assert rc == 2 and "surface" in err and "approach.initial_radius_km" in err
    scn = load_scenario("paper_table1")
    limit = (scn.planet.radius_m + scn.tether.length_m) / 1e3
    load_scenario("paper_table1", {"approach.eccentricity": 1.5,  # just above: accepted
                                   "approach.initial_radius_km": limit + 1.0})


def test_nan_in_a_summary_is_json_null(capsys, monkeypatch):
    real = simulate_mod.simulate

    def with_nan(*a, **k):
        res = real(*a, **k)
        res.summary["e_min"] = math.nan
        res.summary["max_tension_N"] = math.inf
        return res

    monkeypatch.setattr(simulate_mod, "simulate", with_nan)
    rc, out, _ = run_cli(capsys, ["simulate", "paper_calibrated", *sum([["--set", s] for s in FAST], []), "--json"])
    assert rc == 0
    got = strict_json(out)
    assert got["e_min"] is None and got["max_tension_N"] is None and got["e_final"] is not None
    json.dumps(json.loads(dumps_json({"a": [np.float64("nan"), 1.0]})), allow_nan=False)


def test_an_impact_is_never_within_limits():
    """A strong tether on a hyperbola whose periapsis is below the surface: the pass ends in an impact
    with the tension far below the strength; that is not a pass within limits."""
    s = simulate("paper_table1", FAST + ["approach.eccentricity=1.3", "tether.ultimate_strength_GPa=1000"]).summary
    assert s["outcome"] == "impact" and s["max_tension_N"] < s["strength_N"]
    assert s["within_limits"] is False and s["captured_within_limits"] is False


# --- validation gaps ----------------------------------------------------------------------------------
def _scenario_file(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text) if isinstance(text, str) else p.write_bytes(text)
    return p


@pytest.mark.parametrize("sets, fragment", [
    (["tether.mass_kg=1" + "0" * 400], "tether.mass_kg"),
    (["planet.name=[]"], "planet.name"),
    (["planet.name={a: 1}"], "planet.name"),
])
def test_set_values_that_crashed_give_messages(sets, fragment, capsys):
    rc, _, err = run_cli(capsys, ["simulate", "paper_table1", *sum([["--set", s] for s in sets], [])])
    assert rc == 2 and fragment in err and "Traceback" not in err


@pytest.mark.parametrize("base", ["5", "[a, b]", "{x: 1}", "''"])
def test_base_must_be_a_file_name(base, tmp_path, capsys):
    p = _scenario_file(tmp_path, f"base: {base}\nrun:\n  max_time_s: 10\n")
    rc, _, err = run_cli(capsys, ["simulate", str(p)])
    assert rc == 2 and "'base'" in err and str(p) in err


def test_empty_section_plus_set_into_it(tmp_path, capsys):
    p = _scenario_file(tmp_path, f"base: {SCENARIO_DIR / 'paper_calibrated.yaml'}\ndeployer:\n")
    scn = load_scenario(p, {"deployer.max_speed_m_s": 5.0})
    assert scn.deployer.max_speed_m_s == 5.0
    assert load_scenario(p).deployer == load_scenario("paper_calibrated").deployer
    p2 = _scenario_file(tmp_path, f"base: {SCENARIO_DIR / 'paper_calibrated.yaml'}\ndeployer: 7\n", "t.yaml")
    with pytest.raises(ScenarioError, match="section 'deployer' must be a mapping"):
        load_scenario(p2, {"deployer.max_speed_m_s": 5.0})


def test_binary_yaml_names_the_file(tmp_path, capsys):
    p = _scenario_file(tmp_path, bytes(range(128, 256)) * 3, "b.yaml")
    rc, _, err = run_cli(capsys, ["simulate", str(p)])
    assert rc == 2 and str(p) in err
    rc, _, err = run_cli(capsys, ["simulate", "paper_table1", "--policy", f"schedule:{p}"])
    assert rc == 2 and str(p) in err


@pytest.mark.parametrize("body, fragment", [
    ("versus: time_s\ncommand: rate_m_s\npoints: {}\n", "'points'"),
    ("versus: [a]\ncommand: rate_m_s\npoints: [[0, 1]]\n", "'versus'"),
    ("versus: time_s\ncommand: {a: 1}\npoints: [[0, 1]]\n", "'command'"),
    ("versus: time_s\ncommand: length_km\npoints: [[0, 20]]\nlength_time_constant_s: [1, 2]\n",
     "'length_time_constant_s'"),
    ("versus: time_s\ncommand: length_km\npoints: [[0, 20]]\nlength_time_constant_s: abc\n",
     "'length_time_constant_s'"),
    ("versus: time_s\ncommand: rate_m_s\npoints: [[0, 1], [2]]\n", "'points'"),
    ("versus: time_s\ncommand: rate_m_s\npoints: [[0, 1], [2, abc]]\n", "'points'"),
    ("versus: time_s\ncommand: rate_m_s\npoints: [[0, 1], [1" + "0" * 400 + ", 2]]\n", "'points'"),
])
def test_bad_schedule_files_name_the_key_and_file(body, fragment, tmp_path, capsys):
    p = _scenario_file(tmp_path, body, "sched.yaml")
    with pytest.raises(ValueError) as exc:
        Schedule.from_file(p)
    assert fragment in str(exc.value) and str(p) in str(exc.value)
    rc, _, err = run_cli(capsys, ["simulate", "paper_table1", "--policy", f"schedule:{p}"])
    assert rc == 2 and fragment in err and "Traceback" not in err


def test_valid_schedules_still_load(tmp_path):
    p = _scenario_file(tmp_path, "versus: time_s\ncommand: rate_m_s\npoints: [[0, 1e5], [2, 3]]\n"
                                 "length_time_constant_s: 5\n", "ok.yaml")
    s = Schedule.from_file(p)
    assert list(s.values) == [1e5, 3.0] and s.tau == 5.0
    shipped = Schedule.from_file(ROOT / "configs" / "policies" / "payout_then_reel_in.yaml")
    assert len(shipped.x) >= 2


# --- simulate --out refuses a non-empty folder --------------------------------------------------------
def test_simulate_out_refuses_a_non_empty_folder_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "tension_profile.png").write_bytes(b"an earlier lumped run's plot")
    (out / "notes.txt").write_text("mine")
    sets = sum([["--set", s] for s in FAST], [])
    rc, _, err = run_cli(capsys, ["simulate", "paper_calibrated", *sets, "--out", str(out)])
    assert rc == 2 and "not empty" in err and "--overwrite" in err
    assert not (out / "summary.json").exists()
    rc, _, err = run_cli(capsys, ["simulate", "paper_calibrated", *sets, "--out", str(out), "--overwrite"])
    assert rc == 0, err
    assert not (out / "tension_profile.png").exists()  # the earlier run's file is gone
    assert (out / "notes.txt").read_text() == "mine"  # not the command's: kept
    assert strict_json((out / "summary.json").read_text())["model"] == "rigid"


# --- silent acceptance --------------------------------------------------------------------------------
def test_only_a_bare_name_falls_back_to_the_shipped_scenarios(capsys):
    rc, _, err = run_cli(capsys, ["simulate", "no/such/dir/paper_table1.yaml"])
    assert rc == 2 and "no/such/dir/paper_table1.yaml" in err
    assert load_scenario("paper_table1").source == str(SCENARIO_DIR / "paper_table1.yaml")
    assert load_scenario("paper_table1.yaml").source == str(SCENARIO_DIR / "paper_table1.yaml")


def test_duplicate_yaml_keys_are_rejected(tmp_path):
    p = _scenario_file(tmp_path, f"base: {SCENARIO_DIR / 'paper_calibrated.yaml'}\n"
                                 "run:\n  max_time_s: 10\n  max_time_s: 20\n")
    with pytest.raises(ScenarioError, match="duplicate key 'max_time_s'") as exc:
        load_scenario(p)
    assert str(p) in str(exc.value)
    p = _scenario_file(tmp_path, "versus: time_s\nversus: time_s\ncommand: rate_m_s\npoints: [[0, 1]]\n", "d.yaml")
    with pytest.raises(ValueError, match="duplicate key 'versus'"):
        Schedule.from_file(p)


def test_sweep_argument_combinations(capsys):
    sets = sum([["--set", s] for s in FAST], [])
    for argv, fragment in (
        (["--param", "approach.initial_radius_km=3650:3660:2", "--param", "approach.initial_radius_km=3650:3655:2"],
         "approach.initial_radius_km"),
        (["--samples", "3"], "--dispersions"),
        (["--dispersions", "nominal"], "--samples"),
    ):
        rc, _, err = run_cli(capsys, ["sweep", "paper_calibrated", *argv, *sets, "--executor", "serial"])
        assert rc == 2 and fragment in err, (argv, err)
    with pytest.raises(ValueError, match="once"):
        studies.sweep("paper_calibrated", ["tether.alpha0_deg=279:281:2", "tether.alpha0_deg=1:2:2"],
                      executor="serial", overrides=FAST)


# --- recorded-output guard ----------------------------------------------------------------------------
class _StopAfterFirst(Exception):
    pass


def test_small_output_step_warns_about_the_recording_size():
    from tether_env.policies import Policy

    class Stop(Policy):
        def command(self, m):
            raise _StopAfterFirst

    with pytest.warns(RecordingSizeWarning, match=r"run\.output_dt_s.*GB"):
        with pytest.raises(_StopAfterFirst):
            simulate("paper_table1", [*FAST, "run.output_dt_s=0.0001"], policy=Stop())
    with warnings.catch_warnings():
        warnings.simplefilter("error", RecordingSizeWarning)
        simulate("paper_table1", FAST)  # the shipped sampling: no warning


def test_expected_pass_time_is_close_to_a_real_pass():
    scn = load_scenario("paper_table1", FAST)
    assert expected_pass_time_s(scn) == pytest.approx(simulate(scn).summary["sim_time_s"], rel=0.25)


def test_cli_json_outputs_are_strict_json(capsys):
    sets = sum([["--set", s] for s in FAST], [])
    rc, out, _ = run_cli(capsys, ["corridor", "paper_calibrated", "--range", "3650", "3660", "--scan", "3", "--json",
                               *sets])
    assert rc == 0 and strict_json(out)["param"] == "approach.initial_radius_km"


# --- agents.evaluation.evaluate arguments -------------------------------------------------------------
@pytest.mark.parametrize("argv, fragment", [
    (["--policy", "passive", "--episodes", "-3"], "--episodes"),
    (["--policy", "passive", "--episodes", "0"], "--episodes"),
    (["--policy", "passive", "--workers", "0"], "--workers"),
    (["--policy", "passive", "passive"], "more than once"),
    (["--policy", "ppo:/nonexistent"], "/nonexistent"),
    (["--policy", "ppo:/tmp"], "config.yaml"),
    (["--policy", "warp-drive"], "warp-drive"),
])
def test_evaluate_usage_errors_exit_2_before_any_episode(argv, fragment, capsys, monkeypatch):
    import agents.evaluation.evaluate as ev

    def never(*a, **k):
        raise AssertionError("evaluated a usage error")

    monkeypatch.setattr(ev, "evaluate", never)
    with pytest.raises(SystemExit) as exc:
        ev.main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2 and fragment in err and "Traceback" not in err
    assert "'/config.yaml'" not in err


def test_evaluate_api_refuses_bad_counts():
    from agents.evaluation.evaluate import evaluate

    for kw, fragment in (({"episodes": 0}, "episodes"), ({"episodes": -3}, "episodes"), ({"workers": 0}, "workers")):
        with pytest.raises(ValueError, match=fragment):
            evaluate(["passive"], model="dumbbell", **kw)
    with pytest.raises(ValueError, match="more than once"):
        evaluate(["passive", "passive"], model="dumbbell", episodes=1)
