"""Observation wrappers for learners: the record of the measurements a policy has read this episode.

:class:`MeasurementHistory` wraps the single environment (``gymnasium.make(id, ...)``),
:class:`MeasurementHistoryVector` the native vector environment (``gymnasium.make_vec`` or
:class:`~tether_env.envs.vector.TetherAerocaptureVectorEnv`, ``AutoresetMode.NEXT_STEP``). Both append
to the observation the measurements of :data:`HISTORY_KEYS` (the record the selecting policies
read, ``agents.policies.select_data.RECORD_KEYS``) sampled every ``every_s`` since the episode
began, at ``t = every_s, 2 every_s, ..., n every_s`` with ``n = floor(horizon_s / every_s)`` (what
the policy was handed after those control steps, noise and biases included: the environment's
:meth:`~tether_env.envs.TetherAerocaptureEnv.measurements`), each ``(value - offset) / scale`` with
fixed scales (:func:`history_scales`: those of the environment's base scenario) clipped to
``[-OBS_BOUND, OBS_BOUND]``, zero until sampled, and a mask (1 where sampled).

Layout of the extra entries after the environment's own observation: ``n x len(HISTORY_KEYS)``
samples, sample-major (entry ``j * len(HISTORY_KEYS) + q`` is key q at ``(j + 1) every_s``), then
the ``n`` mask entries. With the defaults (``every_s=10``, ``horizon_s=450``): 6 keys x 45 samples
+ 45 mask = 315 extra floats, 325 in all on the measured observation. :func:`split` takes an
observation apart again.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorWrapper
from gymnasium.vector.utils import batch_space

from tether_env.envs.core import OBS_BOUND, EnvConfig, lanes_measurements

#: the measurements recorded (the selecting policies' record, agents.policies.select_data.RECORD_KEYS)
HISTORY_KEYS = ("specific_energy_J_kg", "probe_altitude_m", "tension_reel_N", "temperature_max_K", "cm_radius_m",
                "radial_velocity_m_s")


def history_scales(cfg: EnvConfig) -> tuple[np.ndarray, np.ndarray]:
    """The fixed offsets and scales of :data:`HISTORY_KEYS` (SI), those of the environment's own
    observation on its base scenario: energy 1e6 J/kg, altitudes 100 km (the CM radius's offset the
    planet's radius), tension the breaking strength, temperature the working limit, radial velocity
    1 km/s."""
    lim = cfg.limits
    if lim is None:
        raise ValueError("history_scales: the config has no limits (an EnvConfig from build_config has)")
    sc = lim.scales
    table = {"specific_energy_J_kg": (0.0, sc["energy"]), "probe_altitude_m": (0.0, sc["altitude"]),
             "tension_reel_N": (0.0, sc["strength"]), "temperature_max_K": (0.0, sc["temperature"]),
             "cm_radius_m": (float(cfg.scenario.planet.radius_m), sc["altitude"]),
             "radial_velocity_m_s": (0.0, sc["speed"])}
    off = np.array([table[k][0] for k in HISTORY_KEYS])
    scale = np.array([table[k][1] for k in HISTORY_KEYS])
    return off, scale


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(value)) or value <= 0:
        raise ValueError(f"{name}: {value!r} must be a finite number > 0 (seconds)")
    return float(value)


class _Sampler:
    """When to sample and how to normalise (shared by the single and the vector wrapper)."""

    def __init__(self, cfg: EnvConfig, every_s, horizon_s):
        every = _positive("every_s", every_s)
        horizon = _positive("horizon_s", horizon_s)
        dt = cfg.ctrl_dt_s
        stride = round(every / dt)
        if stride < 1 or abs(stride * dt - every) > 1e-9 * max(every, 1.0):
            raise ValueError(f"every_s: {every:g} s is not a whole number of control steps ({dt:g} s); expected "
                             f"a multiple of ctrl_dt_s >= {dt:g} s")
        n = int(math.floor(horizon / every + 1e-9))
        if n < 1:
            raise ValueError(f"horizon_s: {horizon:g} s is shorter than every_s ({every:g} s); expected horizon_s "
                             f">= every_s")
        self.stride, self.n, self.every_s, self.horizon_s = stride, n, every, n * every
        self.off, self.scale = history_scales(cfg)
        self.n_extra = n * len(HISTORY_KEYS) + n

    def slot(self, k: int) -> int:
        """The sample slot of control step ``k``, or -1 if the step is not sampled."""
        if k <= 0 or k % self.stride:
            return -1
        j = k // self.stride - 1
        return j if j < self.n else -1

    def row(self, meas: dict) -> np.ndarray:
        """The normalised sample of one measurement dict (a NaN, the temperature without the thermal
        model, reads 0)."""
        v = np.array([meas[key] for key in HISTORY_KEYS], dtype=np.float64)
        x = np.clip((v - self.off) / self.scale, -OBS_BOUND, OBS_BOUND)
        return np.where(np.isnan(x), 0.0, x)

    def space(self, base: spaces.Box) -> spaces.Box:
        low = np.concatenate([base.low, np.full(self.n * len(HISTORY_KEYS), -OBS_BOUND), np.zeros(self.n)])
        high = np.concatenate([base.high, np.full(self.n * len(HISTORY_KEYS), OBS_BOUND), np.ones(self.n)])
        return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


def split(obs: np.ndarray, n_samples: int, base_dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A wrapped observation (or a batch of them, leading axes kept) taken apart: the environment's
    own observation ``(..., base_dim)``, the history ``(..., n_samples, len(HISTORY_KEYS))`` and the
    mask ``(..., n_samples)``."""
    obs = np.asarray(obs)
    nk = len(HISTORY_KEYS)
    lead = obs.shape[:-1]
    hist = obs[..., base_dim:base_dim + n_samples * nk].reshape(*lead, n_samples, nk)
    return obs[..., :base_dim], hist, obs[..., base_dim + n_samples * nk:]


class MeasurementHistory(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """The single environment's observation with the measurement history appended (module
    docstring): ``MeasurementHistory(gymnasium.make("TetherAerocapture-v1", ...), every_s=10.0,
    horizon_s=450.0)``.

    Parameters
    ----------
    env : a :class:`~tether_env.envs.TetherAerocaptureEnv`, wrapped or not
    every_s : sampling interval, s (a whole number of control steps)
    horizon_s : the last sampled time, s (``floor(horizon_s / every_s)`` samples)
    """

    def __init__(self, env: gym.Env, every_s: float = 10.0, horizon_s: float = 450.0):
        gym.utils.RecordConstructorArgs.__init__(self, every_s=every_s, horizon_s=horizon_s)
        gym.Wrapper.__init__(self, env)
        base = env.observation_space
        if not isinstance(base, spaces.Box) or len(base.shape) != 1:
            raise ValueError(f"env: its observation space {base} is not a 1-D Box (a TetherAerocapture environment)")
        self._sampler = _Sampler(env.unwrapped.cfg, every_s, horizon_s)
        self.n_samples = self._sampler.n
        self.base_dim = int(base.shape[0])
        self.observation_space = self._sampler.space(base)
        self._hist = np.zeros((self.n_samples, len(HISTORY_KEYS)), dtype=np.float32)
        self._mask = np.zeros(self.n_samples, dtype=np.float32)
        self._k = 0

    @property
    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the current history ``(n_samples, len(HISTORY_KEYS))`` and mask ``(n_samples,)``."""
        return self._hist.copy(), self._mask.copy()

    def _observation(self, obs) -> np.ndarray:
        return np.concatenate([np.asarray(obs, dtype=np.float32), self._hist.ravel(), self._mask])

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._hist[:] = 0.0
        self._mask[:] = 0.0
        self._k = 0
        return self._observation(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._k += 1
        j = self._sampler.slot(self._k)
        if j >= 0:
            self._hist[j] = self._sampler.row(self.env.unwrapped.measurements())
            self._mask[j] = 1.0
        return self._observation(obs), reward, terminated, truncated, info


class MeasurementHistoryVector(VectorWrapper):
    """:class:`MeasurementHistory` for every lane of the native vector environment
    (``AutoresetMode.NEXT_STEP`` only: with ``SAME_STEP`` the final observation in ``info`` would
    lack its history): ``MeasurementHistoryVector(gymnasium.make_vec("TetherAerocapture-v1",
    num_envs=8))``. Lane i's observations equal those of :class:`MeasurementHistory` on a single
    environment reset with seed ``seed + i``; a lane autoreset at a step starts an empty history."""

    def __init__(self, env, every_s: float = 10.0, horizon_s: float = 450.0):
        super().__init__(env)
        u = env.unwrapped
        if u.autoreset_mode != AutoresetMode.NEXT_STEP:
            raise ValueError(f"env: autoreset_mode {u.autoreset_mode!r}; MeasurementHistoryVector takes "
                             "AutoresetMode.NEXT_STEP (the default)")
        self._sampler = _Sampler(u.cfg, every_s, horizon_s)
        self.n_samples = self._sampler.n
        base = env.single_observation_space
        self.base_dim = int(base.shape[0])
        self.single_observation_space = self._sampler.space(base)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._hist = np.zeros((self.num_envs, self.n_samples, len(HISTORY_KEYS)), dtype=np.float32)
        self._mask = np.zeros((self.num_envs, self.n_samples), dtype=np.float32)

    def _observation(self, obs) -> np.ndarray:
        n = self.num_envs
        return np.concatenate([np.asarray(obs, dtype=np.float32), self._hist.reshape(n, -1), self._mask], axis=1)

    def _clear_new_episodes(self) -> None:
        fresh = np.flatnonzero(self.env.unwrapped.batch.k == 0)  # lanes at their episode's start
        self._hist[fresh] = 0.0
        self._mask[fresh] = 0.0

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._clear_new_episodes()
        return self._observation(obs), info

    def step(self, actions):
        obs, rewards, terminated, truncated, infos = self.env.step(actions)
        self._clear_new_episodes()
        b = self.env.unwrapped.batch
        slots = [self._sampler.slot(int(k)) for k in b.k]
        lanes = [i for i, j in enumerate(slots) if j >= 0]
        if lanes:
            for i, m in zip(lanes, lanes_measurements(b, lanes), strict=True):
                self._hist[i, slots[i]] = self._sampler.row(m)
                self._mask[i, slots[i]] = 1.0
        return self._observation(obs), rewards, terminated, truncated, infos
