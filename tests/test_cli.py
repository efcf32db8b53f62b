"""The `tether-aerocapture simulate` command: JSON contract, outputs, and refusals."""

import json
import subprocess
import sys

import numpy as np

from tether_env.cli import main

JSON_KEYS = {"outcome", "captured", "e_min", "e_final", "periapsis_km", "apoapsis_km", "max_tension_N",
             "strength_N", "max_temperature_K", "min_probe_altitude_km", "sim_time_s", "wall_time_s"}


def test_simulate_json_has_the_contract_keys(capsys):
    assert main(["simulate", "configs/scenarios/paper_calibrated.yaml", "--set", "model.kind=rigid",
                 "--set", "model.n_elements=40", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert JSON_KEYS <= set(out)
    assert out["outcome"] == "captured" and out["captured"] is True
    assert abs(out["e_min"] - 0.999974) < 2e-6
    assert out["max_temperature_K"] is None  # no thermal model
    assert out["max_tension_N"] > out["strength_N"]  # the paper's tether would snap


def test_escape_reports_null_apoapsis(capsys):
    assert main(["simulate", "paper_calibrated", "--set", "model.kind=dumbbell",
                 "--set", "tether.initial_stretch=unstretched", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["outcome"] == "escaped" and out["apoapsis_km"] is None and out["e_final"] > 1


def test_out_dir_has_series_and_plots(tmp_path, capsys):
    assert main(["simulate", "paper_thermal", "--set", "model.kind=dumbbell", "--out", str(tmp_path)]) == 0
    for name in ("timeseries.npz", "summary.json", "altitude.png", "eccentricity.png", "tension.png",
                 "libration.png", "temperature.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    data = np.load(tmp_path / "timeseries.npz")
    assert data["t_s"][0] == 0.0 and data["eccentricity"].shape == data["t_s"].shape
    assert "e_min" in capsys.readouterr().out


def test_bad_set_exits_2_with_a_clear_message():
    for bad, fragment in ((["--set", "model.colour=red"], "unknown key 'colour'"),
                          (["--set", "approach.eccentricity=fast"], "'fast' is not a number"),
                          (["--set", "nodot"], "expected section.key=value")):
        proc = subprocess.run([sys.executable, "-m", "tether_env.cli", "simulate", "paper_calibrated", *bad],
                              capture_output=True, text=True)
        assert proc.returncode == 2, proc.stderr
        assert fragment in proc.stderr


def test_policy_ppo_with_a_missing_folder_says_the_folder_does_not_exist(capsys, tmp_path):
    missing = tmp_path / "no_such_run"
    rc = main(["simulate", "paper_calibrated", "--set", "model.kind=rigid", "--policy", f"ppo:{missing}"])
    err = capsys.readouterr().err
    assert rc == 2 and "does not exist" in err and str(missing) in err
    assert "expected passive" not in err  # not the list of forms, which says nothing of the folder
    assert main(["simulate", "paper_calibrated", "--policy", "no-such-policy"]) == 2
    assert "expected passive" in capsys.readouterr().err


def test_thermal_off_lumped_run_skips_the_temperature_plots_and_says_so(capsys, tmp_path):
    """Without the thermal model the temperatures are the reference temperature by construction:
    no one-colour map is written, and the listing and summary.json say which plots were left out."""
    out = tmp_path / "run"
    assert main(["simulate", "paper_calibrated", "--set", "model.kind=lumped", "--set", "model.n_masses=6",
                 "--set", "run.max_time_s=40", "--out", str(out)]) == 0
    listing = capsys.readouterr().out
    written = {p.name for p in out.iterdir()}
    assert {"tension_profile.png", "lateral_wave.png", "tension.png"} <= written
    assert not written & {"temperature.png", "temperature_profile.png", "heat_fluxes.png"}
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["plots_skipped"]) == {"temperature.png", "temperature_profile.png", "heat_fluxes.png"}
    assert "not plotted" in listing and "temperature_profile.png: the thermal model is off" in listing
