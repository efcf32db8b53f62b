"""The batched evaluation (policies flown as lanes of the vector environment, sharing a lane while
they command the same: tether_env.envs.rollout.run_shared) gives the rows of the per-episode path
exactly: the same seeds, draws (the ``gram`` profile of an evaluation seed
included), commands and physics, so the same outcome, eccentricity, peak tension, costs and return
to the last bit. Only ``wall_s`` (how long it took) differs."""

import numpy as np
import pytest

from agents.evaluation.evaluate import eval_seeds, evaluate, main
from agents.evaluation.registry import make_policy
from agents.policies.ppo import PPOPolicy, mlp_actions
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.rollout import run_episodes
from tether_env.envs.vector import TetherAerocaptureVectorEnv
from tether_env.outcomes import LIMIT_NAMES
from tether_env.policies import Policy, Schedule

SCENARIO = "control_benchmark_v1"
POLICIES = ["passive", "schedule:configs/policies/open_loop_v1.yaml", "scheduled:configs/policies/scheduled_v1.yaml",
            "tension-setpoint",
            "ppo:agents/pretrained/ppo_rate_lumped", "select:agents/pretrained/select_v1", "npc:configs/policies/npc_v1.yaml"]


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


@pytest.mark.slow
@pytest.mark.parametrize("dispersions", ["nominal", "gram"])
def test_batched_rows_equal_the_per_episode_rows(dispersions):
    kw = dict(scenario=SCENARIO, dispersions=dispersions, episodes=5, workers=1, ceiling=None)
    one = evaluate(POLICIES, per_episode=True, **kw)
    lanes = evaluate(POLICIES, **kw)
    for p in POLICIES:
        assert [r["seed"] for r in lanes["rows"][p]] == eval_seeds(5)
        assert _strip(lanes["rows"][p]) == _strip(one["rows"][p]), p
        # which limits decided each episode (info["limits_crossed"]): the same names on both paths
        assert [r["limits_crossed"] for r in lanes["rows"][p]] == [r["limits_crossed"] for r in one["rows"][p]], p
        assert all((r["limits_crossed"] == []) == r["within_limits"] for r in lanes["rows"][p]), p
    assert {k: v for k, v in lanes.items() if k not in ("wall_s", "rows", "summaries")} == \
        {k: v for k, v in one.items() if k not in ("wall_s", "rows", "summaries")}
    for p in POLICIES:
        s1, s2 = (dict(res["summaries"][p]) for res in (one, lanes))
        s1.pop("wall_s_per_episode"), s2.pop("wall_s_per_episode")
        assert s1 == s2
        assert list(s2["limits_crossed"]) == list(LIMIT_NAMES)


@pytest.mark.slow
def test_shared_chunks_fly_in_the_pool_with_their_trajectories():
    """With workers, the policies fly as chunks of seeds in the pool (all policies of a chunk sharing
    lanes, npc among them); the rows and the recorded trajectories are the per-episode ones."""
    names = ["passive", "npc"]
    res = evaluate(names, scenario=SCENARIO, episodes=3, workers=2, record=True, ceiling=None)
    ref = evaluate(names, scenario=SCENARIO, episodes=3, workers=1, record=True, per_episode=True, ceiling=None)
    assert make_policy("npc").batchable
    for p in names:
        assert _strip(res["rows"][p]) == _strip(ref["rows"][p]), p
        assert [r["limits_crossed"] for r in res["rows"][p]] == [r["limits_crossed"] for r in ref["rows"][p]], p
        assert _strip(res["trajectories"][p]) == _strip(ref["trajectories"][p]), p
        assert [r["seed"] for r in res["trajectories"][p]] == eval_seeds(3)
        assert all("trajectory" not in r for r in res["rows"][p])


def test_lanes_draw_what_the_single_environment_draws_for_evaluation_seeds():
    """eval_index of each lane's seed reaches the draw as in the single env's reset: evaluation seed
    k flies Mars-GRAM profile k under the gram set."""
    seeds = eval_seeds(3) + [5]  # three evaluation seeds and a training seed
    venv = TetherAerocaptureVectorEnv(num_envs=len(seeds), scenario=SCENARIO, dispersions="gram")
    _, info = venv.reset(seed=seeds)
    env = TetherAerocaptureEnv(scenario=SCENARIO, dispersions="gram")
    for i, s in enumerate(seeds):
        _, single = env.reset(seed=s)
        assert venv.batch.dispersion[i] == single["dispersion"]
        if i < 3:
            assert single["dispersion"]["atmosphere.gram_profile"] == i
        else:
            assert single["dispersion"].get("atmosphere.gram_profile") is None


def test_finished_lanes_are_not_stepped_or_reset():
    seeds = eval_seeds(3)
    pol = make_policy("passive")
    venv = TetherAerocaptureVectorEnv(num_envs=3, scenario=SCENARIO, dispersions="nominal",
                                      overrides={"run.max_time_s": 200.0})
    res = run_episodes(venv, pol, seeds)
    b = venv.batch
    assert b.done.all()
    for i, r in enumerate(res):
        assert r["outcome"] == "time_limit" and b.k[i] * venv.cfg.ctrl_dt_s == r["t_s"] == 200.0
    # with different episode lengths each lane stays where it finished
    res = run_episodes(TetherAerocaptureVectorEnv(num_envs=3, scenario=SCENARIO, dispersions="nominal"), pol, seeds)
    assert len({r["t_s"] for r in res}) > 1


class _Counter(Policy):
    """A stateful policy (counts its calls): the default lanes keep one copy each."""

    def reset(self, scenario):
        self.calls = 0

    def command(self, m):
        self.calls += 1
        return float(self.calls)


def test_default_command_batch_keeps_a_policy_copy_per_lane():
    pol = _Counter()
    pol.reset_batch(None, 3)
    assert list(pol.command_batch([{}, {}, {}])) == [1.0, 1.0, 1.0]
    assert list(pol.command_batch([{}, {}], lanes=[0, 2])) == [2.0, 2.0]
    assert list(pol.command_batch([{}], lanes=[0])) == [3.0]
    assert not pol.batchable  # an unknown policy: the evaluation flies it per episode
    with pytest.raises(ValueError, match="measurements: 1 dicts for 2 lanes"):
        pol.command_batch([{}], lanes=[0, 1])
    with pytest.raises(ValueError, match="lanes: indices must lie in"):
        pol.command_batch([{}], lanes=[3])
    with pytest.raises(ValueError, match="more than once"):
        pol.command_batch([{}, {}], lanes=[1, 1])
    with pytest.raises(ValueError, match="n: 0 is not a positive integer"):
        pol.reset_batch(None, 0)
    with pytest.raises(RuntimeError, match="before reset_batch"):
        _Counter().command_batch([{}])


def test_vectorised_schedule_equals_its_scalar_command():
    s = Schedule.from_file("configs/policies/open_loop_v1.yaml")
    s.reset_batch(None, 7)
    ms = [{"t_s": t} for t in (0.0, 25.0, 50.0, 199.999, 333.3, 450.0, 1e4)]
    assert s.command_batch(ms).tolist() == [s.command(m) for m in ms]


def test_ppo_network_gives_a_row_the_same_action_in_any_batch():
    pol = make_policy("ppo:agents/pretrained/ppo_rate_lumped")
    assert isinstance(pol, PPOPolicy) and pol.batchable
    obs = pol.normalise((np.random.default_rng(0).normal(size=(70, 10)) * 3).astype(np.float32))
    full = mlp_actions(pol._layers, obs)
    for n in (1, 2, 7, 8, 9, 33):
        assert np.array_equal(mlp_actions(pol._layers, obs[:n]), full[:n])
    assert all(np.array_equal(mlp_actions(pol._layers, obs[i:i + 1])[0], full[i]) for i in range(70))
    # and it is stable-baselines3's network: model.predict up to float32 rounding
    np.testing.assert_allclose(pol.actions(obs), pol.predict_sb3(obs), rtol=0, atol=1e-6)


def test_cli_per_episode_flag(capsys):
    assert main(["--policy", "passive", "--episodes", "1", "--workers", "1", "--per-episode", "--json",
                 "--scenario", SCENARIO, "--ceiling", "none"]) == 0
    assert '"within_limits"' in capsys.readouterr().out


class _WaitThenReelIn(Policy):
    """Not batchable (the default): the chunk flies it one episode at a time beside the lanes."""

    def command(self, m):
        return 0.0 if m["t_s"] < 150.0 else -5.0


def test_a_chunk_flies_the_policies_that_cannot_share_lanes_per_episode():
    from agents.evaluation.evaluate import _worker, fly_chunk

    seeds = eval_seeds(3)
    pol = _WaitThenReelIn()
    assert not pol.batchable
    kw = dict(scenario=SCENARIO, dispersions="nominal", model="lumped", ctrl_dt=None)
    got = fly_chunk(["passive", "wait"], seeds, record=2, policies={"wait": pol}, **kw)
    ref = _worker(("wait", seeds[:2], SCENARIO, "nominal", "lumped", None, True), _WaitThenReelIn()) + \
        _worker(("wait", seeds[2:], SCENARIO, "nominal", "lumped", None, False), _WaitThenReelIn())
    assert _strip(got["wait"]) == _strip(ref)
    assert [r["limits_crossed"] for r in got["wait"]] == [r["limits_crossed"] for r in ref]
    assert ["trajectory" in r for r in got["wait"]] == ["trajectory" in r for r in got["passive"]] == [True, True, False]
    alone = evaluate(["passive"], scenario=SCENARIO, episodes=3, workers=1, ceiling=None, per_episode=True)
    assert [{k: v for k, v in r.items() if k != "trajectory"} for r in _strip(got["passive"])] == \
        _strip(alone["rows"]["passive"])
