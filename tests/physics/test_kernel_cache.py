"""The on-disk kernel cache cannot serve stale physics (tether_env/physics/_jit.py).

numba's own cache keys a kernel on the file that defines it; the dumbbell's right-hand side inlines
the deployer's ``reel_derivatives`` from another file, so with numba's default an edit to
``deployer.py`` alone left ``DumbbellModel.rhs`` returning the old reel speed. Here a copy of the
package is run in fresh processes: once to fill the cache, once to load from it, then with the
deployer edited; the cached kernel must follow the edit.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import tether_env
from tether_env.physics import _jit

ROOT = Path(tether_env.__file__).resolve().parents[1]

SCRIPT = """
import tether_env
from tether_env.physics import dumbbell as db
scn = tether_env.load_scenario("paper_calibrated", {"model.kind": "dumbbell", "deployer.total_length_km": 30})
model = tether_env.make_model(scn)
y = model.initial_state()
y[db.I_VREEL] = 3.0
print("dLdt", model.rhs(0.0, y)[db.I_LDEP])
print("file", tether_env.__file__)
"""

ORIGINAL = "        return speed, acc, -tension * speed * (1.0 + eps_w)\n"
EDITED = "        return 2.0 * speed, acc, -tension * speed * (1.0 + eps_w)\n"


def _run(copy: Path, cache: Path) -> tuple[float, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(copy), TETHER_AEROCAPTURE_CACHE_DIR=str(cache), NUMBA_DEBUG_CACHE="1")
    proc = subprocess.run([sys.executable, "-c", SCRIPT], cwd=copy, env=env, capture_output=True, text=True,
                          check=True)
    lines = dict(line.split(" ", 1) for line in proc.stdout.splitlines() if line.startswith(("dLdt ", "file ")))
    assert Path(lines["file"]).resolve().is_relative_to(copy.resolve()), "the copy was not the package imported"
    return float(lines["dLdt"]), proc.stdout


@pytest.mark.slow
def test_editing_an_inlined_helper_recompiles_the_cached_kernel(tmp_path):
    copy = tmp_path / "pkg"
    ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc")
    shutil.copytree(ROOT / "tether_env", copy / "tether_env", ignore=ignore)
    shutil.copytree(ROOT / "configs", copy / "configs", ignore=ignore)
    cache = tmp_path / "cache"
    deployer = copy / "tether_env" / "physics" / "deployer.py"
    assert ORIGINAL in deployer.read_text(), "the line this test edits has moved: update ORIGINAL"

    first, log1 = _run(copy, cache)
    assert first == pytest.approx(3.0)
    assert "data saved" in log1 and "rhs_kernel" in log1
    second, log2 = _run(copy, cache)  # the same sources: the kernel comes from the cache
    assert second == first
    assert "data loaded" in log2 and "rhs_kernel" in log2
    folders = {p.name for p in cache.iterdir()}

    deployer.write_text(deployer.read_text().replace(ORIGINAL, EDITED))
    third, _ = _run(copy, cache)
    assert third == pytest.approx(6.0), "the cached dumbbell kernel kept the deployer's old code"
    assert len({p.name for p in cache.iterdir()} - folders) == 1, "the edited sources compile into a new folder"


def test_the_hash_covers_every_kernel_source_and_changes_with_any_of_them(tmp_path):
    sources = {p.relative_to(_jit.PACKAGE_DIR).as_posix() for p in _jit.kernel_sources()}
    # the physics package whole, and the environment's batched kernels beside it
    for name in ("physics/deployer.py", "physics/thermal.py", "physics/atmosphere.py", "physics/orbit.py",
                 "physics/lumped.py", "physics/dumbbell.py", "physics/planets.py", "envs/kernels.py"):
        assert name in sources
    copy = tmp_path / "tether_env"
    shutil.copytree(_jit.PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = _jit.source_hash(copy)
    assert before == _jit.source_hash(copy)
    planets = copy / "physics" / "planets.py"  # constants only, no numba: still part of the key
    planets.write_text(planets.read_text() + "\n# edited\n")
    assert _jit.source_hash(copy) != before
    cli = copy / "cli.py"  # no kernel reads it: not part of the key
    after = _jit.source_hash(copy)
    cli.write_text(cli.read_text() + "\n# edited\n")
    assert _jit.source_hash(copy) == after
