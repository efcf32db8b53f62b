"""Shared fixtures and the hypothesis profiles. Numba kernels compile once per process (and are
cached on disk, tether_env/physics/_jit.py).

Hypothesis profiles (``HYPOTHESIS_PROFILE`` selects one): ``ci`` (the default under ``CI=true``):
derandomized, so a CI run draws the same examples every time; ``dev`` (the default elsewhere): random
examples, remembered in the local example database; ``long``: 20x the examples, for fuzzing by hand.
"""

import functools
import os

import pytest
from hypothesis import settings

from tether_env.scenario import load_scenario

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.register_profile("long", deadline=None, max_examples=2000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


@functools.cache
def _calibrated():
    return load_scenario("paper_calibrated")  # a frozen scenario: one load serves every test


@pytest.fixture(scope="module")
def calibrated():
    return _calibrated()


@pytest.fixture(scope="module")
def vacuum(calibrated):
    """The calibrated scenario with no atmosphere: only gravity and the tether act."""
    return calibrated.replace(**{"atmosphere.density_scale": 0.0})
