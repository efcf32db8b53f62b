"""tether-aerocapture: simulator and reinforcement-learning environment for tethered aerocapture.

``import tether_env`` gives the scenario loader and the simulate API, and registers the Gymnasium
environments ``TetherAerocapture-v0`` (lumped-mass tether) and ``TetherAerocaptureDumbbell-v0``
(:mod:`tether_env.envs`); the physics kernels live in :mod:`tether_env.physics` (numpy + numba, no
gymnasium).
"""

from tether_env.envs import register_envs as _register_envs  # string entry points: imports no physics
from tether_env.scenario import Scenario, ScenarioError, load_scenario
from tether_env.simulate import SimulationResult, make_model, simulate

_register_envs()

__all__ = ["Scenario", "ScenarioError", "SimulationResult", "load_scenario", "make_model", "simulate"]
__version__ = "0.1.0"
