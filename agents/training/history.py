"""The measurement record as extra observation in training and in flight (the config's ``history``).

``history: {every_s: 10, horizon_s: 450}`` gives the learner the features of
:class:`tether_env.envs.wrappers.MeasurementHistory`: the measurements of
:data:`~tether_env.envs.wrappers.HISTORY_KEYS` sampled every ``every_s`` since the episode began (up
to ``horizon_s``), normalised with fixed scales, zero until sampled, then a mask (1 where sampled),
appended to the environment's own observation (6 keys x 45 samples + 45 mask = 315 floats with
those values). :class:`agents.policies.history.LaneHistory` keeps the record of a set of lanes; :func:`history_vecenv` is the
stable-baselines3 ``VecEnvWrapper`` over the SB3 adapter
(:class:`tether_env.envs.sb3.TetherAerocaptureSB3VecEnv`, below ``VecNormalize``) that reads the
lanes' measurements after each step, and :class:`agents.policies.ppo.PPOPolicy` keeps the same
record from the measurements it is handed, so the observation is the same in training and in flight.

One difference from :class:`~tether_env.envs.wrappers.MeasurementHistoryVector`: SB3 resets a
finished lane inside the adapter's step, so the lane's final measurement is gone when the wrapper
reads it; an episode that ends on a sampled step (within ``horizon_s``) has that last sample
unmarked (mask 0) in ``info["terminal_observation"]`` (which PPO reads for a time limit only).
"""

from __future__ import annotations

import numpy as np

from agents.policies.history import DEFAULT_EVERY_S, DEFAULT_HORIZON_S, LaneHistory, history_settings
from tether_env.envs.core import lanes_measurements

__all__ = ["DEFAULT_EVERY_S", "DEFAULT_HORIZON_S", "LaneHistory", "history_settings", "history_vecenv"]

def _adapter(venv):
    """The SB3 adapter under ``venv`` (through any wrappers' ``.venv``)."""
    from tether_env.envs.sb3 import TetherAerocaptureSB3VecEnv

    v = venv
    while not isinstance(v, TetherAerocaptureSB3VecEnv):
        if not hasattr(v, "venv"):
            raise TypeError(f"history: {type(venv).__name__} does not wrap a TetherAerocaptureSB3VecEnv")
        v = v.venv
    return v


def history_vecenv(venv, every_s: float = DEFAULT_EVERY_S, horizon_s: float = DEFAULT_HORIZON_S):
    """``venv`` (the SB3 adapter, or a wrapper of it such as the residual's) with the measurement
    record appended to its observations (module docstring)."""
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class HistoryVecEnv(VecEnvWrapper):
        """The lanes' observations with their measurement records after them."""

        def __init__(self, venv, every_s, horizon_s):
            self.adapter = _adapter(venv)
            self.record = LaneHistory(self.adapter.cfg, every_s, horizon_s, venv.num_envs)
            base = venv.observation_space
            assert isinstance(base, spaces.Box)
            super().__init__(venv, observation_space=self.record.sampler.space(base))

        def reset(self):
            obs = self.venv.reset()
            self.record.clear()
            return self.record.append(obs)

        def step_async(self, actions):
            self.venv.step_async(actions)

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            b = self.adapter.venv.batch
            live = np.flatnonzero(~dones)
            if live.size:
                self.record.record(live, b.k[live], lanes_measurements(b, live))
            for i in np.flatnonzero(dones):  # reset by SB3: its final state is gone (module docstring)
                term = infos[i].get("terminal_observation")
                if term is not None:
                    infos[i]["terminal_observation"] = self.record.append(term[None, :], [i])[0]
            self.record.clear(np.flatnonzero(dones))
            return self.record.append(obs), rewards, dones, infos

    return HistoryVecEnv(venv, every_s, horizon_s)
