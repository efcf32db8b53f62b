"""The identify-and-select predictor-corrector (agents/npc_select.py): the fit recovers a draw from
its measurements, the on-board predictions give the verdicts the episode then flies, and clear
errors for a bad parameter file."""

import json
import math

import numpy as np
import pytest

from agents.policies.npc import NPC
from agents.policies.npc_select import IdentifySelect
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.rollout import run_episode
from tether_env.scenario import load_scenario

STUDY = "configs/policies/scheduled_optima_study.json"
SCN = "control_benchmark_v1"


def _family():
    return json.load(open(STUDY))["family"]


def test_the_fit_recovers_the_draw_from_the_measurements():
    """Seed 1's draw, flown with the reel held: the MAP fit of its 150 s record gives back the density
    scale, entry radius, libration phase and rate and emissivity within 0.02 prior sigmas and the drag
    coefficients within 0.3 (the tether's and the orbiter's trade against each other)."""
    fam = _family()
    pol = IdentifySelect([fam[84]])
    env = TetherAerocaptureEnv(scenario=SCN, dispersions="nominal")
    _, info = env.reset(seed=1)
    pol.reset(env.cfg.scenario)
    for _ in range(150):
        m = env.measurements()
        assert pol.command(m) == 0.0  # the reel holds while the record is taken
        env.step(env.command_to_action(0.0))
    pol.history.append([env.measurements()[k] for k in pol.m_keys])
    z = pol.identify()
    est = pol.values(z)
    nominal = pol.values(np.zeros(len(pol.keys)))
    for key, true in info["dispersion"].items():
        if key not in est:
            continue
        sigma = abs(pol.values(np.eye(len(pol.keys))[pol.keys.index(key)])[key] - nominal[key])
        tol = 0.3 if key.endswith("drag_coefficient") else 0.02
        assert abs(est[key] - true) <= tol * sigma, (key, est[key], true)


def test_the_predicted_verdicts_are_the_flown_ones():
    """Seed 0 with three library members: the member picked is the best predicted, and each member's
    predicted verdict is the one the study's matrix records for it flown on the true draw."""
    study = json.load(open(STUDY))
    members = [84, 64, 50]
    pol = IdentifySelect([study["family"][i] for i in members])
    env = TetherAerocaptureEnv(scenario=SCN, dispersions="nominal")
    r = run_episode(env, pol, seed=0)
    predicted = [p["feasible"] for p in pol.predicted]
    assert predicted == [bool(study["feasible"][0][i]) for i in members]
    assert r["within_limits"] == bool(study["feasible"][0][members[pol.member]])
    assert pol.predicted[pol.member]["feasible"] or not any(predicted)


def test_deterministic():
    fam = _family()
    runs = []
    for _ in range(2):
        pol = IdentifySelect([fam[84], fam[66]])
        r = run_episode(TetherAerocaptureEnv(scenario=SCN, dispersions="nominal"), pol, seed=5)
        runs.append((pol.member, pol.z.tolist(), r["eccentricity"], r["max_tension_N"]))
    assert runs[0] == runs[1]


def test_values_invert_the_prior():
    pol = IdentifySelect([_family()[84]])
    pol.reset(load_scenario(SCN))
    v = pol.values(np.zeros(len(pol.keys)))
    assert v["atmosphere.density_scale"] == pytest.approx(1.0)
    up = pol.values(np.eye(len(pol.keys))[0])
    assert math.log(up["atmosphere.density_scale"]) == pytest.approx(0.10)  # the v1 tier's sigma_ln


@pytest.mark.parametrize(("text", "match"), [
    ("method: identify_select\n", "library"),
    ("method: identify_select\nlibrary: nope.json\n", "no such file"),
    (f"method: identify_select\nlibrary: {STUDY}\nmembers: [0, 500]\n", "members"),
    (f"method: identify_select\nlibrary: {STUDY}\nmembers: []\n", "members"),
    (f"method: identify_select\nlibrary: {STUDY}\nwhatever: 1\n", "unknown identify_select parameter 'whatever'"),
    (f"method: identify_select\nlibrary: {STUDY}\niterations: 0\n", "iterations"),
    (f"method: identify_select\nlibrary: {STUDY}\nfallback: nope.yaml\n", "fallback"),
    (f"method: identify_select\nlibrary: {STUDY}\nmax_misfit_rms: 0\n", "max_misfit_rms"),
    (f"method: identify_select\nlibrary: {STUDY}\nidentify_time_s: 5\n", "identify_time_s"),
    (f"method: identify_select\nlibrary: {STUDY}\nmeasurement_sigmas: {{tension_reel_N: -1}}\n", "tension_reel_N"),
    ("method: magic\n", "method 'magic'"),
    (f"method: identify_select\nlibrary: {STUDY}\nidentify_time_s: .nan\n", "identify_time_s"),
    (f"method: identify_select\nlibrary: {STUDY}\nfd_step_z: abc\n", "fd_step_z"),
    (f"method: identify_select\nlibrary: {STUDY}\nmeasurement_sigmas: [1, 2]\n", "measurement_sigmas"),
    (f"method: identify_select\nlibrary: {STUDY}\nmeasurement_sigmas: {{}}\n", "measurement_sigmas"),
    (f"method: identify_select\nlibrary: {STUDY}\nidentify_time_s: '150'\n", "identify_time_s"),
    ("method: identify_select\nlibrary: configs/policies/npc_v1.yaml\n", "'family' list"),
    (f"method: identify_select\nlibrary: {STUDY}\nfallback: configs/policies/npc_select_v1.yaml\n",
     "fallback .*method 'bias'"),
])
def test_bad_files(tmp_path, text, match):
    f = tmp_path / "p.yaml"
    f.write_text(text)
    with pytest.raises(ValueError, match=match):
        NPC.from_file(f)


def test_a_member_must_hold_until_the_fit():
    with pytest.raises(ValueError, match="hold"):
        IdentifySelect([[[0.0, 0.0], [100.0, 10.0]]])


def test_the_shipped_file_loads():
    pol = NPC.from_file("configs/policies/npc_select_v1.yaml")
    assert isinstance(pol, IdentifySelect) and pol.name == "npc:npc_select_v1.yaml"


def test_lane_overrides_fly_as_an_env_made_with_them():
    """BatchFlyer.fly's per-lane overrides give the numbers of a flyer made with those overrides, and
    a lane that finished early is not disturbed by the others flying on (lanes of unequal length)."""
    from agents.evaluation.ceiling import KNOT_TIMES, BatchFlyer

    fam = _family()
    ov = {"atmosphere.density_scale": 1.07, "probe.drag_coefficient": 0.97}
    plain = BatchFlyer(SCN, "none", "lumped")
    vmax = plain.cfg.command_range[1]
    X = np.array([np.interp(KNOT_TIMES, [t for t, _ in fam[i]], [v for _, v in fam[i]], left=0.0) / vmax
                  for i in (84, 50)])
    got = plain.fly(X, [0, 0], lane_overrides=[ov, {}])
    made = BatchFlyer(SCN, "none", "lumped", overrides=ov).fly(X[:1], [0])[0]
    alone = plain.fly(X[1:], [0])[0]
    assert got[0] == made
    assert got[1] == alone


def test_a_record_the_model_cannot_explain_hands_over_to_the_fallback():
    """On a `gram` training seed (an altitude-varying density: one scale cannot fit it) the fit's misfit
    is far above the shipped gate, and the episode is the fallback's own, bit for bit; on a nominal
    seed the fit explains the record (misfit < 1) and the library flies."""
    pol = NPC.from_file("configs/policies/npc_select_v1.yaml")
    fb = NPC.from_file("configs/policies/npc_v1.yaml")
    env = TetherAerocaptureEnv(scenario=SCN, dispersions="gram")
    r = run_episode(env, pol, seed=61)
    assert pol.fallback_active and pol.misfit_rms > 10 * pol.max_misfit
    r_fb = run_episode(env, fb, seed=61)
    assert (r["eccentricity"], r["max_tension_N"], r["outcome"]) == (r_fb["eccentricity"], r_fb["max_tension_N"], r_fb["outcome"])
    pol.fallback = None  # nominal: no hand-over whatever the gate
    pol.reset(load_scenario(SCN))
    env = TetherAerocaptureEnv(scenario=SCN, dispersions="nominal")
    env.reset(seed=3)
    pol.reset(env.cfg.scenario)
    for _ in range(150):
        env.step(env.command_to_action(0.0))
        pol.history.append([env.measurements()[k] for k in pol.m_keys])
    pol.identify()
    assert pol.misfit_rms < 1.0


def test_refinement_searches_the_on_board_model_and_is_per_episode():
    """Training seed 8, where no member of a 3-member library is predicted within limits: the CMA-ES
    refinement flies at most its budget on the on-board model, ends no worse than the best member's
    predicted score, flies its result, and the next episode starts from the 3 members again."""
    fam = _family()
    pol = IdentifySelect([fam[84], fam[64], fam[66]], refine_budget=24)
    env = TetherAerocaptureEnv(scenario=SCN, dispersions="nominal")
    run_episode(env, pol, seed=8)
    ref = pol.refined
    assert ref is not None and 12 <= ref["episodes"] <= 24
    assert ref["score"] <= ref["start_score"]
    assert (pol.member == 3) == (ref["score"] < ref["start_score"])
    pol.reset(env.cfg.scenario)
    assert len(pol.library) == 3 and pol.refined is None


def test_a_file_that_is_its_own_fallback_is_refused(tmp_path):
    """A fallback is checked before it is loaded: a file naming itself is an error, not a recursion."""
    f = tmp_path / "self.yaml"
    f.write_text(f"method: identify_select\nlibrary: {STUDY}\nfallback: self.yaml\n")
    with pytest.raises(ValueError, match="method 'bias'"):
        NPC.from_file(f)


def test_a_library_that_is_not_a_list_is_refused(tmp_path):
    lib = tmp_path / "lib.json"
    lib.write_text(json.dumps({"family": {"a": 1}}))
    f = tmp_path / "p.yaml"
    f.write_text("method: identify_select\nlibrary: lib.json\n")
    with pytest.raises(ValueError, match="'family' list"):
        NPC.from_file(f)

