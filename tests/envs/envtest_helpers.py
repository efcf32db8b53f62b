"""Shared helpers of the environment tests.

The lumped model's reel (deployer) is being added by a colleague; tests that need the lumped model
to accept reel commands are skipped, with the reason, while it refuses them.
"""

from __future__ import annotations

import functools

import pytest

#: a short episode for API tests: the pass is not reached, the time limit truncates
SHORT = {"run.max_time_s": 20.0}


@functools.lru_cache(maxsize=None)
def lumped_reel_ready() -> bool:
    """Whether LumpedModel has deployer support (a reel state and accepted reel commands)."""
    from tether_env.scenario import load_scenario
    from tether_env.simulate import make_model

    model = make_model(load_scenario("control_benchmark", {"model.kind": "lumped"}))
    try:
        model.set_command("rate", 1.0)
    except NotImplementedError:
        return False
    return hasattr(model, "dp") and "tension_reel_N" in model.diagnostics(0.0, model.initial_state())


needs_lumped_reel = pytest.mark.skipif(
    not lumped_reel_ready(),
    reason="LumpedModel has no deployer_state / reel-command support yet (the lumped deployer is in progress)")


def model_params(kinds=("dumbbell", "lumped")):
    """pytest params over model kinds, the lumped ones marked to skip until its reel lands."""
    return [pytest.param(k, marks=needs_lumped_reel) if k == "lumped" else k for k in kinds]
