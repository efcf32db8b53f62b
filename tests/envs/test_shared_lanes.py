"""Shared lanes: policies that command the same share one lane of the vector environment until they
differ (tether_env.envs.rollout.run_shared), and what each gets is bit for bit its own episode
(run_episode on the single environment). The physics is deterministic, so two policies that have
sent the same actions are in the same state; a lane copied when they part (Batch.copy_lane)
continues as the original would."""

import numpy as np
import pytest

from tether_env.envs.aerocapture import TetherAerocaptureEnv, check_action
from tether_env.envs.core import Batch
from tether_env.envs.rollout import run_episode, run_shared
from tether_env.envs.vector import TetherAerocaptureVectorEnv
from tether_env.policies import ConstantTension, Passive, Policy, Schedule

SCENARIO = "control_benchmark_v1"
SHORT = {"run.max_time_s": 220.0}  # the approach and the start of the pass: enough to part and differ
SEEDS = [11, 12, 13]


class _WaitThenPayOut(Policy):
    """Holds the reel until ``t_s``, then pays out at ``rate``; counts its calls (its own state per lane)."""

    def __init__(self, t_s, rate):
        self.t_s, self.rate = t_s, rate

    def reset(self, scenario):
        self.calls = 0

    def command(self, m):
        self.calls += 1
        return 0.0 if m["t_s"] < self.t_s else self.rate


def _policies():
    return [Passive(), _WaitThenPayOut(150.0, 10.0), _WaitThenPayOut(150.0, 10.0), _WaitThenPayOut(180.0, 10.0),
            _WaitThenPayOut(150.0, 20.0), Schedule("time_s", "rate_m_s", [(0.0, 5.0), (100.0, 0.0)])]


def _strip_traj(r):
    return {k: v for k, v in r.items() if k != "trajectory"}


@pytest.mark.parametrize("model", ["lumped", "dumbbell"])
def test_shared_lanes_give_each_policy_its_own_episodes(model, monkeypatch):
    pols = _policies()
    stepped = []
    real_step = Batch.step

    def counting_step(self, actions, active):
        stepped.append(int(active.sum()))
        return real_step(self, actions, active)

    monkeypatch.setattr(Batch, "step", counting_step)
    venv = TetherAerocaptureVectorEnv(num_envs=len(pols) * len(SEEDS), scenario=SCENARIO, model=model,
                                      dispersions="nominal", overrides=SHORT)
    res = run_shared(venv, pols, SEEDS, record=2)
    shared_lane_steps = sum(stepped)
    monkeypatch.setattr(Batch, "step", real_step)
    env = TetherAerocaptureEnv(scenario=SCENARIO, model=model, dispersions="nominal", overrides=SHORT)
    alone_lane_steps = 0
    for p, pol in enumerate(_policies()):
        for s, seed in enumerate(SEEDS):
            ref = run_episode(env, pol, seed=seed, record=s < 2)
            alone_lane_steps += int(round(ref["t_s"] / env.unwrapped.cfg.ctrl_dt_s))
            got = res[p][s]
            assert _strip_traj(got) == _strip_traj(ref), (p, seed)
            assert ("trajectory" in got) == (s < 2)
            if s < 2:
                assert got["trajectory"].keys() == ref["trajectory"].keys()
                for k in ref["trajectory"]:
                    assert np.array_equal(got["trajectory"][k], ref["trajectory"][k]), (p, seed, k)
    # the lanes really were shared: passive and the three waiting policies fly the first 150 s once
    # per seed, the two identical ones all the way; only the schedule paying out at t = 0 parts at once
    assert res[1][0]["t_s"] == 220.0
    assert shared_lane_steps < 0.6 * alone_lane_steps


def test_copy_lane_continues_as_the_original():
    venv = TetherAerocaptureVectorEnv(num_envs=3, scenario=SCENARIO, dispersions="nominal")
    venv.reset(seed=[5, None, None], options={"reset_mask": np.array([True, False, False])})
    b = venv.batch
    with pytest.raises(ValueError, match="lane 1 has no episode"):
        b.copy_lane(1, 2)
    act = np.array([0.3, 0.0, 0.0])
    for _ in range(30):
        b.step(check_action(act, 3), np.array([True, False, False]))
    b.copy_lane(0, 1)
    b.copy_lane(0, 2)
    assert b.models[1] is not b.models[0] and b.models[1].scenario is b.models[0].scenario
    for k in range(40):  # lanes 0 and 1 the same actions, lane 2 others
        a = np.array([0.3, 0.3, -0.5]) if k < 20 else np.array([-0.2, -0.2, 0.5])
        res = b.step(check_action(a, 3), np.ones(3, dtype=bool))
    assert np.array_equal(b.Y[0], b.Y[1]) and np.array_equal(b.M[0], b.M[1]) and b.k[0] == b.k[1] == 70
    assert res["reward"][0] == res["reward"][1]
    assert not np.array_equal(b.Y[0], b.Y[2])
    for bad in (-1, 3, 1.0, True):
        with pytest.raises(ValueError, match="is not a lane index"):
            b.copy_lane(0, bad)


def test_run_shared_refuses_what_it_cannot_fly():
    venv = TetherAerocaptureVectorEnv(num_envs=4, scenario=SCENARIO, dispersions="nominal", overrides=SHORT)
    with pytest.raises(ValueError, match="2 x 3 = 6 lanes"):
        run_shared(venv, [Passive(), Passive()], [1, 2, 3])
    with pytest.raises(ValueError, match="commands mode 'tension'"):
        run_shared(venv, [Passive(), ConstantTension(1000.0)], [1, 2])
    pol = Passive()
    with pytest.raises(ValueError, match="the same policy object twice"):
        run_shared(venv, [pol, pol], [1, 2])
    with pytest.raises(ValueError, match="record: -1"):
        run_shared(venv, [Passive(), Passive()], [1, 2], record=-1)
    with pytest.raises(ValueError, match="at least one policy"):
        run_shared(venv, [], [1, 2])


def test_lanes_measurements_are_the_lane_by_lane_dicts():
    from tether_env.envs.core import lanes_measurements, measurements

    venv = TetherAerocaptureVectorEnv(num_envs=5, scenario=SCENARIO, dispersions="nominal")
    venv.reset(seed=[1, 2, 3, 4, 5])
    b = venv.batch
    b.step(check_action(np.full(5, 0.2), 5), np.ones(5, dtype=bool))
    b.M[3, :] = np.nan  # a lane whose measurement went non-finite still reads as one
    lanes = [4, 0, 3]
    got = lanes_measurements(b, lanes)
    for lane, m in zip(lanes, got, strict=True):
        ref = measurements(b, lane)
        assert list(m) == list(ref)
        assert all(type(v) is float for v in m.values())
        assert np.array_equal(np.array(list(m.values())), np.array(list(ref.values())), equal_nan=True)


class _Scribbler(Policy):
    """Writes into the measurement dict it is given (no shipped policy does): each policy gets its
    own dicts, and the trajectory records what it was given, as run_episode records it."""

    def command(self, m):
        m["cm_altitude_m"] *= 1e-3
        return 0.0 if m["t_s"] < 100.0 else 5.0


def test_a_policy_that_writes_into_its_measurements_changes_nothing_else():
    pols = [Passive(), _Scribbler()]
    venv = TetherAerocaptureVectorEnv(num_envs=2 * 2, scenario=SCENARIO, dispersions="nominal", overrides=SHORT)
    res = run_shared(venv, pols, SEEDS[:2], record=2)
    env = TetherAerocaptureEnv(scenario=SCENARIO, dispersions="nominal", overrides=SHORT)
    for p, pol in enumerate([Passive(), _Scribbler()]):
        for s, seed in enumerate(SEEDS[:2]):
            ref = run_episode(env, pol, seed=seed, record=True)
            assert _strip_traj(res[p][s]) == _strip_traj(ref)
            for k in ref["trajectory"]:
                assert np.array_equal(res[p][s]["trajectory"][k], ref["trajectory"][k]), (p, k)
