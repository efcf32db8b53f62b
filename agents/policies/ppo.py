"""Reel policies for the benchmark, all behind :class:`tether_env.policies.Policy`.

Every policy here commands the deployer in physical units from the measurements
(:data:`tether_env.policies.MEASUREMENTS`), so it flies :func:`tether_env.simulate.simulate`
(``simulate(scn, policy="npc")``, :mod:`agents.evaluation.registry`) and the Gymnasium environment through
:func:`run_episode` (the adapter: ``env.unwrapped.command_to_action(policy.command(env.unwrapped.measurements()))``),
and the lanes of the vector environment through :func:`tether_env.envs.rollout.run_episodes`
(:meth:`~tether_env.policies.Policy.command_batch`; what ``agents.evaluation.evaluate`` uses for the policies
marked ``batchable``).

Names (:func:`agents.evaluation.registry.make_policy`, the ``--policy`` of ``python -m agents.evaluate`` and of
``tether-aerocapture simulate``)::

    passive               the paper's baseline: the reel holds
    schedule:<file.yaml>  a piecewise-linear schedule (tether_env.policies.Schedule)
    open-loop-optimized   configs/policies/open_loop_optimized.yaml (python -m agents.optimize_open_loop)
    tension-setpoint      closed-loop tension law (mode "tension"), TensionSetpoint
    npc                   numerical predictor-corrector on the dumbbell (agents.policies.npc.NPC)
    ppo:<run dir or model.zip>   a trained stable-baselines3 agent (PPOPolicy)
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from agents.common import OPEN_LOOP_OPTIMIZED, PRETRAINED, command_range  # noqa: F401 - re-exported
from agents.policies.residual import ResidualBase, base_to_action, load_residual
from tether_env.envs.core import action_to_command, observe_measurements
from tether_env.envs.rollout import run_episode  # noqa: F401 - the adapter, re-exported here
from tether_env.policies import Policy, StatelessPolicy, lane_count, lane_indices


class TensionSetpoint(StatelessPolicy):
    """Closed-loop tension law (mode ``"tension"``): command the tension the pass needs, not more.

    The reel servo pays out when the measured tension exceeds the command and reels in below it, so a
    tension command is already a load limiter. On top of it a proportional law on the measured
    osculating eccentricity e *lowers* the set point while the orbit is still unbound, so that the
    reel pays out and the probe dips deeper (more drag), and raises it back once capture is assured::

        T_cmd = T_work * clip(fraction - gain * (e - e_target), lo, hi)

    with T_work the working tension limit (``mission.tension_limit_fraction`` x strength). (The first
    version raised the set point while unbound: the reel then hauled the probe up out of the
    atmosphere and the pass braked less than passive, e 1.0126 against 1.0065 on the benchmark.)
    Outside the drag pulse (probe above ``pass_altitude_km``) it holds ``hold_fraction`` x T_work,
    about the spin tension, so that the reel barely moves on the approach.
    """

    mode = "tension"
    name = "tension-setpoint"

    def __init__(self, fraction: float = 0.9, gain: float = 2.0, e_target: float = 0.97, lo: float = 0.3,
                 hi: float = 0.97, hold_fraction: float = 0.4, pass_altitude_km: float = 120.0):
        self.fraction, self.gain, self.e_target = float(fraction), float(gain), float(e_target)
        self.lo, self.hi, self.hold = float(lo), float(hi), float(hold_fraction)
        self.pass_alt = float(pass_altitude_km) * 1e3
        self.t_work = None

    def reset(self, scenario) -> None:
        self.t_work = scenario.mission.tension_limit_fraction * scenario.tether.strength_N

    def command(self, m: dict) -> float:
        if m["probe_altitude_m"] > self.pass_alt and m["radial_velocity_m_s"] < 0.0:
            return self.hold * self.t_work
        f = self.fraction - self.gain * (m["eccentricity"] - self.e_target)
        return self.t_work * float(np.clip(f, self.lo, self.hi))

    def vector_command(self, measurements: list[dict]) -> np.ndarray:
        alt, vr, e = (np.array([m[k] for m in measurements], dtype=float)
                      for k in ("probe_altitude_m", "radial_velocity_m_s", "eccentricity"))
        f = self.fraction - self.gain * (e - self.e_target)
        out = self.t_work * np.clip(f, self.lo, self.hi)
        out[(alt > self.pass_alt) & (vr < 0.0)] = self.hold * self.t_work
        return out


def push_frame(stack: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """Shift the observation stacks ``stack`` (..., k, d) one decision back, in place, and put
    ``obs`` (..., d) last; returns the flattened stacks (..., k d): stable-baselines3 VecFrameStack's
    layout for 1-D observations (oldest first). :class:`PPOPolicy` and ``agents.training.ppo.evaluate_vec``
    stack with it."""
    stack[..., :-1, :] = stack[..., 1:, :]
    stack[..., -1, :] = obs
    return stack.reshape(stack.shape[:-2] + (-1,))


#: the file of a training run (agents.training.ppo) that says whether it finished:
#: ``{"complete": true|false, "steps": N, "reason": "finished" | "running" | "SIGTERM" | ...}``
RUN_STATUS = "status.json"


def run_status(run: Path) -> str | None:
    """Why the training run in folder ``run`` is not usable (None: it is): marked incomplete in its
    :data:`RUN_STATUS`, or without ``model.zip``. A run without the status file but with its
    ``model.zip`` (the runs made before it existed, such as the shipped ones) is complete."""
    import json

    run = Path(run)
    status = run / RUN_STATUS
    if status.is_file():
        try:
            st = json.loads(status.read_text())
            complete, steps, reason = st["complete"], int(st.get("steps", 0)), str(st.get("reason", "unknown"))
        except (OSError, ValueError, KeyError, TypeError):
            return f"its {RUN_STATUS} is unreadable"
        if complete is not True:
            if reason == "running":
                return "not finished: still training, or killed before it could say so"
            if reason.startswith("error"):
                return f"stopped by an error ({reason.partition(': ')[2] or 'unknown'}) at {steps:,} steps"
            saved = "" if st.get("saved", True) else ", the model not saved"
            return f"stopped by {reason} at {steps:,} steps{saved}"
    if not (run / "model.zip").is_file():
        return "no model.zip: training did not finish"
    return None


class PPOPolicy(Policy):
    """A trained stable-baselines3 PPO agent as a :class:`Policy`.

    ``path``: a run directory (``model.zip`` or ``best_model.zip`` with the matching VecNormalize
    statistics and ``config.yaml``) or a model file next to them. The observation is rebuilt from
    the measurements exactly as the environment's ``observation="measured"`` does (offset, scale,
    clip to +-10), normalised with the saved VecNormalize statistics; the action (deterministic) is
    held for the ``ctrl_dt_s`` the agent was trained with, so it can fly a finer control step. An agent
    trained with ``residual_schedule`` or ``residual_policy`` adds its action to that base plan's
    mean over the step, as in training (:class:`agents.policies.residual.ResidualBase`; the run directory keeps
    a copy of the plan's file). An agent trained with ``frame_stack``
    k sees its last k normalised observations (one per decision, oldest first, zeros before the
    episode's first), as ``VecFrameStack`` gave them in training.

    The deterministic action is the actor network evaluated by :func:`mlp_actions` (float64, row by
    row in the same operations whatever the batch): stable-baselines3's ``model.predict`` runs the
    layers as MKL matrix products whose rounding depends on the batch size (one row alone and the
    same row among 200 differ by up to 2e-7 in the action), so a lane of a batch would not fly the
    episode the agent flies alone. :meth:`command` and :meth:`command_batch` (one network call on
    the stacked observations of the lanes due for a new action) both use it, so the two agree
    bit for bit; it differs from ``model.predict`` by float32 rounding only (:meth:`predict_sb3`; on
    the 200 evaluation seeds of ``control_benchmark_v1`` / ``nominal`` the shipped agents' outcomes
    were all unchanged by it, their final eccentricities moved by 1e-9, at most 7e-7).
    ``deterministic=False`` samples through ``model.predict`` (and is not batchable).

    A run of ``algo: RecurrentPPO`` (sb3-contrib, ``MlpLstmPolicy``) flies through ``model.predict``
    with its LSTM state carried per lane and reset at each episode's start (``episode_start``); the
    actor cache and :func:`mlp_actions` are not used for it (they hold the MLP only). Its lanes are
    predicted one row at a time, so a lane flies as it flies alone (:meth:`command` and
    :meth:`command_batch` agree bit for bit). A run trained with ``history`` sees the measurement
    record (:class:`agents.policies.history.LaneHistory`, kept from the measurements at each decision)
    after the observation, as in training.
    """

    def __init__(self, path: str | Path, which: str = "best", deterministic: bool = True):
        import yaml

        from tether_env.envs import env_id_kwargs
        from tether_env.envs.core import build_config

        p = Path(path)
        run = p if p.is_dir() else p.parent
        if not p.exists():
            raise ValueError(f"ppo:{path}: no such run directory or model file")
        if not (run / "config.yaml").is_file():
            raise ValueError(f"ppo:{path}: {run} has no config.yaml (a run directory of agents.training.ppo holds "
                             f"config.yaml, model.zip / best_model.zip and the VecNormalize statistics)")
        problem = run_status(run)
        if problem is not None:
            raise ValueError(f"ppo:{path}: the training run is incomplete ({problem}); train it to the end "
                             f"(python -m agents.train ... --overwrite) or fly another run")
        if p.is_dir():
            model_file = run / f"{which}_model.zip" if (run / f"{which}_model.zip").exists() else run / "model.zip"
        else:
            model_file = p
        stats = run / ("best_vecnormalize.pkl" if model_file.name.startswith("best") else "vecnormalize.pkl")
        raw = yaml.safe_load((run / "config.yaml").read_text())
        env_id = next(k for k in raw if not k.startswith("_"))
        hp = raw[env_id]
        self.env_kwargs = dict(hp.get("env_kwargs", {}))
        self.mode = self.env_kwargs.get("action_mode", "rate")
        cfg = build_config(**{**env_id_kwargs(env_id), **self.env_kwargs})
        if cfg.observation != "measured":
            raise ValueError(f"{run}: PPOPolicy flies agents trained on observation='measured'")
        self.ctrl_dt = cfg.ctrl_dt_s
        self.lo, self.hi = cfg.command_range
        self.cfg = cfg
        # the resolved T_ref the environment reads for a NaN temperature (thermal model off)
        self._t_ref = float(cfg.base_model.tp.reference_temperature_K)
        self._model_file = model_file
        self._model = None
        self.deterministic = bool(deterministic)
        self.algo = hp.get("algo", "PPO")
        if self.algo not in ("PPO", "RecurrentPPO"):
            raise ValueError(f"ppo:{path}: algo: {self.algo!r} is not PPO or RecurrentPPO")
        self.recurrent = self.algo == "RecurrentPPO"
        # the deterministic actor and the statistics, from the actor cache when it holds this model
        # (no stable-baselines3 or torch import: ~2.5 s a process), else read from the files; a
        # recurrent actor (an LSTM) is neither cached nor read into numpy layers
        mlp = self.deterministic and not self.recurrent
        cached = read_actor_cache(model_file, stats) if mlp else None
        if cached is not None:
            self._layers, self._obs_rms, self._clip_obs, self._eps, self._norm, obs_shape, self._low, self._high = cached
        else:
            import pickle

            import stable_baselines3  # noqa: F401 - VecNormalize's class, for the pickle

            with open(stats, "rb") as fh:
                vn = pickle.load(fh)
            self._obs_rms, self._clip_obs, self._eps = vn.obs_rms, vn.clip_obs, vn.epsilon
            self._norm = bool(vn.norm_obs)
            self._layers = actor_layers(self.model) if mlp else None
            obs_shape = tuple(self.model.observation_space.shape)
            self._low = np.asarray(self.model.action_space.low, dtype=np.float32)
            self._high = np.asarray(self.model.action_space.high, dtype=np.float32)
            if self._layers is not None:
                write_actor_cache(model_file, stats, self._layers, self._obs_rms, self._clip_obs, self._eps,
                                  self._norm, obs_shape, self._low, self._high)
        self.residual = load_residual(hp, run)
        self.n_stack = int(hp.get("frame_stack", 1))
        if self.recurrent and self.n_stack != 1:
            raise ValueError(f"ppo:{path}: frame_stack: {self.n_stack} with algo RecurrentPPO; allowed: 1")
        self._obs_dim = len(self._obs_rms.mean)
        if obs_shape != (self._obs_dim * self.n_stack,):
            raise ValueError(f"ppo:{path}: the network takes {obs_shape} observations, not "
                             f"frame_stack {self.n_stack} x {self._obs_dim}")
        from agents.policies.history import LaneHistory, history_settings

        self._history_s = history_settings(hp)
        self._record = None if self._history_s is None else LaneHistory(cfg, *self._history_s, 1)
        self._record_lanes: LaneHistory | None = None
        base_dim = int(observe_measurements(cfg, _zero_measurements(), self._t_ref).shape[0])
        extra = 0 if self._record is None else self._record.n_extra
        if self._obs_dim != base_dim + extra:
            what = f"the observation ({base_dim})" + (f" + the history ({extra})" if extra else "")
            raise ValueError(f"ppo:{path}: the network's statistics are of {self._obs_dim} observations, not "
                             f"{what} (config.yaml's history?)")
        self._k = 0
        self._k_lanes: np.ndarray | None = None
        self._lstm: tuple | None = None
        self._lstm_lanes: tuple | None = None
        self._starts: np.ndarray | None = None
        self._starts_one: np.ndarray | None = None
        self._stack = np.zeros((self.n_stack, self._obs_dim), dtype=np.float32)
        self._stack_lanes: np.ndarray | None = None
        # deterministic through mlp_actions (or a recurrent model row by row): a lane's action does not
        # depend on the other lanes
        self.batchable = self._layers is not None or (self.recurrent and self.deterministic)
        self.name = f"ppo:{run.name}"
        self._next = 0.0
        self._cmd = 0.0
        self._next_lanes: np.ndarray | None = None
        self._cmd_lanes: np.ndarray | None = None
        self._base: ResidualBase | None = None
        self._base_lanes: ResidualBase | None = None

    @property
    def model(self):
        """The stable-baselines3 PPO model (loaded on first use: the deterministic actor flies
        without it)."""
        if self._model is None:
            if self.recurrent:
                from sb3_contrib import RecurrentPPO

                self._model = RecurrentPPO.load(self._model_file, device="cpu")
            else:
                from stable_baselines3 import PPO

                self._model = PPO.load(self._model_file, device="cpu")
        return self._model

    def __deepcopy__(self, memo):
        import copy

        new = copy.copy(self)
        memo[id(self)] = new
        for k, v in self.__dict__.items():
            setattr(new, k, v if k == "_model" else copy.deepcopy(v, memo))
        return new

    def reset(self, scenario) -> None:
        self._next = 0.0
        self._cmd = 0.0
        self._stack[:] = 0.0
        self._k = 0
        if self._record is not None:
            self._record.clear()
        if self.recurrent:
            self._lstm, self._starts_one = self._lstm_zeros(1), np.ones(1, dtype=bool)
        self._base = None if self.residual is None else ResidualBase(self.residual, scenario, 1, self.ctrl_dt)

    def reset_batch(self, scenario, n: int) -> None:
        """Start ``n`` lanes: each holds its own next decision time, command and observation stack
        (as :meth:`reset`)."""
        n = lane_count(n)
        self._next_lanes = np.zeros(n)
        self._cmd_lanes = np.zeros(n)
        self._stack_lanes = np.zeros((n, self.n_stack, self._obs_dim), dtype=np.float32)
        self._k_lanes = np.zeros(n, dtype=np.int64)
        if self._history_s is not None:
            from agents.policies.history import LaneHistory

            self._record_lanes = LaneHistory(self.cfg, *self._history_s, n)
        if self.recurrent:
            self._lstm_lanes, self._starts = self._lstm_zeros(n), np.ones(n, dtype=bool)
        self._base_lanes = None if self.residual is None else ResidualBase(self.residual, scenario, n, self.ctrl_dt)

    def _lstm_zeros(self, n: int) -> tuple:
        """A recurrent actor's LSTM state (h, c) for ``n`` lanes, zeros: (layers, n, hidden) each."""
        layers, _, hidden = self.model.policy.lstm_hidden_state_shape
        return np.zeros((layers, n, hidden), dtype=np.float32), np.zeros((layers, n, hidden), dtype=np.float32)

    def _recurrent_actions(self, obs: np.ndarray, lanes, state: tuple, starts: np.ndarray) -> np.ndarray:
        """A recurrent model's actions for the normalised observations ``obs`` (rows) of ``lanes``
        (their LSTM states ``state`` and episode-start flags ``starts``, updated in place), one row
        at a time (a lane's action whatever the other lanes), through ``model.predict``."""
        h, c = state
        out = np.empty(len(obs))
        for j, lane in enumerate(lanes):
            a, (h1, c1) = self.model.predict(obs[j:j + 1], state=(h[:, lane:lane + 1], c[:, lane:lane + 1]),
                                             episode_start=starts[lane:lane + 1], deterministic=self.deterministic)
            h[:, lane:lane + 1], c[:, lane:lane + 1] = h1, c1
            starts[lane] = False
            out[j] = np.clip(np.asarray(a).reshape(1, -1)[0, 0], -1.0, 1.0)
        return out

    def observation(self, m: dict) -> np.ndarray:
        """The environment's own observation of the measurements ``m``
        (:func:`tether_env.envs.core.observe_measurements`), float32."""
        return observe_measurements(self.cfg, m, self._t_ref).astype(np.float32)

    def normalise(self, obs: np.ndarray) -> np.ndarray:
        """Observations (rows, float32) normalised with the saved VecNormalize statistics, float32."""
        if not self._norm:
            return obs
        return np.clip((obs - self._obs_rms.mean) / np.sqrt(self._obs_rms.var + self._eps),
                       -self._clip_obs, self._clip_obs).astype(np.float32)

    def actions(self, obs: np.ndarray) -> np.ndarray:
        """The agent's actions in [-1, 1] (float64, one per row) for normalised observations ``obs``
        (rows): :func:`mlp_actions` clipped to the action space as ``model.predict`` clips, or
        ``model.predict`` itself when sampling or for a network :func:`actor_layers` does not read."""
        if self._layers is not None:
            a = np.clip(mlp_actions(self._layers, obs), self._low, self._high)
        else:
            a, _ = self.model.predict(obs, deterministic=self.deterministic)
        return np.clip(np.asarray(a).reshape(len(obs), -1)[:, 0].astype(float), -1.0, 1.0)

    def predict_sb3(self, obs: np.ndarray) -> np.ndarray:
        """stable-baselines3's own deterministic actions (``model.predict``) for normalised
        observations ``obs``: what :meth:`actions` reproduces up to float32 rounding."""
        a, _ = self.model.predict(obs, deterministic=True)
        return np.clip(np.asarray(a).reshape(len(obs), -1)[:, 0].astype(float), -1.0, 1.0)

    def _to_command(self, a: float, m: dict, base: ResidualBase | None, lane: int = 0) -> float:
        """The physical command of action ``a`` decided on measurements ``m`` (on the residual's base
        plan, if any: lane ``lane`` of ``base``)."""
        if self.residual is not None:
            plan = base.means([lane], [m["t_s"]], [m])
            a = float(base_to_action(plan, self.residual["scale"], [a], self.hi, self.lo)[0, 0])
        return action_to_command(a, self.lo, self.hi)

    def command(self, m: dict) -> float:
        if m["t_s"] >= self._next - 1e-6:
            self._next += self.ctrl_dt
            o = self.observation(m)[None, :]
            if self._record is not None:  # the decision's step k: sampled into the record first
                self._record.record([0], [self._k], [m])
                o = self._record.append(o)
            self._k += 1
            o = self.normalise(o)
            if self.n_stack > 1:
                o = push_frame(self._stack, o[0])[None, :]
            if self.recurrent:
                assert self._lstm is not None and self._starts_one is not None, "command() before reset()"
                a = float(self._recurrent_actions(o, [0], self._lstm, self._starts_one)[0])
            else:
                a = float(self.actions(o)[0])
            self._cmd = self._to_command(a, m, self._base)
        return self._cmd

    def command_batch(self, measurements: list[dict], lanes=None) -> np.ndarray:
        """:meth:`command` for each lane: the lanes whose decision time has come get a new action from
        one network call on their stacked observations; the others hold theirs."""
        if self._next_lanes is None:
            raise RuntimeError(f"{self.name}: command_batch() before reset_batch()")
        idx = lane_indices(lanes, measurements, len(self._next_lanes))
        t = np.array([m["t_s"] for m in measurements], dtype=float)
        due = np.flatnonzero(t >= self._next_lanes[idx] - 1e-6)
        if due.size:
            self._next_lanes[idx[due]] += self.ctrl_dt
            lanes_due = idx[due]
            obs = np.stack([self.observation(measurements[j]) for j in due])
            if self._record_lanes is not None:
                self._record_lanes.record(lanes_due, self._k_lanes[lanes_due], [measurements[j] for j in due])
                obs = self._record_lanes.append(obs, lanes_due)
            self._k_lanes[lanes_due] += 1
            obs = self.normalise(obs)
            if self.n_stack > 1:
                st = self._stack_lanes[lanes_due]
                obs = push_frame(st, obs)
                self._stack_lanes[lanes_due] = st
            if self.recurrent:
                assert self._lstm_lanes is not None and self._starts is not None
                acts = self._recurrent_actions(obs, lanes_due, self._lstm_lanes, self._starts)
            else:
                acts = self.actions(obs)
            for j, a in zip(due, acts, strict=True):
                self._cmd_lanes[idx[j]] = self._to_command(float(a), measurements[j], self._base_lanes, int(idx[j]))
        return self._cmd_lanes[idx].copy()


def _zero_measurements() -> dict:
    """A measurement dict of zeros (the observation's size only)."""
    from tether_env.policies import MEASUREMENTS

    return dict.fromkeys(MEASUREMENTS, 0.0)


#: bump when what the actor cache stores, or how actor_layers reads a network, changes
ACTOR_CACHE_FORMAT = 1


def _actor_cache_file(model_file: Path, stats: Path) -> Path | None:
    """The actor cache's file for this model and its statistics (keyed on their bytes), or None
    without a writable cache folder (:func:`tether_env.physics._jit.kernel_cache_dir`'s)."""
    import hashlib

    from tether_env.physics._jit import kernel_cache_dir

    folder = kernel_cache_dir()
    if folder is None:
        return None
    h = hashlib.sha256(f"ppo-actor-{ACTOR_CACHE_FORMAT}".encode())
    for f in (model_file, stats):
        h.update(b"\0")
        h.update(Path(f).read_bytes())
    return folder / "ppo_actors" / f"{h.hexdigest()[:24]}.npz"


def read_actor_cache(model_file: Path, stats: Path):
    """What :class:`PPOPolicy` needs of a deterministic agent, from the actor cache (written by
    :func:`write_actor_cache` from stable-baselines3's own files, keyed on their bytes), or None:
    ``(layers, obs_rms, clip_obs, epsilon, norm_obs, obs_shape, action_low, action_high)``."""
    from types import SimpleNamespace

    path = _actor_cache_file(model_file, stats)
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            kinds = [str(k) for k in z["kinds"]]
            layers, j = [], 0
            for kind in kinds:
                if kind == "linear":
                    layers.append(("linear", z[f"w{j}"], z[f"b{j}"]))
                    j += 1
                else:
                    layers.append((kind,))
            rms = SimpleNamespace(mean=z["obs_mean"], var=z["obs_var"])
            return (layers, rms, float(z["clip_obs"]), float(z["epsilon"]), bool(z["norm_obs"]),
                    tuple(int(x) for x in z["obs_shape"]), z["action_low"], z["action_high"])
    except Exception:  # noqa: BLE001 - a damaged entry (truncated, empty, bad CRC, ...): read the agent's own files
        return None


def write_actor_cache(model_file, stats, layers, obs_rms, clip_obs, epsilon, norm_obs, obs_shape, low, high) -> None:
    """Store a deterministic agent's actor and statistics in the actor cache (best effort)."""
    path = _actor_cache_file(model_file, stats)
    if path is None:
        return
    arrays = {"kinds": np.array([layer[0] for layer in layers]), "obs_mean": np.asarray(obs_rms.mean),
              "obs_var": np.asarray(obs_rms.var), "clip_obs": np.float64(clip_obs), "epsilon": np.float64(epsilon),
              "norm_obs": np.bool_(norm_obs), "obs_shape": np.array(obs_shape, dtype=np.int64),
              "action_low": low, "action_high": high}
    j = 0
    for layer in layers:
        if layer[0] == "linear":
            arrays[f"w{j}"], arrays[f"b{j}"] = layer[1], layer[2]
            j += 1
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(tmp, **arrays)
        os.replace(tmp, path)  # atomic: a reader sees the whole entry or none
    except OSError:
        tmp.unlink(missing_ok=True)


def actor_layers(model) -> list | None:
    """The deterministic actor of a stable-baselines3 PPO ``model`` as float64 numpy layers
    ``[("linear", W, b) | ("tanh",) | ("relu",), ...]`` (features extractor, policy MLP, action
    net), or None when it is not the plain MLP with a diagonal Gaussian head these layers
    reproduce (then the policy falls back to ``model.predict``)."""
    import torch.nn as nn
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.torch_layers import FlattenExtractor

    pol = model.policy
    if hasattr(pol, "lstm_actor"):  # sb3-contrib's recurrent policy: an LSTM before the MLP, not read here
        return None
    extractor = pol.features_extractor if pol.share_features_extractor else pol.pi_features_extractor
    if (not isinstance(pol.action_dist, DiagGaussianDistribution) or pol.squash_output
            or not isinstance(extractor, FlattenExtractor) or len(model.observation_space.shape) != 1):
        return None
    layers: list = []
    for mod in [*pol.mlp_extractor.policy_net, pol.action_net]:
        if isinstance(mod, nn.Linear):
            layers.append(("linear", mod.weight.detach().cpu().numpy().astype(np.float64),
                           mod.bias.detach().cpu().numpy().astype(np.float64)))
        elif isinstance(mod, nn.Tanh):
            layers.append(("tanh",))
        elif isinstance(mod, nn.ReLU):
            layers.append(("relu",))
        else:
            return None
    return layers


def mlp_actions(layers: list, obs: np.ndarray) -> np.ndarray:
    """The network ``layers`` (:func:`actor_layers`) on the rows of ``obs``, float32 (rows, outputs).

    Why not a matrix product: BLAS blocks a product by the number of rows, so a row's sums are
    rounded differently alone and in a batch. Here every output is the same elementwise product and
    numpy reduction over its own contiguous row of inputs (float64), whatever the number of rows, so
    row i of a batch is bit for bit the row evaluated alone."""
    x = np.asarray(obs, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"obs: expected a 2-D array of observations (rows), got shape {x.shape}")
    for layer in layers:
        if layer[0] == "linear":
            _, w, b = layer
            x = (x[:, None, :] * w[None, :, :]).sum(axis=-1) + b
        elif layer[0] == "tanh":
            x = np.tanh(x)
        else:
            x = np.maximum(x, 0.0)
    return x.astype(np.float32)
