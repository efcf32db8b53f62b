"""Residual RL: the agent's action is a correction to a base reel-rate plan (``python -m agents.train``).

Two bases, one per config key:

- ``residual_schedule: <file.yaml>``: an open-loop schedule (:class:`tether_env.policies.Schedule`);
- ``residual_policy: scheduled:<file.yaml>``: a closed-loop plan, the drag-scheduled selection
  (:class:`agents.policies.scheduled.DragScheduled`): the reel holds, the energy lost by the sensing time
  picks one member of its family, and the agent corrects the member's plan from then on. The base
  keeps per-lane state (the energy at reset, the pick), reset with each episode.

Either way the environment gets ``mean of the base's plan over the control step + residual_scale x
max_speed x action`` (the plan's mean, not its value at the step's start: a 10 s step then holds
what the plan does on average over it). A policy base is read at the agent's decisions only (the
step starts), in training and in flight alike, and its load-cell limiter is not applied: the agent
owns the tension (its cost is in the reward).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from agents.common import find, plan_mean
from agents.policies.scheduled import DragScheduled
from tether_env.envs.core import command_to_action_value
from tether_env.policies import Schedule

#: the base kinds a config may name with ``residual_policy`` (a plan to add a residual to)
POLICY_BASES = ("scheduled:",)


def schedule_mean(schedule: Schedule, t0, dt: float, n: int = 21) -> np.ndarray:
    """The schedule's mean command over [t0, t0 + dt] (what a control step of dt holds), for an array t0."""
    return plan_mean(schedule.x, schedule.values, t0, dt, n)


def base_to_action(base_cmd, scale: float, residual, hi: float, lo: float) -> np.ndarray:
    """Env actions (n, 1) for residual actions in [-1, 1] on base commands ``base_cmd`` (m/s):
    ``base_cmd + scale * hi * residual``, mapped to [-1, 1] as the environment's ``command_to_action``."""
    r = np.clip(np.asarray(residual, dtype=float).reshape(-1), -1.0, 1.0)
    cmd = np.asarray(base_cmd, dtype=float).reshape(-1) + scale * hi * r
    return command_to_action_value(cmd, lo, hi).reshape(-1, 1).astype(np.float32)


class ResidualBase:
    """The base plan of ``n`` lanes (module docstring): :meth:`means` gives each lane's mean planned
    command over the coming control step; a policy base is fed the lane's measurements first."""

    def __init__(self, residual: dict, scenario, n: int, ctrl_dt_s: float):
        self.schedule = residual.get("schedule")
        self.template = residual.get("policy")
        self.scenario, self.ctrl_dt = scenario, float(ctrl_dt_s)
        self.lanes: list = [None] * int(n)
        for i in range(int(n)):
            self.reset_lane(i)

    def reset_lane(self, i: int) -> None:
        """Lane ``i`` starts a new episode (a policy base forgets its reading and pick)."""
        if self.template is not None:
            pol = copy.deepcopy(self.template)
            pol.reset(self.scenario)
            self.lanes[i] = pol

    def means(self, lanes, t_s, measurements=None) -> np.ndarray:
        """Mean planned command (m/s) over [t, t + ctrl_dt] for ``lanes`` at times ``t_s``; a policy
        base reads ``measurements`` (one dict per lane, same order) first."""
        t = np.asarray(t_s, dtype=float).reshape(-1)
        if self.template is None:
            return schedule_mean(self.schedule, t, self.ctrl_dt)
        out = np.empty(len(t))
        for j, (i, m) in enumerate(zip(np.asarray(lanes).reshape(-1), measurements, strict=True)):
            pol = self.lanes[int(i)]
            pol.command(m)  # the plan's state (reading, pick); the limiter's command is not used
            out[j] = pol.rate_mean(float(t[j]), self.ctrl_dt)
        return out

    def means_of_batch(self, batch, lanes) -> np.ndarray:
        """:meth:`means` for ``lanes`` of a vector environment's batch
        (:class:`tether_env.envs.core.Batch`) at its current step: the time from the lanes' step
        counters (as :func:`tether_env.envs.core.measurements` reads it), the measurement dicts
        built only for a policy base."""
        from tether_env.envs.core import measurements

        lanes = np.asarray(lanes).reshape(-1)
        if self.template is None:
            return self.means(lanes, batch.k[lanes] * batch.cfg.ctrl_dt_s)
        meas = [measurements(batch, int(i)) for i in lanes]
        return self.means(lanes, [m["t_s"] for m in meas], meas)


def _residual_vecenv_class():
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class ResidualVecEnv(VecEnvWrapper):
        """The agent's action is a residual on a base plan (module docstring): the env gets ``mean of
        the plan over the step + scale * max_speed * action``. It wraps the bare SB3 adapter
        (:class:`tether_env.envs.sb3.TetherAerocaptureSB3VecEnv`, below VecNormalize): the time and a
        policy base's measurements are read from its lanes, and a lane's base is reset when SB3
        auto-resets the lane."""

        def __init__(self, venv, residual: dict):
            super().__init__(venv)
            self.scale = float(residual["scale"])
            self.lo, self.hi = venv.cfg.command_range
            self.base = ResidualBase(residual, venv.cfg.scenario, venv.num_envs, venv.cfg.ctrl_dt_s)
            self._all = np.arange(venv.num_envs)

        def reset(self):
            obs = self.venv.reset()
            for i in range(self.num_envs):
                self.base.reset_lane(i)
            return obs

        def step_async(self, actions):
            base = self.base.means_of_batch(self.venv.venv.batch, self._all)
            self.venv.step_async(base_to_action(base, self.scale, actions, self.hi, self.lo))

        def step_wait(self):
            obs, r, d, infos = self.venv.step_wait()
            for i in np.flatnonzero(d):  # SB3 has reset the lane: a new episode, a fresh base
                self.base.reset_lane(int(i))
            return obs, r, d, infos

    return ResidualVecEnv


def __getattr__(name):  # stable-baselines3 is optional: the wrapper class is built on first use
    if name == "ResidualVecEnv":
        return _residual_vecenv_class()
    raise AttributeError(name)


def _resolve(path: str, base_dir: Path | None) -> Path:
    """A base plan's file: a run directory's copy (``base_dir / name``), else the reference
    relative to ``base_dir`` (the config's folder) or a shipped name (:func:`agents.common.find`)."""
    p = Path(path)
    if base_dir is not None and (base_dir / p.name).is_file():
        return base_dir / p.name
    return find(p, base_dir) or p


def load_residual(hp: dict, base_dir: Path | None = None) -> dict | None:
    """The residual set-up of a config (None without ``residual_schedule`` / ``residual_policy``):
    ``{"schedule": Schedule}`` or ``{"policy": base policy}``, with ``scale`` and ``path`` (the file a
    run directory keeps a copy of). A relative path is from ``base_dir`` (the config's folder; a run
    directory, which keeps its own copy), or a shipped name (``configs/...``). ValueError naming the key."""
    sched, spec = hp.get("residual_schedule"), hp.get("residual_policy")
    if sched and spec:
        raise ValueError("residual_schedule and residual_policy: give one base, not both")
    scale = float(hp.get("residual_scale", 0.5))
    if sched:
        p = _resolve(sched, base_dir)
        return {"schedule": Schedule.from_file(p), "scale": scale, "path": p}
    if not spec:
        return None
    text = str(spec).strip()
    if not text.startswith(POLICY_BASES):
        raise ValueError(f"residual_policy: {text!r}; expected one of {', '.join(b + '<file.yaml>' for b in POLICY_BASES)}")
    arg = text.partition(":")[2]
    if not arg.strip():
        raise ValueError(f"residual_policy: {text!r} names no file")
    p = _resolve(arg, base_dir)
    try:
        pol = DragScheduled.from_file(p)
    except ValueError as exc:
        raise ValueError(f"residual_policy: {exc}") from None
    return {"policy": pol, "scale": scale, "path": p}
