"""Shared fixtures. Numba kernels compile once per process (and are cached on disk)."""

import pytest

from tether_env.scenario import load_scenario


@pytest.fixture(scope="session")
def calibrated():
    return load_scenario("paper_calibrated")


@pytest.fixture(scope="session")
def vacuum(calibrated):
    """The calibrated scenario with no atmosphere: only gravity and the tether act."""
    return calibrated.replace(**{"atmosphere.density_scale": 0.0})
