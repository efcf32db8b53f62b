"""The committed pictures of the docs and the README: a rendered frame and an episode's traces of
each v1 environment id (``docs/_static/env_frame_<id>.png``, ``docs/_static/episode_traces_<id>.png``).

    MPLBACKEND=Agg python docs/_scripts/make_figures.py

The episode: the passive tether (the paper's open-loop baseline) on the first evaluation seed,
nominal dispersions; the frame is drawn at the step of the largest tension (near periapsis).
About half a minute on 2 cores. (The leaderboard chart is drawn at build time from
``docs/results/``.)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

STATIC = Path(__file__).resolve().parents[1] / "_static"
SEED = 1_000_000_000
IDS = ("TetherAerocapture-v1", "TetherAerocaptureDumbbell-v1")


def fly(env_id: str):
    """The passive episode: per-step info and the frame at the tension peak."""
    import gymnasium as gym

    import tether_env  # noqa: F401

    env = gym.make(env_id, dispersions="nominal", render_mode="rgb_array")
    _, info = env.reset(seed=SEED)
    steps, best, frame = [], -1.0, None
    done = False
    while not done:
        _, _, term, trunc, info = env.step([0.0])
        steps.append(dict(info))
        done = term or trunc
        if info["tension_peak_N"] > best:
            best, frame = info["tension_peak_N"], env.render()
    limits = env.unwrapped.limits
    env.close()
    return steps, frame, limits


def traces(env_id: str, steps: list[dict], limits, path: Path) -> None:
    import matplotlib.pyplot as plt
    import numpy as np

    t = np.array([s["t_s"] for s in steps])
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.2), sharex=True)
    axes[0].plot(t, [s["cm_altitude_m"] / 1e3 for s in steps], label="centre of mass")
    axes[0].plot(t, [s["probe_altitude_m"] / 1e3 for s in steps], label="probe")
    axes[0].set_ylabel("altitude (km)")
    axes[0].legend(fontsize=8)
    axes[1].plot(t, [s["tension_peak_N"] / 1e3 for s in steps], color="C3", label="peak tension in the step")
    for name, style in (("tension_limit_N", "--"), ("strength_N", "-")):
        v = getattr(limits, name, None)
        if v:
            axes[1].axhline(v / 1e3, color="k", ls=style, lw=0.8,
                            label="working limit" if name == "tension_limit_N" else "breaking strength")
    axes[1].set_ylabel("tension (kN)")
    axes[1].legend(fontsize=8)
    temps = [s["temperature_max_K"] for s in steps]
    if all(v is not None for v in temps):
        axes[2].plot(t, temps, color="C1", label="hottest point")
        v = getattr(limits, "temperature_limit_K", None)
        if v:
            axes[2].axhline(v, color="k", ls="--", lw=0.8, label="working limit")
        axes[2].legend(fontsize=8)
    axes[2].set_ylabel("temperature (K)")
    axes[2].set_xlabel("time (s)")
    end = steps[-1]
    within = end["success"] and sum(s["cost"] for s in steps) == 0
    fig.suptitle(f"{env_id}, passive tether, evaluation seed 0: {end['outcome']}, "
                 f"{'within' if within else 'not within'} the working limits", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> int:
    import matplotlib.pyplot as plt

    STATIC.mkdir(parents=True, exist_ok=True)
    for env_id in IDS:
        steps, frame, limits = fly(env_id)
        slug = env_id.lower()
        plt.imsave(STATIC / f"env_frame_{slug}.png", frame)
        traces(env_id, steps, limits, STATIC / f"episode_traces_{slug}.png")
        print(f"{env_id}: {len(steps)} steps, {steps[-1]['outcome']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
