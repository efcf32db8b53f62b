"""``agents.evaluate`` and ``agents.ceiling`` as reliable as the environment: a usage error is one
line naming the flag (exit 2) before the first episode, never a traceback or a run that flies and
then refuses; SIGINT / SIGTERM stop every worker process, keep the finished work and exit 130 / 143,
and ``--resume`` (evaluate) or a rerun (ceiling) completes it to the rows of an uninterrupted run;
the outputs are valid JSON; the resources a run would take are bounded up front.

The fuzz tests follow ``tests/test_fuzz_cli.py``: a bounded, derandomised profile by default, whose
runs stop where the first episode would fly (the argument checks are what they test), and ``*_long``
variants marked ``slow``. The interrupt tests signal a run at a random moment after its first
progress and look for its processes by PID in ``/proc``.
"""

from __future__ import annotations

import json
import math
import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from cli_helpers import strict_json
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import agents.evaluation.ceiling as ceiling_mod
import agents.evaluation.evaluate as ev
from agents.evaluation.registry import check_policy_spec, make_policy
from tether_env.envs.aerocapture import EVAL_SEED_BASE
from tether_env.simulate import dumps_json, json_safe

ROOT = Path(__file__).resolve().parents[2]
COMMON = dict(deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                     HealthCheck.too_slow])
BOUNDED = settings(max_examples=40, derandomize=True, **COMMON)
LONG = settings(max_examples=400, **COMMON)
PROGRESS = re.compile(rb"(\d+)/(\d+) \[")
LINUX = sys.platform.startswith("linux")


class _WouldFly(Exception):
    """Raised where the first episode would fly: every check before it passed."""


@pytest.fixture
def no_flight(monkeypatch):
    """agents.evaluate's flying replaced by :class:`_WouldFly` (in this process and in the pool)."""
    def refuse(*a, **k):
        raise _WouldFly

    for name in ("fly_chunk", "_worker", "run_pool"):
        monkeypatch.setattr(ev, name, refuse)
    monkeypatch.setattr(ceiling_mod, "run_ceiling", refuse)


def _main(mod, capsys, argv):
    """``mod.main(argv)`` in this process: (exit code or "flew", stdout, stderr)."""
    try:
        rc = mod.main(argv)
    except SystemExit as exc:
        rc = exc.code
    except _WouldFly:
        rc = "flew"
    out, err = capsys.readouterr()
    return rc, out, err


def _usage_error(rc, err, *names):
    assert rc == 2, (rc, err)
    assert "error:" in err and "Traceback" not in err, err
    assert any(n in err for n in names), err


def _raise_interrupt():
    raise KeyboardInterrupt


def _rows(rows: dict) -> dict:
    """Rows by policy without their wall times (what differs between runs), as results.json has them."""
    return {p: [{k: v for k, v in r.items() if k != "wall_s"} for r in rs] for p, rs in json_safe(rows).items()}


def _summaries(summ: dict) -> dict:
    return {p: {k: v for k, v in s.items() if k != "wall_s_per_episode"} for p, s in json_safe(summ).items()}


# --- the policy registry -------------------------------------------------------------------------
def test_a_selector_run_named_as_ppo_says_to_fly_it_as_select():
    for f in (check_policy_spec, make_policy):
        with pytest.raises(ValueError, match=r"run of agents.training.select .* select:agents/pretrained/select_v1"):
            f("ppo:agents/pretrained/select_v1")
        with pytest.raises(ValueError, match=r"run of agents.training.ppo .* ppo:agents/pretrained/ppo_rate_lumped"):
            f("select:agents/pretrained/ppo_rate_lumped")


@pytest.mark.parametrize("spec", ["ppo:no/such/run", "select:no/such/run", "ppo:"])
def test_a_missing_run_directory_is_said_not_to_exist(spec):
    for f in (check_policy_spec, make_policy):
        with pytest.raises(ValueError, match="does not exist"):
            f(spec)


@pytest.mark.parametrize("spec, says", [("ppo:no/such/run", "does not exist"),
                                         ("ppo:agents/pretrained/select_v1", "select:agents/pretrained/select_v1")])
def test_simulate_says_what_is_wrong_with_a_run_directory(capsys, spec, says):
    from cli_helpers import run_cli

    rc, _, err = run_cli(capsys, ["simulate", "control_benchmark_v1", "--policy", spec])
    assert rc == 2 and says in err and "Traceback" not in err, err


def test_the_constant_commands_of_simulate_are_evaluation_names_too():
    from tether_env.policies import ConstantRate, ConstantTension

    check_policy_spec("rate:5")
    check_policy_spec("tension:2000")
    assert isinstance(make_policy("rate:5"), ConstantRate) and isinstance(make_policy(" tension:2000"), ConstantTension)
    with pytest.raises(ValueError, match="'abc' is not a number"):
        check_policy_spec("rate:abc")


# --- agents.evaluate: usage errors before any episode --------------------------------------------
def _nonempty(tmp_path) -> Path:
    d = tmp_path / "full"
    d.mkdir(exist_ok=True)
    (d / "results.json").write_text("{}")
    return d


@pytest.mark.parametrize("argv, names", [
    (["--policy", "passive", " passive"], ["--policy", "more than once"]),
    (["--policy", "passive", ""], ["--policy"]),
    (["--policy", "passive", "--out", ""], ["--out"]),
    (["--policy", "passive", "--resume"], ["--resume", "--out"]),
    (["--policy", "passive", "--episodes", str(10**23)], ["--episodes", "memory"]),
    (["--policy", "passive", "--episodes", "1000000000"], ["--episodes", "memory"]),
    (["--policy", "passive", "--episodes", "1e23"], ["--episodes"]),
    (["--policy", "passive", "--dispersions", "gram", "--episodes", "201"], ["--episodes", "gram", "200"]),
    (["--policy", "ppo:agents/pretrained/select_v1"], ["--policy", "select:agents/pretrained/select_v1"]),
    (["--policy", "ppo:no/such/run"], ["--policy", "does not exist"]),
    (["--policy", "rate:abc"], ["--policy"]),
    (["--policy", "passive", "--ctrl-dt", "0"], ["--ctrl-dt"]),
    (["--policy", "passive", "--ctrl-dt", "1e-9"], ["--ctrl-dt", "control steps"]),
    (["--policy", "passive", "--scenario", "no_such_scenario"], ["--scenario"]),
])
def test_evaluate_refuses_bad_arguments_by_name_before_any_episode(capsys, no_flight, argv, names):
    rc, out, err = _main(ev, capsys, argv)
    _usage_error(rc, err, *names)
    assert all(n in err for n in names), err
    assert len(err.strip().splitlines()[-1]) > 0 and out == ""


def test_evaluate_refuses_a_folder_that_is_not_empty_without_overwrite(capsys, no_flight, tmp_path):
    full = _nonempty(tmp_path)
    rc, _, err = _main(ev, capsys, ["--policy", "passive", "--out", str(full)])
    _usage_error(rc, err, "--overwrite")
    assert (full / "results.json").read_text() == "{}"
    rc, _, err = _main(ev, capsys, ["--policy", "passive", "--out", str(full), "--overwrite"])
    assert rc == "flew" and not (full / "results.json").exists()  # only then this command's files go
    rc, _, err = _main(ev, capsys, ["--policy", "passive", "--out", str(full), "--overwrite", "--resume"])
    _usage_error(rc, err, "--overwrite and --resume")


def test_evaluate_caps_the_workers_at_the_cores_with_a_note(capsys, monkeypatch):
    seen = {}

    def fake(policies, *a, **k):
        seen["workers"] = a[5]
        raise _WouldFly

    monkeypatch.setattr(ev, "evaluate", fake)
    monkeypatch.setattr(ev, "usable_cores", lambda: 2)
    rc, _, err = _main(ev, capsys, ["--policy", "passive", "--workers", "100000"])
    assert rc == "flew" and seen["workers"] == 2
    assert "note: --workers 100000: capped at 2" in err


def test_more_episodes_than_the_ceiling_covers_fly_and_are_not_refused(capsys, no_flight):
    """The committed 200-seed ceiling with --episodes 300: checked before the first episode, then
    flown (it was refused after every episode had flown)."""
    rc, _, err = _main(ev, capsys, ["--policy", "passive", "--episodes", "300", "--workers", "2"])
    assert rc == "flew", err


def test_a_ceiling_share_is_over_the_covered_seeds_and_says_how_many(tmp_path):
    from agents.evaluation.evaluate import eval_seeds, evaluate, table

    seeds = eval_seeds(3)
    f = tmp_path / "c.json"
    f.write_text(json.dumps({"rows": [{"seed": s, "feasible": True, "reason": None} for s in seeds[:2]]}))
    res = evaluate(["passive"], episodes=3, workers=1, ceiling=f, held_ceiling=None)
    share = res["summaries"]["passive"]["ceiling_share"]
    covered = [r for r in res["rows"]["passive"] if r["seed"] in seeds[:2]]
    assert (share["seeds_covered"], share["seeds"]) == (2, 3)
    assert share["achieved"] == sum(r["within_limits"] for r in covered)
    assert len(res["rows"]["passive"]) == 3  # every episode has its row
    assert "(over 2 of 3 seeds)" in table(res["summaries"], res["target_apoapsis_km"])


# --- agents.evaluate: progress, outputs ----------------------------------------------------------
def test_progress_is_on_stderr_and_quiet_under_json_or_no_progress(capsys, tmp_path):
    argv = ["--policy", "passive", "--episodes", "2", "--workers", "1", "--dispersions", "none", "--ceiling", "none",
            "--held-ceiling", "none"]
    rc, out, err = _main(ev, capsys, argv)
    assert rc == 0 and "evaluate: 100%" in err and "2/2 [" in err and "episode" not in out.splitlines()[0]
    assert "2/2" not in out
    rc, out, err = _main(ev, capsys, [*argv, "--json"])
    assert rc == 0 and "2/2 [" not in err and strict_json(out)["episodes"] == 2
    rc, out, err = _main(ev, capsys, [*argv, "--no-progress"])
    assert rc == 0 and "2/2 [" not in err


def test_a_finished_out_folder_is_refused_resumed_as_it_is_or_overwritten(capsys, tmp_path):
    d = tmp_path / "run"
    argv = ["--policy", "passive", "--episodes", "1", "--workers", "1", "--dispersions", "none", "--ceiling", "none",
            "--held-ceiling", "none", "--no-progress", "--out", str(d)]
    rc, out, err = _main(ev, capsys, argv)
    assert rc == 0 and sorted(p.name for p in d.iterdir()) == sorted(ev.OUT_FILES)
    first = (d / "results.json").read_text()
    rc, _, err = _main(ev, capsys, argv)
    _usage_error(rc, err, "--overwrite")
    rc, out, err = _main(ev, capsys, [*argv, "--resume"])
    assert rc == 0 and "nothing to fly" in err and "| passive | 1 |" in out
    assert (d / "results.json").read_text() == first
    (d / "mine.txt").write_text("kept")
    rc, out, err = _main(ev, capsys, [*argv, "--overwrite"])
    assert rc == 0 and (d / "mine.txt").read_text() == "kept"  # only this command's files are replaced


# --- agents.evaluate: interruption, in this process ----------------------------------------------
def _interrupt_second_chunk(monkeypatch, how):
    """fly_chunk that flies its first call and is interrupted (``how``) in its second."""
    real, calls = ev.fly_chunk, []

    def chunk(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            how()
        return real(*a, **k)

    monkeypatch.setattr(ev, "fly_chunk", chunk)


_KW = dict(episodes=10, workers=1, ceiling=None, held_ceiling=None, record=True)


@pytest.fixture(scope="module")
def uninterrupted():
    """The in-process evaluation the interrupted ones must complete to."""
    return ev.evaluate(["passive"], **_KW)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_evaluation_keeps_its_finished_chunks_and_resumes_to_the_same_rows(monkeypatch, tmp_path,
                                                                                            uninterrupted, signum):
    """Ten seeds in two chunks, a signal in the second: the first chunk's rows come back (partial),
    and a run that keeps them flies the other five to the rows of an uninterrupted run; a NaN in a
    kept row survives results.json (written as null)."""
    how = _raise_interrupt if signum == signal.SIGINT else (lambda: os.kill(os.getpid(), signal.SIGTERM))
    prev = signal.getsignal(signal.SIGTERM)
    _interrupt_second_chunk(monkeypatch, how)
    with pytest.raises(ev.EvaluationInterrupted) as info:
        ev.evaluate(["passive"], **_KW)
    assert signal.getsignal(signal.SIGTERM) is prev  # the handler is the caller's again
    part = info.value.result
    assert info.value.signum == signum and part["partial"]["signal"] == signal.Signals(signum).name
    kept = [r["seed"] for r in part["rows"]["passive"]]
    assert part["partial"]["episodes_finished"] == len(kept) == 5
    assert part["summaries"]["passive"]["episodes"] == 5
    part["rows"]["passive"][0]["total_cost_s"] = math.nan  # as a numerical failure would leave it
    part["partial"]["nonfinite"] = ev._nonfinite_cells(part["rows"])
    monkeypatch.undo()
    path = tmp_path / "results.json"
    path.write_text(dumps_json(part))
    keep = ev.load_results(path)
    assert math.isnan(keep["rows"]["passive"][0]["total_cost_s"])
    keep["rows"]["passive"][0]["total_cost_s"] = uninterrupted["rows"]["passive"][
        [r["seed"] for r in uninterrupted["rows"]["passive"]].index(kept[0])]["total_cost_s"]
    done = ev.evaluate(["passive"], **_KW, keep=keep)
    assert done["resumed"] == {"episodes_kept": 5}
    assert _rows(done["rows"]) == _rows(uninterrupted["rows"])
    assert _summaries(done["summaries"]) == _summaries(uninterrupted["summaries"])
    assert _rows(done["trajectories"]) == _rows(uninterrupted["trajectories"])


def test_ctrl_c_without_out_is_one_line_and_exit_130(capsys, monkeypatch):
    _interrupt_second_chunk(monkeypatch, _raise_interrupt)
    rc, out, err = _main(ev, capsys, ["--policy", "passive", "--episodes", "10", "--workers", "1", "--ceiling",
                                      "none", "--held-ceiling", "none", "--no-progress"])
    assert rc == 130 and out == "" and "Traceback" not in err
    assert err.strip().splitlines() == [
        "python -m agents.evaluate: interrupted by SIGINT: 5 of 10 episodes of each policy finished; nothing "
        "written (no --out)"]


def test_resume_refuses_the_results_of_another_evaluation(capsys, no_flight, tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    (d / "results.json").write_text(json.dumps({"scenario": "control_benchmark_v1", "dispersions": "nominal",
                                                "model": "lumped", "ctrl_dt_s": None, "sensor_noise": None,
                                                "episodes": 20, "rows": {"passive": []}, "trajectories": {},
                                                "partial": {"episodes_finished": 0, "episodes": 20}}))
    rc, _, err = _main(ev, capsys, ["--policy", "passive", "--episodes", "30", "--out", str(d), "--resume"])
    _usage_error(rc, err, "--resume")
    assert "episodes 20, not 30" in err
    (d / "results.json").write_text("[1, 2")
    rc, _, err = _main(ev, capsys, ["--policy", "passive", "--episodes", "20", "--out", str(d), "--resume"])
    _usage_error(rc, err, "--resume")


# --- agents.ceiling ------------------------------------------------------------------------------
@pytest.mark.parametrize("argv, names", [
    (["--note", "x", "--out", "{d}"], ["--note", "--revalidate"]),
    (["--out", ""], ["--out"]),
    (["--seeds", str(10**23), "--out", "{d}"], ["--seeds"]),
    (["--seeds", "0", "--out", "{d}"], ["--seeds"]),
    (["--seed-range", "0:999999999", "--out", "{d}"], ["--seed-range", "memory"]),
    (["--seed-range", "5:3", "--out", "{d}"], ["--seed-range"]),
    (["--seed-range", "5", "--out", "{d}"], ["--seed-range"]),
    (["--seed-list", "3,3", "--out", "{d}"], ["--seed-list"]),
    (["--seed-list", "-1", "--out", "{d}"], ["--seed-list"]),
    (["--seeds", "3", "--seed-list", "1", "--out", "{d}"], ["--seed-list"]),
    (["--verify-step-fraction", "1e-9", "--out", "{d}"], ["--verify-step-fraction", "0.015625"]),
    (["--verify-step-fraction", "nan", "--out", "{d}"], ["--verify-step-fraction"]),
    (["--verify-step-fraction", "1.5", "--out", "{d}"], ["--verify-step-fraction"]),
    (["--export", "{d}", "--out", "{d}"], ["--export"]),
    (["--export", "/proc/no/such/x.json", "--out", "{d}"], ["--export"]),
    (["--export", "", "--out", "{d}"], ["--export"]),
    (["--scenario", "no_such_scenario", "--out", "{d}"], ["--scenario"]),
])
def test_ceiling_refuses_bad_arguments_by_name_before_any_search(capsys, no_flight, tmp_path, argv, names):
    argv = [a.replace("{d}", str(tmp_path)) for a in argv]
    rc, out, err = _main(ceiling_mod, capsys, argv)
    _usage_error(rc, err, *names)
    assert all(n in err for n in names), err
    assert not (tmp_path / "seeds").exists()


def test_ceiling_takes_a_seed_range_or_list_and_keeps_seeds_n(capsys, monkeypatch, tmp_path):
    seen = []

    def fake(scenario, dispersions, seeds, out, **k):
        seen.append(list(seeds))
        raise _WouldFly

    monkeypatch.setattr(ceiling_mod, "run_ceiling", fake)
    for argv in (["--seed-range", "100:200"], ["--seed-list", "3,7,9"], ["--seeds", "5"], []):
        assert _main(ceiling_mod, capsys, [*argv, "--out", str(tmp_path)])[0] == "flew"
    assert seen[0] == [EVAL_SEED_BASE + k for k in range(100, 200)]
    assert seen[1] == [EVAL_SEED_BASE + k for k in (3, 7, 9)]
    assert seen[2] == ev.eval_seeds(5) and seen[3] == ev.eval_seeds(200)


def _fake_seed_row(seed: int, feasible: bool) -> dict:
    best = {"outcome": "captured" if feasible else "escaped", "success": feasible, "feasible": feasible,
            "violation": 0.0 if feasible else 0.5, "eccentricity": 0.9 if feasible else 1.1,
            "apoapsis_km": 30000.0 if feasible else None, "max_tension_N": 1e4, "max_temperature_K": 900.0,
            "margin_tension": 0.1, "margin_temperature": 0.2, "margin_apoapsis": 0.3 if feasible else None}
    return {"seed": seed, "feasible": feasible, "episodes": 24, "schedule_knots_m_s": [[float(t), 0.0] for t in
                                                                                       ceiling_mod.KNOT_TIMES],
            "best": best, "reason": None if feasible else "escapes_however_flown",
            "dispersion": {"atmosphere.density_scale": 1.0}, "wall_s": 1.0}


def test_ceiling_summary_and_export_are_valid_json_without_a_fine_step_check(tmp_path):
    """--verify-step-fraction 0 re-flies nothing: the fine-step ratios are null, not NaN (which is
    not JSON), in summary.json and in the --export file, and the readers take the null."""
    out = tmp_path / "run"
    (out / "seeds").mkdir(parents=True)
    seeds = ev.eval_seeds(2)
    (out / "config.json").write_text(json.dumps({"scenario": "control_benchmark_v1", "dispersions": "nominal",
                                                 "model": "lumped", "verify_step_fraction": None}))
    for s, feas in zip(seeds, (True, False), strict=True):
        (out / "seeds" / f"{s}.json").write_text(json.dumps(_fake_seed_row(s, feas)))
    summary = ceiling_mod.summarize(out, seeds)
    assert summary["fine_step_check"] == {"n": 0, "still_feasible": 0, "tension_ratio_median": None,
                                          "tension_ratio_min": None}
    strict_json((out / "summary.json").read_text())
    path = ceiling_mod.export(out, tmp_path / "export.json", seeds)
    data = strict_json(path.read_text())
    assert data["summary"]["fine_step_check"]["tension_ratio_median"] is None
    assert set(ev.load_ceiling(path)) == set(seeds)  # evaluate reads it


def test_an_interrupted_ceiling_keeps_its_finished_seeds(capsys, monkeypatch, tmp_path):
    """The second seed's search stopped by SIGTERM (then SIGINT): exit 143 (130) with one line, the
    first seed's file kept; the rerun goes on from it."""
    calls = []

    def task(t):
        calls.append(t[3])
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGTERM)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return _fake_seed_row(t[3], True)

    monkeypatch.setattr(ceiling_mod, "_task", task)
    argv = ["--seeds", "3", "--budget", "24", "--executor", "serial", "--verify-step-fraction", "0", "--out",
            str(tmp_path), "--no-progress"]
    rc, _, err = _main(ceiling_mod, capsys, argv)
    assert rc == 143 and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("python -m agents.ceiling: interrupted by SIGTERM: 1 of 3 seeds")
    assert sorted(p.name for p in (tmp_path / "seeds").glob("*.json")) == [f"{EVAL_SEED_BASE}.json"]
    rc, _, err = _main(ceiling_mod, capsys, argv)
    assert rc == 130 and "interrupted by SIGINT: 2 of 3 seeds" in err
    assert calls == [EVAL_SEED_BASE, EVAL_SEED_BASE + 1, EVAL_SEED_BASE + 1, EVAL_SEED_BASE + 2]


# --- fuzz: every outcome a result or a usage error naming the argument -----------------------------
POLICIES = ["passive", " passive", "rate:5", "rate:-3", "rate:abc", "rate:", "rate:nan", "tension:2000",
            "tension:1e400", "schedule:configs/policies/open_loop_v1.yaml", "schedule:no_such.yaml",
            "open-loop-optimized", "npc", "npc:configs/policies/npc_v1.yaml", "ppo:agents/pretrained/select_v1",
            "ppo:no/such/run", "select:agents/pretrained/ppo_rate_lumped", "select:no/such/run", "bogus", "", " "]
#: cheap names that fly
FLYING = ["passive", "rate:5", "tension:2000", "open-loop-optimized", "schedule:configs/policies/open_loop_v1.yaml"]
numbers = st.one_of(st.integers(-3, 250).map(str), st.sampled_from(["0", "1e23", str(10**23), "1000000000", "2.5", "",
                                                                     "x", "-0", "201", "100000"]))
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.sampled_from(["0", "-1", "1e-9", "x",
                                                                                               "", "0.5", "1e9"]))


def _options(draw_pairs: list) -> list[str]:
    argv = []
    for flag, value in draw_pairs:
        argv += [flag] if value is None else [flag, value]
    return argv


def _eval_argv(tmp_path):
    outs = st.sampled_from(["", "{new}", "{full}", "{file}", "{tmp}"])
    pairs = st.lists(st.one_of(
        st.tuples(st.just("--episodes"), numbers), st.tuples(st.just("--workers"), numbers),
        st.tuples(st.just("--dispersions"), st.sampled_from(["none", "nominal", "gram", "hard", "bogus"])),
        st.tuples(st.just("--scenario"), st.sampled_from(["control_benchmark_v1", "control_benchmark", "nope", "",
                                                          "configs/scenarios/control_benchmark_v1.yaml"])),
        st.tuples(st.just("--model"), st.sampled_from(["lumped", "dumbbell", "rigid", "bogus"])),
        st.tuples(st.just("--ctrl-dt"), floats),
        st.tuples(st.just("--sensor-noise"), st.sampled_from(["none", "flight", "bogus"])),
        st.tuples(st.just("--sensor-noise-level"), floats),
        st.tuples(st.sampled_from(["--ceiling", "--held-ceiling"]), st.sampled_from(["auto", "none", "{file}",
                                                                                     "no/such.json", "{tmp}"])),
        st.tuples(st.just("--out"), outs),
        st.tuples(st.sampled_from(["--json", "--per-episode", "--resume", "--overwrite", "--no-progress"]),
                  st.none()),
    ), max_size=6)
    return st.tuples(st.lists(st.sampled_from(POLICIES), min_size=1, max_size=3), pairs)


def _fill(argv, tmp_path, n):
    full = _nonempty(tmp_path)
    (tmp_path / "file.txt").write_text("not json")
    subs = {"{new}": str(tmp_path / f"new{n}"), "{full}": str(full), "{file}": str(tmp_path / "file.txt"),
            "{tmp}": str(tmp_path)}
    return [subs.get(a, a) for a in argv]


def _check_outcome(rc, err, argv):
    """A run that reached its first episode (or a finished one), or exit 2 naming an argument given."""
    assert rc in ("flew", 0, 2), (rc, err)
    assert "Traceback" not in err, err
    if rc == 2:
        flags = {a for a in argv if a.startswith("--")} | {"--policy", "--out"}
        assert "error:" in err and any(f in err for f in flags), (argv, err)


def _fuzz_evaluate(capsys, tmp_path, case, n):
    policies, pairs = case
    argv = _fill(["--policy", *policies, *_options(pairs)], tmp_path, n)
    rc, out, err = _main(ev, capsys, argv)
    _check_outcome(rc, err, argv)
    return rc, argv


_N = iter(range(10**9))


@BOUNDED
@given(case=st.data())
def test_fuzz_evaluate_arguments(capsys, no_flight, tmp_path, case):
    _fuzz_evaluate(capsys, tmp_path, case.draw(_eval_argv(tmp_path)), next(_N))


def _ceiling_argv():
    return st.lists(st.one_of(
        st.tuples(st.just("--seeds"), numbers), st.tuples(st.just("--budget"), numbers),
        st.tuples(st.just("--workers"), numbers),
        st.tuples(st.just("--seed-range"), st.sampled_from(["0:3", "100:200", "5:3", "3", ":", "a:b", "0:1000000000",
                                                            "-1:2", "0:0"])),
        st.tuples(st.just("--seed-list"), st.sampled_from(["3,7,9", "3,3", "", "-1", "x", "1,,2", "999999999"])),
        st.tuples(st.just("--verify-step-fraction"), floats), st.tuples(st.just("--hold-until-s"), floats),
        st.tuples(st.just("--executor"), st.sampled_from(["process", "serial", "dask", "bogus"])),
        st.tuples(st.just("--dispersions"), st.sampled_from(["none", "nominal", "gram", "bogus"])),
        st.tuples(st.just("--scenario"), st.sampled_from(["control_benchmark_v1", "nope", ""])),
        st.tuples(st.just("--model"), st.sampled_from(["lumped", "bogus"])),
        st.tuples(st.just("--note"), st.sampled_from(["", "x"])),
        st.tuples(st.just("--export"), st.sampled_from(["", "{tmp}", "{new}/x.json", "/proc/no/x.json"])),
        st.tuples(st.sampled_from(["--warm-start", "--revalidate"]), st.sampled_from(["{file}", "no/such.json",
                                                                                    "{tmp}", ""])),
        st.tuples(st.just("--out"), st.sampled_from(["", "{new}", "{file}"])),
        st.tuples(st.just("--no-progress"), st.none()),
    ), max_size=6)


def _fuzz_ceiling(capsys, tmp_path, pairs, n):
    argv = _fill(["--out", "{new}", *_options(pairs)], tmp_path, n)
    rc, out, err = _main(ceiling_mod, capsys, argv)
    _check_outcome(rc, err, argv)


@BOUNDED
@given(pairs=_ceiling_argv())
def test_fuzz_ceiling_arguments(capsys, no_flight, tmp_path, pairs):
    _fuzz_ceiling(capsys, tmp_path, pairs, next(_N))


@pytest.mark.slow
@LONG
@given(pairs=_ceiling_argv())
def test_fuzz_ceiling_arguments_long(capsys, no_flight, tmp_path, pairs):
    _fuzz_ceiling(capsys, tmp_path, pairs, next(_N))


@pytest.mark.slow
@settings(max_examples=25, **COMMON)
@given(case=st.data())
def test_fuzz_evaluate_arguments_long(capsys, tmp_path, case):
    """The same, flying what passes (a few short episodes): a table, JSON or files, or exit 2."""
    policies, pairs = case.draw(_eval_argv(tmp_path))
    if case.draw(st.booleans()):  # half the examples with names that fly, so that most of those fly
        policies = case.draw(st.lists(st.sampled_from(FLYING), min_size=1, max_size=2, unique=True))
        pairs = [(f, v) for f, v in pairs if f in ("--workers", "--per-episode", "--json", "--out", "--no-progress",
                                                   "--model", "--sensor-noise")]
    pairs = [(f, v) for f, v in pairs if f not in ("--episodes", "--dispersions", "--ctrl-dt")]
    pairs += [("--episodes", case.draw(st.sampled_from(["1", "2", "3"]))), ("--dispersions", "none"),
              ("--ctrl-dt", case.draw(st.sampled_from(["1", "2", "0", "-1", "nan", "x", "1e-9"])))]
    rc, argv = _fuzz_evaluate(capsys, tmp_path, (policies, pairs), next(_N))
    assert rc in (0, 2)


# --- interrupts of the commands: SIGINT / SIGTERM at a random moment after the first progress ------
def _descendants(pid: int) -> dict[int, str]:
    """The processes below ``pid`` (pid -> its start time, /proc/<pid>/stat field 22)."""
    parent, start = {}, {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                fields = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            parent[int(d)], start[int(d)] = int(fields[1]), fields[19]
    out, todo = {}, [pid]
    while todo:
        q = todo.pop()
        for k, v in parent.items():
            if v == q and k not in out:
                out[k] = start[k]
                todo.append(k)
    return out


def _alive(pid: int, start: str) -> bool:
    """``pid`` still runs as the same process (not a zombie, not a new process with the same id)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return fields[0] != "Z" and fields[19] == start


def _interrupted(cmd: list[str], signum: int, rng: random.Random) -> tuple[int, str, dict]:
    """Run ``cmd``, wait for its first progress, wait a random moment, signal it: (exit code,
    stderr, the processes it had). Returns once the command has exited and none of its processes is
    left 5 s after (asserted)."""
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    buf, first = bytearray(), threading.Event()

    def pump():
        while chunk := os.read(proc.stderr.fileno(), 4096):
            buf.extend(chunk)
            if any(int(a) > 0 for a, _ in PROGRESS.findall(buf)):
                first.set()
        first.set()

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    try:
        assert first.wait(900), "no progress"
        time.sleep(rng.uniform(0.0, 0.3))
        kids = _descendants(proc.pid)
        proc.send_signal(signum)
        rc = proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    reader.join(timeout=60)
    deadline = time.monotonic() + 5.0
    while any(_alive(p, s) for p, s in kids.items()) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = [p for p, s in kids.items() if _alive(p, s)]
    for p in left:  # leave nothing behind for the next test, then fail
        os.kill(p, signal.SIGKILL)
    assert not left, f"processes left 5 s after the command exited: {left}"
    return rc, bytes(buf).decode(errors="replace"), kids


def _check_interrupted(rc, err, signum, kids, pool: bool):
    assert rc in (0, 128 + signum), (rc, err)
    assert "Traceback" not in err, err
    if rc:  # (0: it finished before the signal, and its rows are checked all the same)
        assert f"interrupted by {signal.Signals(signum).name}" in err.strip().splitlines()[-1], err
        if pool and ev.usable_cores() >= 2:
            assert len(kids) >= 2, (kids, err)  # the pool's workers were there, and are gone


def _evaluate_interrupt_case(tmp_path, signum, extra: list[str], policies: list[str], episodes: int):
    rng = random.Random()
    out = tmp_path / f"out-{int(signum)}"
    cmd = [sys.executable, "-m", "agents.evaluate", "--policy", *policies, "--episodes", str(episodes),
           "--workers", "2", "--dispersions", "nominal", "--ceiling", "none", "--held-ceiling", "none",
           "--out", str(out), *extra]
    rc, err, kids = _interrupted(cmd, signum, rng)
    _check_interrupted(rc, err, signum, kids, pool=True)
    partial = json.loads((out / "results.json").read_text())
    if rc:
        assert partial["partial"]["signal"] == signal.Signals(signum).name
        # every episode may have finished, and a recorded trajectory not
        assert 0 < partial["partial"]["episodes_finished"] <= episodes
        again = subprocess.run([*cmd, "--resume", "--no-progress"], cwd=ROOT, capture_output=True, text=True,
                               timeout=900)
        assert again.returncode == 0, again.stderr
    done = json.loads((out / "results.json").read_text())
    assert "partial" not in done
    ref = ev.evaluate(policies, episodes=episodes, workers=1, record=True, ceiling=None, held_ceiling=None)
    assert _rows(done["rows"]) == _rows(ref["rows"])
    assert _summaries(done["summaries"]) == _summaries(ref["summaries"])
    assert _rows(done["trajectories"]) == _rows(ref["trajectories"])


@pytest.mark.skipif(not LINUX, reason="looks for the processes in /proc")
def test_sigterm_stops_the_per_episode_pool_and_resume_completes_the_rows(tmp_path):
    """The shortest whole case: one policy, one episode a task, SIGTERM after the first."""
    _evaluate_interrupt_case(tmp_path, signal.SIGTERM, ["--per-episode"], ["passive"], 10)


@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="looks for the processes in /proc")
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_the_evaluation_pool_and_resume_completes_the_rows(tmp_path, signum):
    """The main job's path: policies sharing lanes in chunks of seeds across two workers."""
    _evaluate_interrupt_case(tmp_path, signum, [], ["passive", "open-loop-optimized"], 20)


@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="looks for the processes in /proc")
def test_sigkill_of_the_evaluation_leaves_no_worker(tmp_path):
    """Killed outright (no handler runs), the workers still end: they exit with their parent."""
    cmd = [sys.executable, "-m", "agents.evaluate", "--policy", "passive", "--episodes", "20", "--workers", "2",
           "--per-episode", "--ceiling", "none", "--held-ceiling", "none"]
    rc, err, kids = _interrupted(cmd, signal.SIGKILL, random.Random())
    assert rc in (0, -signal.SIGKILL)
    if ev.usable_cores() >= 2:
        assert len(kids) >= 2


@pytest.fixture(scope="module")
def ceiling_reference(tmp_path_factory):
    """An uninterrupted ceiling run of the interrupt tests' settings."""
    out = tmp_path_factory.mktemp("ceiling_ref")
    r = subprocess.run([sys.executable, "-m", "agents.ceiling", *_CEILING_ARGS, "--out", str(out), "--no-progress"],
                       cwd=ROOT, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr
    return out


_CEILING_ARGS = ["--seeds", "4", "--budget", "24", "--verify-step-fraction", "0", "--workers", "2"]


def _seed_rows(out: Path) -> dict:
    return {p.name: {k: v for k, v in json.loads(p.read_text()).items() if k != "wall_s"}
            for p in sorted((out / "seeds").glob("*.json"))}


@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="looks for the processes in /proc")
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_the_ceiling_pool_and_a_rerun_completes_the_seeds(tmp_path, ceiling_reference, signum):
    cmd = [sys.executable, "-m", "agents.ceiling", *_CEILING_ARGS, "--out", str(tmp_path)]
    rc, err, kids = _interrupted(cmd, signum, random.Random())
    _check_interrupted(rc, err, signum, kids, pool=True)
    if rc:
        assert 0 < len(_seed_rows(tmp_path)) <= 4
        again = subprocess.run([*cmd, "--no-progress"], cwd=ROOT, capture_output=True, text=True, timeout=1800)
        assert again.returncode == 0, again.stderr
    assert _seed_rows(tmp_path) == _seed_rows(ceiling_reference)
    wall = ("seed_wall_s", "wall_s_this_run")
    a, b = (strict_json((d / "summary.json").read_text()) for d in (tmp_path, ceiling_reference))
    assert {k: v for k, v in a.items() if k not in wall} == {k: v for k, v in b.items() if k not in wall}
