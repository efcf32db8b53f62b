"""Reliability of the Gymnasium layer: per-episode overrides rebuild every derived limit,
ResetNeeded before reset, set_state validates before writing, actions that are
not real numbers of the action space's shape, human rendering without a display."""

import gymnasium as gym
import numpy as np
import pytest

from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.vector import TetherAerocaptureVectorEnv

WEAK = {"tether.ultimate_strength_GPa": 1.0, "run.max_time_s": 3.0}


def _fly(env, options=None, action=0.0, seed=0, steps=10_000):
    """(rewards, infos, terminated, truncated) of one episode with a constant action."""
    _, info0 = env.reset(seed=seed, options=options)
    rewards, infos = [], [info0]
    for _ in range(steps):
        _, r, term, trunc, info = env.step(np.array([action], dtype=np.float32))
        rewards.append(r)
        infos.append(info)
        if term or trunc:
            return rewards, infos, term, trunc
    raise AssertionError("episode did not end")


def test_reset_overrides_apply_every_derived_limit_as_make_does():
    """The issue's reproduction: a 1 GPa tether and a 3 s episode given at reset behave exactly as
    the same overrides given at make (the snap strength, the tension penalty limits, the episode
    length), not as the make-time scenario."""
    at_reset = gym.make("TetherAerocaptureDumbbell-v0")
    at_make = gym.make("TetherAerocaptureDumbbell-v0", overrides=WEAK)
    a = _fly(at_reset, {"overrides": WEAK})
    b = _fly(at_make)
    assert a[0] == b[0] and a[2:] == b[2:]
    assert [i.get("outcome") for i in a[1]] == [i.get("outcome") for i in b[1]]
    assert a[1][-1]["outcome"] == "tether_snapped" and len(a[0]) == 1  # the issue: snaps at step 1
    lim, ref = at_reset.unwrapped.limits, at_make.unwrapped.cfg
    assert lim.strength_N == ref.strength_N == at_reset.unwrapped.scenario.tether.strength_N
    assert lim.tension_limit_N == ref.tension_limit_N and lim.max_steps == ref.max_steps == 3
    # the next episode without overrides is the make-time scenario's again
    base = gym.make("TetherAerocaptureDumbbell-v0", overrides={"run.max_time_s": 40.0})
    c = _fly(base, {"overrides": {"tether.ultimate_strength_GPa": 1.0}})
    d = _fly(base)
    assert base.unwrapped.limits.strength_N == base.unwrapped.cfg.strength_N
    assert c[1][-1]["outcome"] == "tether_snapped" and d[1][-1]["outcome"] != "tether_snapped"


def test_reset_overrides_rescale_the_action_and_the_settle_time():
    over = {"deployer.max_speed_m_s": 5.0, "deployer.total_length_km": 30.0, "run.settle_time_s": 7.0,
            "run.max_time_s": 4.0}
    at_reset = TetherAerocaptureEnv(model="dumbbell")
    at_make = TetherAerocaptureEnv(model="dumbbell", overrides=over)
    a = _fly(at_reset, {"overrides": over}, action=1.0)
    b = _fly(at_make, action=1.0)
    assert a[1][1]["command"] == b[1][1]["command"] == 5.0  # full action = the episode's reel speed
    assert a[0] == b[0]
    assert at_reset.limits.settle_time_s == 7.0 and at_reset.limits.command_range == at_make.cfg.command_range
    assert at_reset.command_to_action(5.0)[0] == pytest.approx(1.0)


def test_vector_lane_with_its_own_overrides_equals_the_single_env():
    venv = TetherAerocaptureVectorEnv(2, model="dumbbell", overrides={"run.max_time_s": 6.0})
    venv.reset(seed=0)
    mask = np.array([False, True])
    venv.reset(options={"reset_mask": mask, "overrides": {"tether.ultimate_strength_GPa": 1.0}})
    plain = TetherAerocaptureEnv(model="dumbbell", overrides={"run.max_time_s": 6.0})
    weak = TetherAerocaptureEnv(model="dumbbell", overrides={"run.max_time_s": 6.0, "tether.ultimate_strength_GPa": 1.0})
    plain.reset(seed=0)
    weak.reset(seed=1)
    for _ in range(3):
        _, rew, term, trunc, infos = venv.step(np.zeros((2, 1)))
        _, r0, t0, u0, i0 = plain.step(np.zeros(1))
        _, r1, t1, u1, i1 = weak.step(np.zeros(1))
        assert rew[0] == r0 and rew[1] == r1 and term[0] == t0 and term[1] == t1
        assert infos["reward_tension"][1] == i1["reward_tension"] and infos["outcome"][1] == i1["outcome"]
        if term[1]:
            break
    assert infos["outcome"][1] == "tether_snapped" and infos["outcome"][0] is None


@pytest.mark.parametrize("key, value", [("integrator.dt_s", 0.01), ("run.output_dt_s", 2.0),
                                        ("integrator.step_fraction", 0.5)])
def test_reset_refuses_overrides_that_would_change_the_steps(key, value):
    env = TetherAerocaptureEnv(model="dumbbell", overrides={"run.max_time_s": 5.0})
    with pytest.raises(ValueError, match=f"{key} cannot change per episode"):
        env.reset(seed=0, options={"overrides": {key: value}})
    with pytest.raises(ValueError, match="longer than the episode"):
        env.reset(seed=0, options={"overrides": {"run.max_time_s": 0.5}})


def test_vector_step_before_reset_raises_reset_needed():
    venv = TetherAerocaptureVectorEnv(2, model="dumbbell", overrides={"run.max_time_s": 5.0})
    with pytest.raises(gym.error.ResetNeeded):
        venv.step(np.zeros((2, 1)))
    venv.reset(seed=0, options={"reset_mask": np.array([True, False])})
    with pytest.raises(gym.error.ResetNeeded, match="lane 1"):
        venv.step(np.zeros((2, 1)))


def test_sb3_step_before_reset_raises_reset_needed():
    pytest.importorskip("stable_baselines3")
    from tether_env.envs.sb3 import TetherAerocaptureSB3VecEnv

    venv = TetherAerocaptureSB3VecEnv(2, model="dumbbell", overrides={"run.max_time_s": 5.0})
    with pytest.raises(gym.error.ResetNeeded):
        venv.step(np.zeros((2, 1)))


def test_render_before_reset_raises_reset_needed():
    env = TetherAerocaptureEnv(model="dumbbell", overrides={"run.max_time_s": 5.0}, render_mode="rgb_array")
    with pytest.raises(gym.error.ResetNeeded):
        env.render()
    venv = TetherAerocaptureVectorEnv(2, model="dumbbell", overrides={"run.max_time_s": 5.0}, render_mode="rgb_array")
    with pytest.raises(gym.error.ResetNeeded):
        venv.render()
    env.reset(seed=0)
    assert env.render().ndim == 3


def _lane_state(env):
    b = env._batch
    return b.Y[0].copy(), int(b.k[0]), b.obs[0].copy(), env.np_random.bit_generator.state


def test_set_state_validates_the_whole_snapshot_before_writing():
    kw = dict(model="dumbbell", overrides={"run.max_time_s": 80.0})
    measured = TetherAerocaptureEnv(**kw)
    measured.reset(seed=1)
    for _ in range(50):
        measured.step(np.array([0.2]))
    snap = measured.get_state()
    full = TetherAerocaptureEnv(observation="full", **kw)
    full.reset(seed=2)
    full.step(np.zeros(1))
    before = _lane_state(full)
    with pytest.raises(ValueError, match="observation"):
        full.set_state(snap)
    old = dict(snap)  # a snapshot without the argument names (as an older get_state gave)
    del old["observation"]
    with pytest.raises(ValueError, match="'obs'"):
        full.set_state(old)
    after = _lane_state(full)
    assert np.array_equal(before[0], after[0]) and before[1] == after[1] == 1
    assert np.array_equal(before[2], after[2]) and before[3] == after[3]
    for bad, fragment in (({**snap, "y": list(snap["y"])}, "'y' is a list"),
                          ({k: v for k, v in snap.items() if k != "lane"}, "'lane'"),
                          ({**snap, "lane": {k: v for k, v in snap["lane"].items() if k != "k"}}, "'k'"),
                          ({**snap, "cmd": np.zeros(3)}, "'cmd'"),
                          ({**snap, "scenario": "control_benchmark"}, "'scenario'")):
        with pytest.raises(ValueError, match=fragment):
            measured.set_state(bad)
    measured.set_state(snap)  # the good snapshot still restores
    assert measured._batch.k[0] == 50


# --- actions, human rendering -------------------------------------------------------------------------
@pytest.mark.parametrize("bad", ["0.5", np.array(["0.5"]), 0.5 + 0.0j, np.array([0.5 + 1j]), np.zeros((1, 1, 1)),
                                 np.zeros((1, 1)), [[0.5]], None, {"a": 1}, np.array([True])])
def test_actions_that_are_not_real_numbers_of_the_space_shape_are_refused(bad):
    env = TetherAerocaptureEnv(model="dumbbell", overrides={"run.max_time_s": 5.0})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)
    assert env._batch.k[0] == 0


def test_valid_actions_still_work():
    env = TetherAerocaptureEnv(model="dumbbell", overrides={"run.max_time_s": 20.0})
    results = []
    for a in (np.array([0.5], dtype=np.float32), [0.5], 0.5, np.float32(0.5), np.array(0.5)):
        env.reset(seed=0)
        results.append(env.step(a)[:2])
    assert all(np.array_equal(results[0][0], o) and results[0][1] == r for o, r in results)
    venv = TetherAerocaptureVectorEnv(2, model="dumbbell", overrides={"run.max_time_s": 20.0})
    venv.reset(seed=0)
    o1 = venv.step(np.full((2, 1), 0.5))[0]
    venv.reset(seed=0)
    o2 = venv.step(np.full(2, 0.5))[0]
    assert np.array_equal(o1, o2)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 1, 1)))
    with pytest.raises(ValueError, match="real numbers"):
        venv.step(np.array([["a"], ["b"]]))


def test_human_rendering_without_a_display_warns():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "ps", "svg", "cairo", "template"):
        pytest.skip("a display is available here")
    env = TetherAerocaptureEnv(model="dumbbell", overrides={"run.max_time_s": 5.0}, render_mode="human")
    with pytest.warns(UserWarning, match="render_mode='human'.*no window"):
        env.reset(seed=0)
    env.close()


# --- sensor noise drawn per control step -----------------------------------------------------------
def test_sensor_rows_drawn_per_step_are_the_rows_of_one_episode_table():
    """numpy's standard_normal fills in order: the rows drawn one per control step are, to the bit,
    the rows of the (n_steps + 1, n_columns) table the same generator gives at once."""
    from tether_env.envs.sensors import resolve

    model = resolve("flight", 0.7)
    rows = np.array([model.draw(g) for g in [np.random.default_rng(11)] for _ in range(300)])
    table = np.random.default_rng(11).standard_normal((300, model.columns.shape[0])) * model.scale
    assert rows.tobytes() == table.tobytes()


def test_a_short_control_step_holds_no_episode_noise_table():
    """At ctrl_dt_s 1e-4 s an episode has 12 million control steps; the noise of one step per lane
    is what the environment holds, and the episode runs."""
    env = TetherAerocaptureEnv(model="dumbbell", ctrl_dt_s=1e-4, sensor_noise="flight")
    assert env.cfg.max_steps == 12_000_000
    env.reset(seed=3)
    b = env._batch
    assert b._noise_row.shape == (1, len(b.sensors.columns)) and b._noise_row.nbytes < 1000
    first = env.measurements()
    for _ in range(3):
        env.step(np.zeros(1))
    assert env.measurements()["specific_energy_J_kg"] != first["specific_energy_J_kg"]
    assert int(b._noise_k[0]) == int(b.k[0]) == 3


def test_a_sigma_whose_noise_overflows_is_refused_by_name():
    from tether_env.envs.core import build_config

    with pytest.raises(ValueError, match=r"sensor_noise\['tension_reel_N'\].*too large"):
        build_config("control_benchmark_v1", model="dumbbell", sensor_noise={"tension_reel_N": 1e308})
    with pytest.raises(ValueError, match="sensor_noise_level.*too large"):
        build_config("control_benchmark_v1", model="dumbbell", sensor_noise="flight", sensor_noise_level=1e306)
    # a sigma a float holds, whose noise still makes a derived reading infinite (the eccentricity
    # from the sensed energy): refused when it happens, naming the reading, never returned as inf
    env = TetherAerocaptureEnv(model="dumbbell", sensor_noise={"specific_energy_J_kg": 1e306})
    with pytest.raises(ValueError, match="sensor_noise.*eccentricity"):
        for seed in range(20):
            env.reset(seed=seed)


def test_measurements_before_reset_raise_reset_needed():
    env = TetherAerocaptureEnv(model="dumbbell")
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.measurements()
    env.reset(seed=0)
    assert env.measurements()["t_s"] == 0.0


# --- set_state refuses what does not fit -----------------------------------------------------------
def _noisy_snapshot(**kw):
    env = TetherAerocaptureEnv(model="dumbbell", overrides={"run.max_time_s": 80.0}, **kw)
    env.reset(seed=1)
    for _ in range(5):
        env.step(np.array([0.2]))
    return env, env.get_state()


def test_set_state_refuses_a_snapshot_of_other_sensors_naming_both():
    _, snap = _noisy_snapshot(sensor_noise="flight")
    other, own = _noisy_snapshot(sensor_noise="flight", sensor_noise_level=0.5)
    before = _lane_state(other)
    with pytest.raises(ValueError, match=r"'flight' at level 1 .*'flight' at level 0\.5"):
        other.set_state(snap)
    with pytest.raises(ValueError, match=r"'custom' at level 1 \(tension_reel_N=10\).*'flight' at level 0\.5"):
        other.set_state(_noisy_snapshot(sensor_noise={"tension_reel_N": 10.0})[1])
    after = _lane_state(other)
    assert np.array_equal(before[0], after[0]) and before[1] == after[1]
    other.set_state(own)  # its own still restores


@pytest.mark.parametrize("edit, fragment", [
    (lambda s: {**s, "y": np.full_like(s["y"], np.nan)}, "'y' is not finite"),
    (lambda s: {**s, "cmd": np.array([0.0, np.inf])}, "'cmd' is not finite"),
    (lambda s: {**s, "lane": {**s["lane"], "phi": np.float64(np.nan)}}, "'phi' is not finite"),
    (lambda s: {**s, "lane": {**s["lane"], "k": np.int64(-5)}},
     r"'k' \(the control step\) is -5, expected an integer in 0\.\.80"),
    (lambda s: {**s, "lane": {**s["lane"], "k": 81}}, r"'k' \(the control step\) is 81"),
    (lambda s: {**s, "lane": {**s["lane"], "k": "abc"}}, "lane field 'k' is str 'abc', expected an integer"),
    (lambda s: {**s, "lane": {**s["lane"], "k": 2.5}}, "lane field 'k' is float 2.5, expected an integer"),
    (lambda s: {**s, "lane": {**s["lane"], "done": "no"}}, "lane field 'done' is str 'no', expected true or false"),
    (lambda s: {**s, "lane": {**s["lane"], "obs": "x"}}, "lane field 'obs' is str 'x', expected a number array"),
    (lambda s: {**s, "sensing": {**s["sensing"], "k": 99}}, r"sensing\['k'\]"),
    (lambda s: {**s, "sensing": {**s["sensing"], "rng": {"bit_generator": "MT19937"}}}, r"sensing\['rng'\]"),
    (lambda s: {**s, "sensing": {"S": s["sensing"]["S"], "noise": np.zeros((10, 6))}}, "table"),
])
def test_set_state_refuses_a_broken_snapshot_by_name(edit, fragment):
    env, snap = _noisy_snapshot(sensor_noise="flight")
    before = _lane_state(env)
    env.step(np.zeros(1))
    mid = _lane_state(env)
    with pytest.raises(ValueError, match=fragment):
        env.set_state(edit(snap))
    after = _lane_state(env)
    assert np.array_equal(mid[0], after[0]) and mid[1] == after[1] == before[1] + 1
    env.set_state(snap)
    assert env._batch.k[0] == before[1]


# --- argument types named in the message -----------------------------------------------------------
@pytest.mark.parametrize("overrides", [{1: 2}, {None: 1.0}, {"tether": 2.0}, {"tether.": 2.0}])
def test_override_keys_that_are_not_section_key_strings_are_refused(overrides):
    with pytest.raises(ValueError, match=r"overrides: key .* is not a 'section\.key' string"):
        gym.make("TetherAerocaptureDumbbell-v1", overrides=overrides)
    env = TetherAerocaptureEnv(model="dumbbell", overrides={"run.max_time_s": 5.0})
    with pytest.raises(ValueError, match=r"reset options\['overrides'\]: key .* is not a 'section\.key' string"):
        env.reset(seed=0, options={"overrides": overrides})


@pytest.mark.parametrize("seed", [1.5, -1, True, "a", [1, 2.5], [0, -3], {"a": 1}, np.zeros((2, 1), int)])
def test_vector_reset_refuses_a_seed_that_is_not_an_int_or_a_list_of_them(seed):
    venv = TetherAerocaptureVectorEnv(2, model="dumbbell", overrides={"run.max_time_s": 5.0})
    with pytest.raises(ValueError, match=r"seed: .*(integer >= 0|needed)"):
        venv.reset(seed=seed)


def test_vector_reset_takes_an_int_a_list_or_an_array_of_seeds():
    venv = TetherAerocaptureVectorEnv(2, model="dumbbell", overrides={"run.max_time_s": 5.0})
    a = venv.reset(seed=7)[0]
    b = venv.reset(seed=[7, 8])[0]
    c = venv.reset(seed=np.array([7, 8]))[0]
    assert np.array_equal(a, b) and np.array_equal(a, c)
    venv.reset(seed=[None, 3])
    with pytest.raises(ValueError, match="a list of 2 seeds is needed"):
        venv.reset(seed=[1])
    with pytest.raises(gym.error.ResetNeeded):
        TetherAerocaptureVectorEnv(2, model="dumbbell").step(np.zeros((2, 1)))
    from tether_env.envs.core import lanes_measurements

    fresh = TetherAerocaptureVectorEnv(2, model="dumbbell")
    with pytest.raises(gym.error.ResetNeeded, match="lane 0"):
        lanes_measurements(fresh.batch, [0, 1])


# --- dispersions that stay inside what the scenario allows -------------------------------------------
def test_a_dispersed_angle_near_its_limit_wraps_and_every_reset_runs():
    """alpha0 359.5 deg with the nominal 1-deg libration draw: a third of the draws were above the
    scenario's 360 and failed at reset; the same angle a turn away is drawn instead, and its
    z-score is the short way round."""
    from tether_env.envs.core import DISPERSION_KEYS

    env = TetherAerocaptureEnv(model="dumbbell", dispersions="nominal", observation="full",
                               overrides={"tether.alpha0_deg": 359.5})
    j = len(env.cfg.obs_names) - len(DISPERSION_KEYS) + DISPERSION_KEYS.index("tether.alpha0_deg")
    drawn = []
    for seed in range(200):
        obs, info = env.reset(seed=seed)
        a0 = info["dispersion"]["tether.alpha0_deg"]
        assert -360.0 <= a0 <= 360.0 and env.scenario.tether.alpha0_rad == pytest.approx(np.radians(a0))
        assert abs(obs[j]) < 6.01  # one sigma is 1 deg
        drawn.append(a0)
    assert sum(a < 1.0 for a in drawn) > 30  # the wrapped ones, just past a full turn
    venv = TetherAerocaptureVectorEnv(4, model="dumbbell", dispersions="nominal",
                                      overrides={"tether.alpha0_deg": 359.5, "run.max_time_s": 2.0})
    venv.reset(seed=0)
    for _ in range(12):  # episodes of 2 steps: autoresets mid-run draw again
        venv.step(np.zeros((4, 1)))


@pytest.mark.parametrize("key, value", [("tether.alphadot0_rad_s", 0.19),  # the spin limit of the tether: 0.1918
                                        ("thermal.expansion_coefficient_per_K", 1e-3),
                                        ("approach.initial_radius_km", "periapsis + 1")])
def test_a_value_a_draw_could_carry_out_of_range_is_refused_at_make_by_key(key, value):
    """Either end of a key's draw (+-6 sigma for a normal, the half-width for a uniform) must be a
    scenario the file would allow and the model could start from; otherwise make refuses naming the
    key, not some later reset."""
    from tether_env.scenario import ScenarioError, load_scenario

    if value == "periapsis + 1":  # the entry radius: a cross-field limit (at or above the periapsis)
        scn = load_scenario("control_benchmark_v1")
        value = scn.approach.semi_major_axis_m * (1.0 - scn.approach.eccentricity) / 1e3 + 1.0
    gym.make("TetherAerocaptureDumbbell-v1", overrides={key: value})  # legal without dispersions
    with pytest.raises(ScenarioError, match=rf"dispersions 'nominal': key '{key}' is drawn .* from .* to "):
        gym.make("TetherAerocaptureDumbbell-v1", dispersions="nominal", overrides={key: value})


def test_a_curriculum_set_is_checked_before_its_first_draw():
    from tether_env.scenario import ScenarioError, load_scenario

    scn = load_scenario("control_benchmark_v1")
    near = scn.approach.semi_major_axis_m * (1.0 - scn.approach.eccentricity) / 1e3 + 2.0  # 6 x 0.2 km fits
    env = TetherAerocaptureEnv("control_benchmark_v1", model="dumbbell", dispersions="nominal",
                               overrides={"approach.initial_radius_km": near})
    env.reset(seed=0)
    env._batch.tier_chooser = lambda lane: "hard"  # 0.5 km sigma: 3 km does not
    with pytest.raises(ScenarioError, match="dispersions 'hard': key 'approach.initial_radius_km'"):
        env.reset(seed=1)


def test_normal_draws_are_truncated_at_the_checked_range_and_the_transform_wraps():
    from tether_env import dispersions as disp
    from tether_env.scenario import load_scenario

    class Extreme:  # every normal deviate 100 sigma out
        def normal(self, loc, scale):
            return 100.0 * scale

        def uniform(self, lo, hi):
            return hi

    scn = load_scenario("control_benchmark_v1")
    d = disp.draw("nominal", Extreme(), scn)
    raw = scn.raw
    assert d["approach.initial_radius_km"] == raw["approach"]["initial_radius_km"] + disp.TAIL * 0.2
    assert d["tether.alphadot0_rad_s"] == raw["tether"]["alphadot0_rad_s"] * (1.0 + disp.TAIL * 0.01)
    near = scn.replace(**{"tether.alpha0_deg": 359.5})
    prior = disp.prior_table(near, ["tether.alpha0_deg"])
    v = disp.from_z(prior, [2.0])["tether.alpha0_deg"]
    assert v == pytest.approx(1.5) and disp.to_z(prior, {"tether.alpha0_deg": v})[0] == pytest.approx(2.0)
