"""The sensor-noise study of the learned selector (select_noise.py, beside this file)."""

import json

import numpy as np
import pytest

from agents.policies.select_data import RECORD_KEYS

SHIPPED = "agents/pretrained/select_v1"


@pytest.mark.slow
def test_the_noise_study_at_level_zero_is_the_evaluation():
    """The study reads a pick's verdict off the flown library matrix: with no noise its count is the
    evaluation's own (agents.evaluation.evaluate flew the shipped selector on the same 200 seeds)."""
    from select_noise import study

    res = study(SHIPPED, "configs/select/select_v1.yaml", levels=[0.0], draws=1, retrain=False, progress=False)
    rows = json.load(open("studies/learned_select/nominal.json"))["rows"]["select:runs/select/seed1"]
    assert res["rows"][0]["shipped_mean"] == np.mean([r["within_limits"] for r in rows])


def test_noise_has_the_flight_like_sigmas():
    from select_noise import FLIGHT_SIGMAS, noisy

    x = noisy(np.zeros((400, 150, len(RECORD_KEYS))), RECORD_KEYS, 0.5, np.random.default_rng(0))
    assert np.allclose(x.std(axis=(0, 1)), [0.5 * FLIGHT_SIGMAS[k] for k in RECORD_KEYS], rtol=0.02)


def test_the_study_refuses_bad_input_with_an_error_line(tmp_path, capsys):
    from select_noise import main as noise_main

    assert noise_main(["--run", str(tmp_path), "--no-retrain"]) == 2
    assert "model.npz" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        noise_main(["--npc-select", "500"])
