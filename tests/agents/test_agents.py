"""agents/: the policies behind the one interface, the evaluation, the training CLI and the shipped agent.

The regression tests fly the nominal benchmark (``dispersions="none"``) on the lumped environment at
its 1 s control step, the configuration the README's table uses."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agents.common import PRETRAINED
from agents.evaluation.evaluate import eval_seeds, evaluate, paired, wilson
from agents.evaluation.registry import make_policy
from tether_env.envs import EVAL_SEEDS
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.rollout import run_episode

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def rate_env():
    return TetherAerocaptureEnv(model="lumped")


def fly(env, name):
    return run_episode(env, make_policy(name))


# --- scripted policies on the nominal scenario ------------------------------------------------------
def test_passive_escapes(rate_env):
    # the benchmark is built so that the paper's passive tether just escapes (scenario comments)
    r = fly(rate_env, "passive")
    assert r["outcome"] == "escaped" and 1.0 < r["eccentricity"] < 1.02


def test_open_loop_optimized_captures_within_limits(rate_env):
    # it was optimised for exactly this case, with a 3 % tension margin: it captures within every
    # working limit, braking more than the passive tether does on the same case
    r = fly(rate_env, "open-loop-optimized")
    assert r["within_limits"] and r["eccentricity"] < fly(rate_env, "passive")["eccentricity"] - 0.01
    assert r["max_tension_N"] < rate_env.cfg.tension_limit_N


def test_schedule_from_yaml(rate_env):
    # a paper-study profile (pay out, then reel in) read from YAML, untuned for this scenario: it
    # escapes, by more than passive: the benchmark needs a tuned profile
    r = fly(rate_env, "schedule:" + str(ROOT / "configs/policies/payout_then_reel_in.yaml"))
    assert r["outcome"] == "escaped" and r["eccentricity"] > fly(rate_env, "passive")["eccentricity"] + 0.01


def test_npc_nominal_stays_within_limits(rate_env):
    # the predictor-corrector flies the open-loop profile plus a corrected bias, with a tension margin
    # (0.85 x working limit) and a load-cell limiter: on the nominal case it stays inside every
    # working limit and captures (e < 1, where passive escapes), but trades braking for tension: it
    # brakes less than the open-loop profile it corrects
    r = fly(rate_env, "npc")
    assert r["total_cost"] == 0.0 and r["max_tension_N"] < rate_env.cfg.tension_limit_N
    assert r["outcome"] == "captured"
    assert fly(rate_env, "open-loop-optimized")["eccentricity"] < r["eccentricity"] < 1.0


def test_tension_setpoint_brakes_more_than_passive(rate_env):
    # the tension law (set point lowered while unbound, so the reel pays out and the probe dips
    # deeper) keeps the load under the working limit and brakes more than the passive tether flown on
    # the same scenario now: it captures where passive escapes
    passive = fly(rate_env, "passive")
    env = TetherAerocaptureEnv(model="lumped", action_mode="tension")
    r = fly(env, "tension-setpoint")
    assert r["eccentricity"] < passive["eccentricity"] - 5e-3
    assert r["outcome"] == "captured" and passive["outcome"] == "escaped"
    assert r["total_cost"] == 0.0 and r["max_tension_N"] < env.cfg.tension_limit_N


def test_policy_flies_simulate_too():
    from tether_env.simulate import simulate

    res = simulate("control_benchmark", policy=make_policy("open-loop-optimized"))
    assert res.summary["outcome"] == "captured" and res.summary["bound_orbit"]


def test_mode_mismatch_is_an_error(rate_env):
    with pytest.raises(ValueError, match="mode"):
        run_episode(rate_env, make_policy("tension-setpoint"))


# --- evaluation ------------------------------------------------------------------------------------
def test_eval_seeds_extend_the_fixed_list():
    s = eval_seeds(150)
    assert s[:100] == list(EVAL_SEEDS) and s[100] == EVAL_SEEDS[-1] + 1 and len(set(s)) == 150


def test_wilson_interval():
    lo, hi = wilson(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)
    assert wilson(0, 10)[0] == 0.0


def test_paired_comparison_counts_discordant_seeds_and_mcnemar_p():
    """wins/losses are the seeds where only one of the two policies stays within limits; the exact
    McNemar p of 7 wins against 1 loss is 2 * P(Binomial(8, 1/2) <= 1) = 2 * 9 / 256."""
    base = [{"seed": k, "within_limits": k in (0, 1, 2, 3)} for k in range(20)]
    other = [{"seed": k, "within_limits": k in (1, 2, 3) or 10 <= k < 17} for k in range(20)]
    r = paired(base, other)
    assert (r["wins"], r["losses"]) == (7, 1)
    assert r["mcnemar_p"] == pytest.approx(2 * 9 / 256, rel=1e-12)
    assert paired(base, base) == {"wins": 0, "losses": 0, "mcnemar_p": 1.0}
    with pytest.raises(ValueError, match="same seeds"):
        paired(base, other[::-1])


def strip(res):
    return {p: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows] for p, rows in res["rows"].items()}


@pytest.mark.slow
def test_evaluation_is_deterministic_for_a_fixed_seed_list():
    a = evaluate(["passive", "open-loop-optimized"], episodes=3, workers=1)
    b = evaluate(["passive", "open-loop-optimized"], episodes=3, workers=2, per_episode=True)  # the pool
    assert strip(a) == strip(b)
    assert [r["seed"] for r in a["rows"]["passive"]] == list(EVAL_SEEDS[:3])
    assert a["summaries"]["passive"]["episodes"] == 3


def test_evaluate_cli_json_and_plots(tmp_path):
    out = subprocess.run([sys.executable, "-m", "agents.evaluate", "--policy", "passive", "--episodes", "2",
                          "--workers", "1", "--dispersions", "none", "--json", "--out", str(tmp_path / "run")],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["scenario"] == "control_benchmark_v1"  # the default: the current benchmark
    assert res["summaries"]["passive"]["failures"] == {}  # v1's nominal pass captures within limits
    tmp_path = tmp_path / "run"
    for f in ("results.json", "table.md", "distributions.png", "trajectories.png"):
        assert (tmp_path / f).exists()


# --- training --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_ppo_smoke_training_through_the_cli(tmp_path):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text("""
TetherAerocaptureDumbbell-v0:
  env_kwargs: {scenario: control_benchmark, action_mode: rate, ctrl_dt_s: 20.0, dispersions: nominal}
  n_envs: 4
  n_timesteps: 256
  policy_kwargs: {net_arch: [16, 16], activation_fn: tanh}
  n_steps: 32
  batch_size: 64
  n_epochs: 1
  learning_rate: 3.0e-4
  eval_freq: 128
  n_eval_episodes: 2
  checkpoint_freq: 128
""")
    out = subprocess.run([sys.executable, "-m", "agents.train", "--config", str(cfg), "--total-timesteps", "256",
                          "--seed", "3", "--out", str(tmp_path), "--name", "run", "--no-progress"],
                         capture_output=True, text=True, cwd=ROOT, timeout=180)
    assert out.returncode == 0, out.stderr
    run = tmp_path / "run"
    for f in ("config.yaml", "command.txt", "git_commit.txt", "model.zip", "vecnormalize.pkl", "best_model.zip",
              "best_vecnormalize.pkl", "evaluations.json", "summary.json"):
        assert (run / f).exists(), f
    assert "agents.train" in (run / "command.txt").read_text()
    assert any((run / "checkpoints").iterdir())
    # the trained agent flies the env through the same policy interface
    pol = make_policy(f"ppo:{run}")
    r = run_episode(TetherAerocaptureEnv(model="dumbbell", ctrl_dt_s=20.0, dispersions="nominal"), pol, seed=5)
    assert r["outcome"] in ("captured", "escaped", "tether_snapped", "tether_melted", "impact")


def test_config_rejects_unknown_keys(tmp_path):
    from agents.training.ppo import load_config

    cfg = tmp_path / "bad.yaml"
    cfg.write_text("TetherAerocapture-v0:\n  n_env: 4\n")
    with pytest.raises(ValueError, match="unknown key 'n_env'"):
        load_config(cfg)


# --- the shipped agent -----------------------------------------------------------------------------
@pytest.mark.parametrize("name, scenario", [("ppo_rate_lumped", "control_benchmark"),
                                            ("ppo_tension_lumped", "control_benchmark"),
                                            ("ppo_rate_residual_v1_lagrangian", "control_benchmark_v1"),
                                            ("ppo_rate_residual_v1_lagrangian_stack4", "control_benchmark_v1"),
                                            ("ppo_tension_v1_lagrangian_stack4", "control_benchmark_v1")])
def test_shipped_agent_loads_and_evaluates(name, scenario):
    shipped = PRETRAINED / name
    if not (shipped / "config.yaml").exists():
        pytest.skip(f"no shipped agent {name} under agents/pretrained/")
    pol = make_policy(f"ppo:{shipped}")
    env = TetherAerocaptureEnv(scenario=scenario, model="lumped", action_mode=pol.mode, ctrl_dt_s=pol.ctrl_dt,
                               dispersions="nominal")
    # the observation rebuilt from the measurements is the environment's own
    obs, _ = env.reset(seed=int(EVAL_SEEDS[0]))
    np.testing.assert_allclose(pol.observation(env.unwrapped.measurements()), obs, rtol=1e-6, atol=1e-6)
    res = evaluate([f"ppo:{shipped}"], scenario=scenario, episodes=2, workers=1)
    s = res["summaries"][f"ppo:{shipped}"]
    rows = res["rows"][f"ppo:{shipped}"]
    assert s["episodes"] == 2 and s["within_limits_rate"] == sum(r["within_limits"] for r in rows) / 2
    # the evaluation flies the agent exactly as flying it by hand on the same seed does (the
    # evaluation's environment: the scenario's own control step; the agent holds its command for
    # its training control interval)
    hand_env = TetherAerocaptureEnv(scenario=scenario, model="lumped", action_mode=pol.mode, dispersions="nominal")
    hand = run_episode(hand_env, pol, seed=int(EVAL_SEEDS[1]))
    assert rows[1]["seed"] == int(EVAL_SEEDS[1])
    assert (rows[1]["outcome"], rows[1]["eccentricity"], rows[1]["within_limits"]) == (
        hand["outcome"], hand["eccentricity"], hand["within_limits"])
    assert rows[1]["peak_tension_over_strength"] == hand["max_tension_N"] / hand_env.unwrapped.cfg.scenario.tether.strength_N


# --- the ceiling row (agents.evaluation.ceiling's per-seed results in the evaluation) -------------------------
def test_ceiling_share_counts_the_ceilings_feasible_seeds_a_policy_flies():
    from agents.evaluation.evaluate import ceiling_share, ceiling_summary, table

    ceiling = {s: {"seed": s, "feasible": s < 8, "reason": None if s < 8 else "escapes_however_flown"}
               for s in range(10)}
    rows = [{"seed": s, "within_limits": s in (0, 1, 2, 9)} for s in range(10)]
    share = ceiling_share(rows, ceiling)
    assert share == {"share": 3 / 8, "achieved": 3, "ceiling_feasible": 8, "beyond_ceiling": 1}
    row = ceiling_summary(ceiling, list(range(10)))
    assert row["within_limits"] == 8 and row["failures"] == {"escapes_however_flown": 2}
    s = {"episodes": 10, "within_limits": 4, "within_limits_rate": 0.4, "within_limits_ci95": (0.1, 0.7),
         "capture_rate": 0.5, "apoapsis_median_km": None, "peak_tension_over_strength_p95": 0.9,
         "peak_temperature_p95_K": None, "failures": {}, "ceiling_share": share}
    text = table({"ceiling": row, "passive": s}, None)
    assert "| ceiling | 10 | 0.800" in text and "| passive | 10 | 0.400 [0.100, 0.700] | 0.375 (+1 beyond) |" in text


def test_evaluation_reads_the_committed_ceiling_file(tmp_path):
    """A ceiling file for the evaluated tier adds the ceiling row; a file missing a seed gives its
    shares over the seeds it covers (and says so), one covering none is refused before any episode."""
    import json as _json

    from agents.evaluation.evaluate import eval_seeds

    seeds = eval_seeds(2)
    rows = [{"seed": s, "feasible": True, "reason": None} for s in seeds]
    f = tmp_path / "c.json"
    f.write_text(_json.dumps({"rows": rows}))
    res = evaluate(["passive"], episodes=2, workers=1, ceiling=f)
    assert list(res["summaries"])[0] == "ceiling" and res["summaries"]["ceiling"]["within_limits"] == 2
    assert res["summaries"]["passive"]["ceiling_share"]["ceiling_feasible"] == 2
    f.write_text(_json.dumps({"rows": rows[:1]}))
    res = evaluate(["passive"], episodes=2, workers=1, ceiling=f)
    assert res["summaries"]["ceiling"]["episodes"] == 1 and res["summaries"]["ceiling"]["seeds_covered"] == 1
    share = res["summaries"]["passive"]["ceiling_share"]
    assert (share["seeds_covered"], share["seeds"], share["ceiling_feasible"]) == (1, 2, 1)
    f.write_text(_json.dumps({"rows": [{"seed": 7, "feasible": True, "reason": None}]}))
    with pytest.raises(ValueError, match="no result for any of the 2 seeds"):
        evaluate(["passive"], episodes=2, workers=1, ceiling=f)


def test_ppo_policy_observes_through_the_environment_with_thermal_off(tmp_path):
    """Regression: with the thermal model off and thermal.reference_temperature_K null the
    temperature measurement is NaN; PPOPolicy used to leave that NaN in observation entry 8, while the
    environment reads the resolved T_ref there. It now calls the environment's own observation code:
    the same observation as the environment's, bit for bit, every step."""
    import shutil

    import yaml

    from agents.policies.ppo import PPOPolicy
    from tether_env.envs.aerocapture import TetherAerocaptureEnv

    run = tmp_path / "run"
    shutil.copytree(PRETRAINED / "ppo_rate_lumped", run)
    raw = yaml.safe_load((run / "config.yaml").read_text())
    env_id = next(k for k in raw if not k.startswith("_"))
    overrides = {"thermal.enabled": False, "thermal.reference_temperature_K": None, "run.max_time_s": 60.0}
    raw[env_id]["env_kwargs"]["overrides"] = overrides
    (run / "config.yaml").write_text(yaml.safe_dump(raw))
    pol = PPOPolicy(run)
    # the nominal episode: the policy knows the nominal scenario (its T_ref), not an episode's draw
    kw = {**{k: v for k, v in raw[env_id]["env_kwargs"].items() if k != "reward_weights"}, "dispersions": "none"}
    env = TetherAerocaptureEnv(**kw)
    obs, _ = env.reset(seed=5)
    for _ in range(4):
        m = env.measurements()
        assert math.isnan(m["temperature_max_K"])
        o = pol.observation(m)
        assert np.all(np.isfinite(o))
        np.testing.assert_array_equal(o, obs)
        obs, *_ = env.step(np.array([0.2], dtype=np.float32))


def test_npc_parameter_file_is_read_and_checked(tmp_path):
    """``npc:<file.yaml>``: the benchmark's file loads with its base schedule; a bad key or value is a
    ValueError naming the file and the key."""
    from agents.evaluation.registry import check_policy_spec
    from agents.policies.npc import NPC

    pol = make_policy("npc:" + str(ROOT / "configs/policies/npc_v1.yaml"))
    assert isinstance(pol, NPC) and pol.name == "npc:npc_v1.yaml"
    assert pol.base_v.max() > 0.0  # the v1 single schedule pays out
    bad = tmp_path / "bad.yaml"
    bad.write_text("e_targt: 0.99\n")
    with pytest.raises(ValueError, match="unknown NPC parameter 'e_targt'"):
        check_policy_spec(f"npc:{bad}")
    bad.write_text("n_grid: 0\n")
    with pytest.raises(ValueError, match="n_grid must be a positive integer"):
        make_policy(f"npc:{bad}")
    bad.write_text("first_decision_s: -1\n")
    with pytest.raises(ValueError, match=r"bad.yaml: first_decision_s: -1.0 must be a finite number >= 0"):
        make_policy(f"npc:{bad}")
    bad.write_text("base_schedule: nowhere.yaml\n")
    with pytest.raises(ValueError, match="base_schedule 'nowhere.yaml'"):
        make_policy(f"npc:{bad}")
    with pytest.raises(ValueError, match="no such parameter file"):
        make_policy(f"npc:{tmp_path / 'missing.yaml'}")


def test_lagrangian_settings_are_validated(tmp_path):
    from agents.training.lagrangian import parse
    from agents.training.ppo import load_config

    assert parse(None) is None
    assert parse({"lr": 0.1}) == {"cost_limit": 0.0, "lr": 0.1, "lambda_init": 0.0, "lambda_max": 5.0}
    with pytest.raises(ValueError, match="lagrangian.lr: -1 is outside the allowed range"):
        parse({"lr": -1})
    with pytest.raises(ValueError, match="unknown key 'rate'"):
        parse({"rate": 1})
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("TetherAerocapture-v1:\n  lagrangian: {lambda_init: 9, lambda_max: 1}\n")
    with pytest.raises(ValueError, match="lambda_init: 9 is above lambda_max 1"):
        load_config(cfg)


def test_lagrangian_penalty_and_dual_ascent():
    """The wrapper subtracts lambda x cost from the reward and raises lambda by lr x (mean episode
    cost - budget) after a rollout (projected onto [0, lambda_max]); under budget it falls."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.training.lagrangian import CostPenaltyVecEnv

    class Costly(gym.Env):
        observation_space = gym.spaces.Box(-1.0, 1.0, (1,))
        action_space = gym.spaces.Box(-1.0, 1.0, (1,))

        def reset(self, seed=None, options=None):
            self.k = 0
            return np.zeros(1, dtype=np.float32), {}

        def step(self, action):
            self.k += 1
            return np.zeros(1, dtype=np.float32), 1.0, self.k == 3, False, {"cost": 2.0}

    venv = CostPenaltyVecEnv(DummyVecEnv([Costly, Costly]), {"cost_limit": 1.0, "lr": 0.5, "lambda_init": 0.25,
                                                            "lambda_max": 3.0})
    venv.reset()
    for _ in range(3):
        venv.step_async(np.zeros((2, 1)))
        _, r, _, _ = venv.step_wait()
        np.testing.assert_allclose(r, 1.0 - 0.25 * 2.0)
    lam, mean = venv.update()  # two episodes of cost 6 s each: 0.25 + 0.5 (6 - 1)
    assert mean == 6.0 and lam == pytest.approx(2.75)
    assert venv.update() == (2.75, None)  # no episode finished: unchanged
    venv.finished[:] = [0.0]
    assert venv.update()[0] == pytest.approx(2.25)  # under budget: lambda falls
    venv.finished[:] = [100.0]
    assert venv.update()[0] == 3.0  # projected onto [0, lambda_max]


def test_frame_stack_layout_is_vecframestacks():
    """PPOPolicy's stack (agents.policies.ppo.push_frame) is stable-baselines3's VecFrameStack on a
    1-D observation: oldest first, zeros before the episode's first observation, cleared at a reset."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack

    from agents.policies.ppo import push_frame

    class Counter(gym.Env):
        observation_space = gym.spaces.Box(-100.0, 100.0, (2,))
        action_space = gym.spaces.Box(-1.0, 1.0, (1,))

        def reset(self, seed=None, options=None):
            self.k = 0
            return np.array([0.0, -0.0], dtype=np.float32), {}

        def step(self, action):
            self.k += 1
            return np.array([self.k, -self.k], dtype=np.float32), 0.0, self.k == 4, False, {}

    venv = VecFrameStack(DummyVecEnv([Counter]), 3)
    got = [venv.reset()[0]]
    for _ in range(5):
        got.append(venv.step(np.zeros((1, 1)))[0][0])
    stack = np.zeros((3, 2), dtype=np.float32)
    raw = [(0, 0), (1, -1), (2, -2), (3, -3), None, (1, -1)]  # the episode ends at k = 4: reset obs (0, 0)
    for k, (o, want) in enumerate(zip(raw, got, strict=True)):
        if o is None:  # done: VecFrameStack clears the stack and puts the reset observation last
            stack[:] = 0.0
            o = (0, 0)
        np.testing.assert_array_equal(push_frame(stack, np.array(o, dtype=np.float32)), want, err_msg=str(k))


@pytest.mark.slow
def test_frame_stacked_agent_trains_and_flies_alone_and_batched(tmp_path):
    """A frame-stacked agent (frame_stack 3) trains, loads, and flies a lane of a batch exactly as
    alone (each lane keeps its own stack)."""
    cfg = tmp_path / "stack.yaml"
    cfg.write_text("""
TetherAerocaptureDumbbell-v0:
  env_kwargs: {scenario: control_benchmark, action_mode: rate, ctrl_dt_s: 20.0, dispersions: nominal}
  n_envs: 4
  n_timesteps: 128
  policy_kwargs: {net_arch: [8], activation_fn: tanh, log_std_init: 0.0}
  n_steps: 32
  batch_size: 64
  n_epochs: 1
  eval_freq: 128
  n_eval_episodes: 2
  frame_stack: 3
""")
    from agents.training.ppo import train

    run = train(cfg, seed=2, out=tmp_path, progress=False, run_name="run")
    pol = make_policy(f"ppo:{run}")
    assert pol.n_stack == 3 and pol.model.observation_space.shape == (3 * pol._obs_dim,)
    env = TetherAerocaptureEnv(model="dumbbell", ctrl_dt_s=20.0, dispersions="nominal")
    alone = []
    for seed in (11, 12):
        obs, _ = env.reset(seed=seed)
        pol.reset(env.unwrapped.cfg.scenario)
        cmds = []
        for _ in range(8):
            m = env.unwrapped.measurements()
            c = pol.command(m)
            cmds.append(c)
            env.step(env.unwrapped.command_to_action(c))
        alone.append(cmds)
    pol.reset_batch(None, 2)
    envs = [TetherAerocaptureEnv(model="dumbbell", ctrl_dt_s=20.0, dispersions="nominal") for _ in range(2)]
    for e, seed in zip(envs, (11, 12), strict=True):
        e.reset(seed=seed)
    for k in range(8):
        ms = [e.unwrapped.measurements() for e in envs]
        cs = pol.command_batch(ms)
        for j, e in enumerate(envs):
            assert cs[j] == alone[j][k]
            e.step(e.unwrapped.command_to_action(cs[j]))
    bad = tmp_path / "bad.yaml"
    bad.write_text("TetherAerocapture-v1:\n  frame_stack: 0\n")
    from agents.training.ppo import load_config

    with pytest.raises(ValueError, match=r"frame_stack: 0 is not an integer in \[1, 64\]"):
        load_config(bad)


def test_npc_compiled_predictor_equals_the_python_loop():
    """npc's prediction (the compiled tether_env.physics.dumbbell.fly_rate_schedule) is bit for bit
    the Python loop over the chunks it replaced, over a whole episode's predictions."""
    pol = make_policy("npc:configs/policies/npc_v1.yaml")
    env = TetherAerocaptureEnv(scenario="control_benchmark_v1", dispersions="nominal")
    compiled = pol.predict
    seen = []

    def both(y0, t0, u):
        a, b = compiled(y0, t0, u), pol.predict_python(y0, t0, u)
        seen.append((a, b))
        return a

    pol.predict = both
    run_episode(env, pol, seed=int(EVAL_SEEDS[2]))
    assert len(seen) > 50
    for a, b in seen:
        assert a == b or (math.isinf(a[0]) and math.isinf(b[0]))


def test_npc_on_the_drag_scheduled_plan_biases_the_member_the_table_picks(tmp_path):
    """``base_selection``: the reel holds until the table's sensing time, then the corrector's base is
    the member a DragScheduled fed the same measurements picks; a file giving both bases, or a first
    decision before the pick, is refused naming the key."""
    from agents.policies.scheduled import DragScheduled

    pol = make_policy("npc:configs/policies/npc_scheduled_v1.yaml")
    ref = DragScheduled.from_file("configs/policies/scheduled_v1.yaml")
    env = TetherAerocaptureEnv(scenario="control_benchmark_v1", dispersions="nominal", ctrl_dt_s=10.0)
    env.reset(seed=3)
    pol.reset(env.unwrapped.cfg.scenario)
    ref.reset(env.unwrapped.cfg.scenario)
    for _ in range(17):  # to t = 160 s
        m = env.unwrapped.measurements()
        c = pol.command(m)
        ref.command(m)
        if m["t_s"] < 150.0:
            assert c == 0.0 and pol.bias == 0.0 and pol.n_predictions == 0
        env.step(env.unwrapped.command_to_action(c))
    assert ref.member >= 0 and pol._sel.member == ref.member
    pts = ref.family[ref.member]
    assert np.array_equal(pol.base_t, pts[:, 0]) and np.array_equal(pol.base_v, pts[:, 1])
    assert pol.n_predictions > 0  # the corrector has started
    bad = tmp_path / "bad.yaml"
    bad.write_text("base_selection: configs/policies/scheduled_v1.yaml\nbase_schedule: configs/policies/open_loop_v1.yaml\n")
    with pytest.raises(ValueError, match="bad.yaml: base_schedule and base_selection"):
        make_policy(f"npc:{bad}")
    bad.write_text("base_selection: configs/policies/scheduled_v1.yaml\nfirst_decision_s: 100\n")
    with pytest.raises(ValueError, match="first_decision_s: 100.0 must be >= the base selection's sense_time_s"):
        make_policy(f"npc:{bad}")
    bad.write_text("base_selection: nowhere.yaml\n")
    with pytest.raises(ValueError, match="base_selection 'nowhere.yaml'"):
        make_policy(f"npc:{bad}")


def test_the_held_ceiling_adds_its_row_and_column_and_is_not_taken_for_the_ceiling(tmp_path):
    """A held ceiling (``agents.ceiling --hold-until-s``) gives a second ceiling row, the share of
    the ceiling it keeps, and a *share of held ceiling* per policy; a held file passed as the
    ceiling, or a free one as the held ceiling, is refused."""
    import json as _json

    from agents.evaluation.evaluate import eval_seeds, table

    seeds = eval_seeds(2)
    free, held = tmp_path / "free.json", tmp_path / "held.json"
    free.write_text(_json.dumps({"rows": [{"seed": s, "feasible": True, "reason": None} for s in seeds]}))
    held.write_text(_json.dumps({"summary": {"hold_until_s": 150.0}, "rows": [
        {"seed": seeds[0], "feasible": True, "reason": None},
        {"seed": seeds[1], "feasible": False, "reason": "escapes_however_flown"}]}))
    res = evaluate(["passive"], episodes=2, workers=1, ceiling=free, held_ceiling=held)
    s = res["summaries"]
    assert list(s) == ["ceiling", "ceiling, reel held to 150 s", "passive"]
    assert s["ceiling, reel held to 150 s"]["within_limits"] == 1
    assert s["ceiling, reel held to 150 s"]["ceiling_share"]["share"] == 0.5
    assert s["passive"]["held_ceiling_share"]["ceiling_feasible"] == 1
    text = table(s, res["target_apoapsis_km"])
    assert "share of ceiling | share of held ceiling |" in text
    assert "| ceiling | 2 | 1.000 [0.342, 1.000] | 1.000 | - |" in text
    assert "| ceiling, reel held to 150 s | 2 | 0.500 [0.095, 0.905] | 0.500 | 1.000 |" in text
    with pytest.raises(ValueError, match="a held ceiling .* not the ceiling"):
        evaluate(["passive"], episodes=2, workers=1, ceiling=held, held_ceiling=None)
    with pytest.raises(ValueError, match="holds the reel for 0 s"):
        evaluate(["passive"], episodes=2, workers=1, ceiling=None, held_ceiling=free)


def test_a_ceiling_file_that_cannot_be_read_is_a_usage_error_before_any_episode(tmp_path, capsys):
    """--ceiling / --held-ceiling FILE: missing, a folder, not JSON or not per-seed rows: exit 2 with
    a message naming the flag (it was a traceback after the episodes had flown)."""
    from agents.evaluation.evaluate import main

    bad = {"missing": tmp_path / "nope.json", "folder": tmp_path, "text": tmp_path / "t.json",
           "rows": tmp_path / "r.json", "row": tmp_path / "k.json"}
    bad["text"].write_text("not json")
    bad["rows"].write_text('{"rows": 5}')
    bad["row"].write_text('{"rows": [{"seed": 1}]}')
    for flag in ("--ceiling", "--held-ceiling"):
        for path in bad.values():
            with pytest.raises(SystemExit) as e:
                main(["--policy", "passive", "--episodes", "1", flag, str(path)])
            assert e.value.code == 2
            assert f"{flag} {path}: not a per-seed result file of agents.evaluation.ceiling" in capsys.readouterr().err
