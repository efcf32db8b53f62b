"""agents.train's ``algo: RecurrentPPO`` (sb3-contrib's LSTM policy) and ``history`` (the measurement
record as extra observation): they train, save, load as ``ppo:<run>`` and fly the evaluation's paths
deterministically; the history observation is the same in training, in the held-out check
(tether_env.envs.wrappers.MeasurementHistoryVector) and in flight (PPOPolicy); the schema refuses
bad values by name; the default config trains as before.
"""

from __future__ import annotations

import copy
import hashlib
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.evaluation.evaluate import _worker, fly_batched
from agents.evaluation.registry import make_policy
from agents.training import ppo as train_mod
from agents.training.history import history_vecenv
from agents.training.schema import SCHEMA, schema_markdown
from tether_env.envs import env_id_kwargs
from tether_env.envs.core import lanes_measurements
from tether_env.envs.sb3 import TetherAerocaptureSB3VecEnv
from tether_env.envs.vector import TetherAerocaptureVectorEnv
from tether_env.envs.wrappers import MeasurementHistoryVector

pytest.importorskip("sb3_contrib")

ENV = "TetherAerocaptureDumbbell-v1"
ENV_KW = {"action_mode": "rate", "ctrl_dt_s": 20.0, "dispersions": "nominal"}
BASE = {"env_kwargs": ENV_KW, "n_envs": 2, "n_timesteps": 128, "n_steps": 64, "batch_size": 64, "n_epochs": 1,
        "policy_kwargs": {"net_arch": [8], "activation_fn": "tanh"}, "eval_freq": 128, "n_eval_episodes": 2}
RECURRENT = {**BASE, "algo": "RecurrentPPO",
             "policy_kwargs": {"net_arch": [8], "activation_fn": "tanh", "lstm_hidden_size": 8, "n_lstm_layers": 1}}
HISTORY = {**BASE, "history": {"every_s": 40, "horizon_s": 400}}


def _config(tmp_path: Path, hp: dict, name: str = "c.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump({ENV: copy.deepcopy(hp)}, sort_keys=False))
    return p


def _train(tmp_path: Path, hp: dict, name: str, seed: int = 1) -> Path:
    return train_mod.train(_config(tmp_path, hp, f"{name}.yaml"), seed=seed, out=tmp_path / "runs", progress=False,
                           run_name=name, argv=["test"])


def _weights(run: Path) -> dict[str, str]:
    with zipfile.ZipFile(run / "model.zip") as z:
        return {n: hashlib.sha256(z.read(n)).hexdigest() for n in z.namelist() if n.endswith(".pth")}


def _fly(run: Path) -> tuple[list[dict], list[dict]]:
    """Two episodes as lanes (fly_batched) and one at a time (_worker), the rows without wall time."""
    scenario, model = env_id_kwargs(ENV)["scenario"], env_id_kwargs(ENV)["model"]
    name = f"ppo:{run}"
    pol = make_policy(name)
    assert pol.batchable
    batched = fly_batched(name, pol, [5, 6], scenario, "nominal", model, ENV_KW["ctrl_dt_s"])
    single = _worker((name, [5, 6], scenario, "nominal", model, ENV_KW["ctrl_dt_s"], False), policy=make_policy(name))

    def strip(rows):
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]

    return strip(batched), strip(single)


@pytest.fixture(scope="module")
def recurrent_run(tmp_path_factory):
    return _train(tmp_path_factory.mktemp("recurrent"), RECURRENT, "lstm")


@pytest.fixture(scope="module")
def history_run(tmp_path_factory):
    return _train(tmp_path_factory.mktemp("history"), HISTORY, "hist")


def test_the_schema_has_the_new_keys():
    assert {"algo", "history"} <= set(SCHEMA)
    md = schema_markdown()
    assert "`algo`" in md and "`history`" in md and "lstm_hidden_size" in md


def test_a_recurrent_run_trains_loads_and_flies_deterministically(recurrent_run):
    from sb3_contrib import RecurrentPPO

    cfg = yaml.safe_load((recurrent_run / "config.yaml").read_text())
    assert cfg[ENV]["algo"] == "RecurrentPPO"
    model = RecurrentPPO.load(recurrent_run / "model.zip", device="cpu")
    assert model.policy.lstm_hidden_state_shape == (1, 1, 8)
    pol = make_policy(f"ppo:{recurrent_run}")
    assert pol.recurrent and pol._layers is None  # the numpy actor (and its cache) is not used
    batched, single = _fly(recurrent_run)
    assert batched == single  # a lane flies as it flies alone
    again, _ = _fly(recurrent_run)
    assert again == batched  # deterministic: the same rows twice


def test_the_lstm_state_is_carried_and_reset_at_each_episode_start(recurrent_run):
    pol = make_policy(f"ppo:{recurrent_run}")
    venv = TetherAerocaptureVectorEnv(1, **env_id_kwargs(ENV), **ENV_KW)
    venv.reset(seed=[5])
    m = lanes_measurements(venv.batch, [0])[0]
    pol.reset(venv.cfg.scenario)
    first = pol.command(m)
    h = pol._lstm[0].copy()
    assert np.any(h != 0.0)  # the state moved on
    pol.reset(venv.cfg.scenario)  # a new episode: zeros and episode_start again
    assert not np.any(pol._lstm[0]) and pol._starts_one.all()
    assert pol.command(m) == first
    venv.close()


def test_a_history_run_trains_loads_and_flies_deterministically(history_run):
    cfg = yaml.safe_load((history_run / "config.yaml").read_text())
    assert cfg[ENV]["history"] == {"every_s": 40.0, "horizon_s": 400.0}
    pol = make_policy(f"ppo:{history_run}")
    assert pol._record is not None and pol._record.n_extra == 10 * 7  # 10 samples x (6 keys + mask)
    batched, single = _fly(history_run)
    assert batched == single
    again, _ = _fly(history_run)
    assert again == batched


def test_the_history_observation_is_the_same_in_training_in_the_check_and_in_flight(history_run):
    """The SB3 wrapper's observations (training), MeasurementHistoryVector's (the held-out check) and
    the observations PPOPolicy builds from the measurements (before normalisation) agree bit for bit
    over the first episode of two lanes, under the same actions."""
    every, horizon = 40.0, 400.0
    seeds = [11, 12]
    train_env = history_vecenv(TetherAerocaptureSB3VecEnv(num_envs=2, **env_id_kwargs(ENV), **ENV_KW), every, horizon)
    train_env.seed(seeds[0])
    check_env = MeasurementHistoryVector(TetherAerocaptureVectorEnv(2, **env_id_kwargs(ENV), **ENV_KW), every, horizon)
    pol = make_policy(f"ppo:{history_run}")
    seen: list[np.ndarray] = []
    pol.normalise = lambda o: (seen.append(o.copy()), o)[1]  # the raw observation it flies on
    pol.actions = lambda o: np.zeros(len(o))
    pol.reset_batch(check_env.unwrapped.cfg.scenario, 2)
    a = np.zeros((2, 1), dtype=np.float32)
    obs_t = train_env.reset()
    obs_c, _ = check_env.reset(seed=seeds)
    b = check_env.unwrapped.batch
    steps = 0
    while True:
        pol.command_batch(lanes_measurements(b, [0, 1]))
        np.testing.assert_array_equal(obs_t, obs_c)
        np.testing.assert_array_equal(seen[-1], obs_c)
        steps += 1
        obs_t, _, done_t, _ = train_env.step(a)
        obs_c, _, term, trunc, _ = check_env.step(a)
        if (term | trunc).any() or done_t.any():
            assert done_t.tolist() == (term | trunc).tolist()
            break
    assert steps > horizon / ENV_KW["ctrl_dt_s"]  # past the record's horizon
    assert obs_c[0, -10:].sum() == 10  # every sample taken
    train_env.close()
    check_env.close()


@pytest.mark.parametrize("change, fragment", [
    ({"algo": "SAC"}, "algo: 'SAC' is not one of PPO, RecurrentPPO"),
    ({"algo": "RecurrentPPO", "frame_stack": 4}, "frame_stack: 4 with algo RecurrentPPO"),
    ({"algo": "RecurrentPPO", "policy": "MlpPolicy"}, "policy: 'MlpPolicy' is not algo RecurrentPPO's policy"),
    ({"policy_kwargs": {"lstm_hidden_size": 8}}, "policy_kwargs: lstm_hidden_size: 8 is RecurrentPPO's"),
    ({"algo": "RecurrentPPO", "policy_kwargs": {"lstm_hidden_size": 0}}, "policy_kwargs: lstm_hidden_size: 0 is not an integer"),
    ({"algo": "RecurrentPPO", "policy_kwargs": {"n_lstm_layers": 17}}, "policy_kwargs: n_lstm_layers: 17 is not an integer"),
    ({"algo": "RecurrentPPO", "policy_kwargs": {"shared_lstm": True}}, "policy_kwargs: shared_lstm: true needs"),
    ({"history": {"every_s": 0}}, "history: every_s: 0 is not a finite number > 0"),
    ({"history": {"every_s": 30}}, "history: every_s: 30 s is not a whole number of control steps"),
    ({"history": {"every_s": 40, "horizon_s": 20}}, "history: horizon_s: 20 s is shorter than every_s"),
    ({"history": {"when": 3}}, "history: unknown key 'when'"),
    ({"history": [10, 450]}, "history: [10, 450] is not a mapping"),
])
def test_bad_values_are_refused_by_name(tmp_path, capsys, change, fragment):
    p = _config(tmp_path, {**BASE, **change})
    rc = train_mod.main(["--config", str(p), "--check", "--out", str(tmp_path / "runs")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert f"{ENV}: {fragment}" in err, err
    assert not (tmp_path / "runs").exists()


def test_history_defaults_fill_in():
    from agents.training.schema import validate

    hp = validate({**BASE, "env_kwargs": {**ENV_KW, "ctrl_dt_s": 10.0}, "history": {}}, "c", ENV).hp
    assert hp["history"] == {"every_s": 10.0, "horizon_s": 450.0}
    assert "history" not in validate(dict(BASE), "c", ENV).hp


def test_the_default_algo_trains_bit_identically(tmp_path):
    """``algo: PPO`` written out trains the same weights as a config without it (the default), and
    a run twice the same."""
    plain = _train(tmp_path, BASE, "plain", seed=2)
    again = _train(tmp_path, BASE, "again", seed=2)
    named = _train(tmp_path, {**BASE, "algo": "PPO", "policy": "MlpPolicy"}, "named", seed=2)
    assert _weights(plain) == _weights(again) == _weights(named)
