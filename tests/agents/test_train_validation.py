"""agents.train checks its config and flags before anything is written, and an interrupted run never
looks usable (agents/training/schema.py, agents/training/ppo.py, agents/policies/ppo.py).

Every bad key or flag is one line naming the file, the environment id, the key (or flag), the value
and what is allowed, exit 2, with nothing written; ``--check`` validates and exits 0. SIGINT and
SIGTERM save the model so far marked incomplete (status.json) and ``ppo:<run>`` refuses it by name.
The fuzz tests (hypothesis, as tests/test_fuzz_cli.py) run the command in-process on ``--check`` and
on the real path with the learner stopped before its first step.
"""

from __future__ import annotations

import copy
import glob
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from agents.evaluation.registry import make_policy
from agents.policies.ppo import RUN_STATUS, PPOPolicy, run_status
from agents.training import ppo as train_mod
from agents.training.schema import OUR_KEYS, PPO_KEYS, SCHEMA, env_arguments, rounding_note, schema_markdown, schema_rows

ROOT = Path(__file__).resolve().parents[2]
ENV = "TetherAerocaptureDumbbell-v1"
#: a tiny valid config (one rollout of 128 steps)
BASE = {ENV: {"env_kwargs": {"action_mode": "rate", "ctrl_dt_s": 20.0, "dispersions": "nominal"}, "n_envs": 4,
              "n_timesteps": 128, "policy_kwargs": {"net_arch": [8], "activation_fn": "tanh"}, "n_steps": 32,
              "batch_size": 64, "n_epochs": 1, "eval_freq": 128, "n_eval_episodes": 2}}
SCHEDULE = "configs/policies/open_loop_v1.yaml"


def _write(tmp_path, hp_changes=None, drop=(), name="c.yaml", doc=None) -> Path:
    cfg = copy.deepcopy(BASE) if doc is None else doc
    if doc is None:
        cfg[ENV].update(hp_changes or {})
        for k in drop:
            cfg[ENV].pop(k, None)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return p


def _main(capsys, argv):
    """agents.train in-process: (exit code, stdout, stderr); argparse's usage errors are SystemExit(2)."""
    try:
        rc = train_mod.main(argv)
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def _one_line_error(rc, err):
    assert rc == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "error:" in lines[0] and "Traceback" not in err, err
    return lines[0]


# --- the schema ----------------------------------------------------------------------------------
def test_the_schema_is_one_table_of_every_key():
    assert set(SCHEMA) == set(PPO_KEYS) | set(OUR_KEYS) and not set(PPO_KEYS) & set(OUR_KEYS)
    assert train_mod.PPO_KEYS == PPO_KEYS and train_mod.OUR_KEYS == OUR_KEYS
    for key, typ, allowed, default, meaning in schema_rows():
        assert typ and allowed and default and meaning, key
    table = schema_markdown().splitlines()
    assert table[0].startswith("| key | type | allowed | default | meaning |")
    assert len(table) == 2 + len(SCHEMA)
    assert all(row.count(" | ") == 4 for row in table[2:])  # a "|" inside a cell is escaped


def test_the_shipped_configs_pass_the_schema():
    files = sorted(glob.glob(str(ROOT / "configs/ppo/*.yaml")) + glob.glob(str(ROOT / "agents/pretrained/ppo_*/config.yaml")))
    assert len(files) >= 10
    for f in files:
        env_id, hp = train_mod.load_config(f)  # a run's config.yaml (with its _run) too
        assert env_id in f or env_id.startswith("TetherAerocapture"), f
        assert set(hp) <= set(SCHEMA)


def test_a_valid_config_keeps_the_values_the_trainer_always_passed(tmp_path):
    p = _write(tmp_path, {"learning_rate": "3e-4", "gamma": 1, "n_envs": 4.0, "eval_freq": 1.28e2,
                          "normalize": {"norm_obs": True, "clip_obs": 10}})
    _, hp = train_mod.load_config(p)
    assert hp["learning_rate"] == 3e-4 and isinstance(hp["learning_rate"], float)
    assert hp["gamma"] == 1.0 and isinstance(hp["gamma"], float)
    assert hp["n_envs"] == 4 and isinstance(hp["n_envs"], int) and hp["eval_freq"] == 128
    assert hp["n_steps"] == 32 and hp["normalize"] == {"norm_obs": True, "clip_obs": 10.0}


# key, value, a fragment of the message (the value or the allowed range); each is a one-line exit 2
BAD = [
    ("gamma", 1.5, "1.5 is not a number in (0, 1]"),
    ("gamma", 0, "0 is not a number in (0, 1]"),
    ("gae_lambda", -0.1, "-0.1 is not a number in [0, 1]"),
    ("clip_range", 0, "0 is not a finite number > 0"),
    ("learning_rate", "abc", "'abc' is not a finite number > 0"),
    ("learning_rate", math.nan, "nan is not a finite number > 0"),
    ("learning_rate", -1e-3, "-0.001 is not a finite number > 0"),
    ("n_steps", 0, "0 is not an integer >= 1"),
    ("n_steps", 12.5, "12.5 is not an integer >= 1"),
    ("batch_size", 10_000, "10000 is not an integer in [2, n_steps x n_envs = 128]"),
    ("batch_size", 1, "1 is not an integer in [2, n_steps x n_envs = 128]"),
    ("n_epochs", 0, "0 is not an integer in [1, 10000]"),
    ("n_envs", 0, "0 is not an integer in [1, 65536]"),
    ("n_envs", "four", "'four' is not an integer"),
    ("ent_coef", -0.1, "-0.1 is not a finite number >= 0"),
    ("vf_coef", math.inf, "inf is not a finite number >= 0"),
    ("max_grad_norm", 0, "0 is not a finite number > 0"),
    ("target_kl", -1, "-1 is not null or a finite number > 0"),
    ("use_sde", "yes", "'yes' is not true or false"),
    ("sde_sample_freq", -2, "-2 is not an integer >= -1"),
    ("normalize_advantage", 1, "1 is not true or false"),
    ("device", "gpu", "'gpu' is not one of cpu, cuda, auto"),
    ("policy", "CnnPolicy", "'CnnPolicy' is not one of MlpPolicy"),
    ("policy_kwargs", {"net_arch": [0]}, "net_arch: [0] is not a list of at most 16 layer widths in [1, 4096]"),
    ("policy_kwargs", {"net_arch": {"pi": [8]}}, "net_arch: {'pi': [8]} is not a list of widths or a mapping"),
    ("policy_kwargs", {"activation_fn": "sigmoid"}, "activation_fn: 'sigmoid' is not one of tanh, relu, elu, gelu"),
    ("policy_kwargs", {"dropout": 0.1}, "unknown key 'dropout'; allowed: net_arch"),
    ("policy_kwargs", {"log_std_init": "big"}, "log_std_init: 'big' is not a number in [-20, 20]"),
    ("policy_kwargs", {"log_std_init": 1e300}, "log_std_init: 1e+300 is not a number in [-20, 20]"),
    ("normalize", {"clip_obs": -1}, "clip_obs: -1 is not a finite number > 0"),
    ("normalize", {"gamma": 0.9}, "unknown key 'gamma'; allowed: norm_obs"),
    ("normalize", False, "False is not a mapping"),
    ("env_kwargs", {"wings": 2}, "unknown key 'wings'; allowed: scenario, model, action_mode"),
    ("env_kwargs", {"action_mode": "fly"}, "action_mode: 'fly' is not one of 'rate', 'tension'"),
    ("env_kwargs", {"ctrl_dt_s": -1}, "ctrl_dt_s: -1"),
    ("env_kwargs", {"scenario": "nowhere"}, "nowhere"),
    ("env_kwargs", {"render_mode": "human"}, "render_mode: 'human' is not allowed"),
    ("env_kwargs", [1, 2], "[1, 2] is not a mapping"),
    ("eval_freq", 0, "0 is not an integer >= 1"),
    ("eval_freq", -5, "-5 is not an integer >= 1"),
    ("n_eval_episodes", 0, "0 is not an integer in [1, 100000]"),
    ("n_eval_episodes", 10**8, "100000000 is not an integer in [1, 100000]"),
    ("checkpoint_freq", "often", "'often' is not an integer >= 1"),
    ("eval_seed_base", -1, "-1 is not an integer >= 0"),
    ("eval_seed_base", 999_999_999, "is above the evaluation seeds"),
    ("eval_seed_base", 0, "overlap the training lanes' seeds [0, 4) of --seed 0"),
    ("frame_stack", 0, "0 is not an integer in [1, 64]"),
    ("residual_schedule", "nowhere.yaml", "'nowhere.yaml': no such file"),
    ("residual_schedule", 5, "5 is not an existing schedule file"),
    ("residual_scale", 0.3, "is set without residual_schedule or residual_policy"),
    ("residual_policy", "npc:x.yaml", "'npc:x.yaml' is not scheduled:<file.yaml>"),
    ("lagrangian", {"lr": -1}, "lagrangian.lr: -1 is outside the allowed range [0, inf)"),
    ("lagrangian", {"lr": True}, "lagrangian.lr: True is not a number"),
    ("lagrangian", [1], "lagrangian: expected a mapping"),
    ("curriculum", [{"from_step": 5, "tiers": {"nominal": 1}}], "curriculum[0].from_step: the first stage starts at 0"),
    ("curriculum", [{"from_step": 0, "tiers": {"nominal": 10**400}}], "curriculum[0].tiers.nominal"),
    ("eval_dispersions", ["mars"], "eval_dispersions: ['mars'] must be a non-empty list"),
    ("n_timesteps", 10, "10 is not an integer in [128, 1,000,000,000,000]: at least one rollout"),
    ("n_timesteps", "lots", "'lots' is not an integer"),
    ("n_timesteps", 10**400, "is not an integer in [n_steps x n_envs"),
    ("n_env", 4, "unknown key 'n_env'; allowed: learning_rate"),
]


@pytest.mark.parametrize("key, value, fragment", BAD, ids=[f"{k}={v!r}"[:40] for k, v, _ in BAD])
def test_a_bad_key_is_one_line_naming_the_file_id_key_value_and_range(tmp_path, capsys, key, value, fragment):
    p = _write(tmp_path, {key: value})
    out = tmp_path / "runs"
    rc, _, err = _main(capsys, ["--config", str(p), "--out", str(out), "--name", "r"])
    line = _one_line_error(rc, err)
    assert f"{p}: {ENV}: " in line and key in line and fragment in line, line
    assert not out.exists()  # nothing written
    with pytest.raises(ValueError, match=key):  # the library call says the same
        train_mod.train(p, out=out, run_name="r", progress=False)
    assert not out.exists()


def test_a_residual_is_checked_for_its_range_plan_and_mode(tmp_path, capsys):
    cases = [({"residual_schedule": SCHEDULE, "residual_scale": 2}, "residual_scale: 2 is not a number in (0, 1]"),
             ({"residual_schedule": SCHEDULE, "residual_policy": "scheduled:x.yaml"}, "give one base, not both"),
             ({"residual_schedule": "configs/scenarios/control_benchmark_v1.yaml"}, "residual_schedule"),
             ({"residual_schedule": SCHEDULE, "env_kwargs": {"action_mode": "tension", "ctrl_dt_s": 20.0}},
              "a residual adds to a reel-rate plan, but env_kwargs.action_mode is 'tension'")]
    length = tmp_path / "length.yaml"
    length.write_text("versus: time_s\ncommand: length_km\npoints: [[0, 1], [100, 2]]\n")
    cases.append(({"residual_schedule": str(length)}, "is a schedule of length_km versus time_s"))
    for changes, fragment in cases:
        p = _write(tmp_path, changes)
        line = _one_line_error(*_main(capsys, ["--config", str(p), "--check"])[::2])
        assert f"{p}: {ENV}: " in line and fragment in line, line
    p = _write(tmp_path, {"residual_schedule": SCHEDULE, "residual_scale": 0.3})
    rc, out, err = _main(capsys, ["--config", str(p), "--check"])
    assert rc == 0, err


def test_device_cuda_is_refused_where_there_is_none(tmp_path, capsys):
    import torch

    p = _write(tmp_path, {"device": "cuda"})
    rc, _, err = _main(capsys, ["--config", str(p), "--check"])
    if torch.cuda.is_available():
        assert rc == 0, err
    else:
        assert "device: 'cuda' is not available here" in _one_line_error(rc, err)


@pytest.mark.parametrize("text, fragment", [
    ("a: [1, 2\n", "not YAML: expected ',' or ']'"),
    ("TetherAerocapture-v1:\n\tgamma: 1\n", "not YAML: found character '\\t' that cannot start any token (line 2"),
    ("- 1\n- 2\n", "expected a mapping keyed by environment id"),
    ("", "expected a mapping keyed by environment id"),
    ("TetherAerocapture-v1: 5\n", "TetherAerocapture-v1: 5 is not a mapping of training keys"),
    ("TetherAerocapture-v9: {}\n", "key 'TetherAerocapture-v9' is not an environment id"),
    ("TetherAerocapture-v1: {gamma: 0.9, gamma: 0.8}\n", "key 'gamma' is given twice"),
    ("TetherAerocapture-v0: {}\nTetherAerocaptureDumbbell-v0: {}\n", "several environment ids"),
])
def test_a_bad_file_is_one_line(tmp_path, capsys, text, fragment):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    line = _one_line_error(*_main(capsys, ["--config", str(p), "--out", str(tmp_path / "runs")])[::2])
    assert str(p) in line and fragment in line, line
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("flags, fragment", [
    (["--seed", "-1"], "argument --seed: '-1' is not an integer >= 0"),
    (["--seed", "abc"], "argument --seed: 'abc' is not an integer >= 0"),
    (["--seed", "1000000000"], "--seed: 1000000000: the training lanes' seeds"),
    (["--total-timesteps", "0"], "--total-timesteps: 0 is not an integer in [128, "),
    (["--total-timesteps", "-5"], "--total-timesteps: -5 is not an integer in [128, "),
    (["--total-timesteps", "1e5"], "argument --total-timesteps: '1e5' is not an integer"),
    (["--env-id", "Nope-v9"], "--env-id: 'Nope-v9' is not an environment id"),
    (["--env-id", "TetherAerocapture-v0"], "--env-id: 'TetherAerocapture-v0': "),
    (["--name", "../escape"], "--name: '../escape' is not a folder name"),
    (["--name", ""], "--name: '' is not a folder name"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_a_bad_flag_is_one_line_naming_it(tmp_path, capsys, flags, fragment):
    p = _write(tmp_path)
    line = _one_line_error(*_main(capsys, ["--config", str(p), "--out", str(tmp_path / "runs"), *flags])[::2])
    assert fragment in line, line
    assert not (tmp_path / "runs").exists()


def test_a_missing_config_or_a_folder_is_one_line(tmp_path, capsys):
    line = _one_line_error(*_main(capsys, ["--config", str(tmp_path / "nope.yaml")])[::2])
    assert "--config: " in line and "nope.yaml': no such file" in line
    line = _one_line_error(*_main(capsys, ["--config", str(tmp_path)])[::2])
    assert "no such file (a folder)" in line
    line = _one_line_error(*_main(capsys, [])[::2])
    assert "--config" in line


def test_the_command_line_gives_one_line_and_exit_2_not_a_traceback(tmp_path):
    p = _write(tmp_path, {"gamma": 1.5})
    out = subprocess.run([sys.executable, "-m", "agents.train", "--config", str(p), "--out", str(tmp_path / "runs")],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 2 and out.stderr.strip().count("\n") == 0, out.stderr
    assert f"{p}: {ENV}: gamma: 1.5 is not a number in (0, 1]" in out.stderr
    assert not (tmp_path / "runs").exists()


# --- the run directory ---------------------------------------------------------------------------
def test_an_earlier_run_is_refused_without_overwrite(tmp_path, capsys):
    p = _write(tmp_path)
    runs = tmp_path / "runs"
    done = runs / "done"
    done.mkdir(parents=True)
    (done / "config.yaml").write_text("x: 1\n")
    (done / "model.zip").write_text("x")
    line = _one_line_error(*_main(capsys, ["--config", str(p), "--out", str(runs), "--name", "done"])[::2])
    assert "already holds a finished training run; pass --overwrite" in line
    (done / RUN_STATUS).write_text(json.dumps({"complete": False, "steps": 3, "reason": "SIGTERM"}))
    line = _one_line_error(*_main(capsys, ["--config", str(p), "--out", str(runs), "--name", "done"])[::2])
    assert "already holds an incomplete training run" in line
    rc, out, err = _main(capsys, ["--config", str(p), "--out", str(runs), "--name", "done", "--overwrite", "--check"])
    assert rc == 0 and "(replacing it)" in out, err
    assert (done / "model.zip").exists()  # --check writes (and removes) nothing
    other = runs / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    line = _one_line_error(*_main(capsys, ["--config", str(p), "--out", str(runs), "--name", "other", "--overwrite"])[::2])
    assert "holds other files (not a run of agents.train)" in line and (other / "notes.txt").exists()
    (runs / "empty").mkdir()
    assert _main(capsys, ["--config", str(p), "--out", str(runs), "--name", "empty", "--check"])[0] == 0
    (tmp_path / "afile").write_text("x")
    line = _one_line_error(*_main(capsys, ["--config", str(p), "--out", str(tmp_path / "afile")])[::2])
    assert "--out: " in line and "is a file" in line


# --- the steps -----------------------------------------------------------------------------------
def test_check_says_how_the_steps_round_up_and_writes_nothing(tmp_path, capsys):
    p = _write(tmp_path, {"n_envs": 16, "n_steps": 256, "batch_size": 256})
    rc, out, err = _main(capsys, ["--config", str(p), "--total-timesteps", "20000", "--out", str(tmp_path / "runs"),
                                  "--name", "r", "--check"])
    assert rc == 0, err
    assert out.splitlines()[0] == "20,000 steps round up to 20,480 (5 rollouts of 4,096)"
    assert "20,480 steps (5 rollouts of 4,096)" in out.splitlines()[1]
    assert not (tmp_path / "runs").exists()
    assert rounding_note(4096, 4096) == (4096, None)
    assert rounding_note(1, 4096) == (4096, "1 steps round up to 4,096 (1 rollout of 4,096)")


def test_env_kwargs_keys_are_the_environments_own_arguments():
    from tether_env.envs.core import build_config

    assert "dispersions" in env_arguments() and "reward_weights" in env_arguments()
    import inspect

    assert env_arguments() == tuple(inspect.signature(build_config).parameters)


# --- interrupted and incomplete runs ---------------------------------------------------------------
def _fake_run(path: Path, status=None, model=True) -> Path:
    path.mkdir(parents=True)
    (path / "config.yaml").write_text(yaml.safe_dump({ENV: BASE[ENV]}))
    if model:
        (path / "model.zip").write_text("not a model")
    if status is not None:
        (path / RUN_STATUS).write_text(json.dumps(status))
    return path


def test_an_incomplete_run_is_refused_by_name(tmp_path):
    stopped = _fake_run(tmp_path / "stopped", {"complete": False, "steps": 4096, "reason": "SIGTERM", "saved": True})
    running = _fake_run(tmp_path / "running", {"complete": False, "steps": 0, "reason": "running"})
    failed = _fake_run(tmp_path / "failed", {"complete": False, "steps": 64, "reason": "error: ValueError"})
    no_model = _fake_run(tmp_path / "no_model", model=False)
    bad = _fake_run(tmp_path / "bad", model=True)
    (bad / RUN_STATUS).write_text("{not json")
    assert run_status(stopped) == "stopped by SIGTERM at 4,096 steps"
    for run, fragment in [(stopped, r"\(stopped by SIGTERM at 4,096 steps\)"), (running, "not finished"),
                          (failed, r"stopped by an error \(ValueError\) at 64 steps"),
                          (no_model, "no model.zip: training did not finish"), (bad, "status.json is unreadable")]:
        with pytest.raises(ValueError, match=rf"ppo:{run}: the training run is incomplete .*{fragment}"):
            PPOPolicy(run)
        with pytest.raises(ValueError, match=re.escape(str(run))):  # the registry's own check may come first
            make_policy(f"ppo:{run}")
    with pytest.raises(ValueError, match="the training run is incomplete"):
        PPOPolicy(stopped / "model.zip")  # the model file of an incomplete run too


def test_the_shipped_runs_have_no_status_file_and_are_complete():
    runs = sorted(p.parent for p in (ROOT / "agents/pretrained").glob("ppo_*/model.zip"))
    assert len(runs) >= 5
    for run in runs:
        assert run_status(run) is None, run


@pytest.fixture
def tiny_training(monkeypatch):
    """The trainer sped up for the in-process tests: the held-out check replaced by a stub (its
    first call may send a signal)."""
    calls = []

    def fake_eval(*args, **kwargs):
        calls.append(1)
        if hooks.get("signal") and len(calls) == 1:
            os.kill(os.getpid(), hooks["signal"])
        return {"success_rate": 0.0, "within_limits_rate": 0.0, "mean_return": 0.0}

    hooks: dict = {}
    monkeypatch.setattr(train_mod, "evaluate_vec", fake_eval)
    return hooks


@pytest.mark.slow
def test_a_finished_run_is_marked_complete_and_records_the_steps(tmp_path, tiny_training):
    p = _write(tmp_path, {"n_timesteps": 200})
    run = train_mod.train(p, seed=1, out=tmp_path / "runs", run_name="r", progress=False)
    status = json.loads((run / RUN_STATUS).read_text())
    assert status["complete"] is True and status["steps"] == 256 and status["requested_steps"] == 200
    summary = json.loads((run / "summary.json").read_text())
    assert summary["timesteps"] == 256 and summary["requested_timesteps"] == 200
    assert yaml.safe_load((run / "config.yaml").read_text())["_run"]["timesteps"] == 256
    assert run_status(run) is None
    with pytest.raises(ValueError, match="already holds a finished training run"):
        train_mod.train(p, seed=1, out=tmp_path / "runs", run_name="r", progress=False)
    again = train_mod.train(p, seed=1, out=tmp_path / "runs", run_name="r", progress=False, overwrite=True)
    assert again == run and json.loads((run / RUN_STATUS).read_text())["complete"] is True


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_learning_saves_the_model_marked_incomplete(tmp_path, tiny_training, sig):
    tiny_training["signal"] = sig  # at the first held-out check, 64 steps in
    p = _write(tmp_path, {"n_timesteps": 4096, "eval_freq": 64})
    with pytest.raises(train_mod.TrainingInterrupted) as info:
        train_mod.train(p, seed=1, out=tmp_path / "runs", run_name="r", progress=False)
    run = tmp_path / "runs" / "r"
    assert info.value.signum == sig and info.value.run == run and info.value.saved
    name = signal.Signals(sig).name
    assert f"stopped by {name} at 64 of 4,096 steps" in str(info.value)
    status = json.loads((run / RUN_STATUS).read_text())
    assert status == {**status, "complete": False, "steps": 64, "reason": name, "saved": True}
    assert (run / "model.zip").is_file() and (run / "vecnormalize.pkl").is_file()
    assert not (run / "summary.json").exists()
    with pytest.raises(ValueError, match=rf"ppo:{run}: the training run is incomplete \(stopped by {name} at 64 steps\)"):
        make_policy(f"ppo:{run}")
    assert signal.getsignal(sig) in (signal.default_int_handler, signal.SIG_DFL)  # the handlers are put back


def test_a_signal_during_set_up_leaves_no_run_directory(tmp_path, monkeypatch):
    def interrupted_make_venv(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        raise AssertionError("the handler raises first")

    monkeypatch.setattr(train_mod, "make_venv", interrupted_make_venv)
    p = _write(tmp_path)
    with pytest.raises(train_mod.TrainingInterrupted, match="before training started; no run directory kept"):
        train_mod.train(p, out=tmp_path / "runs", run_name="r", progress=False)
    assert not (tmp_path / "runs" / "r").exists()


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_the_command_stopped_by_a_signal_exits_and_its_run_is_refused(tmp_path, sig):
    """A real ``python -m agents.train`` (a tiny config long enough not to finish), signalled once its
    first checkpoint is written: it exits 128 + the signal with one line, leaves no process behind,
    and its run is marked incomplete and refused by name."""
    import psutil

    p = _write(tmp_path, {"n_envs": 2, "n_steps": 8, "batch_size": 16, "n_timesteps": 1_000_000,
                          "checkpoint_freq": 16}, drop=("eval_freq",))
    run = tmp_path / "runs" / "r"
    proc = subprocess.Popen([sys.executable, "-m", "agents.train", "--config", str(p), "--out", str(tmp_path / "runs"),
                             "--name", "r", "--no-progress"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, process_group=0)
    try:
        for _ in range(6000):  # wait (at most ~10 min, a hang guard) for the first checkpoint
            if proc.poll() is not None or list((run / "checkpoints").glob("model_*_steps.zip")):
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.communicate()
        family = [psutil.Process(proc.pid), *psutil.Process(proc.pid).children(recursive=True)]
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    name = signal.Signals(sig).name
    assert proc.returncode == 128 + sig, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and f"stopped by {name} at " in lines[0] and "marked incomplete" in lines[0], err
    assert not any(q.is_running() and q.status() != psutil.STATUS_ZOMBIE for q in family)
    status = json.loads((run / RUN_STATUS).read_text())
    assert status["complete"] is False and status["reason"] == name and status["steps"] >= 16
    assert (run / "model.zip").is_file() and (run / "vecnormalize.pkl").is_file()
    with pytest.raises(ValueError, match=rf"the training run is incomplete \(stopped by {name} at "):
        make_policy(f"ppo:{run}")
    ev = subprocess.run([sys.executable, "-m", "agents.evaluate", "--policy", f"ppo:{run}", "--episodes", "1",
                         "--workers", "1", "--out", str(tmp_path / "eval")], cwd=ROOT, capture_output=True,
                        text=True, timeout=300)
    assert "the training run is incomplete" in ev.stderr and "Traceback" not in ev.stderr, ev.stderr


# --- fuzz ----------------------------------------------------------------------------------------
COMMON = dict(deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                     HealthCheck.too_slow])
BOUNDED = settings(max_examples=60, derandomize=True, **COMMON)
LONG = settings(max_examples=600, **COMMON)

hostile = st.one_of(
    st.integers(), st.just(10**400), st.just(-(10**400)), st.integers(min_value=-3, max_value=300),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(min_value=-2, max_value=2),
    st.text(max_size=8), st.booleans(), st.none(),
    st.sampled_from(["3e-4", "1e5", "tanh", "relu", "cpu", "auto", "cuda", "nominal", "gram", "MlpPolicy", SCHEDULE,
                     "scheduled:configs/policies/scheduled_v1.yaml", "rate", "tension", "measured", "full"]),
    st.lists(st.integers(min_value=-2, max_value=40), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
#: nested keys worth reaching into, each with the section it belongs to
NESTED = {"env_kwargs": ["action_mode", "ctrl_dt_s", "dispersions", "observation", "reward_weights", "scenario",
                         "model", "enforce_limits", "shaping_gamma", "sensor_noise_level", "overrides", "wings"],
          "policy_kwargs": ["net_arch", "activation_fn", "log_std_init", "ortho_init", "dropout"],
          "normalize": ["norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon", "gamma"],
          "lagrangian": ["cost_limit", "lr", "lambda_init", "lambda_max", "rate"]}
#: values of the right type, often in range (so that a fair share of the cases is accepted)
PLAUSIBLE = {"number": st.floats(min_value=0.0, max_value=1.0), "integer": st.integers(min_value=-1, max_value=300),
             "boolean": st.booleans(), "number or null": st.one_of(st.none(), st.floats(min_value=0.0, max_value=1.0))}


def _value_for(key):
    typ = SCHEMA[key].type if key in SCHEMA else ""
    good = PLAUSIBLE.get(typ, hostile)
    return st.one_of(good, good, hostile)


top_changes = st.lists(st.sampled_from([*SCHEMA, "n_env", "colour"]).flatmap(
    lambda key: st.tuples(st.just(key), _value_for(key))), max_size=2)
top_changes = st.one_of(st.lists(st.sampled_from([*SCHEMA, "n_env", "colour"]).flatmap(
    lambda key: st.tuples(st.just(key), PLAUSIBLE.get(SCHEMA[key].type if key in SCHEMA else "", hostile))),
    max_size=1), top_changes)
nested_changes = st.lists(st.sampled_from(list(NESTED)).flatmap(
    lambda sec: st.tuples(st.just(sec), st.sampled_from(NESTED[sec]), hostile)), max_size=1)
flag_values = st.fixed_dictionaries({}, optional={
    "--seed": st.integers(min_value=0, max_value=9).map(str),
    "--total-timesteps": st.integers(min_value=128, max_value=1000).map(str)}) | st.fixed_dictionaries({}, optional={
    "--seed": st.one_of(st.integers(min_value=0, max_value=100).map(str), st.integers(min_value=0, max_value=9).map(str),
                        st.integers(min_value=-5, max_value=10**10).map(str), st.text(max_size=5)),
    "--total-timesteps": st.one_of(st.integers(min_value=100, max_value=5000).map(str),
                                   st.integers(min_value=128, max_value=1000).map(str),
                                   st.integers(min_value=-10, max_value=10**13).map(str), st.text(max_size=5)),
    "--env-id": st.sampled_from([ENV, ENV, ENV, ENV, "TetherAerocapture-v1", "Nope-v0", ""]),
    "--name": st.sampled_from(["r", "r2", "x y", "a/b", "..", ""]),
})


def _fuzz_case(tmp_path, top, nested, flags, check: bool):
    hp = copy.deepcopy(BASE[ENV])
    for key, value in top:
        hp[key] = value
    for sec, key, value in nested:
        if not isinstance(hp.get(sec), dict):
            hp[sec] = {}
        hp[sec][key] = value
    p = tmp_path / "fuzz.yaml"
    p.write_text(yaml.safe_dump({ENV: hp}, sort_keys=False))
    argv = ["--config", str(p), "--out", str(tmp_path / "runs"), "--no-progress", "--overwrite"]
    if "--name" not in flags:
        argv += ["--name", "r"]
    for flag, value in flags.items():
        argv.append(f"{flag}={value}")
    if check:
        argv.append("--check")
    names = [k for k, _ in top] + [s for s, _, _ in nested] + list(flags) + ["argument --", "--name", "--out"]
    return argv, names


def _assert_outcome(rc, err, names, started=None):
    assert rc in (0, 2), (rc, err)
    if rc == 2:
        line = _one_line_error(rc, err)
        assert started is None or not started, line
        assert any(n in line for n in names), line


def _fuzz_check(tmp_path, capsys, top, nested, flags):
    argv, names = _fuzz_case(tmp_path, top, nested, flags, check=True)
    rc, out, err = _main(capsys, argv)
    _assert_outcome(rc, err, names)
    if rc == 0:
        assert "ok: " in out
    assert not (tmp_path / "runs").exists()


@BOUNDED
@given(top=top_changes, nested=nested_changes, flags=flag_values)
def test_fuzz_check_is_ok_or_a_one_line_error_naming_the_key(tmp_path, capsys, top, nested, flags):
    _fuzz_check(tmp_path, capsys, top, nested, flags)


@pytest.mark.slow
@LONG
@given(top=top_changes, nested=nested_changes, flags=flag_values)
def test_fuzz_check_long(tmp_path, capsys, top, nested, flags):
    _fuzz_check(tmp_path, capsys, top, nested, flags)


class _Started(Exception):
    pass


@pytest.mark.slow
@settings(max_examples=25, derandomize=True, **COMMON)
@given(top=top_changes, nested=nested_changes, flags=flag_values)
def test_fuzz_the_real_path_starts_training_or_is_a_one_line_error(tmp_path, capsys, monkeypatch, top, nested, flags):
    """The command without --check: every accepted case gets as far as the learner (stopped there,
    no training), every refused one is a one-line exit 2; the set-up in between never raises."""
    import shutil

    from stable_baselines3 import PPO

    def stop(self, *args, **kwargs):
        raise _Started()

    monkeypatch.setattr(PPO, "learn", stop)
    argv, names = _fuzz_case(tmp_path, top, nested, flags, check=False)
    try:
        plan = train_mod.prepare(*_plan_args(argv))
    except (ValueError, SystemExit):
        plan = None
    capsys.readouterr()  # what the look-ahead printed
    assume(plan is None or (plan.n_envs <= 64 and plan.rollout <= 65536))  # a large run: not what this tests
    started = False
    try:
        rc, _, err = _main(capsys, argv)
    except _Started:
        rc, err, started = 0, "", True
    _assert_outcome(rc, err, names, started)
    if rc == 0:
        assert started
    shutil.rmtree(tmp_path / "runs", ignore_errors=True)


def _plan_args(argv):
    args = train_mod.build_parser().parse_args(argv)
    return args.config, args.total_timesteps, args.seed, args.out, args.env_id, args.name, args.overwrite
