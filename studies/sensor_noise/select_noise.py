"""How much of the learned selector survives sensor noise (a study; the environment has none).

    python studies/sensor_noise/select_noise.py --run agents/pretrained/select_v1 --config configs/select/select_v1.yaml
        [--levels 0 0.01 0.03 0.1 0.3 1] [--draws 5] [--out studies/sensor_noise]

Both selectors (identify-and-select and the learned one) read a noise-free record; a flight system
would not. This study adds white Gaussian noise to the 150 s record, per sample and per
measurement, ``level`` x a flight-like one-sigma (:data:`FLIGHT_SIGMAS`), and asks two questions
on the 200 evaluation seeds:

1. the shipped network, trained on clean records: on how many seeds is its pick within limits?
2. the same network retrained on noisy records (the training records with fresh noise at the same
   level, ``augment`` copies each, the config's seed): on how many, and on the clean records?

No episode is flown for the verdicts: every member's verdict on every evaluation seed with its draw
is already known (``studies/learned_select/library_bound_eval.json``, flown by
:func:`agents.policies.select_data.fly_dataset`), and the member flown after the pick does not depend on the
record, so a pick's verdict is that matrix's entry (at level 0 the count is the evaluation's, a
test). The records are flown once (held reel, 150 s a seed). The retraining needs the training
data's cache (``runs/select/<config>.npz``; ``agents.training.select`` flies it when absent, ~27 min).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

#: a flight-like one-sigma per measurement, per sample (SI): the environment's table
#: (``sensor_noise="flight"``; the reasons for each value are in tether_env/envs/sensors.py)
from tether_env.envs.sensors import FLIGHT_SIGMAS

LEVELS = (0.0, 0.01, 0.03, 0.1, 0.3, 1.0)
LIBRARY_MATRIX = Path("studies/learned_select/library_bound_eval.json")


def noisy(records: np.ndarray, keys, level: float, rng: np.random.Generator) -> np.ndarray:
    """``records`` (..., steps, keys) with white noise of ``level`` x :data:`FLIGHT_SIGMAS`."""
    sig = np.array([FLIGHT_SIGMAS[k] for k in keys]) * level
    return records + rng.standard_normal(records.shape) * sig


def picks(pol, records: np.ndarray) -> np.ndarray:
    """The member the policy's network picks for each record (the gate not applied)."""
    return np.array([pol.select(r) for r in records])


def study(run, config, levels=LEVELS, draws: int = 5, augment: int = 4, matrix=LIBRARY_MATRIX,
          progress: bool = True, retrain: bool = True) -> dict:
    from tqdm import tqdm

    from agents.evaluation.evaluate import eval_seeds
    from agents.policies.learned_select import LearnedSelect
    from agents.policies.select_data import held_records
    from agents.training.select import load_config, train

    pol = LearnedSelect.from_run(run)
    lib = json.loads(Path(matrix).read_text())
    seeds = eval_seeds(200)
    if lib["seeds"] != seeds:
        raise ValueError(f"{matrix}: its seeds are not the 200 evaluation seeds")
    feas = np.asarray(lib["feasible"], dtype=bool)
    if feas.shape[1] != len(pol.members):
        raise ValueError(f"{matrix}: {feas.shape[1]} members, the network scores {len(pol.members)}")
    cfg = load_config(config)
    import yaml

    from agents.common import find_beside

    lib_file = find_beside(cfg["_path"], cfg["library"])
    want = cfg.get("members")
    if want is None and lib_file is not None and lib_file.suffix in (".yaml", ".yml"):
        want = yaml.safe_load(lib_file.read_text()).get("members")
    if want is not None and list(want) != list(lib["members"]):
        raise ValueError(f"{matrix}: flown for the members {lib['members'][:5]}..., the config's library is another")
    recs = held_records(cfg["scenario"], cfg["dispersions"], seeds, cfg["sense_time_s"], cfg["model"])
    rows = []
    for level in tqdm(levels, desc="noise levels", disable=not progress):
        rng = np.random.default_rng(12345)
        shipped = [float(np.mean(feas[np.arange(len(seeds)), picks(pol, noisy(recs, pol.keys, level, rng))]))
                   for _ in range(draws if level > 0 else 1)]
        row = {"level": level, "shipped_mean": float(np.mean(shipped)), "shipped_draws": shipped}
        if level > 0 and retrain:
            import tempfile

            with tempfile.TemporaryDirectory() as tmp:
                c = dict(cfg)
                c["noise_augment"] = {"level": level, "copies": augment, "sigmas": FLIGHT_SIGMAS}
                train(c, Path(tmp), progress=False)
                retrained = LearnedSelect.from_run(tmp)
            rng = np.random.default_rng(12345)
            r = [float(np.mean(feas[np.arange(len(seeds)), picks(retrained, noisy(recs, pol.keys, level, rng))]))
                 for _ in range(draws)]
            clean = float(np.mean(feas[np.arange(len(seeds)), picks(retrained, recs)]))
            row.update(retrained_mean=float(np.mean(r)), retrained_draws=r, retrained_on_clean=clean)
        rows.append(row)
    return {"run": str(run), "config": str(config), "flight_sigmas": FLIGHT_SIGMAS, "draws": draws,
            "augment": augment, "library_bound": float(np.mean(feas.any(axis=1))), "rows": rows}


def npc_select_under_noise(n_seeds: int, level: float, flight_weights: bool, matrix=LIBRARY_MATRIX,
                           npc_file: str = "configs/policies/npc_select_v1.yaml") -> dict:
    """The identify-and-select fit (:mod:`agents.policies.npc_select`) on the first ``n_seeds`` evaluation
    seeds' records with the noise of ``level``: its picks' verdicts from the same matrix (its members
    are the matrix's), the gate not applied. ``flight_weights``: the fit weighs the residuals by the
    noise's own sigmas (the right weights for noisy data) instead of the file's ~1e-4 of each signal.
    ~7 CPU-s a seed."""
    from agents.evaluation.evaluate import eval_seeds
    from agents.policies.npc import NPC
    from agents.policies.select_data import held_records
    from tether_env.scenario import load_scenario

    pol = NPC.from_file(npc_file)
    if flight_weights:
        pol.m_sigma = np.array([FLIGHT_SIGMAS[k] for k in pol.m_keys])
    pol.fallback = None
    lib = json.loads(Path(matrix).read_text())
    seeds = eval_seeds(200)[:n_seeds]
    feas = np.asarray(lib["feasible"], dtype=bool)[:n_seeds]
    scn = load_scenario("control_benchmark_v1")
    recs = held_records("control_benchmark_v1", "nominal", seeds, 150.0)
    if level > 0:
        recs = noisy(recs, pol.m_keys, level, np.random.default_rng(12345))
    ok, misfit = [], []
    for i, r in enumerate(recs):
        pol.reset(scn)  # no fallback: the pick is never handed over
        pol.history = [list(x) for x in r]
        ok.append(bool(feas[i, pol.pick(r)]))
        misfit.append(pol.misfit_rms)
    return {"seeds": n_seeds, "level": level, "flight_weights": flight_weights, "within_limits": int(sum(ok)),
            "misfit_median": float(np.median(misfit)), "misfit_max": float(np.max(misfit))}


def plot(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = res["rows"]
    x = [max(r["level"], 3e-3) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 3.8))
    ax.semilogx(x, [r["shipped_mean"] for r in rows], "o-", label=f"{Path(res['run']).name} as shipped")
    rr = [r for r in rows if "retrained_mean" in r]
    ax.semilogx([r["level"] for r in rr], [r["retrained_mean"] for r in rr], "s-", label="retrained on noisy records")
    ax.axhline(res["library_bound"], color="k", ls="--", label="library bound")
    ax.set_xlabel("noise, x flight-like sigmas (leftmost point: none)")
    ax.set_ylabel("evaluation seeds within limits")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python studies/sensor_noise/select_noise.py", description=__doc__.split("\n")[0])
    ap.add_argument("--run", default="agents/pretrained/select_v1")
    ap.add_argument("--config", default="configs/select/select_v1.yaml")
    ap.add_argument("--levels", type=float, nargs="+", default=list(LEVELS))
    ap.add_argument("--draws", type=int, default=5, help="noise draws per level")
    ap.add_argument("--augment", type=int, default=4, help="noisy copies of each training record for the retraining")
    ap.add_argument("--out", default="studies/sensor_noise")
    ap.add_argument("--no-retrain", action="store_true", help="only the run's own network under noise")
    ap.add_argument("--name", default="noise_study", help="the output files' stem")
    ap.add_argument("--npc-select", type=int, default=0, metavar="N",
                    help="instead: the identify-and-select fit on the first N evaluation seeds at each level, "
                         "with the file's weights and with the noise's (~7 CPU-s a seed each)")
    a = ap.parse_args(argv)
    if any(not (lv >= 0.0) for lv in a.levels):
        ap.error(f"--levels: {a.levels} must be numbers >= 0")
    if a.draws < 1 or a.augment < 1:
        ap.error("--draws and --augment must be >= 1")
    if not 0 <= a.npc_select <= 200:
        ap.error(f"--npc-select: {a.npc_select} must be in [0, 200] (evaluation seeds with a flown library matrix)")
    try:
        return _run(a)
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _run(a) -> int:
    if a.npc_select:
        rows = [npc_select_under_noise(a.npc_select, lv, w) for lv in a.levels for w in (False, True)]
        for r in rows:
            print(f"npc_select, noise {r['level']:g} x flight sigmas, {'noise' if r['flight_weights'] else 'file'} "
                  f"weights: {r['within_limits']}/{r['seeds']} within limits (misfit median {r['misfit_median']:.3g})")
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "npc_select_noise.json").write_text(json.dumps(rows, indent=1))
        return 0
    res = study(a.run, a.config, a.levels, a.draws, a.augment, retrain=not a.no_retrain)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{a.name}.json").write_text(json.dumps(res, indent=1))
    plot(res, out / f"{a.name}.png")
    for r in res["rows"]:
        print(f"noise {r['level']:g} x flight sigmas: shipped {r['shipped_mean']:.3f}"
              + (f", retrained {r['retrained_mean']:.3f} (on clean records {r['retrained_on_clean']:.3f})"
               if "retrained_mean" in r else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
