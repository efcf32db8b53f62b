"""The learned selector (agents/learned_select.py, agents/select_data.py, agents/train_select.py):
its training data are the flown verdicts, the record it is handed in an episode is the record it
was trained on, it flies the member its network scores best, and clear errors for bad files."""

import json
import math

import numpy as np
import pytest
import yaml

from agents.evaluation.evaluate import evaluate
from agents.evaluation.registry import make_policy
from agents.policies.learned_select import MLP, LearnedSelect, features
from agents.policies.npc import NPC
from agents.policies.select_data import RECORD_KEYS, fly_dataset, held_records, member_knots
from agents.training.select import load_config, main
from tether_env.envs.aerocapture import TetherAerocaptureEnv
from tether_env.envs.rollout import run_episode

STUDY = "configs/policies/scheduled_optima_study.json"
SCN = "control_benchmark_v1"
SHIPPED = "agents/pretrained/select_v1"


def _family():
    return json.load(open(STUDY))["family"]


def _policy(members, scores, n_steps=150, every=10, **kw):
    """A selector whose network scores the members with the constants ``scores`` (whatever the record)."""
    knots = np.array([member_knots(m, 50.0) for m in members])
    n_in = len(np.arange(n_steps - 1, -1, -every)) * len(RECORD_KEYS)
    net = MLP([(np.zeros((n_in, 2)), np.zeros(2)), (np.zeros((2, len(members))), np.asarray(scores, dtype=float))])
    return LearnedSelect(net, knots, np.zeros((n_steps, len(RECORD_KEYS))), RECORD_KEYS, np.ones(len(RECORD_KEYS)),
                         np.zeros(n_in), np.ones(n_in), every, **kw)


def test_the_data_are_the_flown_verdicts(tmp_path):
    """Three members on training seeds 0 and 3: the verdicts are the study matrix's (flown there by
    agents.design.fit_scheduled on the same draws), the file resumes without flying again."""
    study = json.load(open(STUDY))
    idx = [84, 64, 50]
    out = tmp_path / "d.npz"
    d = fly_dataset(SCN, "nominal", [study["family"][i] for i in idx], [0, 3], out, progress=False)
    assert d["feasible"].tolist() == [[bool(study["feasible"][s][i]) for i in idx] for s in (0, 3)]
    assert d["records"].shape == (2, 150, len(RECORD_KEYS)) and np.all(np.isfinite(d["records"]))
    again = fly_dataset(SCN, "nominal", [study["family"][i] for i in idx], [0, 3], out, progress=False)
    assert np.array_equal(again["score"], d["score"])


def test_the_episode_hands_the_policy_the_training_record():
    """What the policy has recorded at the pick (flown by run_episode, one episode) is bit for bit
    the held record agents.policies.select_data trains on (flown as a lane of the vector env)."""
    pol = _policy(_family()[84:85], [0.0])
    run_episode(TetherAerocaptureEnv(scenario=SCN, dispersions="nominal"), pol, seed=7)
    assert np.array_equal(np.asarray(pol.history), held_records(SCN, "nominal", [7], 150.0)[0])


def test_it_flies_the_member_the_network_scores_lowest():
    fam = _family()
    members = [fam[84], fam[64], fam[66]]
    pol = _policy(members, [0.3, -0.5, 0.1])
    env = TetherAerocaptureEnv(scenario=SCN, dispersions="nominal")
    r = run_episode(env, pol, seed=2, record=True)
    assert pol.member == 1
    traj = r["trajectory"]
    t, cmd = np.asarray(traj["t_s"]), np.asarray(traj["command"])
    want = np.interp(t, np.asarray(members[1])[:, 0], np.asarray(members[1])[:, 1], left=0.0)
    late = (t >= 150.0) & (t <= 450.0)
    assert np.all(cmd[t < 150.0] == 0.0)
    assert np.allclose(cmd[late], want[late], atol=1e-9)


def test_features_subsample_from_the_last_step_and_subtract_the_nominal():
    rec = np.arange(30.0).reshape(10, 3)
    nom = np.ones((10, 3))
    f = features(rec, nom, 4, np.array([1.0, 2.0, 1.0]))
    # steps 1, 5, 9 (the last one included)
    assert f.tolist() == [(rec[i, j] - 1.0) / [1.0, 2.0, 1.0][j] for i in (1, 5, 9) for j in range(3)]


def test_out_of_distribution_hands_over_to_the_fallback():
    """A gate no record passes: the episode is the fallback's own, bit for bit."""
    fb = NPC.from_file("configs/policies/npc_v1.yaml")
    pol = _policy(_family()[84:86], [0.0, 1.0], max_record_residual=1e-12, fallback=fb)
    env = TetherAerocaptureEnv(scenario=SCN, dispersions="nominal")
    r = run_episode(env, pol, seed=4)
    assert pol.fallback_active
    r_fb = run_episode(env, NPC.from_file("configs/policies/npc_v1.yaml"), seed=4)
    assert (r["eccentricity"], r["max_tension_N"], r["outcome"]) == (r_fb["eccentricity"], r_fb["max_tension_N"],
                                                                   r_fb["outcome"])


def test_a_member_must_hold_until_the_pick():
    with pytest.raises(ValueError, match="hold"):
        _policy([[[0.0, 5.0], [400.0, 5.0]]], [0.0])


def test_the_network_must_fit_the_members():
    knots = np.zeros((2, 10))
    net = MLP([(np.zeros((4, 3)), np.zeros(3))])
    with pytest.raises(ValueError, match="scores 3 members"):
        LearnedSelect(net, knots, np.zeros((150, 6)), RECORD_KEYS, np.ones(6), np.zeros(4), np.ones(4), 10)
    with pytest.raises(ValueError, match="layer 1"):
        MLP([(np.zeros((4, 3)), np.zeros(3)), (np.zeros((2, 2)), np.zeros(2))])


@pytest.mark.parametrize("text, match", [
    ("[1, 2]", "mapping"),
    ("scenario: control_benchmark_v1\nlibrary: x\ntrain_seeds: [0, 4]\nval_seeds: [3, 6]\n", "overlap"),
    ("scenario: control_benchmark_v1\nlibrary: x\ntrain_seeds: [0, 4]\n", "val_seeds"),
    ("scenario: control_benchmark_v1\nlibrary: x\ntrain_seeds: [0, 1000000001]\nval_seeds: [3, 6]\n", "below the evaluation"),
    ("scenario: control_benchmark_v1\nlibrary: x\ntrain_seeds: [0, 4]\nval_seeds: [4, 6]\nhidden: []\n", "hidden"),
    ("scenario: control_benchmark_v1\nlibrary: x\ntrain_seeds: [0, 4]\nval_seeds: [4, 6]\nepochs: 0\n", "epochs"),
    ("scenario: control_benchmark_v1\nlibrary: x\ntrain_seeds: [0, 4]\nval_seeds: [4, 6]\nscore_clip: [1, 0]\n", "score_clip"),
    ("scenario: control_benchmark_v1\nlibrary: x\ntrain_seeds: [0, 4]\nval_seeds: [4, 6]\nlearning_rate: nan\n", "learning_rate"),
    ("scenario: control_benchmark_v1\nlibrary: x\ntrain_seeds: [0, 4]\nval_seeds: [4, 6]\nbogus: 1\n", "unknown key 'bogus'"),
])
def test_bad_training_configs(tmp_path, text, match):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_config(p)


def test_a_run_directory_without_a_model_is_refused(tmp_path):
    with pytest.raises(ValueError, match="model.npz"):
        make_policy(f"select:{tmp_path}")


@pytest.mark.slow
def test_train_end_to_end_and_fly_batched_as_per_episode(tmp_path):
    """A tiny training run (3 members, 4 training and 2 validation seeds, 3 epochs) writes a run
    directory the registry loads; flown on 3 evaluation seeds as lanes it gives the per-episode rows."""
    lib = tmp_path / "lib.json"
    fam = _family()
    lib.write_text(json.dumps({"family": [fam[84], fam[64], fam[66]]}))
    cfg = {"scenario": SCN, "library": str(lib), "train_seeds": [10, 14], "val_seeds": [0, 2], "epochs": 3,
           "hidden": [8], "fallback": "configs/policies/npc_v1.yaml", "max_record_residual": 1e9,
           "ood_components": 2, "input_components": 2}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    run = tmp_path / "run"
    assert main(["--config", str(tmp_path / "c.yaml"), "--out", str(run), "--data", str(tmp_path / "d.npz"),
                 "--no-progress"]) == 0
    log = json.loads((run / "train_log.json").read_text())
    assert len(log["curve"]) == 3 and 0.0 <= log["val_selection_rate"] <= log["val_library_bound"] <= 1.0
    assert (run / "curve.png").is_file()
    name = f"select:{run}"
    a = evaluate([name], scenario=SCN, episodes=3, ceiling=None)
    b = evaluate([name], scenario=SCN, episodes=3, ceiling=None, per_episode=True)
    strip = [{k: v for k, v in r.items() if k != "wall_s"} for r in a["rows"][name]]
    assert strip == [{k: v for k, v in r.items() if k != "wall_s"} for r in b["rows"][name]]


def test_deterministic():
    pol = _policy(_family()[84:86], [0.0, 1.0])
    runs = [run_episode(TetherAerocaptureEnv(scenario=SCN, dispersions="nominal"), pol, seed=9) for _ in range(2)]
    assert runs[0]["eccentricity"] == runs[1]["eccentricity"] and runs[0]["max_tension_N"] == runs[1]["max_tension_N"]


def test_the_shipped_selector_loads():
    pol = make_policy(f"select:{SHIPPED}")
    assert pol.batchable and pol.net.n_out == len(pol.members) and math.isfinite(float(pol.std.min()))


def test_a_longer_data_file_gives_its_first_seeds_without_flying(tmp_path):
    fam = _family()
    out = tmp_path / "d.npz"
    d = fly_dataset(SCN, "nominal", [fam[84]], [0, 3], out, progress=False)
    stamp = out.stat().st_mtime_ns
    first = fly_dataset(SCN, "nominal", [fam[84]], [0], out, progress=False)
    assert out.stat().st_mtime_ns == stamp and first["seeds"].tolist() == [0]
    assert np.array_equal(first["records"][0], d["records"][0])


def test_noise_augment_is_checked(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("scenario: control_benchmark_v1\nlibrary: x\ntrain_seeds: [0, 4]\nval_seeds: [4, 6]\n"
                 "noise_augment: {level: 1}\n")
    with pytest.raises(ValueError, match="noise_augment"):
        load_config(p)


def test_the_noisy_variant_loads_without_a_gate():
    pol = make_policy("select:agents/pretrained/select_v1_noisy")
    assert pol.max_residual == math.inf and pol.batchable


def test_a_cache_of_other_flights_is_an_error_not_reused(tmp_path):
    fam = _family()
    out = tmp_path / "d.npz"
    fly_dataset(SCN, "nominal", [fam[84]], [0], out, progress=False)
    with pytest.raises(ValueError, match="dispersions differ"):
        fly_dataset(SCN, "hard", [fam[84]], [0], out, progress=False)
    with pytest.raises(ValueError, match="members differ"):
        fly_dataset(SCN, "nominal", [fam[64]], [0], out, progress=False)
    with pytest.raises(ValueError, match="prefix"):
        fly_dataset(SCN, "nominal", [fam[84]], [1], out, progress=False)


def test_a_member_must_hold_through_the_flown_knot():
    """Sensing at 160 s: a member starting at 160 s is flown from the knots, whose ramp to 200 s
    starts at 150 s, so it does not hold until the pick."""
    from agents.policies.select_data import check_holds

    with pytest.raises(ValueError, match="flown knots"):
        check_holds([[[160.0, 0.0], [200.0, 10.0]]], 160.0)
    check_holds([[[200.0, 0.0], [250.0, 10.0]]], 160.0)


def test_a_gate_needs_a_fallback():
    with pytest.raises(ValueError, match="fallback"):
        _policy(_family()[84:86], [0.0, 1.0], max_record_residual=0.1)


def test_the_input_bound_hands_over_to_the_fallback():
    fb = NPC.from_file("configs/policies/npc_v1.yaml")
    n_in = 15 * len(RECORD_KEYS)
    pol = _policy(_family()[84:86], [0.0, 1.0], fallback=fb, input_abs_max=np.full(n_in, 1e-12), max_input_ratio=1.0)
    run_episode(TetherAerocaptureEnv(scenario=SCN, dispersions="nominal"), pol, seed=4)
    assert pol.fallback_active and pol.input_ratio > 1.0


def test_a_record_with_a_missing_measurement_is_a_clear_error():
    pol = _policy(_family()[84:85], [0.0])
    rec = np.zeros((150, len(RECORD_KEYS)))
    rec[:, RECORD_KEYS.index("temperature_max_K")] = np.nan
    with pytest.raises(ValueError, match="temperature_max_K"):
        pol.select(rec)


def test_a_run_directory_without_its_config_is_refused(tmp_path):
    import shutil

    shutil.copy(f"{SHIPPED}/model.npz", tmp_path / "model.npz")
    with pytest.raises(ValueError, match="config.yaml"):
        make_policy(f"select:{tmp_path}")


def test_the_clis_refuse_bad_input_with_an_error_line(tmp_path, capsys):
    bad = tmp_path / "c.yaml"
    bad.write_text("a: [1,\n")
    assert main(["--config", str(bad), "--out", str(tmp_path / "r")]) == 2
    assert "not YAML" in capsys.readouterr().err
