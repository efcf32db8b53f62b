"""Episodes of the environment driven by a :class:`tether_env.policies.Policy`: the adapter between
the policy interface (physical commands from measurements) and the env's scaled actions. Shared by
the open-loop helpers here and by ``agents/``.

:func:`run_episode` flies one episode of the single environment; :func:`run_episodes` flies one
episode per lane of the vector environment (one batched kernel call per control step for all
lanes, :meth:`tether_env.policies.Policy.command_batch` for their commands) and returns for lane i
exactly what :func:`run_episode` returns for the single environment reset with the same seed."""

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


def run_episodes(venv, policy: Policy, seeds, options: dict | None = None) -> list[dict]:
    """Fly one episode per lane of ``venv`` (a :class:`~tether_env.envs.vector.TetherAerocaptureVectorEnv`
    with ``num_envs == len(seeds)``), lane i reset with ``seeds[i]``, and return per lane what
    :func:`run_episode` returns (without ``record``), bit for bit the same numbers.

    Why it equals the single environment: each lane is reset as the single environment is (its own
    generator from its seed, ``eval_index`` from the seed: the ``gram`` set's Mars-GRAM profile),
    steps the same compiled physics (:class:`~tether_env.envs.core.Batch`), and the policy's lanes
    (:meth:`~tether_env.policies.Policy.reset_batch` with the nominal scenario, as ``run_episode``
    resets the policy) command what the policy commands alone. The lanes are stepped through the
    batch's ``active`` mask, not ``venv.step``: a finished lane is neither stepped again nor
    autoreset, its last step's info is its result. The vector environment's lanes are left
    finished; reset it before stepping it again.
    """
    from tether_env.envs.aerocapture import check_action
    from tether_env.envs.core import command_to_action_value, measurements
    from tether_env.envs.kernels import M_TEMPERATURE_MAX, M_TENSION_PEAK

    cfg = venv.cfg
    if cfg.action_mode != policy.mode:
        raise ValueError(f"policy {policy.name} commands mode {policy.mode!r}; the environment is in "
                         f"action_mode={cfg.action_mode!r}")
    seeds = [None if s is None else int(s) for s in seeds]
    n = venv.num_envs
    if len(seeds) != n:
        raise ValueError(f"seeds: {len(seeds)} seeds for a vector environment of {n} lanes (one per lane)")
    venv.reset(seed=seeds, options=options)
    b = venv.batch
    policy.reset_batch(cfg.scenario, n)
    ret, cost, t_max, temp_max = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    active = np.ones(n, dtype=bool)
    out: list[dict | None] = [None] * n
    actions = np.zeros(n)
    while active.any():
        idx = np.flatnonzero(active)
        cmd = np.asarray(policy.command_batch([measurements(b, int(i)) for i in idx], idx), dtype=float)
        if cmd.shape != (len(idx),):
            raise ValueError(f"policy {policy.name}: command_batch returned shape {cmd.shape} for {len(idx)} lanes")
        # as run_episode: the command as the env's float32 action (command_to_action), in each
        # episode's own command range
        actions[:] = 0.0
        actions[idx] = command_to_action_value(cmd, b.cmd_lo[idx], b.cmd_hi[idx]).astype(np.float32)
        res = b.step(check_action(actions, n), active)
        ret[idx] += res["reward"]
        cost[idx] += res["cost"]
        peak = res["M"][:, M_TENSION_PEAK]
        t_max[idx] = np.where(peak > t_max[idx], peak, t_max[idx])  # max() of run_episode: a NaN is skipped
        temp = res["M"][:, M_TEMPERATURE_MAX]  # NaN without the thermal model (info None): skipped too
        temp_max[idx] = np.where(temp > temp_max[idx], temp, temp_max[idx])
        for j in np.flatnonzero(res["terminated"] | res["truncated"]):
            i = int(idx[j])
            info = b.lane_info(res, int(j))
            total = float(cost[i])
            r = {**info, "return": float(ret[i]), "total_cost": total, "max_tension_N": float(t_max[i]),
                 "max_temperature_K": float(temp_max[i]) if info["temperature_max_K"] is not None else None,
                 "within_working_limits": bool(info["success"] and total == 0.0)}
            r["within_limits"] = r["within_working_limits"]
            out[i] = r
            active[i] = False
    return out  # type: ignore[return-value]
