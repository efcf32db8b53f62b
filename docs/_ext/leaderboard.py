"""The benchmark's leaderboard, generated from the committed evaluation results in ``docs/results/``.

Each ``docs/results/<name>.json`` is an ``agents.evaluate --out`` ``results.json`` without its
per-episode rows and trajectories (``python docs/_scripts/import_results.py``). This module turns one
into a Markdown table (policy, within limits with its 95 % interval, share of the ceiling and of the
held ceiling, the paired comparison with the passive tether, training cost), used by the Sphinx
extension (``tether_docs``) for the results page and by the README between its marker comments::

    python docs/_ext/leaderboard.py --check    # exit 1 if README.md's table is not the generated one
    python docs/_ext/leaderboard.py --write    # rewrite README.md's table
    python docs/_ext/leaderboard.py --plot docs/_static/leaderboard.png
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
RESULTS = DOCS / "results"
README = ROOT / "README.md"
START, END = "<!-- leaderboard:start -->", "<!-- leaderboard:end -->"
#: the results file the README's table comes from
README_RESULTS = "v1_nominal"

#: the settings in the order the results page shows them: file stem -> (tier, sensors)
SETTINGS = {
    "v1_nominal": ("nominal", "exact"),
    "v1_gram": ("gram", "exact"),
    "v1_nominal_flight": ("nominal", "flight-like"),
    "v1_gram_flight": ("gram", "flight-like"),
}

#: readable names of the policy specs
LABELS = {
    "passive": "passive tether (the paper's open-loop baseline)",
    "schedule:configs/policies/open_loop_v1_late_optimum.yaml": "late optimum (the best single open-loop schedule)",
    "schedule:configs/policies/open_loop_v1.yaml": "open_loop_v1 (single open-loop schedule)",
    "npc:configs/policies/npc_v1.yaml": "npc_v1 (predictor-corrector)",
    "npc:configs/policies/npc_select_v1.yaml": "npc_select_v1 (identify and select)",
    "npc:configs/policies/npc_select_v1_flight.yaml": "npc_select_v1_flight (identify and select, flight sigmas)",
    "scheduled:configs/policies/scheduled_v1.yaml": "scheduled_v1 (drag-scheduled table)",
    "ppo:agents/pretrained/ppo_rate_residual_v1_lagrangian_stack4": "PPO-Lagrangian, residual, 4-frame stack",
    "select:agents/pretrained/select_v1": "select_v1 (learned selector)",
    "select:agents/pretrained/select_v1_noisy": "select_v1_noisy (learned selector, trained with sensor noise)",
}


def _minutes(s: float) -> str:
    return f"{s / 60:.0f} min" if s >= 60 else f"{s:.0f} s"


def training_cost(spec: str, root: Path = ROOT) -> str:
    """What training the policy took, from its run folder (``agents/pretrained/<run>``): steps and
    wall time of a PPO run (``summary.json``), seeds flown and the fit time of a learned selector
    (``train_log.json``); "-" for a policy that is not trained."""
    kind, _, arg = spec.partition(":")
    run = root / arg if arg else None
    try:
        if kind == "ppo":
            s = json.loads((run / "summary.json").read_text())
            return f"{s['timesteps'] / 1e3:.0f}k steps, {_minutes(s['wall_time_s'])}"
        if kind == "select":
            s = json.loads((run / "train_log.json").read_text())
            lo, hi = s["train_seeds"]
            fit = s["wall_s"]["fit"] if isinstance(s["wall_s"], dict) else s["wall_s"]
            return f"{s['members']} schedules x {hi - lo} training seeds flown, fit {_minutes(fit)}"
    except (OSError, KeyError, TypeError, ValueError):
        return "-"
    return "-"


def label(spec: str, bold: bool = False) -> str:
    """The policy's name in a table (its spec in :func:`policies_table`)."""
    name = LABELS.get(spec) or f"`{spec}`"
    return f"**{name}**" if bold else name


def policies_table(results: Path = RESULTS) -> str:
    """Every policy of the results files: its name and the ``--policy`` spec that flies it."""
    specs: list[str] = []
    for name in all_tables(results):
        for p, s in load(name, results)["summaries"].items():
            if not s.get("ceiling") and p not in specs:
                specs.append(p)
    lines = ["| policy | `--policy` spec |", "|---|---|"]
    lines += [f"| {LABELS.get(p, '-')} | `{p}` |" for p in specs]
    return "\n".join(lines) + "\n"


def load(name: str, results: Path = RESULTS) -> dict:
    return json.loads((results / f"{name}.json").read_text())


def caption(res: dict) -> str:
    sn = res.get("sensor_noise")
    sensors = "exact sensors" if not sn else f"{sn['name']}-like sensor noise x {sn['level']:g}"
    lo, hi = res["seeds"]
    return (f"`{res['scenario']}`, `{res['dispersions']}` dispersions, {res['model']} model, {sensors}, "
            f"{res['episodes']} evaluation seeds ({lo}-{hi}).")


def table(res: dict, root: Path = ROOT) -> str:
    """The leaderboard of one results file: the ceilings first (what no policy can beat by more than
    the search misses), then the policies by their within-limits rate."""
    summ = res["summaries"]
    policies = [p for p, s in summ.items() if not s.get("ceiling")]
    base = policies[0] if policies else None
    head = ["policy", "within limits [95 % CI]", "share of ceiling", "share of held ceiling",
            f"vs {base}: +/- (p)", "training cost"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def share(s: dict, key: str, own: bool) -> str:
        if own:
            return "1.000"
        cs = s.get(key)
        return "-" if cs is None else f"{cs['share']:.3f}"

    def rate(s: dict) -> str:
        lo, hi = s["within_limits_ci95"]
        return f"{s['within_limits_rate']:.3f} [{lo:.3f}, {hi:.3f}]"

    for s in summ.values():
        if not s.get("ceiling"):
            continue
        held = bool(s.get("hold_until_s"))
        what = f"held ceiling (reel held to {s['hold_until_s']:g} s)" if held else "ceiling"
        lines.append(f"| *{what}* | {rate(s)} | {share(s, 'ceiling_share', not held)} | "
                     f"{share(s, 'held_ceiling_share', held)} | - | - |")
    for p in sorted(policies, key=lambda p: (-summ[p]["within_limits_rate"], policies.index(p))):
        s = summ[p]
        pv = s.get("paired")
        pcol = "-" if not pv else f"+{pv['wins']} / -{pv['losses']} ({pv['mcnemar_p']:.2g})"
        name = label(p, bold=p == base)
        lines.append(f"| {name} | {rate(s)} | {share(s, 'ceiling_share', False)} | "
                     f"{share(s, 'held_ceiling_share', False)} | {pcol} | {training_cost(p, root)} |")
    return "\n".join(lines) + "\n"


def all_tables(results: Path = RESULTS, root: Path = ROOT) -> dict[str, str]:
    """{file stem: its caption and table} for every results file, in :data:`SETTINGS`' order."""
    names = sorted((p.stem for p in results.glob("*.json")),
                   key=lambda n: (list(SETTINGS).index(n) if n in SETTINGS else len(SETTINGS), n))
    return {n: caption(load(n, results)) + "\n\n" + table(load(n, results), root) for n in names}


def readme_block(results: Path = RESULTS, root: Path = ROOT) -> str:
    """What the README holds between its markers."""
    res = load(README_RESULTS, results)
    return f"{START}\n{caption(res)}\n\n{table(res, root)}{END}"


def readme_current(text: str) -> str | None:
    i, j = text.find(START), text.find(END)
    return None if i < 0 or j < i else text[i: j + len(END)]


def plot(path: Path, results: Path = RESULTS) -> Path:
    """The leaderboard chart: each policy's within-limits rate with its 95 % interval, one panel per
    results file, the ceilings as vertical lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(all_tables(results))
    ncol = 2 if len(names) > 1 else 1
    nrow = (len(names) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(6.2 * ncol, 2.9 * nrow), sharex=True, squeeze=False)
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for ax, name in zip(axes.flat, names, strict=False):
        res = load(name, results)
        summ = res["summaries"]
        pols = [p for p, s in summ.items() if not s.get("ceiling")]
        pols.sort(key=lambda p: summ[p]["within_limits_rate"])
        rates = [summ[p]["within_limits_rate"] for p in pols]
        err = [[r - summ[p]["within_limits_ci95"][0] for p, r in zip(pols, rates, strict=True)],
               [summ[p]["within_limits_ci95"][1] - r for p, r in zip(pols, rates, strict=True)]]
        short = [LABELS.get(p, p).split(" (")[0] for p in pols]
        colors = ["0.65" if p == "passive" else "C0" for p in pols]
        ax.barh(range(len(pols)), rates, xerr=err, color=colors, capsize=3, height=0.6)
        for s in summ.values():
            if s.get("ceiling"):
                held = bool(s.get("hold_until_s"))
                ax.axvline(s["within_limits_rate"], color="C3" if held else "k", ls="--" if held else "-", lw=1.2,
                           label=f"{'held ceiling' if held else 'ceiling'} {s['within_limits_rate']:.3f}")
        tier, sensors = SETTINGS.get(name, (res["dispersions"], "?"))
        ax.set_title(f"{tier} tier, {sensors} sensors", fontsize=10)
        ax.set_yticks(range(len(pols)), short, fontsize=8)
        ax.set_xlim(0, 1)
        ax.grid(axis="x", alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    for ax in axes[-1]:
        ax.set_xlabel("within limits, share of 200 evaluation seeds (95 % interval)", fontsize=8)
    fig.suptitle("TetherAerocapture-v1 leaderboard (grey: the passive tether, the paper's open-loop baseline)",
                 fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python docs/_ext/leaderboard.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md's table is not the generated one")
    ap.add_argument("--write", action="store_true", help="rewrite README.md's table in place")
    ap.add_argument("--plot", metavar="PNG", help="write the leaderboard chart")
    args = ap.parse_args(argv)
    if args.plot:
        plot(Path(args.plot))
    want = readme_block()
    text = README.read_text(encoding="utf-8")
    have = readme_current(text)
    if args.write:
        if have is None:
            print(f"README.md has no {START} ... {END} block", file=sys.stderr)
            return 1
        README.write_text(text.replace(have, want), encoding="utf-8")
        return 0
    if args.check:
        if have != want:
            print("README.md's leaderboard differs from docs/results: run python docs/_ext/leaderboard.py --write",
                  file=sys.stderr)
            return 1
        return 0
    print(want)
    return 0


if __name__ == "__main__":
    sys.exit(main())
