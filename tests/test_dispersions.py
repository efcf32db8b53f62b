"""The dispersion transform: a draw in prior sigmas and back (tether_env.dispersions)."""

import numpy as np
import pytest

from agents.policies.npc_select import IDENTIFY_KEYS
from tether_env import dispersions as disp
from tether_env.scenario import load_scenario

SCN = "control_benchmark_v1"


def test_z_round_trip_and_the_selectors_mapping():
    from agents.policies.npc_select import IdentifySelect

    scn = load_scenario(SCN)
    prior = disp.prior_table(scn, IDENTIFY_KEYS)
    z = np.array([-1.3, 0.4, 2.0, -0.7, 0.1, -2.2, 1.5, 0.9])
    v = disp.from_z(prior, z)
    assert np.allclose(disp.to_z(prior, v), z, rtol=0, atol=1e-12)
    pol = IdentifySelect([[[0.0, 0.0], [600.0, 0.0]]])
    pol.reset(scn)
    assert pol.values(z) == v  # the fit flies the same draw for the same z
    with pytest.raises(ValueError, match="not a dispersed key"):
        disp.prior_table(scn, ["probe.mass_kg"])


def test_from_z_clips_to_the_bounds_as_the_draw_does():
    scn = load_scenario(SCN)
    prior = disp.prior_table(scn, ["thermal.emissivity", "probe.drag_coefficient"])
    v = disp.from_z(prior, [100.0, -1e3])
    assert v["thermal.emissivity"] == disp.BOUNDS["thermal.emissivity"][1]
    assert v["probe.drag_coefficient"] == 0.0


def test_prior_table_refuses_an_unknown_set():
    with pytest.raises(ValueError, match="dispersions"):
        disp.prior_table(load_scenario(SCN), IDENTIFY_KEYS, "wide")
