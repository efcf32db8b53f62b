"""agents.evaluate --sensor-noise: every policy reads the flight-like sensors (tether_env.envs.sensors),
the batched path gives the per-episode rows to the bit as without noise, the noise reaches the
closed-loop policies (a PPO agent acting on what it reads flies another trajectory) and not the
open-loop ones, and bad flags are usage errors before anything flies."""

import pytest

from agents.evaluation.evaluate import evaluate, main

SCENARIO = "control_benchmark_v1"
POLICIES = ["passive", "ppo:agents/pretrained/ppo_rate_lumped", "select:agents/pretrained/select_v1",
            "npc:configs/policies/npc_v1.yaml"]


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


@pytest.mark.slow
def test_noisy_batched_rows_equal_the_noisy_per_episode_rows():
    kw = dict(scenario=SCENARIO, dispersions="nominal", episodes=3, workers=1, ceiling=None, held_ceiling=None)
    noisy = dict(sensor_noise="flight")
    one = evaluate(POLICIES, per_episode=True, **kw, **noisy)
    lanes = evaluate(POLICIES, **kw, **noisy)
    exact = evaluate(POLICIES, **kw)
    for p in POLICIES:
        assert _strip(lanes["rows"][p]) == _strip(one["rows"][p]), p
    assert lanes["sensor_noise"] == {"name": "flight", "level": 1.0,
                                     "sigmas": {"specific_energy_J_kg": 50.0, "probe_altitude_m": 100.0,
                                                "tension_reel_N": 10.0, "temperature_max_K": 2.0,
                                                "cm_radius_m": 100.0, "radial_velocity_m_s": 0.05}}
    assert exact["sensor_noise"] is None
    # open loop: the same flight; the PPO agent acts on what it reads: another flight
    assert _strip(lanes["rows"]["passive"]) == _strip(exact["rows"]["passive"])
    ppo = "ppo:agents/pretrained/ppo_rate_lumped"
    assert [r["eccentricity"] for r in lanes["rows"][ppo]] != [r["eccentricity"] for r in exact["rows"][ppo]]


@pytest.mark.parametrize("argv, match", [
    (["--sensor-noise", "gps"], "invalid choice"),
    (["--sensor-noise-level", "0.5"], "without --sensor-noise flight"),
    (["--sensor-noise", "flight", "--sensor-noise-level", "-1"], "sensor_noise_level"),
    (["--sensor-noise", "flight", "--sensor-noise-level", "nan"], "sensor_noise_level"),
])
def test_bad_sensor_flags_are_usage_errors(argv, match, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--policy", "passive", "--scenario", SCENARIO, "--episodes", "1", *argv])
    assert exc.value.code == 2
    assert match in capsys.readouterr().err


def test_the_flight_fit_weighs_its_residuals_by_the_environments_flight_sigmas():
    from agents.policies.npc import NPC
    from tether_env.envs.sensors import FLIGHT_SIGMAS

    pol = NPC.from_file("configs/policies/npc_select_v1_flight.yaml")
    assert dict(zip(pol.m_keys, pol.m_sigma.tolist(), strict=True)) == {k: FLIGHT_SIGMAS[k] for k in pol.m_keys}
    assert set(pol.m_keys) == set(FLIGHT_SIGMAS)
    assert 1.0 < pol.max_misfit < 1.2  # the noise's chi (~1) plus ~2 sampling sd, not the noise-free gate of 10
