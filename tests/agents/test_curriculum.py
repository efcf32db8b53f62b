"""agents.training.curriculum: the dispersion set of each training episode, by stage."""

import json

import numpy as np
import pytest

from agents.training.curriculum import Curriculum, parse

STAGES = [{"from_step": 0, "tiers": {"nominal": 1.0}}, {"from_step": 100, "tiers": {"nominal": 1, "gram": 3}}]


def test_stages_parse_and_pick_by_timestep():
    st = parse(STAGES)
    assert st == [(0, {"nominal": 1.0}), (100, {"nominal": 0.25, "gram": 0.75})]
    c = Curriculum(st, seed=3)
    assert [c(i) for i in range(20)] == ["nominal"] * 20  # stage 0
    c.timesteps = 100
    picks = [c(i) for i in range(4000)]
    assert 0.72 < picks.count("gram") / len(picks) < 0.78
    assert c.stage_at(99) == 0 and c.stage_at(100) == 1 and c.counts == {"nominal": 20 + picks.count("nominal"),
                                                                       "gram": picks.count("gram")}
    again = Curriculum(st, seed=3)
    again.timesteps = 100
    assert [again(i) for i in range(4000)] == picks  # its own seeded stream
    assert parse(None) is None


@pytest.mark.parametrize("raw, match", [
    ([], "non-empty list"),
    ([{"from_step": 5, "tiers": {"nominal": 1}}], "first stage starts at 0"),
    ([{"from_step": 0, "tiers": {"nominal": 1}}, {"from_step": 0, "tiers": {"gram": 1}}], "greater than"),
    ([{"from_step": 0, "tiers": {"mars": 1}}], "not a dispersion set"),
    ([{"from_step": 0, "tiers": {"nominal": 0}}], "must be a finite number > 0"),
    ([{"from_step": 0}], "exactly the keys"),
    ([{"from_step": 0, "tiers": {"nominal": 1e308, "gram": 1e308}}], "overflow"),
    ([{"from_step": -1, "tiers": {"nominal": 1}}], "integer >= 0"),
])
def test_bad_stages_are_refused_by_name(raw, match):
    with pytest.raises(ValueError, match=match):
        parse(raw, "cfg: curriculum")


def test_the_environment_asks_the_chooser_at_every_reset():
    from tether_env.envs.sb3 import TetherAerocaptureSB3VecEnv

    venv = TetherAerocaptureSB3VecEnv(num_envs=2, model="dumbbell", scenario="control_benchmark_v1",
                                      dispersions="nominal")
    asked = []

    def chooser(lane):
        asked.append(lane)
        return "gram" if lane == 0 else "nominal"

    venv.venv.batch.tier_chooser = chooser
    venv.seed(7)
    venv.reset()
    d = venv.venv.batch.dispersion
    assert d[0]["atmosphere.perturbation"] == "gauss_markov" and "atmosphere.density_scale" not in d[0]
    assert "atmosphere.density_scale" in d[1] and "atmosphere.perturbation" not in d[1]
    assert asked == [0, 1]
    # without a chooser the environment's own set, and the lane's draw as before
    plain = TetherAerocaptureSB3VecEnv(num_envs=2, model="dumbbell", scenario="control_benchmark_v1",
                                       dispersions="nominal")
    plain.seed(7)
    plain.reset()
    assert plain.venv.batch.dispersion[1] == d[1]


def test_a_curriculum_run_trains_and_reports_each_tier(tmp_path):
    cfg = tmp_path / "cur.yaml"
    cfg.write_text("""
TetherAerocaptureDumbbell-v1:
  env_kwargs: {action_mode: rate, ctrl_dt_s: 20.0, dispersions: nominal}
  n_envs: 4
  n_timesteps: 256
  policy_kwargs: {net_arch: [8], activation_fn: tanh, log_std_init: 0.0}
  n_steps: 32
  batch_size: 64
  n_epochs: 1
  eval_freq: 128
  n_eval_episodes: 2
  curriculum:
    - {from_step: 0, tiers: {nominal: 1}}
    - {from_step: 128, tiers: {gram: 1}}
  eval_dispersions: [nominal, gram]
""")
    from agents.training.ppo import load_config, train

    run = train(cfg, seed=1, out=tmp_path, progress=False, run_name="run")
    hist = json.loads((run / "evaluations.json").read_text())
    assert [h["curriculum_stage"] for h in hist] == [1, 1, 1]  # at 128, 256 and the final check
    for h in hist:
        assert set(h["per_tier"]) == {"nominal", "gram"}
        assert h["within_limits_rate"] == pytest.approx(np.mean([r["within_limits_rate"] for r in h["per_tier"].values()]))
    assert hist[-1]["episodes_per_tier"]["nominal"] >= 4 and hist[-1]["episodes_per_tier"].get("gram", 0) >= 1
    bad = tmp_path / "bad.yaml"
    bad.write_text(cfg.read_text().replace("[nominal, gram]", "[nominal, mars]"))
    with pytest.raises(ValueError, match="eval_dispersions"):
        load_config(bad)
    bad.write_text(cfg.read_text().replace("[nominal, gram]", "[{nominal: 1}]"))
    with pytest.raises(ValueError, match="eval_dispersions"):
        load_config(bad)
    bad.write_text(cfg.read_text().replace("from_step: 128", "from_step: 0"))
    with pytest.raises(ValueError, match="curriculum"):
        load_config(bad)
