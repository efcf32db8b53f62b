"""The held-out curves of the curriculum runs (python -m agents.train with
studies/curriculum/rate_residual_v1_lagrangian_stack4_curriculum.yaml), per tier, beside the shipped
stack4 agent's (its training curve on nominal; it never trained on gram, and its best model is
flown here on the same 64 held-out seeds of both tiers, ~20 s).

    python studies/curriculum/curves.py runs/curriculum/cur_s1 runs/curriculum/cur_s2 ...

Copies each run's evaluations.json here (evaluations_<run>.json) and writes curves.png.
"""

import json
import shutil
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent
SHIPPED = HERE.parents[1] / "agents/pretrained/ppo_rate_residual_v1_lagrangian_stack4/evaluations.json"


def shipped_heldout() -> dict:
    """The shipped stack4 agent's best model on the held-out check's 64 seeds, per tier."""
    import pickle

    import yaml
    from stable_baselines3 import PPO

    from agents.policies.residual import load_residual
    from agents.training.ppo import evaluate_vec

    run = SHIPPED.parent
    raw = yaml.safe_load((run / "config.yaml").read_text())
    env_id = next(k for k in raw if not k.startswith("_"))
    hp = raw[env_id]
    model = PPO.load(run / "best_model.zip", device="cpu")
    with open(run / "best_vecnormalize.pkl", "rb") as fh:
        vn = pickle.load(fh)
    res = load_residual(hp, run)
    seeds = range(int(hp["eval_seed_base"]), int(hp["eval_seed_base"]) + int(hp["n_eval_episodes"]))
    return {tier: evaluate_vec(model, vn, env_id, {**hp["env_kwargs"], "dispersions": tier}, seeds, res,
                               int(hp.get("frame_stack", 1)))["within_limits_rate"] for tier in ("nominal", "gram")}


def main(runs):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for run in map(Path, runs):
        hist = json.loads((run / "evaluations.json").read_text())
        shutil.copy(run / "evaluations.json", HERE / f"evaluations_{run.name}.json")
        t = [h["timesteps"] for h in hist]
        for ax, tier in zip(axes, ("nominal", "gram"), strict=True):
            ax.plot(t, [h["per_tier"][tier]["within_limits_rate"] for h in hist], marker="o", label=run.name)
    ship = json.loads(SHIPPED.read_text())
    axes[0].plot([h["timesteps"] for h in ship], [h["within_limits_rate"] for h in ship], "k--",
                 label="shipped stack4 (nominal only)")
    best = shipped_heldout()
    (HERE / "shipped_stack4_heldout.json").write_text(json.dumps(best) + "\n")
    for ax, tier in zip(axes, ("nominal", "gram"), strict=True):
        ax.axhline(best[tier], color="k", lw=0.8, ls=":", label=f"shipped stack4's best model: {best[tier]:.3f}")
        ax.axvline(150000, color="grey", lw=0.8, ls=":")
        ax.set_title(f"held-out within limits, {tier} (64 seeds 900000000+)")
        ax.set_xlabel("timesteps (gram joins at 150k)")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("within-limits rate")
    fig.tight_layout()
    fig.savefig(HERE / "curves.png", dpi=120)
    print(f"-> {HERE / 'curves.png'}")


if __name__ == "__main__":
    main(sys.argv[1:])
