"""The ``gram`` and ``hard`` dispersion sets: evaluation seed k flies Mars-GRAM profile k, a training
seed a sample of the fitted model, and the environment's atmosphere is the scenario's times the
profile's factor."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from envtest_helpers import SHORT

import tether_env  # noqa: F401
from tether_env import dispersions as disp
from tether_env.envs.aerocapture import EVAL_SEED_BASE, EVAL_SEEDS, TetherAerocaptureEnv, eval_index
from tether_env.envs.core import command_to_action
from tether_env.physics import atmosphere as atm_mod
from tether_env.physics import density_perturbation as dp
from tether_env.scenario import load_scenario


def test_eval_index_is_the_position_in_the_evaluation_seed_list():
    from agents.evaluation.evaluate import eval_seeds

    assert [eval_index(s) for s in eval_seeds(250)] == list(range(250))
    assert eval_index(EVAL_SEEDS[7]) == 7
    assert eval_index(None) is None and eval_index(0) is None and eval_index(EVAL_SEED_BASE - 1) is None


def test_gram_set_is_nominal_with_the_density_scale_replaced():
    nominal = {k: (kind, par) for k, kind, par in disp.DISPERSIONS["nominal"]}
    gram = {k: (kind, par) for k, kind, par in disp.DISPERSIONS["gram"]}
    assert gram.pop("atmosphere.perturbation")[0] == "gram"
    assert nominal.pop("atmosphere.density_scale") == ("lognormal", "dispersion.density_sigma_ln")
    assert gram == nominal
    hard = {k: par for k, _, par in disp.DISPERSIONS["hard"]}
    assert hard["atmosphere.density_scale"] == "dispersion.hard_density_sigma_ln"
    assert hard["approach.initial_radius_km"] == 0.5
    assert len(hard) == len(nominal) + 1
    # the widths are the scenario's: v0 keeps the sets' original ones, v1 sets its main tier's
    v0, v1 = load_scenario("control_benchmark"), load_scenario("control_benchmark_v1")
    assert disp.width(v0, "dispersion.density_sigma_ln") == 0.15
    assert disp.width(v0, "dispersion.hard_density_sigma_ln") == 0.25
    assert disp.width(v1, "dispersion.density_sigma_ln") == 0.10
    assert disp.width(v1, "dispersion.hard_density_sigma_ln") == 0.25


def test_the_density_width_is_the_scenarios():
    """The same seed draws the same standard normal: the ln-density scales with the scenario's sigma."""
    import math

    v0 = load_scenario("control_benchmark")
    v1 = v0.replace(**{"dispersion.density_sigma_ln": 0.05})
    a = disp.draw("nominal", np.random.default_rng(3), v0)
    b = disp.draw("nominal", np.random.default_rng(3), v1)
    base = v0.atmosphere.density_scale
    ra = math.log(a["atmosphere.density_scale"] / base)
    rb = math.log(b["atmosphere.density_scale"] / base)
    assert rb == pytest.approx(ra / 3.0, rel=1e-12) and ra != 0.0
    assert {k: v for k, v in a.items() if k != "atmosphere.density_scale"} == \
        {k: v for k, v in b.items() if k != "atmosphere.density_scale"}
    with pytest.raises(ValueError, match="density_sigma_ln"):
        v0.replace(**{"dispersion.density_sigma_ln": -0.1})


def test_a_dispersion_width_cannot_change_per_episode():
    """The widths are the make-time scenario's: a reset override of one is refused, not ignored."""
    from tether_env.envs.aerocapture import TetherAerocaptureEnv

    env = TetherAerocaptureEnv(scenario="control_benchmark_v1", dispersions="nominal")
    with pytest.raises(ValueError, match="dispersion.density_sigma_ln cannot change per episode"):
        env.reset(seed=1, options={"overrides": {"dispersion.density_sigma_ln": 0.0}})
    made = TetherAerocaptureEnv(scenario="control_benchmark_v1", dispersions="nominal",
                                overrides={"dispersion.density_sigma_ln": 0.0})
    _, info = made.reset(seed=1)
    assert info["dispersion"]["atmosphere.density_scale"] == made.unwrapped.cfg.scenario.atmosphere.density_scale


def test_gram_draw_picks_profile_k_for_evaluation_and_the_model_for_training():
    scn = load_scenario("control_benchmark")
    for k in (0, 1, 123, 199, 200, 457):
        d = disp.draw("gram", np.random.default_rng(k), scn, eval_index=k)
        assert d["atmosphere.perturbation"] == "gram" and d["atmosphere.gram_profile"] == k % dp.N_PROFILES
        assert "atmosphere.perturbation_seed" not in d and "atmosphere.density_scale" not in d
    seeds = set()
    for s in range(20):
        d = disp.draw("gram", np.random.default_rng(s), scn)
        assert d["atmosphere.perturbation"] == "gauss_markov" and "atmosphere.gram_profile" not in d
        assert d == disp.draw("gram", np.random.default_rng(s), scn)  # deterministic
        seeds.add(d["atmosphere.perturbation_seed"])
    assert len(seeds) == 20
    # the other keys draw alike whether or not the episode is an evaluation
    a = disp.draw("gram", np.random.default_rng(5), scn, eval_index=3)
    b = disp.draw("gram", np.random.default_rng(5), scn)
    assert {k: v for k, v in a.items() if not k.startswith("atmosphere.")} == \
        {k: v for k, v in b.items() if not k.startswith("atmosphere.")}
    with pytest.raises(ValueError, match="eval_index"):
        disp.draw("gram", np.random.default_rng(0), scn, eval_index=-1)


def _density_ratio(env_atm, bare_atm, r0, alt_m):
    return np.array([atm_mod.density(r0 + h, env_atm) / atm_mod.density(r0 + h, bare_atm) for h in alt_m])


@pytest.mark.parametrize("kind", ["dumbbell", "lumped"])
def test_env_flies_the_profile_of_its_evaluation_seed(kind):
    env = TetherAerocaptureEnv(model=kind, dispersions="gram", overrides=SHORT)
    bare = TetherAerocaptureEnv(model=kind, overrides=SHORT)
    bare.reset(seed=0)
    bare_atm = bare._batch.models[0].atm
    r0 = env.cfg.scenario.planet.radius_m
    prof = dp.load_profiles()
    alt = np.arange(60e3, 111e3, 10e3)
    idx = np.searchsorted(prof.altitude_m, alt)
    for k in (0, 5, 150):
        _, info = env.reset(seed=EVAL_SEED_BASE + k)
        assert info["dispersion"]["atmosphere.gram_profile"] == k
        assert env.scenario.atmosphere.perturbation == "gram" and env.scenario.atmosphere.gram_profile == k
        ratio = prof.total_density_kg_m3[k, idx] / prof.mean_density_kg_m3[idx]
        np.testing.assert_allclose(_density_ratio(env._batch.models[0].atm, bare_atm, r0, alt), ratio, rtol=1e-12)
    # a training seed: the fitted model's sample from the drawn seed
    _, info = env.reset(seed=12)
    s = info["dispersion"]["atmosphere.perturbation_seed"]
    assert info["dispersion"]["atmosphere.perturbation"] == "gauss_markov"
    delta = dp.fitted_model().sample(np.random.default_rng(s))
    np.testing.assert_allclose(_density_ratio(env._batch.models[0].atm, bare_atm, r0, alt), np.exp(delta[idx]),
                               rtol=1e-12)
    # a reset with no seed is a training episode
    assert env.reset()[1]["dispersion"]["atmosphere.perturbation"] == "gauss_markov"


def test_make_gram_env_runs_an_episode_through_the_profile():
    """gymnasium.make("TetherAerocapture-v0", dispersions="gram"): a whole passive pass on evaluation
    seed 3 ends, and differs from the same draw flown without the perturbation."""
    env = gym.make("TetherAerocapture-v0", dispersions="gram", ctrl_dt_s=10.0)
    _, info = env.reset(seed=EVAL_SEED_BASE + 3)

    def fly(e):  # passive: the reel holds (rate 0 m/s)
        a = np.array([command_to_action(e.unwrapped.cfg, 0.0)], dtype=np.float32)
        while True:
            _, _, term, trunc, inf = e.step(a)
            if term or trunc:
                return inf

    end = fly(env)
    assert end["outcome"] in ("captured", "escaped", "tether_snapped", "tether_melted", "impact", "time_limit")
    d = dict(info["dispersion"])
    d["atmosphere.perturbation"] = "none"
    del d["atmosphere.gram_profile"]
    plain = gym.make("TetherAerocapture-v0", ctrl_dt_s=10.0)
    plain.reset(seed=0, options={"overrides": d})
    end_plain = fly(plain)
    assert math.isfinite(end["eccentricity"]) and end["eccentricity"] != end_plain["eccentricity"]


def test_hard_set_draws_wider():
    scn = load_scenario("control_benchmark")
    rng_h, rng_n = np.random.default_rng(1), np.random.default_rng(1)
    ln_h = [math.log(disp.draw("hard", rng_h, scn)["atmosphere.density_scale"]) for _ in range(400)]
    ln_n = [math.log(disp.draw("nominal", rng_n, scn)["atmosphere.density_scale"]) for _ in range(400)]
    assert np.std(ln_h) == pytest.approx(0.25, rel=0.1) and np.std(ln_n) == pytest.approx(0.15, rel=0.1)
