"""The measurement-history wrappers (tether_env.envs.wrappers): the appended record is the
measurements the environment handed out at the sampled steps (noise included), normalised by the
fixed scales, zero-padded with a mask; the wrapped environment passes Gymnasium's checker; the same
seed gives the same observations; and a vector lane equals the single wrapper on its seed."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tether_env  # noqa: F401 - registers the ids
from tether_env.envs.core import OBS_BOUND
from tether_env.envs.vector import TetherAerocaptureVectorEnv
from tether_env.envs.wrappers import HISTORY_KEYS, MeasurementHistory, MeasurementHistoryVector, history_scales, split

ID = "TetherAerocaptureDumbbell-v1"


def test_size_and_space():
    env = MeasurementHistory(gym.make(ID))
    assert env.n_samples == 45 and len(HISTORY_KEYS) == 6
    assert env.observation_space.shape == (10 + 6 * 45 + 45,)
    assert env.observation_space.dtype == np.float32
    sp = env.observation_space
    assert np.all(sp.low[10:280] == -OBS_BOUND) and np.all(sp.high[10:280] == OBS_BOUND)
    assert np.all(sp.low[280:] == 0.0) and np.all(sp.high[280:] == 1.0)
    full = MeasurementHistory(gym.make(ID, observation="full"), every_s=30.0, horizon_s=100.0)
    assert full.n_samples == 3 and full.observation_space.shape == (28 + 6 * 3 + 3,)


def test_the_keys_are_the_selecting_policies_record():
    select_data = pytest.importorskip("agents.policies.select_data")
    assert HISTORY_KEYS == tuple(select_data.RECORD_KEYS)


def test_the_history_is_the_measurements_read_step_by_step():
    env = MeasurementHistory(gym.make(ID, dispersions="nominal", sensor_noise="flight"), every_s=5.0, horizon_s=300.0)
    u = env.unwrapped
    off, scale = history_scales(u.cfg)
    obs, _ = env.reset(seed=7)
    _, hist, mask = split(obs, env.n_samples, env.base_dim)
    assert not hist.any() and not mask.any()
    read = {}
    for k in range(1, 400):
        obs, *_ = env.step(np.array([0.0 if k < 150 else 0.3], np.float32))
        m = u.measurements()
        if k % 5 == 0:
            read[k // 5 - 1] = np.array([m[key] for key in HISTORY_KEYS])
        base, hist, mask = split(obs, env.n_samples, env.base_dim)
        assert env.observation_space.contains(obs)
        filled = sorted(j for j in read if j < env.n_samples)
        assert np.flatnonzero(mask).tolist() == filled
        for j in filled:
            want = np.clip((read[j] - off) / scale, -OBS_BOUND, OBS_BOUND).astype(np.float32)
            assert np.array_equal(hist[j], want), (k, j)
        assert not hist[len(filled):].any()
    assert mask.all()  # 60 samples by 300 s


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")  # checking the wrapper is the point
def test_determinism_and_check_env():
    def run():
        env = MeasurementHistory(gym.make(ID, dispersions="nominal", sensor_noise="flight", sensor_bias="flight"))
        out = [env.reset(seed=3)[0]]
        for _ in range(60):
            out.append(env.step(np.array([0.5], np.float32))[0])
        return np.array(out)
    assert np.array_equal(run(), run())
    check_env(MeasurementHistory(gym.make(ID, overrides={"run.max_time_s": 30.0}), every_s=2.0, horizon_s=20.0),
              skip_render_check=True)


@pytest.mark.parametrize("kw, match", [
    ({"every_s": 0.0}, "every_s: 0.0 must be a finite number > 0"),
    ({"every_s": 2.5}, "every_s: 2.5 s is not a whole number of control steps"),
    ({"horizon_s": float("nan")}, "horizon_s: nan must be a finite number > 0"),
    ({"horizon_s": 5.0}, "horizon_s: 5 s is shorter than every_s"),
])
def test_bad_arguments_are_refused_by_name(kw, match):
    with pytest.raises(ValueError, match=match):
        MeasurementHistory(gym.make(ID), **kw)


def test_vector_lanes_equal_the_single_wrapper():
    n, seed = 3, 50
    kw = {"dispersions": "nominal", "sensor_noise": "flight", "overrides": {"run.max_time_s": 40.0}}
    venv = MeasurementHistoryVector(TetherAerocaptureVectorEnv(num_envs=n, scenario="control_benchmark_v1",
                                                               model="dumbbell", **kw), every_s=5.0, horizon_s=30.0)
    assert venv.single_observation_space.shape == (10 + 6 * 6 + 6,)
    singles = [MeasurementHistory(gym.make(ID, **kw), every_s=5.0, horizon_s=30.0) for _ in range(n)]
    vobs, _ = venv.reset(seed=seed)
    sobs = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    assert np.array_equal(vobs, np.array(sobs))
    for k in range(40):
        vobs, _, term, trunc, _ = venv.step(np.zeros((n, 1), np.float32))
        sobs = [e.step(np.zeros(1, np.float32))[0] for e in singles]
        assert np.array_equal(vobs, np.array(sobs)), k
    assert trunc.all()
    vobs, *_ = venv.step(np.zeros((n, 1), np.float32))  # the autoreset: an empty history again
    assert not split(vobs, venv.n_samples, venv.base_dim)[2].any()
    with pytest.raises(ValueError, match="NEXT_STEP"):
        MeasurementHistoryVector(TetherAerocaptureVectorEnv(num_envs=1, model="dumbbell", autoreset_mode="SameStep"))
