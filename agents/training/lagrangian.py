"""PPO-Lagrangian for the working limits (the Safety-Gymnasium practice: Ray, Achiam & Amodei 2019,
"Benchmarking Safe Exploration in Deep Reinforcement Learning").

The learner sees ``r - lambda * c`` per step, with ``c = info["cost"]`` (seconds over a working
limit in the step: tension, temperature or slack; zero within limits) and ``lambda >= 0`` a
multiplier raised by dual (projected gradient) ascent after every rollout while the episodes' mean
cost exceeds the budget ``cost_limit`` (seconds per episode), and lowered while it is under:
``lambda <- clip(lambda + lr (mean episode cost - cost_limit), 0, lambda_max)``. The penalty is
applied below ``VecNormalize``, so the normalised reward includes it. A config turns it on with::

    lagrangian: {cost_limit: 0.0, lr: 0.02, lambda_init: 0.0, lambda_max: 5.0}
"""

from __future__ import annotations

import math

import numpy as np

#: the keys of a config's ``lagrangian`` mapping, with their defaults and allowed ranges (lo, hi)
KEYS = {"cost_limit": (0.0, (0.0, math.inf)), "lr": (0.02, (0.0, math.inf)),
        "lambda_init": (0.0, (0.0, math.inf)), "lambda_max": (5.0, (0.0, math.inf))}


def parse(cfg, where: str = "lagrangian") -> dict | None:
    """The validated settings of a config's ``lagrangian`` mapping (None when absent or null);
    ValueError naming the key and its allowed range."""
    if cfg is None:
        return None
    if not isinstance(cfg, dict):
        raise ValueError(f"{where}: expected a mapping with keys {', '.join(KEYS)}, got {cfg!r}")
    unknown = [k for k in cfg if k not in KEYS]
    if unknown:
        raise ValueError(f"{where}: unknown key {str(unknown[0])!r}; allowed: {', '.join(KEYS)}")
    out = {}
    for key, (default, (lo, hi)) in KEYS.items():
        raw = cfg.get(key, default)
        try:
            if isinstance(raw, bool):
                raise TypeError
            v = float(raw)
        except (TypeError, ValueError, OverflowError):
            text = repr(raw) if len(repr(raw)) <= 60 else repr(raw)[:57] + "..."
            raise ValueError(f"{where}.{key}: {text} is not a number; allowed [{lo:g}, {hi:g})") from None
        if not (lo <= v < hi):
            raise ValueError(f"{where}.{key}: {v:g} is outside the allowed range [{lo:g}, {hi:g})")
        out[key] = v
    if out["lambda_init"] > out["lambda_max"]:
        raise ValueError(f"{where}.lambda_init: {out['lambda_init']:g} is above lambda_max {out['lambda_max']:g}")
    return out


def _cost_penalty_class():
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class CostPenaltyVecEnv(VecEnvWrapper):
        """Subtracts ``lam * info["cost"]`` from each lane's reward and keeps the costs of the
        episodes finished since the last :meth:`update`."""

        def __init__(self, venv, settings: dict):
            super().__init__(venv)
            self.settings = dict(settings)
            self.lam = float(settings["lambda_init"])
            self._episode_cost = np.zeros(venv.num_envs)
            self.finished: list[float] = []

        def reset(self):
            self._episode_cost[:] = 0.0
            return self.venv.reset()

        def step_wait(self):
            obs, r, d, infos = self.venv.step_wait()
            c = np.array([float(info.get("cost", 0.0)) for info in infos])
            self._episode_cost += c
            for i in np.flatnonzero(d):
                self.finished.append(float(self._episode_cost[i]))
                self._episode_cost[i] = 0.0
            return obs, (r - self.lam * c).astype(r.dtype), d, infos

        def update(self) -> tuple[float, float | None]:
            """One dual-ascent step on the episodes finished since the last call; returns (lambda,
            their mean cost or None when none finished, lambda then unchanged)."""
            if not self.finished:
                return self.lam, None
            mean = float(np.mean(self.finished))
            self.finished.clear()
            s = self.settings
            self.lam = float(np.clip(self.lam + s["lr"] * (mean - s["cost_limit"]), 0.0, s["lambda_max"]))
            return self.lam, mean

    return CostPenaltyVecEnv


def __getattr__(name):  # stable-baselines3 is optional: the wrapper class is built on first use
    if name == "CostPenaltyVecEnv":
        return _cost_penalty_class()
    raise AttributeError(name)
