"""The Gymnasium contract: registration, the checkers of Gymnasium and stable-baselines3, spaces,
action scaling and errors, the docstring's sections."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from envtest_helpers import SHORT

import tether_env  # noqa: F401  (registers the ids)
from tether_env.envs import ENV_IDS
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.physics.deployer import command_limits

ID = {"lumped": "TetherAerocapture-v0", "dumbbell": "TetherAerocaptureDumbbell-v0"}


def test_ids_registered_with_their_models_and_scenarios():
    for env_id, kind in ENV_IDS.items():
        spec = gym.spec(env_id)
        assert spec.kwargs["model"] == kind
        assert spec.kwargs["scenario"] == ("control_benchmark_v1" if env_id.endswith("-v1") else "control_benchmark")
        assert spec.vector_entry_point is not None
    env = gym.make("TetherAerocapture-v1")
    assert env.unwrapped.cfg.scenario.name == "control_benchmark_v1" and env.unwrapped.cfg.model_kind == "lumped"


def test_make_with_module_prefix_needs_no_prior_import():
    code = ("import gymnasium, sys\n"
            "env = gymnasium.make('tether_env:TetherAerocaptureDumbbell-v0', overrides={'run.max_time_s': 2})\n"
            "obs, info = env.reset(seed=1)\n"
            "assert 'tether_env' in sys.modules and obs.shape == (10,)\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def _no_warnings(record, allowed=()):
    bad = [str(w.message) for w in record if not any(a in str(w.message) for a in allowed)]
    assert not bad, bad


@pytest.mark.parametrize("env_id", list(ENV_IDS))
@pytest.mark.parametrize("mode", ["rate", "tension"])
def test_gymnasium_env_checker(env_id, mode):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, action_mode=mode, overrides=SHORT)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        # the unwrapped env: check_env warns on a wrapped one; it renders every declared mode through
        # env.spec.make (human falls back to drawing off screen without a display)
        check_env(env.unwrapped)
    # human rendering without a display now warns that nothing is shown (the one
    # warning allowed; it was silent before)
    _no_warnings(record, allowed=("render_mode='human'",) if _no_display() else ())
    env.close()


def _no_display() -> bool:
    import matplotlib

    return matplotlib.get_backend().lower() in ("agg", "pdf", "ps", "svg", "cairo", "template")


@pytest.mark.parametrize("env_id", list(ENV_IDS))
@pytest.mark.parametrize("mode", ["rate", "tension"])
def test_sb3_env_checker(env_id, mode):
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id, action_mode=mode, overrides=SHORT, dispersions="nominal")
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        check_env(env.unwrapped, warn=True)
    _no_warnings(record)


def test_spaces_and_full_observation():
    env = TetherAerocaptureEnv(model="dumbbell", overrides=SHORT)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    assert env.observation_space.shape == (10,) and env.observation_space.dtype == np.float32
    full = TetherAerocaptureEnv(model="dumbbell", overrides=SHORT, observation="full", dispersions="nominal")
    assert full.observation_space.shape == (28,)
    obs, info = full.reset(seed=3)
    assert full.observation_space.contains(obs)
    # the dispersion z-scores are the last entries, the density scale first among them
    z = obs[19]
    ds = info["dispersion"]["atmosphere.density_scale"]
    assert z == pytest.approx((ds - 1.0) / 0.15, rel=1e-5)
    assert obs[:10] == pytest.approx(full.reset(seed=3)[0][:10])


@pytest.mark.parametrize("mode", ["rate", "tension"])
def test_action_scaling_to_the_deployer_limits(mode):
    env = TetherAerocaptureEnv(model="dumbbell", action_mode=mode, overrides=SHORT)
    env.reset(seed=0)
    lo, hi = command_limits(env.model.dp, 0 if mode == "rate" else 1, env.scenario.tether.strength_N)
    for a, expected in ((-1.0, lo), (0.0, 0.5 * (lo + hi)), (1.0, hi)):
        _, _, _, _, info = env.step(np.array([a], dtype=np.float32))
        assert info["command"] == pytest.approx(expected)
        assert env.model.cmd[1] == pytest.approx(expected)
        assert not info["action_clipped"]
    _, _, _, _, info = env.step(np.array([7.0]))
    assert info["command"] == pytest.approx(hi) and info["action_clipped"]
    assert env.command_to_action(info["command"])[0] == pytest.approx(1.0)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_raise(bad):
    env = TetherAerocaptureEnv(model="dumbbell", overrides=SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or an infinite"):
        env.step(np.array([bad]))
    with pytest.raises(ValueError, match="expected 1 value"):
        env.step(np.zeros(2))


def test_step_after_the_end_raises():
    env = TetherAerocaptureEnv(model="dumbbell", overrides={"run.max_time_s": 2.0})
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1))
    env.reset(seed=0)
    env.step(np.zeros(1))
    _, _, term, trunc, info = env.step(np.zeros(1))
    assert trunc and not term and info["outcome"] == "time_limit"
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1))


@pytest.mark.parametrize("kwargs, match", [
    ({"action_mode": "torque"}, "action_mode"),
    ({"ctrl_dt_s": -1.0}, "ctrl_dt_s"),
    ({"ctrl_dt_s": float("nan")}, "ctrl_dt_s"),
    ({"dispersions": "wild"}, "dispersions"),
    ({"observation": "pixels"}, "observation"),
    ({"render_mode": "ansi"}, "render_mode"),
    ({"model": "spring"}, "model"),
    ({"scenario": "no_such_scenario"}, "no such scenario"),
    ({"overrides": {"tether.length_km": -1.0}}, "tether.length_km"),
    ({"overrides": {"integrator.method": "dop853"}}, "rk4"),
    ({"reward_weights": {"bonus": 1.0}}, "unknown term"),
    ({"shaping_gamma": 1.5}, "shaping_gamma"),
])
def test_invalid_arguments_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TetherAerocaptureEnv(**{"model": "dumbbell", **kwargs})


def test_docstring_has_gymnasium_sections():
    doc = TetherAerocaptureEnv.__doc__
    for section in ("## Description", "## Action Space", "## Observation Space", "## Rewards",
                    "## Starting State", "## Episode End", "## Arguments", "## Version History"):
        assert section in doc
    from tether_env.envs import core

    for i, (name, *_) in enumerate(core.MEASURED_OBS + core.PRIVILEGED_OBS):  # the table's rows, in order
        assert f"| {i} | {name} |" in doc, f"observation entry {i} {name!r} has no row in the docstring's table"
    for key in core.DISPERSION_KEYS:
        assert key in doc
    for outcome in core.OUTCOME_NAMES[1:]:
        assert outcome in doc


def test_rgb_array_rendering():
    env = TetherAerocaptureEnv(model="dumbbell", overrides=SHORT, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(1))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] >= 300 and frame.shape[1] >= 400
    assert frame.std() > 10  # something is drawn
    env.close()


def test_docstring_dispersion_table_matches_the_dispersion_sets():
    from tether_env.dispersions import DISPERSIONS, width
    from tether_env.scenario import load_scenario

    doc = TetherAerocaptureEnv.__doc__
    fmt = {"lognormal": "sigma of ln {:g}", "normal_abs": "sigma {:g}", "normal_rel": "sigma {:g} %",
           "uniform_abs": "+-{:g}"}
    v0, v1 = load_scenario("control_benchmark"), load_scenario("control_benchmark_v1")
    for key, kind, par in DISPERSIONS["nominal"]:
        row = next(line for line in doc.splitlines() if key in line and line.strip().startswith("|"))
        p0 = width(v0, par)
        assert fmt[kind].format(p0 * 100 if kind == "normal_rel" else p0) in row, (key, row)
        if isinstance(par, str):  # a width the scenario sets: v1's is named in the row too
            assert f"{par.split('.')[1]}``; {width(v1, par):g} in v1" in row, (key, row)


def test_model_interface_fallback_gives_the_same_episode(monkeypatch):
    """Without the measurement and advance kernels (a model they do not fit), the environment falls
    back to the model interface (``advance``, ``cm_state``, ``diagnostics``): the same episode."""
    from tether_env.physics.dumbbell import DumbbellModel

    kw = dict(model="dumbbell", dispersions="nominal", overrides={"run.max_time_s": 40.0})
    fast = TetherAerocaptureEnv(**kw)
    o1, _ = fast.reset(seed=8)
    monkeypatch.setattr(DumbbellModel, "kernels", None)  # a model without compiled kernels
    slow = TetherAerocaptureEnv(**kw)
    o2, _ = slow.reset(seed=8)
    assert slow._batch._kernels[0] is None and fast._batch._kernels[0] is not None
    np.testing.assert_allclose(o1, o2, rtol=1e-6, atol=1e-6)
    for k in range(40):
        a = np.array([0.5 * np.sin(0.1 * k)], dtype=np.float32)
        o1, r1, t1, u1, i1 = fast.step(a)
        o2, r2, t2, u2, i2 = slow.step(a)
        np.testing.assert_allclose(o1, o2, rtol=1e-6, atol=1e-6)
        assert r1 == pytest.approx(r2, abs=1e-9) and (t1, u1) == (t2, u2)
        assert i1["tension_max_N"] == pytest.approx(i2["tension_max_N"], rel=1e-12)
