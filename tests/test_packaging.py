"""The wheel does the main job: built with ``pip wheel .`` and installed (not editable) in a fresh
virtual environment, it flies every policy of the main job by the README's specs, trains with a
shipped PPO config and evaluates the result, from a folder outside the checkout.

The new venv reads the running interpreter's site-packages for numpy, numba, gymnasium and torch
(nothing is downloaded; the wheel itself is installed with ``--no-deps``) through a ``.pth`` line,
not ``--system-site-packages``: from inside a venv that flag would give the *base* interpreter's
packages, and a ``.pth`` path is added without running that folder's own ``.pth`` files, so an
editable install of this project there cannot shadow the wheel."""

import json
import os
import shlex
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _main_job_policies() -> list[str]:
    """The policy specs of the main job, as ``.ci/run`` (the README's Quick start) runs it."""
    line = next(ln for ln in (ROOT / ".ci" / "run").read_text().splitlines() if "agents.evaluate" in ln)
    words = shlex.split(line[line.index("python -m agents.evaluate"):])
    i = words.index("--policy") + 1
    out = []
    while i < len(words) and not words[i].startswith("--"):
        out.append(words[i])
        i += 1
    return out


@pytest.fixture(scope="module")
def wheel_venv(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    wheels = tmp / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "-w", str(wheels), "--no-deps", "-q"],
                   check=True, cwd=tmp)
    (wheel,) = wheels.glob("tether_aerocapture-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv), "--without-pip"], check=True)
    py = venv / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    outer = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    Path(site, "outer_site_packages.pth").write_text("\n".join(sorted(outer)) + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
                    "--force-reinstall", str(wheel)], check=True)
    outside = tmp / "elsewhere"
    outside.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    return venv, outside, env


def _run(venv, outside, env, *args, timeout=900):
    return subprocess.run([str(venv / "bin" / args[0]), *args[1:]], cwd=outside, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.slow
def test_the_wheel_imports_from_site_packages_by_one_name(wheel_venv):
    venv, outside, env = wheel_venv
    code = ("import gymnasium, tether_env, agents, agents.evaluation.registry as r; "
            "assert 'site-packages' in tether_env.__file__ and 'site-packages' in agents.__file__, agents.__file__; "
            "gymnasium.make('TetherAerocapture-v1').reset(seed=0); "
            "assert r.PRETRAINED.joinpath('select_v1', 'model.npz').is_file(); "
            "print(tether_env.__version__)")
    out = _run(venv, outside, env, "python", "-c", code)
    assert out.returncode == 0, out.stderr
    import tether_env

    assert out.stdout.strip() == tether_env.__version__
    sim = _run(venv, outside, env, "tether-aerocapture", "simulate", "paper_calibrated", "--json")
    assert sim.returncode == 0, sim.stderr
    assert json.loads(sim.stdout)["scenario"] == "paper_calibrated"


@pytest.mark.slow
def test_the_wheel_flies_the_main_job_and_trains_and_evaluates_a_run(wheel_venv):
    venv, outside, env = wheel_venv
    specs = _main_job_policies()
    assert len(specs) >= 5 and any(s.startswith("select:") for s in specs), specs
    ev = _run(venv, outside, env, "tether-agents", "evaluate", "--policy", *specs, "--scenario",
              "control_benchmark_v1", "--episodes", "2", "--workers", "1", "--json", "--out", "eval")
    assert ev.returncode == 0, ev.stderr[-3000:]
    result = json.loads((outside / "eval" / "results.json").read_text())
    assert list(result["rows"]) == specs  # every policy flew (the ceiling rows come beside them)
    assert all(len(rows) == 2 for rows in result["rows"].values())
    train = _run(venv, outside, env, "python", "-m", "agents.train", "--config",
                 "configs/ppo/rate_residual_v1_lagrangian_stack4.yaml", "--total-timesteps", "4096",
                 "--out", "runs", "--name", "tiny", "--no-progress")
    assert train.returncode == 0, train.stderr[-3000:]
    run = outside / "runs" / "tiny"
    assert (run / "model.zip").is_file()
    ev2 = _run(venv, outside, env, "python", "-m", "agents.evaluate", "--policy", f"ppo:{run}", "passive",
               "--episodes", "2", "--workers", "1", "--out", "eval_run")
    assert ev2.returncode == 0, ev2.stderr[-3000:]
    assert (outside / "eval_run" / "results.json").is_file()
