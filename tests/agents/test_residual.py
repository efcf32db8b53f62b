"""agents.policies.residual: residual RL on a base plan, an open-loop schedule or the drag-scheduled selection.

What must hold: a zero residual flies the base plan (its mean over each control step); a policy base
starts fresh with every episode, SB3's auto-reset included; an agent trained on a policy base flies a
lane of a batch exactly as alone; a bad residual set-up is refused naming the key."""

from __future__ import annotations

import numpy as np
import pytest

from agents.evaluation.registry import make_policy
from agents.policies.residual import ResidualBase, base_to_action, load_residual, schedule_mean
from agents.policies.scheduled import DragScheduled
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.core import command_to_action_value

SCHEDULED = "scheduled:configs/policies/scheduled_v1.yaml"
ENV = {"scenario": "control_benchmark_v1", "model": "dumbbell", "action_mode": "rate", "ctrl_dt_s": 10.0,
       "dispersions": "nominal"}


def test_bad_residual_set_ups_name_the_key():
    with pytest.raises(ValueError, match="residual_schedule and residual_policy"):
        load_residual({"residual_schedule": "configs/policies/open_loop_v1.yaml", "residual_policy": SCHEDULED})
    with pytest.raises(ValueError, match="residual_policy: 'npc'"):
        load_residual({"residual_policy": "npc"})
    with pytest.raises(ValueError, match="residual_policy: .*no_such.yaml"):
        load_residual({"residual_policy": "scheduled:no_such.yaml"})
    with pytest.raises(ValueError, match="residual_policy: .*open_loop_v1.yaml: unknown key 'versus'"):
        load_residual({"residual_policy": "scheduled:configs/policies/open_loop_v1.yaml"})
    with pytest.raises(ValueError, match="residual_policy: 'scheduled:' names no file"):
        load_residual({"residual_policy": "scheduled:"})
    assert load_residual({}) is None


def test_schedule_base_is_the_schedules_step_mean():
    res = load_residual({"residual_schedule": "configs/policies/open_loop_v1.yaml", "residual_scale": 0.3})
    base = ResidualBase(res, None, 3, 10.0)
    t = np.array([0.0, 170.0, 195.0])
    assert np.array_equal(base.means([0, 1, 2], t), schedule_mean(res["schedule"], t, 10.0))
    # 25 m/s at t = 200 s, half of the range (50 m/s) from 0.3 x 50 = 15 m/s of residual: 10 or 40 m/s
    a = base_to_action([25.0, 25.0], 0.3, [-1.0, 1.0], 50.0, -50.0)
    assert np.allclose(a[:, 0], command_to_action_value(np.array([10.0, 40.0]), -50.0, 50.0))


def test_zero_residual_flies_the_drag_scheduled_plan_and_each_episode_starts_fresh():
    """Two SB3 lanes flown with a zero residual through an auto-reset: every command the wrapper sends
    is the plan's step mean of a DragScheduled reset at that lane's episode start and fed the same
    measurements (so the pick of the second episode is that episode's own)."""
    from agents.policies.residual import ResidualVecEnv
    from tether_env.envs.sb3 import TetherAerocaptureSB3VecEnv

    res = load_residual({"residual_policy": SCHEDULED, "residual_scale": 0.3})
    inner = TetherAerocaptureSB3VecEnv(num_envs=2, **ENV)
    venv = ResidualVecEnv(inner, res)
    sent, seen = [], []
    step_async = inner.step_async
    inner.step_async = lambda a: (sent.append(np.array(a)), step_async(a))[1]
    means = venv.base.means
    venv.base.means = lambda lanes, t, meas: (seen.append([dict(m) for m in meas]), means(lanes, t, meas))[1]
    venv.seed(5)
    venv.reset()
    episodes = np.zeros(2, dtype=int)
    for _ in range(300):  # until both lanes are past the pick of their second episode
        _, _, done, _ = venv.step(np.zeros((2, 1), dtype=np.float32))
        episodes += done
        if episodes.min() >= 1 and all(m["t_s"] > 170.0 for m in seen[-1]):
            break
    assert episodes.min() >= 1, "both lanes went through an auto-reset"
    lo, hi = inner.cfg.command_range
    for lane in range(2):
        pol = None
        for meas, act in zip(seen, sent, strict=True):
            m = meas[lane]
            if m["t_s"] == 0.0:  # an episode starts: a fresh plan
                pol = DragScheduled.from_file(SCHEDULED.partition(":")[2])
                pol.reset(inner.cfg.scenario)
            pol.command(m)
            want = command_to_action_value(np.array([pol.rate_mean(m["t_s"], 10.0)]), lo, hi).astype(np.float32)
            assert act[lane, 0] == want[0]
        assert pol.member >= 0  # the second episode made its own pick
    venv.close()


def test_agent_on_the_scheduled_plan_trains_keeps_its_plan_and_flies_alone_as_batched(tmp_path):
    cfg = tmp_path / "res.yaml"
    cfg.write_text(f"""
TetherAerocaptureDumbbell-v0:
  residual_policy: {SCHEDULED}
  residual_scale: 0.3
  env_kwargs: {{scenario: control_benchmark_v1, action_mode: rate, ctrl_dt_s: 10.0, dispersions: nominal}}
  n_envs: 4
  n_timesteps: 128
  policy_kwargs: {{net_arch: [8], activation_fn: tanh, log_std_init: 0.0}}
  n_steps: 32
  batch_size: 64
  n_epochs: 1
  eval_freq: 128
  n_eval_episodes: 2
  frame_stack: 2
""")
    from agents.training.ppo import train

    run = train(cfg, seed=1, out=tmp_path, progress=False, run_name="run")
    assert (run / "scheduled_v1.yaml").is_file()  # the run keeps the plan it learnt on
    pol = make_policy(f"ppo:{run}")
    assert pol.residual["path"] == run / "scheduled_v1.yaml"
    env = TetherAerocaptureEnv(model="dumbbell", scenario="control_benchmark_v1", ctrl_dt_s=10.0, dispersions="nominal")
    seeds, n_steps = (21, 22), 20  # through the pick at 150 s
    alone = []
    for seed in seeds:
        env.reset(seed=seed)
        pol.reset(env.unwrapped.cfg.scenario)
        cmds = []
        for _ in range(n_steps):
            c = pol.command(env.unwrapped.measurements())
            cmds.append(c)
            env.step(env.unwrapped.command_to_action(c))
        alone.append(cmds)
        assert pol._base.lanes[0].member >= 0
    envs = [TetherAerocaptureEnv(model="dumbbell", scenario="control_benchmark_v1", ctrl_dt_s=10.0,
                                 dispersions="nominal") for _ in seeds]
    for e, seed in zip(envs, seeds, strict=True):
        e.reset(seed=seed)
    pol.reset_batch(envs[0].unwrapped.cfg.scenario, 2)
    for k in range(n_steps):
        cs = pol.command_batch([e.unwrapped.measurements() for e in envs])
        for j, e in enumerate(envs):
            assert cs[j] == alone[j][k]
            e.step(e.unwrapped.command_to_action(cs[j]))
