"""Per-episode sensor biases (``sensor_bias=``, tether_env.envs.sensors): offsets drawn at the reset
and held for the episode, beside the white noise, on what a policy reads only. The judged flight
(reward, costs, termination, limits, info read-outs) is the noise-free environment's to the bit;
the sensed readouts differ from the truth by a constant offset per episode (the altitude carrying
the radius's, the eccentricity re-derived from the biased energy, the load cell reading
``(1 + s) T + b``); the biases differ between seeds, repeat for a seed, leave the white noise of a
seed as it was, and are carried by snapshots, copied lanes and the vector environment."""

import math

import gymnasium as gym
import numpy as np
import pytest

import tether_env  # noqa: F401 - registers the ids
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.sensors import BIAS_KEYS, FLIGHT_BIASES, MAX_SCALE_SIGMA, resolve_bias
from tether_env.envs.vector import TetherAerocaptureVectorEnv
from tether_env.physics import measure as K

ID = "TetherAerocaptureDumbbell-v1"
SEED = 1_000_000_011
N = 220  # the approach and the start of the pass


def _fly(env, seed, n=N, action=0.2):
    env.reset(seed=seed)
    u = env.unwrapped
    out = {"info": [], "meas": [u.measurements()], "obs": []}
    for k in range(n):
        obs, r, term, trunc, info = env.step(np.array([0.0 if k < 150 else action], np.float32))
        out["info"].append({**info, "reward": r, "terminated": term, "truncated": trunc})
        out["meas"].append(u.measurements())
        out["obs"].append(obs)
        if term or trunc:
            break
    return out


def _diff(a, b, key):
    return np.array([x[key] - y[key] for x, y in zip(a["meas"], b["meas"], strict=True)])


def test_the_judged_flight_is_the_truths_and_the_readouts_carry_one_held_offset():
    exact = _fly(gym.make(ID, dispersions="nominal"), SEED)
    env = gym.make(ID, dispersions="nominal", sensor_bias="flight")
    biased = _fly(env, SEED)
    assert biased["info"] == exact["info"]  # reward, costs, termination, read-outs: the truth
    b = env.unwrapped._batch
    row = b._bias_row[0]
    offsets = dict(zip([k for k in FLIGHT_BIASES if k != "tension_reel_scale"], row[:-1], strict=True))
    gain = row[-1]
    for key in ("specific_energy_J_kg", "cm_radius_m", "probe_altitude_m", "temperature_max_K"):
        d = _diff(biased, exact, key)
        assert np.allclose(d, offsets[key], rtol=1e-9, atol=1e-6), key  # held: the same every step
        assert offsets[key] != 0.0
    # one position: the altitude carries the radius's bias
    assert np.allclose(_diff(biased, exact, "cm_altitude_m"), offsets["cm_radius_m"], rtol=1e-9, atol=1e-6)
    # the load cell: (1 + s) T + b
    t_true = np.array([m["tension_reel_N"] for m in exact["meas"]])
    t_read = np.array([m["tension_reel_N"] for m in biased["meas"]])
    assert np.allclose(t_read, (1.0 + gain) * t_true + offsets["tension_reel_N"], rtol=1e-12, atol=1e-6)
    # one orbit: the eccentricity from the biased energy, e^2 = e0^2 + 2 d_eps p / mu
    S, M, mu = b.S[0], b.M[0], b._mu[0]
    p = M[K.M_PERIAPSIS] * (1.0 + M[K.M_ECCENTRICITY])
    want = math.sqrt(M[K.M_ECCENTRICITY] ** 2 + 2.0 * (S[K.M_ENERGY] - M[K.M_ENERGY]) * p / mu)
    assert S[K.M_ECCENTRICITY] == pytest.approx(want, rel=1e-12)
    # the reel encoder is not biased
    for key in ("deployed_length_m", "reel_speed_m_s", "radial_velocity_m_s", "t_s"):
        assert [m[key] for m in biased["meas"]] == [m[key] for m in exact["meas"]]


def test_biases_differ_per_seed_repeat_per_seed_and_leave_the_white_noise_alone():
    env = TetherAerocaptureEnv("control_benchmark_v1", model="dumbbell", sensor_bias="flight")
    rows = []
    for seed in (1, 2, 1):
        env.reset(seed=seed)
        rows.append(env._batch._bias_row[0].copy())
    assert np.array_equal(rows[0], rows[2]) and not np.array_equal(rows[0], rows[1])
    # draws over many seeds have about the asked sigmas (600 seeds: +-~6 % on a sigma)
    draws = []
    for seed in range(600):
        env.reset(seed=seed)
        draws.append(env._batch._bias_row[0].copy())
    model = resolve_bias("flight")
    sig = np.append(model.scale, model.gain_sigma)  # the row: the offsets, then the scale factor
    assert np.all(np.abs(np.std(draws, axis=0) / sig - 1.0) < 0.2)
    # the white noise of a seed is the same with the biases: noise + bias minus bias = noise
    noisy = _fly(gym.make(ID, sensor_noise="flight"), SEED, 40)
    both_env = gym.make(ID, sensor_noise="flight", sensor_bias="flight")
    both = _fly(both_env, SEED, 40)
    exact = _fly(gym.make(ID), SEED, 40)
    off = both_env.unwrapped._batch._bias_row[0]
    j = [k for k in FLIGHT_BIASES if k != "tension_reel_scale"].index("specific_energy_J_kg")
    assert np.allclose(_diff(both, exact, "specific_energy_J_kg") - off[j], _diff(noisy, exact, "specific_energy_J_kg"),
                       rtol=0, atol=1e-6)
    assert both["info"] == exact["info"]


def test_default_is_no_bias_and_no_extra_draw():
    assert resolve_bias(None) is None and resolve_bias("none") is None
    assert resolve_bias({"cm_radius_m": 0.0}) is None
    a = TetherAerocaptureEnv("control_benchmark_v1", model="dumbbell", dispersions="nominal", sensor_noise="flight")
    b = TetherAerocaptureEnv("control_benchmark_v1", model="dumbbell", dispersions="nominal", sensor_noise="flight",
                             sensor_bias=None)
    for env in (a, b):
        env.reset(seed=3)
    assert a.np_random.bit_generator.state == b.np_random.bit_generator.state
    assert np.array_equal(a._batch.S, b._batch.S)
    assert a.get_state()["sensing"].keys() == {"sensors", "S", "row", "k", "rng"}


def test_snapshots_copied_lanes_and_vector_lanes_carry_the_biases():
    kw = {"scenario": "control_benchmark_v1", "model": "dumbbell", "dispersions": "nominal",
          "sensor_noise": "flight", "sensor_bias": "flight"}
    env = TetherAerocaptureEnv(**kw)
    ref = _fly(env, SEED, 80)
    env.reset(seed=SEED)
    for _ in range(30):
        env.step(np.zeros(1, np.float32))
    snap = env.get_state()
    other = TetherAerocaptureEnv(**kw)
    other.reset(seed=4)
    other.set_state(snap)
    meas = [other.measurements()]
    for k in range(30, 80):
        other.step(np.array([0.0 if k < 150 else 0.2], np.float32))
        meas.append(other.measurements())
    assert meas == ref["meas"][30:]
    # biases only (no white noise): the snapshot carries them without a noise generator
    only = TetherAerocaptureEnv(**{**kw, "sensor_noise": None})
    only.reset(seed=SEED)
    s2 = only.get_state()
    assert s2["sensing"]["rng"] is None and s2["sensing"]["sensors"] is None
    m0 = only.measurements()
    only.reset(seed=1)
    only.set_state(s2)
    assert only.measurements() == m0
    # a snapshot of other biases, or of none, is refused by name
    with pytest.raises(ValueError, match="sensor_bias"):
        TetherAerocaptureEnv(**{**kw, "sensor_bias": None}).set_state(snap)
    with pytest.raises(ValueError, match="sensor_bias"):
        TetherAerocaptureEnv(**{**kw, "sensor_bias": {"cm_radius_m": 1.0}}).set_state(snap)
    bad = {**snap, "sensing": {**snap["sensing"], "bias": {**snap["sensing"]["bias"], "row": np.zeros(2)}}}
    with pytest.raises(ValueError, match="episode's biases"):
        TetherAerocaptureEnv(**kw).set_state(bad)
    # vector lanes: lane i is the single environment reset with seed + i, biases and all
    venv = TetherAerocaptureVectorEnv(num_envs=3, **kw)
    venv.reset(seed=SEED - 1)
    for _ in range(5):
        venv.step(np.zeros((3, 1), np.float32))
    single = TetherAerocaptureEnv(**kw)
    single.reset(seed=SEED)
    for _ in range(5):
        single.step(np.zeros(1, np.float32))
    assert np.array_equal(venv.batch.S[1], single._batch.S[0])
    # a copied lane reads the same biases
    venv.batch.copy_lane(1, 2)
    assert np.array_equal(venv.batch._bias_row[2], venv.batch._bias_row[1])
    venv.step(np.zeros((3, 1), np.float32))
    assert np.array_equal(venv.batch.S[2], venv.batch.S[1])


@pytest.mark.parametrize("arg, match", [
    ("loud", "sensor_bias: 'loud' is not one of"),
    (3.0, "sensor_bias: 3.0 is not None"),
    ({"altitude": 1.0}, "sensor_bias: unknown key 'altitude'; allowed: " + ", ".join(BIAS_KEYS)),
    ({"cm_radius_m": -1.0}, r"sensor_bias\['cm_radius_m'\]: -1.0 must be a finite number >= 0"),
    ({"cm_radius_m": float("nan")}, r"sensor_bias\['cm_radius_m'\]: nan must be a finite number >= 0"),
    ({"temperature_max_K": float("inf")}, r"sensor_bias\['temperature_max_K'\]: inf must be a finite"),
    ({"tension_reel_N": "5"}, r"sensor_bias\['tension_reel_N'\]: '5' must be a finite number"),
    ({"tension_reel_scale": 0.5}, r"sensor_bias\['tension_reel_scale'\]: 0.5 is too large; expected a sigma in "
                                  rf"\[0, {MAX_SCALE_SIGMA:.4g}\]"),
    ({"cm_radius_m": 1e308}, r"sensor_bias\['cm_radius_m'\]: 1e\+308 is too large"),
])
def test_bad_input_is_refused_by_name(arg, match):
    with pytest.raises(ValueError, match=match):
        gym.make(ID, sensor_bias=arg)
