"""The measurement record a PPO run trained with ``history`` reads (:mod:`agents.training.history`
adds it in training): :class:`LaneHistory` keeps the record of a set of lanes in the layout of
:class:`tether_env.envs.wrappers.MeasurementHistory` (samples sample-major, then the mask), so that
:class:`agents.policies.ppo.PPOPolicy` flies with the observation the learner saw."""

from __future__ import annotations

import numpy as np

from tether_env.envs.core import EnvConfig
from tether_env.envs.wrappers import HISTORY_KEYS, _Sampler

__all__ = ["DEFAULT_EVERY_S", "DEFAULT_HORIZON_S", "LaneHistory", "history_settings"]

#: the defaults of ``history``'s keys (MeasurementHistory's)
DEFAULT_EVERY_S = 10.0
DEFAULT_HORIZON_S = 450.0


def history_settings(hp: dict) -> tuple[float, float] | None:
    """(every_s, horizon_s) of a (validated) config's ``history``, or None when it is off."""
    h = hp.get("history")
    if h is None:
        return None
    return float(h.get("every_s", DEFAULT_EVERY_S)), float(h.get("horizon_s", DEFAULT_HORIZON_S))


class LaneHistory:
    """The measurement record of ``n`` lanes (the layout of
    :class:`~tether_env.envs.wrappers.MeasurementHistory`: samples sample-major, then the mask)."""

    def __init__(self, cfg: EnvConfig, every_s: float, horizon_s: float, n: int):
        self.sampler = _Sampler(cfg, every_s, horizon_s)  # ValueError naming every_s / horizon_s
        self.n_samples = self.sampler.n
        self.n_extra = self.sampler.n_extra
        self.hist = np.zeros((n, self.n_samples, len(HISTORY_KEYS)), dtype=np.float32)
        self.mask = np.zeros((n, self.n_samples), dtype=np.float32)

    def clear(self, lanes=None) -> None:
        """Empty the record of ``lanes`` (all: None): a new episode."""
        idx = slice(None) if lanes is None else np.asarray(lanes, dtype=np.int64)
        self.hist[idx] = 0.0
        self.mask[idx] = 0.0

    def record(self, lanes, steps, measurements) -> None:
        """Lane ``lanes[j]`` is at control step ``steps[j]`` (since its episode began) with the
        measurements ``measurements[j]``: kept where the step is a sampled one."""
        for i, k, m in zip(lanes, steps, measurements, strict=True):
            j = self.sampler.slot(int(k))
            if j >= 0:
                self.hist[int(i), j] = self.sampler.row(m)
                self.mask[int(i), j] = 1.0

    def append(self, obs: np.ndarray, lanes=None) -> np.ndarray:
        """The observations ``obs`` (rows, of ``lanes``; all: None) with their lanes' records after
        them, float32."""
        idx = slice(None) if lanes is None else np.asarray(lanes, dtype=np.int64)
        hist, mask = self.hist[idx], self.mask[idx]
        return np.concatenate([np.asarray(obs, dtype=np.float32), hist.reshape(len(hist), -1), mask], axis=1)
