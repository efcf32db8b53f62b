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

#: the time series ``record`` keeps: measurement keys, then the policy's command
TRAJECTORY_KEYS = ("t_s", "cm_altitude_m", "probe_altitude_m", "eccentricity", "deployed_length_m", "reel_speed_m_s",
                   "tension_reel_N", "command")


def episode_result(info: dict, ret, cost, t_max, temp_max) -> dict:
    """An episode's result: its last ``info`` plus ``return``, ``total_cost``, ``max_tension_N``,
    ``max_temperature_K`` (None without the thermal model), ``within_working_limits`` and its alias
    ``within_limits`` (the docstring of :func:`run_episode`)."""
    total = float(cost)
    out = {**info, "return": float(ret), "total_cost": total, "max_tension_N": float(t_max),
           "max_temperature_K": float(temp_max) if info["temperature_max_K"] is not None else None,
           "within_working_limits": bool(info["success"] and total == 0.0)}
    out["within_limits"] = out["within_working_limits"]  # alias (the evaluation's documented key)
    return out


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
    traj: dict[str, list] = {k: [] for k in TRAJECTORY_KEYS}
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
    out = episode_result(info, ret, cost, t_max, temp_max)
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
    from tether_env.envs.core import command_to_action_value, lanes_measurements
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
        cmd = np.asarray(policy.command_batch(lanes_measurements(b, idx), idx), dtype=float)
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
            out[i] = episode_result(b.lane_info(res, int(j)), ret[i], cost[i], t_max[i], temp_max[i])
            active[i] = False
    return out  # type: ignore[return-value]


def run_shared(venv, policies: list[Policy], seeds, options: dict | None = None, record: int = 0
               ) -> list[list[dict]]:
    """Fly every policy of ``policies`` on every seed of ``seeds`` as lanes of ``venv`` (a
    :class:`~tether_env.envs.vector.TetherAerocaptureVectorEnv` with ``num_envs == len(policies) *
    len(seeds)``), sharing the physics while policies agree, and return per policy what
    :func:`run_episodes` returns for it, bit for bit the same numbers.

    Why it can share: the environment is deterministic, so two policies that have sent the same
    actions on the same seed are in the same state, and each sees exactly the measurements it would
    alone. Every (policy, seed) is a *rider* on a lane. At the start all the riders of a seed ride
    the first policy's lane; each control step every policy commands its riders from their lane's
    measurements, the lane applies its *owner's* action (the policy whose own lane it is), and a
    rider whose float32 action differs from the owner's is moved to a copy of the lane
    (:meth:`~tether_env.envs.core.Batch.copy_lane`) on its own lane (``p * len(seeds) + s``), which it
    then owns with the riders that agree with it. A lane that ends ends all its riders' episodes.
    Policies that hold the reel through the approach (the paper's passive case, and schedules and
    guidance that wait for the atmosphere) fly that stretch once per seed instead of once each.

    ``record``: the first ``record`` seeds also return each policy's time series, as
    :func:`run_episode` with ``record=True`` gives it (``"trajectory"`` in the result).
    """
    from tether_env.envs.aerocapture import check_action
    from tether_env.envs.core import command_to_action_value, lanes_measurements
    from tether_env.envs.kernels import M_TEMPERATURE_MAX, M_TENSION_PEAK

    cfg = venv.cfg
    policies = list(policies)
    if not policies:
        raise ValueError("policies: at least one policy is needed")
    for pol in policies:
        if cfg.action_mode != pol.mode:
            raise ValueError(f"policy {pol.name} commands mode {pol.mode!r}; the environment is in "
                             f"action_mode={cfg.action_mode!r}")
    if len({id(p) for p in policies}) != len(policies):
        raise ValueError("policies: the same policy object twice (each needs its own lanes)")
    seeds = [None if s is None else int(s) for s in seeds]
    n_pol, n_seed = len(policies), len(seeds)
    n = venv.num_envs
    if n != n_pol * n_seed:
        raise ValueError(f"run_shared: a vector environment of {n_pol} x {n_seed} = {n_pol * n_seed} lanes is "
                         f"needed (policies x seeds), got {n}")
    if isinstance(record, bool) or not isinstance(record, (int, np.integer)) or record < 0:
        raise ValueError(f"record: {record!r} is not a number of seeds (an integer >= 0)")
    first = np.zeros(n, dtype=bool)
    first[:n_seed] = True
    venv.reset(seed=seeds + [None] * (n - n_seed), options={**(options or {}), "reset_mask": first})
    b = venv.batch
    for p in range(1, n_pol):  # every lane holds an episode of its seed (the batched kernel's lanes)
        for s in range(n_seed):
            b.copy_lane(s, p * n_seed + s)
    for pol in policies:
        pol.reset_batch(cfg.scenario, n_seed)
    host = np.tile(np.arange(n_seed), (n_pol, 1))  # the lane rider (p, s) is on
    live = np.ones((n_pol, n_seed), dtype=bool)
    ret, cost, t_max, temp_max = (np.zeros((n_pol, n_seed)) for _ in range(4))
    out: list[list[dict | None]] = [[None] * n_seed for _ in range(n_pol)]
    n_rec = min(int(record), n_seed)
    traj = [[{k: [] for k in TRAJECTORY_KEYS} for _ in range(n_rec)] for _ in range(n_pol)]
    acts = np.zeros((n_pol, n_seed), dtype=np.float32)
    actions = np.zeros(n)
    active = np.zeros(n, dtype=bool)
    pos = np.zeros(n, dtype=np.int64)
    while live.any():
        lanes = np.unique(host[live])
        meas = dict(zip(lanes.tolist(), lanes_measurements(b, lanes), strict=True))
        for p, pol in enumerate(policies):
            idx = np.flatnonzero(live[p])
            if not idx.size:
                continue
            on = host[p, idx]
            ms = [dict(meas[int(lane)]) for lane in on]  # each policy its own dicts
            cmd = np.asarray(pol.command_batch(ms, idx), dtype=float)
            if cmd.shape != (len(idx),):
                raise ValueError(f"policy {pol.name}: command_batch returned shape {cmd.shape} for {len(idx)} lanes")
            # as run_episodes: the command as the env's float32 action, in each episode's own range
            acts[p, idx] = command_to_action_value(cmd, b.cmd_lo[on], b.cmd_hi[on]).astype(np.float32)
            for j in np.flatnonzero(idx < n_rec):  # as run_episode records: the dict the policy was given
                rec, m = traj[p][idx[j]], ms[j]
                for k in TRAJECTORY_KEYS:
                    rec[k].append(cmd[j] if k == "command" else m[k])
        # riders that leave their lane: those whose action is not their lane owner's
        owner = host // n_seed
        cols = np.arange(n_seed)
        leaving = live & (acts != acts[owner, cols[None, :]])
        for s in np.flatnonzero(leaving.any(axis=0)):
            groups: dict[tuple, int] = {}
            for p in np.flatnonzero(leaving[:, s]):
                key = (int(host[p, s]), acts[p, s].item())
                if key not in groups:  # the first of the group owns the new lane: its own
                    groups[key] = int(p) * n_seed + int(s)
                    b.copy_lane(key[0], groups[key])
                host[p, s] = groups[key]
        lanes = np.unique(host[live])
        active[:] = False
        active[lanes] = True
        actions[:] = 0.0
        actions[lanes] = acts[lanes // n_seed, lanes % n_seed]
        res = b.step(check_action(actions, n), active)
        pos[lanes] = np.arange(len(lanes))  # b.step reports the active lanes in increasing order
        j = pos[host[live]]
        ret[live] += res["reward"][j]
        cost[live] += res["cost"][j]
        peak = res["M"][j, M_TENSION_PEAK]
        t_max[live] = np.where(peak > t_max[live], peak, t_max[live])  # max() of run_episode: NaN skipped
        temp = res["M"][j, M_TEMPERATURE_MAX]  # NaN without the thermal model: skipped too
        temp_max[live] = np.where(temp > temp_max[live], temp, temp_max[live])
        finished = np.zeros_like(live)
        finished[live] = (res["terminated"] | res["truncated"])[j]  # the riders of the lanes that ended
        for p, s in zip(*np.nonzero(finished), strict=True):
            r = episode_result(b.lane_info(res, int(pos[host[p, s]])), ret[p, s], cost[p, s], t_max[p, s],
                               temp_max[p, s])
            if s < n_rec:
                r["trajectory"] = {k: np.asarray(v, dtype=float) for k, v in traj[p][s].items()}
            out[p][s] = r
            live[p, s] = False
    return out  # type: ignore[return-value]
