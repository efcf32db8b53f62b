"""Sensor noise (tether_env.envs.sensors): what a policy reads is noisy, what the benchmark judges is
not. With noise the reward, costs, termination and info read-outs are those of the noise-free
environment to the bit (the same seed, the same actions); the observation and the measurement dicts
differ from the truth by white noise of the asked sigmas (the altitude carrying the radius's error,
the eccentricity re-derived from the sensed energy); the noise is seeded per episode, so the same
seed reads the same noise in the single environment, a vector lane, a copied lane and a restored
snapshot; and without the argument nothing changes."""

import math

import gymnasium as gym
import numpy as np
import pytest

import tether_env  # noqa: F401 - registers the ids
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.core import MEASURED_OBS, build_config, measurements
from tether_env.envs.sensors import FLIGHT_SIGMAS, resolve
from tether_env.envs.vector import TetherAerocaptureVectorEnv
from tether_env.physics import measure as K

ID = "TetherAerocaptureDumbbell-v1"  # the dumbbell: the same env code, a faster model
SEED = 1_000_000_007
N_STEPS = 200  # the reel held: the approach, no end of episode


def _fly(env, seed, n=N_STEPS, action=0.0):
    obs, info = env.reset(seed=seed)
    u = env.unwrapped
    out = {"obs": [obs], "info": [info], "meas": [u.measurements()]}
    for _ in range(n):
        obs, r, term, trunc, info = env.step(np.array([action], np.float32))
        out["obs"].append(obs)
        out["info"].append({**info, "reward": r, "terminated": term, "truncated": trunc})
        out["meas"].append(u.measurements())
        if term or trunc:
            break
    return out


def test_without_noise_nothing_changes():
    cfg = build_config("control_benchmark_v1", model="dumbbell", sensor_noise=None)
    assert cfg.sensors is None
    assert resolve("flight", 0.0) is None  # level 0: exact, the same environment
    env = TetherAerocaptureEnv("control_benchmark_v1", model="dumbbell", dispersions="nominal", sensor_noise="none")
    assert env.unwrapped._batch.S is env.unwrapped._batch.M
    a = _fly(env, SEED, 30)
    b = _fly(gym.make(ID, dispersions="nominal"), SEED, 30)
    assert all(np.array_equal(x, y) for x, y in zip(a["obs"], b["obs"], strict=True))
    assert a["meas"] == b["meas"]


def test_noise_leaves_the_judged_flight_alone_and_reads_the_asked_sigmas():
    exact = _fly(gym.make(ID, dispersions="nominal"), SEED, action=0.3)
    noisy_env = gym.make(ID, dispersions="nominal", sensor_noise="flight")
    noisy = _fly(noisy_env, SEED, action=0.3)
    # the flight and its verdicts: identical (info is the truth)
    assert noisy["info"] == exact["info"]
    # what the policy reads: the truth plus noise of the asked sigmas
    n = len(exact["meas"])
    for key, sig in FLIGHT_SIGMAS.items():
        d = np.array([noisy["meas"][k][key] - exact["meas"][k][key] for k in range(n)])
        assert abs(d.mean()) < 4 * sig / math.sqrt(n), key
        assert 0.8 * sig < d.std() < 1.2 * sig, key
    for key in ("deployed_length_m", "reel_speed_m_s", "t_s"):  # the reel's encoder: exact in "flight"
        assert [m[key] for m in noisy["meas"]] == [m[key] for m in exact["meas"]]
    for m, m0 in zip(noisy["meas"], exact["meas"], strict=True):
        # one position error: the altitude carries the radius's
        assert m["cm_altitude_m"] - m0["cm_altitude_m"] == pytest.approx(m["cm_radius_m"] - m0["cm_radius_m"],
                                                                          abs=1e-6)
    # the eccentricity from the sensed energy and the true angular momentum: e^2 = 1 + 2 eps p / mu
    b = noisy_env.unwrapped._batch
    S, M, mu = b.S[0], b.M[0], b._mu[0]
    p = M[K.M_PERIAPSIS] * (1.0 + M[K.M_ECCENTRICITY])
    assert S[K.M_ECCENTRICITY] ** 2 == pytest.approx(1.0 + 2.0 * S[K.M_ENERGY] * p / mu, rel=1e-9)
    assert S[K.M_ECCENTRICITY] != M[K.M_ECCENTRICITY]
    # the observation is the sensed measurements through the same offsets and scales
    u = noisy_env.unwrapped
    names = [e[0] for e in MEASURED_OBS]
    j = names.index("specific_energy")
    scale = u.cfg.scales[MEASURED_OBS[j][4]]
    assert noisy["obs"][-1][j] == pytest.approx(np.float32(noisy["meas"][-1]["specific_energy_J_kg"] / scale))
    assert not np.array_equal(noisy["obs"][-1], exact["obs"][-1])


def test_the_level_scales_the_sigmas_and_a_mapping_picks_them():
    exact = _fly(gym.make(ID, dispersions="nominal"), SEED, 60)
    tenth = _fly(gym.make(ID, dispersions="nominal", sensor_noise="flight", sensor_noise_level=0.1), SEED, 60)
    d = np.array([a["tension_reel_N"] - b["tension_reel_N"] for a, b in zip(tenth["meas"], exact["meas"], strict=True)])
    assert 0.7 < d.std() < 1.3  # 0.1 x 10 N
    only = _fly(gym.make(ID, dispersions="nominal", sensor_noise={"reel_speed_m_s": 0.01}), SEED, 60)
    for a, b in zip(only["meas"], exact["meas"], strict=True):
        assert {k: v for k, v in a.items() if k != "reel_speed_m_s"} == {k: v for k, v in b.items()
                                                                           if k != "reel_speed_m_s"}
    d = np.array([a["reel_speed_m_s"] - b["reel_speed_m_s"] for a, b in zip(only["meas"], exact["meas"],
                                                                               strict=True)])
    assert 0.006 < d.std() < 0.014


def test_the_same_seed_reads_the_same_noise_everywhere():
    a = _fly(gym.make(ID, dispersions="nominal", sensor_noise="flight"), SEED, 40)
    b = _fly(gym.make(ID, dispersions="nominal", sensor_noise="flight"), SEED, 40)
    c = _fly(gym.make(ID, dispersions="nominal", sensor_noise="flight"), SEED + 1, 40)
    assert all(np.array_equal(x, y) for x, y in zip(a["obs"], b["obs"], strict=True))
    assert a["meas"] == b["meas"]
    assert a["meas"][5]["specific_energy_J_kg"] != c["meas"][5]["specific_energy_J_kg"]
    # a lane of the vector environment reads what the single environment reads
    venv = TetherAerocaptureVectorEnv(num_envs=3, scenario="control_benchmark_v1", model="dumbbell",
                                      dispersions="nominal", sensor_noise="flight")
    obs, _ = venv.reset(seed=[SEED + 5, SEED, SEED + 9])
    assert np.array_equal(obs[1], a["obs"][0])
    for k in range(40):
        obs, *_ = venv.step(np.zeros((3, 1), np.float32))
        assert np.array_equal(obs[1], a["obs"][k + 1]), k
        assert measurements(venv.batch, 1) == a["meas"][k + 1]
    # a copied lane continues with the same sensors
    venv.batch.copy_lane(1, 2)
    obs, *_ = venv.step(np.zeros((3, 1), np.float32))
    assert np.array_equal(obs[1], obs[2])
    assert measurements(venv.batch, 1) == measurements(venv.batch, 2)


def test_a_snapshot_keeps_the_sensors():
    env = gym.make(ID, dispersions="nominal", sensor_noise="flight")
    env.reset(seed=SEED)
    for _ in range(10):
        env.step(np.zeros(1, np.float32))
    snap = env.unwrapped.get_state()
    ref = [env.step(np.zeros(1, np.float32))[0] for _ in range(5)]
    other = gym.make(ID, dispersions="nominal", sensor_noise="flight")
    other.reset(seed=SEED + 3)
    other.unwrapped.set_state(snap)
    got = [other.step(np.zeros(1, np.float32))[0] for _ in range(5)]
    assert all(np.array_equal(x, y) for x, y in zip(ref, got, strict=True))
    exact = gym.make(ID, dispersions="nominal")
    exact.reset(seed=SEED)
    with pytest.raises(ValueError, match="sensor"):
        exact.unwrapped.set_state(snap)
    with pytest.raises(ValueError, match="sensor"):
        other.unwrapped.set_state(exact.unwrapped.get_state())


@pytest.mark.parametrize("kwargs, match", [
    ({"sensor_noise": "gps"}, "sensor_noise: 'gps'"),
    ({"sensor_noise": 5.0}, "sensor_noise: 5.0"),
    ({"sensor_noise": {"altitude": 1.0}}, "unknown measurement 'altitude'"),
    ({"sensor_noise": {"eccentricity": 1e-5}}, "unknown measurement 'eccentricity'"),
    ({"sensor_noise": {"tension_reel_N": -1.0}}, r"sensor_noise\['tension_reel_N'\]"),
    ({"sensor_noise": {"tension_reel_N": float("nan")}}, r"sensor_noise\['tension_reel_N'\]"),
    ({"sensor_noise": {"tension_reel_N": True}}, r"sensor_noise\['tension_reel_N'\]"),
    ({"sensor_noise": "flight", "sensor_noise_level": -0.1}, "sensor_noise_level"),
    ({"sensor_noise": "flight", "sensor_noise_level": float("inf")}, "sensor_noise_level"),
    ({"sensor_noise": "flight", "sensor_noise_level": True}, "sensor_noise_level"),
    ({"sensor_noise_level": 2.0}, "without sensor_noise"),
    ({"sensor_noise": "flight", "sensor_noise_level": 1e308}, "infinite"),
])
def test_bad_sensor_arguments_are_refused_by_name(kwargs, match):
    with pytest.raises(ValueError, match=match):
        build_config("control_benchmark_v1", model="dumbbell", **kwargs)


def test_the_noisy_environment_passes_the_gymnasium_checker():
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make(ID, dispersions="nominal", sensor_noise="flight").unwrapped, skip_render_check=True)
