"""The studies' tools refuse what would lose or mix results: sweep never replaces an earlier sweep's
rows without --overwrite, resumes only the same sweep (its arguments are recorded in sweep.json),
drops a torn last row and runs its point again, checks every value of every axis before the first
run and names --param; Ctrl-C on a Dask sweep is one line and exit 130; corridor says when the
corridor runs past the end of the searched range. The simulations are replaced by a fast stand-in
where a test is about the tool, not the physics."""

import csv
import importlib
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_helpers import run_cli, strict_json

from tether_env import studies

simulate_mod = importlib.import_module("tether_env.simulate")
ROOT = Path(__file__).resolve().parents[1]
FAST = ["--set", "model.kind=rigid", "--set", "model.n_elements=5"]
AXIS = "approach.initial_radius_km=3650:3660:3"


class _Result:
    def __init__(self, summary):
        self.summary = summary


@pytest.fixture
def calls(monkeypatch):
    """simulate() replaced by a stand-in whose e_final is the initial radius in km / 1000, and
    whose captured_within_limits holds from 3645 to 3656 km; the initial radii it was given, km."""
    seen = []

    def fake(scn, overrides=None, policy=None, **kw):
        if overrides:
            scn = scn.replace(**overrides)
        r_km = scn.approach.initial_radius_m / 1e3
        seen.append(round(r_km, 6))
        ok = 3645.0 < r_km < 3656.0
        return _Result({"outcome": "captured" if ok else "escaped", "captured": ok, "bound_orbit": ok,
                        "captured_within_limits": ok, "e_final": r_km / 1000.0, "max_tension_N": 1.0,
                        "strength_N": 2.0})

    monkeypatch.setattr(simulate_mod, "simulate", fake)
    return seen


def _sweep(capsys, out, *extra):
    return run_cli(capsys, ["sweep", "paper_calibrated", "--param", AXIS, "--executor", "serial",
                            "--out", str(out), "--json", *FAST, *extra])


def _rows(out):
    return list(csv.DictReader((Path(out) / "sweep.csv").open(newline="")))


# --- an earlier sweep's rows ------------------------------------------------------------------------
def test_sweep_refuses_to_replace_an_earlier_sweep_without_overwrite(tmp_path, capsys, calls):
    assert _sweep(capsys, tmp_path)[0] == 0
    before = (tmp_path / "sweep.csv").read_text()
    assert len(_rows(tmp_path)) == 3 and len(calls) == 3
    rc, _, err = _sweep(capsys, tmp_path, "--set", "approach.eccentricity=1.5")
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "--overwrite" in err and "not empty" in err
    assert (tmp_path / "sweep.csv").read_text() == before and len(calls) == 3
    rc, _, err = _sweep(capsys, tmp_path, "--overwrite", "--resume")
    assert rc == 2 and "choose one" in err
    assert _sweep(capsys, tmp_path, "--overwrite")[0] == 0 and len(calls) == 6
    assert len(_rows(tmp_path)) == 3
    # the API refuses an existing CSV too
    with pytest.raises(ValueError, match="exists.*--resume.*--overwrite"):
        studies.sweep("paper_calibrated", [AXIS], executor="serial", overrides=FAST[1::2],
                      csv_path=tmp_path / "sweep.csv")


def test_sweep_records_its_arguments_and_resume_refuses_other_ones(tmp_path, capsys, calls):
    assert _sweep(capsys, tmp_path)[0] == 0
    rec = json.loads((tmp_path / "sweep.json").read_text())
    assert rec["arguments"]["param"] == [AXIS]
    assert rec["arguments"]["set"] == {"model.kind": "rigid", "model.n_elements": 5}
    assert rec["arguments"]["policy"] == "passive" and rec["scenario"]["model"]["kind"] == "rigid"
    n = len(calls)
    for extra, fragments in ((["--set", "model.n_elements=6"], ["--set was", "'model.n_elements': 5",
                                                                 "'model.n_elements': 6"]),
                             (["--policy", "rate:1"], ["--policy was 'passive', now 'rate:1'"])):
        rc, _, err = _sweep(capsys, tmp_path, "--resume", *extra)
        assert rc == 2 and len(err.strip().splitlines()) == 1, err
        assert "another sweep's rows" in err and all(f in err for f in fragments), err
    assert len(calls) == n and len(_rows(tmp_path)) == 3
    # the same arguments resume (nothing left to run)
    assert _sweep(capsys, tmp_path, "--resume")[0] == 0 and len(calls) == n


def test_resume_refuses_a_scenario_file_that_changed_naming_the_key(tmp_path, capsys, calls):
    src = (ROOT / "configs/scenarios/paper_calibrated.yaml").read_text().replace(
        "base: paper_table1.yaml", f"base: {ROOT / 'configs/scenarios/paper_table1.yaml'}")
    scn = tmp_path / "s.yaml"
    scn.write_text(src)
    out = tmp_path / "out"
    argv = ["sweep", str(scn), "--param", AXIS, "--executor", "serial", "--out", str(out), "--json", *FAST]
    assert run_cli(capsys, argv)[0] == 0
    scn.write_text(src + "\nmission:\n  tension_limit_fraction: 0.5\n")
    rc, _, err = run_cli(capsys, [*argv, "--resume"])
    assert rc == 2 and "mission.tension_limit_fraction was 0.8, now 0.5" in err, err


def test_resume_drops_a_torn_last_row_and_runs_its_point_again(tmp_path, capsys, calls):
    assert _sweep(capsys, tmp_path)[0] == 0
    full = _rows(tmp_path)
    path = tmp_path / "sweep.csv"
    with path.open(newline="") as fh:
        text = fh.read()
    for cut in (len(text) - 7, len(text) - 2):  # inside the last row; just before its line end
        path.write_text(text[:cut], newline="")
        del calls[:]
        rc, out, err = _sweep(capsys, tmp_path, "--resume")
        assert rc == 0, err
        assert calls == [3660.0]  # the torn row's point, and only it
        assert _rows(tmp_path) == full and len(strict_json(out)) == 3


def test_resume_without_a_record_checks_the_columns_and_warns(tmp_path, capsys, calls):
    assert _sweep(capsys, tmp_path)[0] == 0
    (tmp_path / "sweep.json").unlink()
    with pytest.warns(UserWarning, match="no record"):
        assert _sweep(capsys, tmp_path, "--resume")[0] == 0
    assert (tmp_path / "sweep.json").is_file()


# --- axes checked before the first run ---------------------------------------------------------------
@pytest.mark.parametrize("axis, fragment", [
    ("tether.alpha0_deg=0:400:3", r"--param tether.alpha0_deg=0:400:3: the value 400 is not allowed"),
    ("model.n_elements=1:200:3", r"--param model.n_elements=1:200:3: the value 100.5 is not allowed"),
    ("tether.nope=1:2:2", r"--param tether.nope=.*unknown key 'nope'"),
    ("nosection.x=1:2:2", r"--param nosection.x=.*unknown section"),
])
def test_sweep_checks_every_value_of_every_axis_before_running(axis, fragment, tmp_path, capsys, calls):
    rc, _, err = run_cli(capsys, ["sweep", "paper_calibrated", "--param", "approach.initial_radius_km=3650:3660:2",
                                  "--param", axis, "--executor", "serial", "--out", str(tmp_path), *FAST])
    assert rc == 2 and calls == [] and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert __import__("re").search(fragment, err), err
    assert "--set" not in err


def test_corridor_names_param_for_an_unknown_key(capsys, calls):
    rc, _, err = run_cli(capsys, ["corridor", "paper_calibrated", "--param", "tether.nope", "--range", "1", "2", *FAST])
    assert rc == 2 and "--param tether.nope" in err and "--set" not in err and calls == []


# --- corridor edges -------------------------------------------------------------------------------------
def test_corridor_says_when_no_edge_was_found_within_the_range(capsys, calls):
    # the stand-in succeeds from 3645 to 3656 km: from 3650 the corridor runs past the range's low end
    rc, out, _ = run_cli(capsys, ["corridor", "paper_calibrated", "--param", "approach.initial_radius_km",
                                  "--range", "3650", "3660", "--scan", "5", *FAST])
    assert rc == 0
    assert "from 3650 (no edge found: the range's low end still succeeds) to 3656" in out, out
    assert "(no edge found: the range's high end" not in out
    assert "width at least" in out and "widen --range" in out
    rc, out, _ = run_cli(capsys, ["corridor", "paper_calibrated", "--param", "approach.initial_radius_km",
                                  "--range", "3650", "3660", "--scan", "5", "--json", *FAST])
    res = strict_json(out)
    assert res["lower_edge_found"] is False and res["upper_edge_found"] is True and res["outside_lower"] is None
    rc, out, _ = run_cli(capsys, ["corridor", "paper_calibrated", "--param", "approach.initial_radius_km",
                                  "--range", "3640", "3660", "--scan", "5", *FAST])
    assert "from 3645" in out and "no edge found" not in out and "width at least" not in out, out
    rc, out, _ = run_cli(capsys, ["corridor", "paper_calibrated", "--param", "approach.initial_radius_km",
                                  "--range", "3657", "3660", "--scan", "3", *FAST])
    assert "no within-limits corridor" in out


# --- Ctrl-C on a Dask sweep -------------------------------------------------------------------------------
@pytest.mark.slow
def test_ctrl_c_on_a_dask_sweep_is_one_line_and_exit_130(tmp_path):
    """SIGINT to the foreground process group (what Ctrl-C sends) mid-sweep on a local Dask cluster:
    one line on stderr, exit 130, the finished rows kept, no worker left."""
    pytest.importorskip("distributed")
    psutil = pytest.importorskip("psutil")
    cmd = [sys.executable, "-m", "tether_env.cli", "sweep", "paper_calibrated",
           "--param", "approach.initial_radius_km=3650:3670:400", "--out", str(tmp_path), "--json",
           "--executor", "dask", "--workers", "2", *FAST]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    path = tmp_path / "sweep.csv"
    try:
        t0 = time.monotonic()
        while not (path.is_file() and len(path.read_text().splitlines()) > 3):
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() - t0 < 300, "no rows appeared"
            time.sleep(0.1)
        children = psutil.Process(proc.pid).children(recursive=True)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "interrupted by SIGINT" in lines[0] and "--resume" in lines[0], err
    rows = list(csv.DictReader(path.open()))
    assert len(rows) >= 3 and all(r["outcome"] in ("captured", "escaped") for r in rows)
    _, alive = psutil.wait_procs(children, timeout=20)
    assert not alive, alive


def test_monte_carlo_sweep_refuses_a_draw_the_scenario_does_not_allow_before_running(tmp_path, capsys, calls):
    rc, _, err = run_cli(capsys, ["sweep", "paper_calibrated", "--dispersions", "nominal", "--samples", "3",
                                  "--executor", "serial", "--out", str(tmp_path), *FAST,
                                  "--set", "thermal.expansion_coefficient_per_K=1e-3"])
    assert rc == 2 and calls == [] and len(err.strip().splitlines()) == 1
    assert "dispersions 'nominal': key 'thermal.expansion_coefficient_per_K'" in err


# --- resources said up front ------------------------------------------------------------------------
def test_simulate_refuses_a_recording_that_cannot_fit_before_any_step(capsys, monkeypatch):
    monkeypatch.setattr(simulate_mod, "available_memory_bytes", lambda: 1e9)

    def never(*a, **k):
        raise AssertionError("stepped before checking the recording's size")

    monkeypatch.setattr(simulate_mod, "_sample_compiled", never)
    monkeypatch.setattr(simulate_mod, "_sample_python", never)
    rc, _, err = run_cli(capsys, ["simulate", "paper_calibrated", *FAST, "--set", "run.output_dt_s=1e-5"])
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "run.output_dt_s" in err and "1e-05" in err and "GB" in err and "1 GB of memory available" in err
    with pytest.raises(ValueError, match=r"about 9\.9\d GB in memory"):  # 24 floats x 5.2e7 samples
        simulate_mod.simulate("paper_calibrated", [*FAST[1::2], "run.output_dt_s=1e-5"])


def test_sweep_counts_the_runs_that_go_at_once(tmp_path, capsys, monkeypatch, calls):
    # 24 floats a sample at 0.001 s over a ~520 s pass: ~0.1 GB, ~0.2 GB with its copy; four need ~0.8 GB
    monkeypatch.setattr(simulate_mod, "available_memory_bytes", lambda: 0.6e9)
    argv = ["sweep", "paper_calibrated", "--param", "approach.initial_radius_km=3650:3660:4", "--out", str(tmp_path),
            *FAST, "--set", "run.output_dt_s=0.001"]
    rc, _, err = run_cli(capsys, [*argv, "--executor", "process", "--workers", "4"])
    assert rc == 2 and "for each of 4 runs at once" in err and calls == []
    rc, _, err = run_cli(capsys, [*argv, "--executor", "serial", "--json"])
    assert rc == 0, err
    assert len(calls) == 4


@pytest.mark.parametrize("command", [["simulate", "paper_calibrated"], ["sweep", "paper_calibrated", "--param", AXIS],
                                     ["reproduce", "--quick"]])
def test_an_empty_out_path_is_refused(command, capsys, calls):
    rc, _, err = run_cli(capsys, [*command, "--out", ""])
    assert rc == 2 and "--out ''" in err and calls == []


def _rows_by_point(path) -> dict:
    """sweep.csv's rows keyed by the swept value, without the wall-time column (the physics only)."""
    return {r["approach.initial_radius_km"]: {k: v for k, v in r.items() if k != "wall_time_s"}
            for r in csv.DictReader(path.open())}


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["process", "dask"])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_sweep_stops_its_workers_and_resumes_to_the_uninterrupted_rows(tmp_path, executor, signum):
    """SIGINT (to the process group, as Ctrl-C) or SIGTERM (to the command) at a random moment of a
    sweep on either executor: no process of ours is alive 5 s later, the finished rows are kept, and
    ``--resume`` completes them to the rows of an uninterrupted run."""
    if executor == "dask":
        pytest.importorskip("distributed")
    psutil = pytest.importorskip("psutil")
    axis = "approach.initial_radius_km=3650:3670:400"
    args = ["sweep", "paper_calibrated", "--param", axis, "--json", "--workers", "2", *FAST]
    ref = tmp_path / "ref"
    subprocess.run([sys.executable, "-m", "tether_env.cli", *args, "--executor", "serial", "--out", str(ref)],
                   cwd=ROOT, check=True, capture_output=True, text=True)
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "tether_env.cli", *args, "--executor", executor, "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    path = out / "sweep.csv"
    want = 3 + random.Random(int(signum) * 7 + len(executor)).randrange(20)  # a random moment, reproducible
    try:
        t0 = time.monotonic()
        while not (path.is_file() and len(path.read_text().splitlines()) > want):
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() - t0 < 300, "no rows appeared"
            time.sleep(0.05)
        ours = psutil.Process(proc.pid).children(recursive=True)
        if signum == signal.SIGINT:
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signum, err
    assert "Traceback" not in err and "--resume" in err, err
    _, alive = psutil.wait_procs(ours, timeout=5)
    assert not alive, f"still alive 5 s after the command ended: {alive}"
    kept = _rows_by_point(path)
    assert len(kept) >= want
    rerun = subprocess.run([*cmd, "--resume"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    done = _rows_by_point(path)
    assert done == _rows_by_point(ref / "sweep.csv")
    assert all(done[k] == v for k, v in kept.items())  # the finished rows were kept, not re-flown differently


def _pid(_job) -> int:
    return os.getpid()


def test_a_process_sweep_without_workers_uses_a_pool_of_all_cores():
    """``--executor process`` with no ``--workers`` is a pool of all cores (its help says so), not
    the serial loop a pool of one is."""
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: a pool of all cores is the serial loop")
    pids = studies._map(_pid, list(range(8)), "process", None, progress=False)
    assert os.getpid() not in pids
