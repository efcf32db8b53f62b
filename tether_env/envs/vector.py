"""The native vector environment: ``num_envs`` lanes stepped by one batched numba call per step.

``gymnasium.make_vec("TetherAerocapture-v0", num_envs=32)`` builds it (the ids' ``vector_entry_point``).
Each lane is an episode of :class:`~tether_env.envs.TetherAerocaptureEnv` with the same arguments:
its own model (its own dispersions), its own random generator, seeded as Gymnasium's
``SyncVectorEnv`` seeds its sub-environments (``reset(seed=s)`` gives lane i the seed ``s + i``), so
lane i equals a single environment reset with seed ``s + i``, bit for bit. All lanes advance in one
``prange`` call per step (the model's ``kernels.step_lanes``, e.g. :func:`tether_env.physics.lumped.step_lanes`:
its advance and measurement kernels, lane by lane on ``NUMBA_NUM_THREADS`` threads), and
the episode book-keeping of all lanes is one more compiled call
(:func:`tether_env.envs.kernels.post_lanes`). On a machine shared with other busy processes,
``OMP_WAIT_POLICY=PASSIVE`` (numba's OpenMP threading layer) keeps idle threads from spinning.

Autoreset follows ``AutoresetMode.NEXT_STEP`` (the default; Gymnasium's convention): the step after
a lane terminated or truncated resets it, ignores its action and returns its reset observation with
reward 0 and the reset info. ``AutoresetMode.SAME_STEP`` resets at once and puts the last
observation and info in ``info["final_obs"]`` / ``info["final_info"]`` (used by the SB3 adapter,
:class:`~tether_env.envs.sb3.TetherAerocaptureSB3VecEnv`).
"""

from __future__ import annotations

import numpy as np
from gymnasium import error, spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from tether_env.envs.aerocapture import check_action, eval_index
from tether_env.envs.core import (
    COST_TERMS,
    INFO_READOUTS,
    OBS_BOUND,
    OUTCOME_NAMES,
    REWARD_TERMS,
    Batch,
    build_config,
    step_limits_crossed,
)
from tether_env.envs.kernels import M_TEMPERATURE_MAX


class TetherAerocaptureVectorEnv(VectorEnv):
    """``num_envs`` lanes of :class:`~tether_env.envs.TetherAerocaptureEnv` (module docstring).

    Parameters
    ----------
    num_envs : number of lanes (>= 1)
    autoreset_mode : ``AutoresetMode.NEXT_STEP`` (default) or ``AutoresetMode.SAME_STEP``
    **kwargs : the single environment's arguments (``render_mode`` may only be None or "rgb_array")

    Infos are Gymnasium's vector infos: a dict of arrays over lanes, each key ``k`` with its boolean
    mask ``"_k"`` of the lanes that report it (stepped lanes report the step keys, reset lanes the
    reset keys, and the lanes whose episode ended at the step ``limits_crossed``; with
    ``AutoresetMode.SAME_STEP`` in ``final_info``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 **kwargs):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: {num_envs!r} is not a positive integer")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode: {autoreset_mode!r} is not NextStep or SameStep") from None
        if mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode: Disabled is not supported (use NextStep or SameStep)")
        kwargs.pop("max_episode_steps", None)  # make_vec forwards the spec's (None); the scenario sets the limit
        if kwargs.get("render_mode") == "human":
            raise ValueError("render_mode: the vector environment renders 'rgb_array' only")
        self.cfg = build_config(**kwargs)
        self.num_envs = int(num_envs)
        self.render_mode = self.cfg.render_mode
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.single_observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.cfg.obs_dim,), np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._batch = Batch(self.cfg, self.num_envs, batched=True)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._renderers = None
        self._last_infos = [{} for _ in range(self.num_envs)]

    # --- lanes ---------------------------------------------------------------------------------
    @property
    def batch(self):
        """The lanes (:class:`~tether_env.envs.core.Batch`): for adapters that step them directly."""
        return self._batch

    def reset_lane(self, i: int, seed=None, options=None) -> dict:
        """Reset lane ``i`` alone (``seed``: None continues its generator); returns its reset info."""
        return self._reset_lane(i, seed, options)

    def clear_autoreset(self) -> None:
        """Forget the pending autoresets (an adapter that resets the lanes itself)."""
        self._autoreset[:] = False

    def _reset_lane(self, i: int, seed=None, options=None) -> dict:
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)
        info = self._batch.reset_lane(i, self._rngs[i], options, eval_index=eval_index(seed))
        self._last_infos[i] = info
        if self._renderers is not None and self._renderers[i] is not None:
            self._renderers[i].clear()
        return info

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        """Reset all lanes (or those in ``options["reset_mask"]``). ``seed``: None, an int (lane i
        gets ``seed + i``) or a list of per-lane seeds."""
        n = self.num_envs
        seeds = lane_seeds(seed, n)
        super().reset(seed=int(seed) if _is_seed(seed) else None)
        opts = dict(options or {})
        mask = opts.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['reset_mask']: expected a boolean array of shape ({n},) with a True")
        infos: dict = {}
        for i in np.flatnonzero(mask):
            infos = self._add_info(infos, self._reset_lane(int(i), seeds[i], opts or None), int(i))
        self._autoreset[mask] = False
        return self._batch.obs.astype(np.float32), infos

    def step(self, actions):
        n = self.num_envs
        if any(r is None for r in self._rngs):
            never = [i for i, r in enumerate(self._rngs) if r is None]
            raise error.ResetNeeded(f"step() before reset(): lane{'s' if len(never) > 1 else ''} "
                                    f"{', '.join(map(str, never[:8]))} never reset; call reset() first")
        a = check_action(actions, n)
        b = self._batch
        reset_now = self._autoreset.copy()
        active = ~reset_now & ~b.done
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        infos: dict = {}
        if active.any():
            res = b.step(a, active)
            idx = np.flatnonzero(active)
            rewards[idx] = res["reward"]
            terminated[idx] = res["terminated"]
            truncated[idx] = res["truncated"]
            infos = self._step_infos(res, idx)
            done_idx = idx[res["terminated"] | res["truncated"]]
        else:
            done_idx = np.zeros(0, dtype=np.int64)
        obs = b.obs.astype(np.float32)
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done_idx.size:
            # as SyncVectorEnv: the finished lanes' last observation and info move to final_obs and
            # final_info, and their top-level info is the reset info of the new episode
            done = np.zeros(n, dtype=bool)
            done[done_idx] = True
            final_obs = np.full(n, None, dtype=object)
            for i in done_idx:
                final_obs[i] = obs[i].copy()
            final_info = _mask_infos(infos, done)
            infos = _mask_infos(infos, ~done)
            infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
            infos["final_info"], infos["_final_info"] = final_info, done.copy()
            for i in done_idx:
                infos = self._add_info(infos, self._reset_lane(int(i)), int(i))
            obs = b.obs.astype(np.float32)
            self._autoreset[:] = False
        else:
            for i in np.flatnonzero(reset_now):
                infos = self._add_info(infos, self._reset_lane(int(i)), int(i))
            obs = b.obs.astype(np.float32)
            self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, infos

    def _step_infos(self, res: dict, idx: np.ndarray) -> dict:
        """Gymnasium vector infos of the stepped lanes, built as arrays (not lane by lane)."""
        n = self.num_envs
        mask = np.zeros(n, dtype=bool)
        mask[idx] = True
        infos: dict = {}

        def put(key, values, dtype):
            if dtype is object:
                arr = np.full(n, None, dtype=object)
            else:
                arr = np.zeros(n, dtype=dtype)
            arr[idx] = values
            infos[key] = arr
            infos["_" + key] = mask.copy()

        put("outcome", [OUTCOME_NAMES[int(c)] for c in res["outcome"]], object)
        put("success", res["success"], bool)
        put("t_s", res["t_s"], float)
        put("command", res["command"], float)
        put("action_clipped", res["action_clipped"], bool)
        for name in REWARD_TERMS:
            put("reward_" + name, res["reward_" + name], float)
        put("cost", res["cost"], float)
        for name in COST_TERMS:
            put("cost_" + name, res["cost_" + name], float)
        b = self._batch
        m = res["M"]
        for key, col in INFO_READOUTS:
            put(key, m[:, col], float)
        temp = m[:, M_TEMPERATURE_MAX]
        thermal = [b.models[i].scenario.thermal.enabled for i in idx]  # each lane's own episode
        if all(thermal):
            put("temperature_max_K", temp, float)
        elif not any(thermal):
            put("temperature_max_K", [None] * len(idx), object)
        else:
            put("temperature_max_K", [float(x) if th else None for x, th in zip(temp, thermal, strict=True)], object)
        ended = np.flatnonzero(res["terminated"] | res["truncated"])
        if ended.size:  # the lanes whose episode ended report the limits it crossed (masked to them)
            crossed = np.full(n, None, dtype=object)
            for j in ended:
                crossed[idx[j]] = step_limits_crossed(res, int(j))
            infos["limits_crossed"] = crossed
            infos["_limits_crossed"] = np.zeros(n, dtype=bool)
            infos["_limits_crossed"][idx[ended]] = True
        for j, i in enumerate(idx):
            self._last_infos[i] = {"outcome": OUTCOME_NAMES[int(res["outcome"][j])]}
        return infos

    # --- rendering -----------------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from tether_env.envs.render import Renderer

        if self._renderers is None:
            self._renderers = [None] * self.num_envs
        frames = []
        b = self._batch
        if any(m is None for m in b.models):
            raise error.ResetNeeded("render() before reset(): call reset() first")
        for i in range(self.num_envs):
            if self._renderers[i] is None:
                self._renderers[i] = Renderer(self.cfg)
            frames.append(self._renderers[i].draw(b.models[i], b.Y[i], b.M[i],
                                                  float(b.k[i] * self.cfg.ctrl_dt_s), self._last_infos[i],
                                                  b.limits[i]))
        return tuple(frames)

    def close_extras(self, **kwargs):
        self._renderers = None

    # --- conveniences --------------------------------------------------------------------------
    def lane_scenario(self, i: int):
        """The scenario of lane ``i``'s current episode (dispersions applied)."""
        m = self._batch.models[i]
        return self.cfg.scenario if m is None else m.scenario


def _is_seed(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)) and value >= 0


def lane_seeds(seed, n: int) -> list:
    """The per-lane seeds of ``reset(seed=...)``: None (every lane continues its generator), an
    integer >= 0 (lane i gets ``seed + i``) or a sequence of ``n`` entries, each an integer >= 0 or
    None; ValueError naming ``seed`` and what is allowed otherwise."""
    allowed = (f"expected None, an integer >= 0 (lane i gets seed + i) or a list of {n} integers >= 0 "
               "(None for a lane that continues its generator)")
    if seed is None:
        return [None] * n
    if _is_seed(seed):
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, (str, bytes, dict, set)) or not hasattr(seed, "__len__") or np.ndim(seed) != 1:
        shown = " ".join(repr(seed).split())  # one line, as an array's repr is not
        raise ValueError(f"seed: {shown[:60]} is not allowed; {allowed}")
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"seed: a list of {n} seeds is needed (one per lane), got {len(seeds)}")
    for i, s in enumerate(seeds):
        if s is not None and not _is_seed(s):
            raise ValueError(f"seed: entry {i}, {s!r}, is not allowed; {allowed}")
    return [None if s is None else int(s) for s in seeds]


def _mask_infos(infos: dict, mask: np.ndarray) -> dict:
    """``infos`` restricted to the lanes of ``mask`` (the other lanes' masks cleared)."""
    out = {}
    for k, v in infos.items():
        if k.startswith("_"):
            out[k] = v & mask
        elif isinstance(v, dict):
            out[k] = _mask_infos(v, mask)
        else:
            out[k] = v.copy() if isinstance(v, np.ndarray) else v
    return out

