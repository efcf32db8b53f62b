"""One episode of the environment driven by a :class:`tether_env.policies.Policy`: the adapter
between the policy interface (physical commands from measurements) and the env's scaled actions.
Shared by the open-loop helpers here and by ``agents/``."""

from __future__ import annotations

import numpy as np

from tether_env.policies import Policy


def run_episode(env, policy: Policy, seed: int | None = None, options: dict | None = None,
                record: bool = False) -> dict:
    """Fly one episode of ``env`` with ``policy`` (the adapter between a Policy and the env).

    ``policy.reset`` gets the environment's *nominal* scenario (``env.unwrapped.cfg.scenario``): a
    policy does not know the dispersions drawn for the episode. Returns the last info plus
    ``return``, ``total_cost``, ``max_tension_N``, ``max_temperature_K``, ``within_working_limits``
    (a success with zero constraint cost: never above the mission's working tension or temperature
    limit, never slack; ``within_limits`` is its documented alias; not ``simulate``'s
    ``within_hard_limits``) and, with ``record``, the time series ``trajectory``.
    """
    u = env.unwrapped
    if u.cfg.action_mode != policy.mode:
        raise ValueError(f"policy {policy.name} commands mode {policy.mode!r}; the environment is in "
                         f"action_mode={u.cfg.action_mode!r}")
    _, info = env.reset(seed=seed, options=options)
    policy.reset(u.cfg.scenario)
    ret = cost = 0.0
    t_max = temp_max = 0.0
    traj: dict[str, list] = {k: [] for k in ("t_s", "cm_altitude_m", "probe_altitude_m", "eccentricity",
                                             "deployed_length_m", "reel_speed_m_s", "tension_reel_N", "command")}
    while True:
        m = u.measurements()
        cmd = policy.command(m)
        if record:
            for k in traj:
                traj[k].append(cmd if k == "command" else m[k])
        _, r, term, trunc, info = env.step(u.command_to_action(cmd))
        ret += r
        cost += info["cost"]
        t_max = max(t_max, info["tension_peak_N"])
        if info["temperature_max_K"] is not None:
            temp_max = max(temp_max, info["temperature_max_K"])
        if term or trunc:
            break
    out = {**info, "return": ret, "total_cost": cost, "max_tension_N": t_max,
           "max_temperature_K": temp_max if info["temperature_max_K"] is not None else None,
           "within_working_limits": bool(info["success"] and cost == 0.0)}
    out["within_limits"] = out["within_working_limits"]  # alias (the evaluation's documented key)
    if record:
        out["trajectory"] = {k: np.asarray(v, dtype=float) for k, v in traj.items()}
    return out
