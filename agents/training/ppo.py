"""Train a PPO agent (stable-baselines3) on the native vector environment.

    python -m agents.train --config configs/ppo/rate_residual_v1_lagrangian_stack4.yaml [--total-timesteps N] [--seed S]
        [--out runs/] [--env-id ID] [--no-progress]

The config is YAML keyed by environment id (rl-baselines3-zoo style, see ``configs/ppo/``); strings
are never evaluated (activation functions are names from :data:`ACTIVATIONS`). Training runs on
:class:`tether_env.envs.sb3.TetherAerocaptureSB3VecEnv` (all lanes in one numba call per step)
wrapped in ``VecNormalize``; lane i is seeded ``seed * n_envs + i`` (always below
``EVAL_SEED_BASE``). With ``residual_schedule`` the action is a residual on that open-loop schedule,
with ``residual_policy: scheduled:<file.yaml>`` on the drag-scheduled selection's plan
(``residual_scale`` x the speed limit, :class:`agents.policies.residual.ResidualVecEnv`). Every
``eval_freq`` steps the deterministic policy flies the same held-out seeds (``eval_seed_base + k``,
also below ``EVAL_SEED_BASE``; ``eval_dispersions``: on each of those sets, the rates their mean), the
rates go to TensorBoard and the best model is kept. ``curriculum`` changes the dispersion set the
training episodes draw from as training goes (:mod:`agents.training.curriculum`). Each run directory holds::

    config.yaml        the resolved config (after command-line overrides)
    command.txt        the command line
    git_commit.txt     ``git rev-parse HEAD`` (or "unknown")
    model.zip          the final model;  best_model.zip  the best on the held-out seeds
    vecnormalize.pkl   the VecNormalize statistics of the final model (best_vecnormalize.pkl: of the best)
    evaluations.json   the held-out evaluations during training
    checkpoints/       periodic checkpoints (model + VecNormalize)
    tb/                TensorBoard logs (when tensorboard is installed)
"""

from __future__ import annotations

import argparse
import copy
import json
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from agents.policies.ppo import push_frame
from agents.policies.residual import ResidualBase, base_to_action, load_residual
from tether_env.envs import ENV_IDS, env_id_kwargs
from tether_env.envs.aerocapture import EVAL_SEED_BASE

#: the environment id a config with several ids trains on by default: the current benchmark
DEFAULT_ENV_ID = "TetherAerocapture-v1"

#: activation functions a config may name (no eval of strings)
ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "gelu": "GELU"}
#: PPO keyword arguments a config may set (everything else is a key of ours, below)
PPO_KEYS = ("learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range", "ent_coef",
            "vf_coef", "max_grad_norm", "target_kl", "use_sde", "sde_sample_freq", "normalize_advantage")
OUR_KEYS = ("env_kwargs", "n_envs", "n_timesteps", "policy", "policy_kwargs", "normalize", "eval_freq",
            "n_eval_episodes", "eval_seed_base", "checkpoint_freq", "device", "residual_schedule", "residual_policy",
            "residual_scale", "lagrangian", "frame_stack", "curriculum", "eval_dispersions")


def load_config(path: str | Path, env_id: str | None = None) -> tuple[str, dict]:
    """(env id, hyperparameters) from a YAML file keyed by env id; ValueError naming the file and key.
    ``path`` may be a shipped name (``configs/ppo/<file>.yaml``, :func:`agents.common.find`)."""
    from agents.common import find

    path = find(path) or Path(path)
    if not path.is_file():
        raise ValueError(f"--config {str(path)!r}: no such file")
    raw = yaml.safe_load(path.read_text())
    if not isinstance(raw, dict) or not raw:
        raise ValueError(f"{path}: expected a mapping keyed by environment id ({', '.join(ENV_IDS)})")
    if env_id is None:
        if len(raw) == 1:
            env_id = next(iter(raw))
        elif DEFAULT_ENV_ID in raw:  # the current benchmark's id where a config has several
            env_id = DEFAULT_ENV_ID
        else:
            raise ValueError(f"{path}: several environment ids ({', '.join(raw)}); pick one with --env-id")
    if env_id not in raw:
        raise ValueError(f"{path}: no entry for environment id {env_id!r} (has {', '.join(raw)})")
    if env_id not in ENV_IDS:
        raise ValueError(f"{path}: key {env_id!r} is not an environment id ({', '.join(ENV_IDS)})")
    hp = dict(raw[env_id])
    unknown = set(hp) - set(PPO_KEYS) - set(OUR_KEYS)
    if unknown:
        raise ValueError(f"{path}: {env_id}: unknown key '{sorted(unknown)[0]}'; allowed: "
                         f"{', '.join(PPO_KEYS + OUR_KEYS)}")
    for key in ("learning_rate", "gamma", "gae_lambda", "clip_range", "ent_coef", "vf_coef", "max_grad_norm"):
        if key in hp:
            hp[key] = float(hp[key])  # PyYAML reads 3e-4 as a string
    from agents.training.lagrangian import parse

    parse(hp.get("lagrangian"), f"{path}: {env_id}: lagrangian")  # a bad setting fails before training
    frame_stack(hp, f"{path}: {env_id}")
    from agents.training.curriculum import parse as parse_curriculum

    parse_curriculum(hp.get("curriculum"), f"{path}: {env_id}: curriculum")
    eval_tiers(hp, f"{path}: {env_id}")
    return env_id, hp


def eval_tiers(hp: dict, where: str = "config") -> list[str]:
    """The dispersion sets the held-out check flies (``eval_dispersions``; default the training
    environment's): the check's within-limits rate is their mean, and the best model is kept on it."""
    from tether_env import dispersions as disp

    default = [hp.get("env_kwargs", {}).get("dispersions", "none")]
    tiers = hp.get("eval_dispersions", default)
    if (not isinstance(tiers, list) or not tiers or any(not isinstance(t, str) or t not in disp.names() for t in tiers)
            or len(set(tiers)) != len(tiers)):
        raise ValueError(f"{where}: eval_dispersions: {tiers!r} must be a non-empty list of distinct dispersion "
                         f"set names ({', '.join(disp.names())})")
    return list(tiers)


def frame_stack(hp: dict, where: str = "config") -> int:
    """The config's ``frame_stack`` (default 1: the current observation only): the policy sees its last
    k (normalised) observations, oldest first, as stable-baselines3's ``VecFrameStack`` stacks them
    above ``VecNormalize`` (zeros before the episode's first). ValueError outside 1..64."""
    k = hp.get("frame_stack", 1)
    if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= 64:
        raise ValueError(f"{where}: frame_stack: {k!r} is not an integer in [1, 64]")
    return k


def policy_kwargs_from(cfg: dict) -> dict:
    import torch.nn as nn

    pk = dict(cfg or {})
    if "activation_fn" in pk:
        name = pk["activation_fn"]
        if name not in ACTIVATIONS:
            raise ValueError(f"policy_kwargs.activation_fn: {name!r} is not one of {', '.join(ACTIVATIONS)}")
        pk["activation_fn"] = getattr(nn, ACTIVATIONS[name])
    if "log_std_init" in pk:
        pk["log_std_init"] = float(pk["log_std_init"])
    return pk


def make_venv(env_id: str, n_envs: int, env_kwargs: dict, residual: dict | None = None, tier_chooser=None):
    """The SB3 VecEnv (native vector env); with ``residual`` (:func:`agents.policies.residual.load_residual`)
    the agent's action is a residual on its base plan (:class:`agents.policies.residual.ResidualVecEnv`);
    ``tier_chooser`` (an :class:`agents.training.curriculum.Curriculum`) picks each episode's dispersion set."""
    from tether_env.envs.sb3 import TetherAerocaptureSB3VecEnv

    venv = TetherAerocaptureSB3VecEnv(num_envs=n_envs, **{**env_id_kwargs(env_id), **env_kwargs})
    venv.venv.batch.tier_chooser = tier_chooser
    if residual is not None:
        from agents.policies.residual import ResidualVecEnv

        venv = ResidualVecEnv(venv, residual)
    return venv


def evaluate_vec(model, obs_rms_env, env_id: str, env_kwargs: dict, seeds, residual: dict | None = None,
                 n_stack: int = 1) -> dict:
    """Fly the deterministic policy once on each seed (one lane per seed, native vector env; the
    last ``n_stack`` normalised observations stacked, as in training); returns success (captured) and
    within-limits (captured with zero cost) rates and the mean return."""
    from tether_env.envs.vector import TetherAerocaptureVectorEnv

    seeds = list(seeds)
    venv = TetherAerocaptureVectorEnv(len(seeds), **{**env_id_kwargs(env_id), **env_kwargs})
    obs, _ = venv.reset(seed=seeds)
    n = len(seeds)
    if residual is not None:
        lo, hi = venv.cfg.command_range
        base = ResidualBase(residual, venv.cfg.scenario, n, venv.cfg.ctrl_dt_s)
        lanes = np.arange(n)
    done = np.zeros(n, dtype=bool)
    ret = np.zeros(n)
    cost = np.zeros(n)
    success = np.zeros(n, dtype=bool)
    stack = None
    while not done.all():
        o = obs_rms_env.normalize_obs(obs) if obs_rms_env is not None else obs
        if n_stack > 1:  # VecFrameStack's layout: oldest first, zeros before the first observation
            if stack is None:
                stack = np.zeros((n, n_stack, o.shape[1]), dtype=o.dtype)
            o = push_frame(stack, o)
        act, _ = model.predict(o, deterministic=True)
        if residual is not None:  # finished lanes are stepped on (and ignored): their base reads on too
            act = base_to_action(base.means_of_batch(venv.batch, lanes), residual["scale"], act, hi, lo)
        obs, r, term, trunc, info = venv.step(act)
        live = ~done
        ret[live] += r[live]
        cost[live] += info["cost"][live]
        fin = live & (term | trunc)
        success[fin] = info["success"][fin]
        done |= term | trunc
    venv.close()
    within = success & (cost == 0.0)
    return {"success_rate": float(success.mean()), "within_limits_rate": float(within.mean()),
            "mean_return": float(ret.mean())}


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def train(config: str | Path, total_timesteps: int | None = None, seed: int = 0, out: str | Path = "runs",
          env_id: str | None = None, progress: bool = True, run_name: str | None = None,
          argv: list[str] | None = None) -> Path:
    """Train as the module docstring says; returns the run directory."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList
    from stable_baselines3.common.vec_env import VecNormalize

    env_id, hp = load_config(config, env_id)
    resolved = copy.deepcopy(hp)
    if total_timesteps is not None:
        resolved["n_timesteps"] = int(total_timesteps)
    n_envs = int(resolved.get("n_envs", 8))
    if (seed + 1) * n_envs >= EVAL_SEED_BASE:
        raise ValueError(f"--seed {seed}: training seeds would reach the evaluation seeds (>= {EVAL_SEED_BASE})")
    env_kwargs = dict(resolved.get("env_kwargs", {}))
    eval_base = int(resolved.get("eval_seed_base", 900_000_000))
    n_eval = int(resolved.get("n_eval_episodes", 32))
    if eval_base + n_eval > EVAL_SEED_BASE:
        raise ValueError(f"{config}: eval_seed_base + n_eval_episodes must stay below {EVAL_SEED_BASE}")
    name = run_name or f"{Path(config).stem}_s{seed}_{time.strftime('%Y%m%d-%H%M%S')}"
    run = Path(out) / name
    (run / "checkpoints").mkdir(parents=True, exist_ok=True)
    (run / "config.yaml").write_text(yaml.safe_dump({env_id: resolved, "_run": {"seed": seed, "config": str(config)}},
                                                    sort_keys=False))
    (run / "command.txt").write_text(shlex.join(argv if argv is not None else [sys.executable, *sys.argv]) + "\n")
    (run / "git_commit.txt").write_text(git_commit() + "\n")

    from agents.common import find

    residual = load_residual(resolved, base_dir=(find(config) or Path(config)).parent)
    if residual is not None:
        import shutil

        shutil.copy(residual["path"], run / residual["path"].name)  # the run keeps the plan it learnt on
    torch.set_num_threads(1)
    from agents.training.curriculum import Curriculum
    from agents.training.curriculum import parse as parse_curriculum

    stages = parse_curriculum(resolved.get("curriculum"))
    curriculum = Curriculum(stages, seed) if stages is not None else None
    tiers = eval_tiers(resolved)
    venv = make_venv(env_id, n_envs, env_kwargs, residual, curriculum)
    venv.seed(seed * n_envs)  # lane i: seed * n_envs + i (SB3's make_vec_env convention, disjoint per seed)
    from agents.training.lagrangian import parse

    lagrangian = parse(resolved.get("lagrangian"))
    penalty = None
    if lagrangian is not None:  # PPO-Lagrangian (agents.training.lagrangian): below VecNormalize
        from agents.training.lagrangian import CostPenaltyVecEnv

        venv = penalty = CostPenaltyVecEnv(venv, lagrangian)
    norm = dict(resolved.get("normalize", {"norm_obs": True, "norm_reward": True}))
    venv = norm_env = VecNormalize(venv, gamma=float(resolved.get("gamma", 0.99)), **norm)
    n_stack = frame_stack(resolved)
    if n_stack > 1:  # above VecNormalize: the stack holds normalised observations (the zoo's order)
        from stable_baselines3.common.vec_env import VecFrameStack

        venv = VecFrameStack(norm_env, n_stack)
    try:
        import tensorboard  # noqa: F401

        tb = str(run / "tb")
    except ImportError:
        tb = None
        print("tensorboard is not installed (pip install tensorboard): no TensorBoard logs", file=sys.stderr)
    ppo_kwargs = {k: resolved[k] for k in PPO_KEYS if k in resolved}
    model = PPO(resolved.get("policy", "MlpPolicy"), venv, seed=seed, verbose=0, tensorboard_log=tb,
                policy_kwargs=policy_kwargs_from(resolved.get("policy_kwargs")),
                device=resolved.get("device", "cpu"), **ppo_kwargs)
    eval_seeds = range(eval_base, eval_base + n_eval)
    eval_freq = int(resolved.get("eval_freq", 0))
    ckpt_freq = int(resolved.get("checkpoint_freq", 0))
    history: list[dict] = []

    class Periodic(BaseCallback):
        def __init__(self):
            super().__init__()
            self.best = -np.inf
            self.next_eval = eval_freq
            self.next_ckpt = ckpt_freq

        def _on_rollout_end(self) -> None:
            if penalty is not None:  # the multiplier's dual-ascent step, once per rollout
                lam, mean_cost = penalty.update()
                self.logger.record("lagrangian/lambda", lam)
                if mean_cost is not None:
                    self.logger.record("lagrangian/episode_cost_s", mean_cost)

        def _on_step(self) -> bool:
            t = self.num_timesteps
            if curriculum is not None:
                curriculum.timesteps = t
            if eval_freq and t >= self.next_eval:
                self.next_eval += eval_freq
                self._evaluate()
            if ckpt_freq and t >= self.next_ckpt:
                self.next_ckpt += ckpt_freq
                self.model.save(run / "checkpoints" / f"model_{t}_steps.zip")
                norm_env.save(str(run / "checkpoints" / f"vecnormalize_{t}_steps.pkl"))
            return True

        def _evaluate(self):
            if tiers == [env_kwargs.get("dispersions", "none")]:
                res = evaluate_vec(self.model, norm_env, env_id, env_kwargs, eval_seeds, residual, n_stack)
            else:  # the mean over the named sets, each tier's rates beside it
                per = {t: evaluate_vec(self.model, norm_env, env_id, {**env_kwargs, "dispersions": t}, eval_seeds,
                                       residual, n_stack) for t in tiers}
                res = {k: float(np.mean([r[k] for r in per.values()])) for k in next(iter(per.values()))}
                res["per_tier"] = per
            res["timesteps"] = int(self.num_timesteps)
            if curriculum is not None:
                res["curriculum_stage"] = curriculum.stage_at(self.num_timesteps)
                res["episodes_per_tier"] = dict(curriculum.counts)
            if penalty is not None:
                res["lambda"] = penalty.lam
            history.append(res)
            for k in ("success_rate", "within_limits_rate", "mean_return"):
                self.logger.record(f"eval/{k}", res[k])
            (run / "evaluations.json").write_text(json.dumps(history, indent=1) + "\n")
            score = res["within_limits_rate"] + 1e-3 * res["success_rate"]
            if score > self.best:
                self.best = score
                self.model.save(run / "best_model.zip")
                norm_env.save(str(run / "best_vecnormalize.pkl"))

    class Progress(BaseCallback):
        """A tqdm bar over timesteps (SB3's own progress bar also needs ``rich``)."""

        def _on_training_start(self):
            from tqdm import tqdm

            self.bar = tqdm(total=self.locals["total_timesteps"], unit="step", desc=f"PPO {env_id}", mininterval=5)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self):
            self.bar.close()

    cb = Periodic()
    callbacks = [cb, Progress()] if progress else [cb]
    t0 = time.perf_counter()
    model.learn(total_timesteps=int(resolved.get("n_timesteps", 100_000)), callback=CallbackList(callbacks),
                tb_log_name="ppo")
    wall = time.perf_counter() - t0
    model.save(run / "model.zip")
    norm_env.save(str(run / "vecnormalize.pkl"))
    if eval_freq:
        cb._evaluate()
    summary = {"env_id": env_id, "seed": seed, "timesteps": int(model.num_timesteps), "wall_time_s": wall,
               "final_eval": history[-1] if history else None,
               "best_within_limits_rate": max((h["within_limits_rate"] for h in history), default=None)}
    (run / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary))
    print(f"run directory: {run}")
    return run


def build_parser() -> argparse.ArgumentParser:
    """The command's argument parser (the CLI reference is generated from it)."""
    ap = argparse.ArgumentParser(prog="python -m agents.train", description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True, help="YAML keyed by environment id (configs/ppo/*.yaml)")
    ap.add_argument("--env-id", default=None, help="which entry of the config (needed if it has several)")
    ap.add_argument("--total-timesteps", type=int, default=None, help="override n_timesteps")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs", help="parent of the run directory (default runs/)")
    ap.add_argument("--name", default=None, help="run directory name (default <config>_s<seed>_<time>)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    full = [sys.executable, "-m", "agents.train", *(sys.argv[1:] if argv is None else argv)]
    train(args.config, args.total_timesteps, args.seed, args.out, args.env_id, not args.no_progress, args.name, full)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
