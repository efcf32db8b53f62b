"""Episodes: seeding, reward and cost book-keeping, termination, snapshots, and agreement with
``simulate`` (a zero-action episode is the passive run)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from envtest_helpers import MODEL_KINDS, SHORT

from tether_env.envs import COST_TERMS, EVAL_SEEDS, REWARD_TERMS, is_eval_seed
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.simulate import simulate


def rollout(env, seed, n_steps, action_seed=0, options=None):
    """(observations, rewards, infos) of a random-action rollout, reset whenever an episode ends."""
    rng = np.random.default_rng(action_seed)
    obs, info = env.reset(seed=seed, options=options)
    out_obs, out_rew, out_info = [obs], [], [info]
    for _ in range(n_steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1.0, 1.0, 1).astype(np.float32))
        out_obs.append(obs)
        out_rew.append(r)
        out_info.append(info)
        if term or trunc:
            obs, info = env.reset()
            out_obs.append(obs)
            out_info.append(info)
    return np.array(out_obs), np.array(out_rew), out_info


@pytest.mark.parametrize("kind", MODEL_KINDS)
def test_same_seed_same_trajectory_bit_for_bit(kind):
    kw = dict(model=kind, dispersions="nominal", overrides={"run.max_time_s": 60.0})
    a = rollout(TetherAerocaptureEnv(**kw), seed=7, n_steps=130)
    b = rollout(TetherAerocaptureEnv(**kw), seed=7, n_steps=130)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert [i.get("dispersion") for i in a[2]] == [i.get("dispersion") for i in b[2]]


def test_different_seeds_draw_different_dispersions():
    env = TetherAerocaptureEnv(model="dumbbell", dispersions="nominal", overrides=SHORT)
    draws = [env.reset(seed=s)[1]["dispersion"] for s in range(5)]
    assert len({d["atmosphere.density_scale"] for d in draws}) == 5
    assert env.reset(seed=2)[1]["dispersion"] == draws[2]
    # successive resets without a seed continue the generator: new draws
    assert env.reset()[1]["dispersion"] != draws[2]
    # the drawn values are the episode's scenario (file units)
    d = env.reset(seed=4)[1]["dispersion"]
    assert env.scenario.atmosphere.density_scale == pytest.approx(d["atmosphere.density_scale"])
    assert env.scenario.approach.initial_radius_m == pytest.approx(d["approach.initial_radius_km"] * 1e3)
    none = TetherAerocaptureEnv(model="dumbbell", overrides=SHORT)
    assert none.reset(seed=1)[1]["dispersion"] == {}


def test_eval_seeds_are_disjoint_from_training_seeds():
    assert len(EVAL_SEEDS) == len(set(EVAL_SEEDS)) == 100
    assert all(is_eval_seed(s) for s in EVAL_SEEDS)
    assert not any(is_eval_seed(s) for s in range(0, 100_000, 7))


@pytest.mark.parametrize("kind", MODEL_KINDS)
def test_reward_terms_sum_to_the_reward_on_every_step(kind):
    env = TetherAerocaptureEnv(model=kind, dispersions="nominal")
    rng = np.random.default_rng(3)
    env.reset(seed=11)
    total_shaping = 0.0
    n = 0
    while True:
        a = rng.uniform(-1.0, 1.0, 1)
        _, r, term, trunc, info = env.step(a)
        n += 1
        assert sum(info["reward_" + k] for k in REWARD_TERMS) == r
        assert sum(info["cost_" + k] for k in COST_TERMS) == info["cost"]
        assert all(info["cost_" + k] in (0.0, env.cfg.ctrl_dt_s) for k in COST_TERMS)
        total_shaping += info["reward_shaping"]
        if term or trunc:
            break
    assert term and info["outcome"] in ("captured", "escaped", "tether_snapped", "tether_melted", "impact")
    # potential-based shaping telescopes to -Phi(s_0) = the shaping weight: the same for every policy
    assert total_shaping == pytest.approx(env.cfg.weights["shaping"], abs=1e-9)
    assert n > 100  # a full pass, not a failure at the start


def test_terminal_rewards_and_success():
    env = TetherAerocaptureEnv(model="dumbbell")
    from tether_env.envs.open_loop import fly

    passive = fly(env, ((0.0, 0.0),))
    assert passive["outcome"] == "escaped" and not passive["success"]
    assert passive["reward_capture"] == 0.0 and passive["reward_failure"] == 0.0
    # a denser atmosphere brakes the passive tether into a bound orbit, but above the working limit
    dense = fly(env, ((0.0, 0.0),), options={"overrides": {"atmosphere.density_scale": 1.1}})
    assert dense["outcome"] == "captured" and dense["success"] and dense["reward_capture"] == 10.0
    assert dense["apoapsis_m"] < env.scenario.planet.soi_radius_m
    # with a target band far below what the pass reaches, the same capture is not a success
    target = TetherAerocaptureEnv(model="dumbbell", overrides={"mission.target_apoapsis_km": 50000.0})
    far = fly(target, ((0.0, 0.0),), options={"overrides": {"atmosphere.density_scale": 1.1}})
    assert far["outcome"] == "captured" and not far["success"] and far["reward_capture"] == 0.0


def test_snap_terminates_unless_limits_are_not_enforced():
    scn = "paper_calibrated"  # the paper's tether: 4.08 kN, less than the pass needs (docs/physics.md)
    env = TetherAerocaptureEnv(scenario=scn, model="dumbbell")
    _, info = env.reset(seed=0)
    while True:
        _, r, term, trunc, info = env.step(np.zeros(1))
        if term or trunc:
            break
    assert info["outcome"] == "tether_snapped" and term and not trunc
    assert info["tension_max_N"] > env.scenario.tether.strength_N
    assert info["reward_failure"] == -10.0 and info["cost_tension"] == env.cfg.ctrl_dt_s
    assert info["reward_tension"] < -env.cfg.ctrl_dt_s  # linear to -1 per s at the strength, and beyond


@pytest.mark.parametrize("kind", ["rigid", "dumbbell", "lumped"])
def test_zero_action_episode_reproduces_simulate(kind):
    """The same kernels, the same step, the same termination sample: the passive run of simulate."""
    overrides = {"model.kind": kind}
    if kind == "lumped":
        overrides["model.n_masses"] = 10  # fast; the step is the env's, given to simulate too
    env = TetherAerocaptureEnv(scenario="paper_calibrated", model=kind, enforce_limits=False,
                               overrides={k: v for k, v in overrides.items() if k != "model.kind"})
    overrides["integrator.dt_s"] = env.cfg.sim_dt_s
    ref = simulate("paper_calibrated", overrides).summary
    env.reset(seed=0)
    while True:
        _, _, term, trunc, info = env.step(np.zeros(1))
        if term or trunc:
            break
    assert info["outcome"] == ref["outcome"]
    assert info["t_s"] == ref["sim_time_s"]
    assert info["eccentricity"] == pytest.approx(ref["e_final"], abs=1e-9)
    assert ref["exceeds_strength"] and info["cost_tension"] >= 0.0


@pytest.mark.parametrize("kind", MODEL_KINDS)
def test_state_snapshot_branches_bit_for_bit(kind):
    kw = dict(model=kind, dispersions="nominal", overrides={"run.max_time_s": 80.0})
    env = TetherAerocaptureEnv(**kw)
    env.reset(seed=5)
    for _ in range(30):
        env.step(np.array([0.4]))
    snap = env.get_state()
    cont = [env.step(np.array([-0.3]))[:2] for _ in range(20)]
    # restore into the same env and into a fresh one: the same continuation
    env.set_state(snap)
    again = [env.step(np.array([-0.3]))[:2] for _ in range(20)]
    other = TetherAerocaptureEnv(**kw)
    other.set_state(snap)
    third = [other.step(np.array([-0.3]))[:2] for _ in range(20)]
    for (o1, r1), (o2, r2), (o3, r3) in zip(cont, again, third, strict=True):
        assert np.array_equal(o1, o2) and np.array_equal(o1, o3) and r1 == r2 == r3
    # the generator travels too: the next reset draws the same dispersions
    env.set_state(snap)
    other.set_state(snap)
    assert env.reset()[1]["dispersion"] == other.reset()[1]["dispersion"]
    import pickle

    assert pickle.loads(pickle.dumps(snap))["y"].shape == snap["y"].shape


def test_numerical_failure_is_an_outcome_not_an_exception():
    env = TetherAerocaptureEnv(model="dumbbell", overrides=SHORT)
    obs0, _ = env.reset(seed=0)
    env._batch.Y[0, 0] = math.nan  # the state gone non-finite (set_state refuses such a snapshot)
    obs, r, term, trunc, info = env.step(np.zeros(1))
    assert term and info["outcome"] == "numerical_failure" and info["reward_failure"] == -10.0
    assert np.all(np.isfinite(obs)) and math.isfinite(r)


def test_measurements_mirror_the_policy_interface():
    from tether_env.policies import MEASUREMENTS

    env = TetherAerocaptureEnv(model="dumbbell", overrides=SHORT)
    env.reset(seed=0)
    env.step(np.zeros(1))
    meas = env.measurements()
    assert set(meas) == set(MEASUREMENTS)
    assert meas["t_s"] == env.cfg.ctrl_dt_s
    assert meas["cm_radius_m"] - meas["cm_altitude_m"] == pytest.approx(env.scenario.planet.radius_m)
