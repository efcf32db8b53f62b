"""Train the learned selector (:mod:`agents.policies.learned_select`) on training seeds.

    python -m agents.train_select --config configs/select/select_v1.yaml --out agents/pretrained/select_v1
        [--seed S] [--data FILE.npz] [--no-progress]

1. **Data** (:func:`agents.policies.select_data.fly_dataset`): every library member flown on each training
   seed with its draw (the seeds of ``train_seeds`` and ``val_seeds``, all below the evaluation
   seeds), and each seed's held record to ``sense_time_s``; cached in ``--data`` (default
   ``runs/select/<config name>.npz``), resumed where a run stopped. This is the cost: ~3 s a seed
   for 40 members on 2 cores.
2. **Fit**: a tanh MLP (torch, Adam, ``hidden`` units) from the standardised features (the record
   every ``feature_every_s`` s, less the nominal draw's record, projected on the training
   features' ``input_components`` leading principal components and whitened: eight dispersed
   numbers make the 90 features, and the network learns the pick from those directions far better
   than from all 90, 0.83 against 0.75 of the validation seeds in a study on 220 training
   seeds) to every member's robust score,
   clipped to ``score_clip`` (what matters is the order near the limits, not how far past them a
   member fails), mean squared error, weight decay.
3. **Held-out curve**: after each epoch, the validation seeds' *selection rate*: the share of
   ``val_seeds`` on which the member the network picks is within every limit (read off the flown
   data, no re-flight); the epoch with the best rate is kept (ties: the lower validation loss).

The run directory: ``model.npz`` (what :class:`~agents.policies.learned_select.LearnedSelect` loads),
``config.yaml`` (the config with its seed), ``train_log.json`` (the curve and the data's bounds:
the library's own best per seed), ``curve.png``, ``command.txt``, ``git_commit.txt``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from agents.common import find_beside, finite, show
from agents.policies.learned_select import MODEL_FILE, features
from agents.policies.select_data import RECORD_KEYS, fly_dataset, held_records, member_knots
from tether_env.resources import portable_name

CONFIG_KEYS = ("scenario", "dispersions", "model", "library", "members", "sense_time_s", "train_seeds", "val_seeds",
               "feature_every_s", "hidden", "epochs", "learning_rate", "weight_decay", "batch_size", "score_clip",
               "input_components", "fallback", "ood_components", "max_record_residual", "max_input_ratio",
               "seed", "noise_augment")
#: the records' per-key scale (SI) before the standardisation: agents.policies.npc_select's measurement weights
KEY_SCALE = {"specific_energy_J_kg": 0.05, "probe_altitude_m": 1.0, "tension_reel_N": 0.5, "temperature_max_K": 0.05,
             "cm_radius_m": 1.0, "radial_velocity_m_s": 0.01}


def _range(cfg: dict, key: str, path) -> list[int]:
    v = cfg.get(key)
    if (not isinstance(v, list) or len(v) != 2 or any(isinstance(x, bool) or not isinstance(x, int) for x in v)
            or not 0 <= v[0] < v[1] < 1_000_000_000):
        raise ValueError(f"{path}: {key} must be [first, end) training seeds, 0 <= first < end < 1e9 "
                         f"(below the evaluation seeds), got {v!r}")
    return list(range(v[0], v[1]))


def load_config(path) -> dict:
    """The training config (module docstring), checked: ValueError naming the file and the key."""
    from agents.training.schema import read_yaml

    path = Path(path)
    cfg = read_yaml(path)
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: expected a mapping of {', '.join(CONFIG_KEYS)}")
    bad = [k for k in cfg if k not in CONFIG_KEYS]
    if bad:
        raise ValueError(f"{path}: unknown key {show(bad[0])}; allowed: {', '.join(CONFIG_KEYS)}")
    for key in ("scenario", "library", "train_seeds", "val_seeds"):
        if key not in cfg:
            raise ValueError(f"{path}: missing key {key!r}")
    _scenario_and_model(cfg, path)
    tr, va = _range(cfg, "train_seeds", path), _range(cfg, "val_seeds", path)
    if set(tr) & set(va):
        raise ValueError(f"{path}: train_seeds and val_seeds overlap")
    out = {"dispersions": "nominal", "model": "lumped", "sense_time_s": 150.0, "feature_every_s": 10, "hidden": [128, 128],
           "epochs": 400, "learning_rate": 1e-3, "weight_decay": 1e-4, "batch_size": 64, "score_clip": [-1.5, 2.0],
           "input_components": 16, "fallback": None, "ood_components": 10, "max_record_residual": None,
           "max_input_ratio": None, "seed": 1, **cfg}
    for key, lo, hi in (("sense_time_s", 10.0, 400.0), ("learning_rate", 1e-6, 1.0), ("weight_decay", 0.0, 1.0)):
        v = out[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (finite(v) and lo <= v <= hi):
            raise ValueError(f"{path}: {key}: {show(v)} must be a number in [{lo:g}, {hi:g}]")
    for key, lo, hi in (("feature_every_s", 1, 400), ("epochs", 1, 100_000), ("batch_size", 1, 100_000),
                        ("seed", 0, 2**31 - 1), ("ood_components", 0, 4096), ("input_components", 0, 4096)):
        v = out[key]
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ValueError(f"{path}: {key}: {show(v)} must be an integer in [{lo}, {hi}]")
    h = out["hidden"]
    if not isinstance(h, list) or not h or any(isinstance(x, bool) or not isinstance(x, int) or not 1 <= x <= 4096 for x in h):
        raise ValueError(f"{path}: hidden: {show(h)} must be a non-empty list of layer widths in [1, 4096]")
    c = out["score_clip"]
    if (not isinstance(c, list) or len(c) != 2 or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in c)
            or not (finite(c[0]) and finite(c[1]) and c[0] < c[1])):
        raise ValueError(f"{path}: score_clip: {show(c)} must be [low, high], finite numbers with low < high")
    for key in ("max_record_residual", "max_input_ratio"):
        z = out[key]
        if z is not None and (isinstance(z, bool) or not isinstance(z, (int, float)) or not (finite(z) and z > 0)):
            raise ValueError(f"{path}: {key}: {show(z)} must be a finite number > 0 (or null: always trust the network)")
    gated = out["max_record_residual"] is not None or out["max_input_ratio"] is not None
    if gated and out["fallback"] is None:
        raise ValueError(f"{path}: max_record_residual / max_input_ratio: a gate needs a fallback (an npc file)")
    if out["fallback"] is not None:
        if not isinstance(out["fallback"], str) or find_beside(path, out["fallback"]) is None:
            raise ValueError(f"{path}: fallback {show(out['fallback'])}: no such file")
    na = out.get("noise_augment")
    if na is not None:
        shape_ok = (isinstance(na, dict) and set(na) == {"level", "copies", "sigmas"} and isinstance(na["sigmas"], dict)
                    and set(na["sigmas"]) == set(RECORD_KEYS))
        if not shape_ok:
            raise ValueError(f"{path}: noise_augment: expected {{level, copies, sigmas: {{{', '.join(RECORD_KEYS)}}}}}")
        nums = [na["level"], *na["sigmas"].values()]
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) or not (finite(v) and v >= 0) for v in nums):
            raise ValueError(f"{path}: noise_augment: level and sigmas must be finite numbers >= 0")
        if isinstance(na["copies"], bool) or not isinstance(na["copies"], int) or not 1 <= na["copies"] <= 100:
            raise ValueError(f"{path}: noise_augment: copies: {show(na['copies'])} must be an integer in [1, 100]")
    out["_train"], out["_val"], out["_path"] = tr, va, path
    return out


def _scenario_and_model(cfg: dict, path) -> None:
    """The scenario, dispersion set and model the data is flown on exist (before anything is flown)."""
    from agents.common import model_choices
    from tether_env import dispersions as disp
    from tether_env.scenario import load_scenario

    scn = cfg["scenario"]
    if not isinstance(scn, str) or not scn.strip():
        raise ValueError(f"{path}: scenario: {show(scn)} is not a scenario name or file")
    try:
        load_scenario(scn)
    except Exception as exc:  # noqa: BLE001 - whatever the scenario loader refuses, one line naming it
        raise ValueError(f"{path}: scenario: {show(scn)}: {' '.join(str(exc).split())}") from None
    d = cfg.get("dispersions", "nominal")
    if not isinstance(d, str) or d not in disp.names():
        raise ValueError(f"{path}: dispersions: {show(d)} is not one of {', '.join(disp.names())}")
    m = cfg.get("model", "lumped")
    if not isinstance(m, str) or m not in model_choices():
        raise ValueError(f"{path}: model: {show(m)} is not one of {', '.join(model_choices())}")
    lib = cfg["library"]
    if not isinstance(lib, str) or not lib.strip():
        raise ValueError(f"{path}: library: {show(lib)} is not a file name")


def library_members(cfg: dict) -> list:
    """The members of the config's ``library``: an ``npc`` identify_select file (its library and
    members) or a JSON file with a ``family`` list (``members``: the indices, default all)."""
    from agents.common import find_beside

    path = cfg["_path"]
    lib = find_beside(path, cfg["library"])
    if lib is None:
        raise ValueError(f"{path}: library {cfg['library']!r}: no such file")
    members = cfg.get("members")
    if lib.suffix in (".yaml", ".yml"):
        from agents.training.schema import read_yaml

        raw = read_yaml(lib, "library")
        inner = find_beside(lib, raw["library"]) if isinstance(raw, dict) and "library" in raw else None
        if inner is None:
            raise ValueError(f"{path}: library {lib}: an npc identify_select file naming an existing 'library' is needed")
        members = raw.get("members") if members is None else members
        lib = inner
    try:
        family = json.loads(Path(lib).read_text())["family"]
        if not isinstance(family, list) or not family:
            raise TypeError
    except (ValueError, KeyError, TypeError, OSError):
        raise ValueError(f"{path}: library {lib}: expected JSON with a non-empty 'family' list of member schedules") from None
    members = list(range(len(family))) if members is None else members
    if (not isinstance(members, list) or not members
            or any(isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(family) for i in members)):
        raise ValueError(f"{path}: members must be a non-empty list of indices in [0, {len(family) - 1}]")
    return [family[i] for i in members]


def _fit(X, Y, F_val, X_val, Y_val, hidden, epochs, lr, wd, batch, seed, progress=True):
    """Fit the MLP; returns (the best epoch's layers [(W, b)], the curve)."""
    import torch
    from tqdm import tqdm

    torch.manual_seed(seed)
    g = torch.Generator().manual_seed(seed)
    dims = [X.shape[1], *hidden, Y.shape[1]]
    mods = []
    for i in range(len(dims) - 1):
        mods.append(torch.nn.Linear(dims[i], dims[i + 1]))
        if i < len(dims) - 2:
            mods.append(torch.nn.Tanh())
    net = torch.nn.Sequential(*mods).double()
    opt = torch.optim.Adam(net.parameters(), lr=lr, weight_decay=wd)
    Xt, Yt = torch.from_numpy(X), torch.from_numpy(Y)
    Xv, Yv = torch.from_numpy(X_val), torch.from_numpy(Y_val)
    curve, best, best_key = [], None, None
    for ep in tqdm(range(epochs), desc="epochs", disable=not progress):
        net.train()
        perm = torch.randperm(len(Xt), generator=g)
        loss_sum = 0.0
        for j in range(0, len(Xt), batch):
            b = perm[j:j + batch]
            opt.zero_grad()
            loss = torch.mean((net(Xt[b]) - Yt[b]) ** 2)
            loss.backward()
            opt.step()
            loss_sum += float(loss.detach()) * len(b)
        net.eval()
        with torch.no_grad():
            pv = net(Xv)
            val_loss = float(torch.mean((pv - Yv) ** 2))
        pick = np.argmin(pv.numpy(), axis=1)
        rate = float(np.mean(F_val[np.arange(len(pick)), pick]))
        curve.append({"epoch": ep + 1, "train_loss": loss_sum / len(Xt), "val_loss": val_loss, "val_selection_rate": rate})
        key = (rate, -val_loss)
        if best_key is None or key > best_key:
            best_key = key
            best = [(m.weight.detach().numpy().T.copy(), m.bias.detach().numpy().copy())
                    for m in net if isinstance(m, torch.nn.Linear)]
    return best, curve


def train(cfg: dict, out: Path, data_path: Path | None = None, progress: bool = True) -> dict:
    """The whole run (module docstring); returns the train log."""
    t0 = time.perf_counter()
    members = library_members(cfg)
    seeds = sorted(set(cfg["_val"]) | set(cfg["_train"]))
    name = Path(cfg["_path"]).stem
    data_path = Path(data_path) if data_path is not None else Path("runs/select") / f"{name}.npz"
    data_path.parent.mkdir(parents=True, exist_ok=True)
    data = fly_dataset(cfg["scenario"], cfg["dispersions"], members, seeds, data_path, cfg["sense_time_s"],
                       cfg["model"], progress=progress)
    t_data = time.perf_counter() - t0
    from agents.policies.flyer import BatchFlyer

    vmax = BatchFlyer(cfg["scenario"], "none", cfg["model"]).cfg.command_range[1]
    knots = np.array([member_knots(m, vmax) for m in members])
    nominal = held_records(cfg["scenario"], "none", [0], cfg["sense_time_s"], cfg["model"])[0]
    ctrl_dt = cfg["sense_time_s"] / nominal.shape[0]
    every = max(1, int(round(cfg["feature_every_s"] / ctrl_dt)))
    scale = np.array([KEY_SCALE[k] for k in RECORD_KEYS])
    pos = {int(s): i for i, s in enumerate(data["seeds"])}
    tr = np.array([pos[s] for s in cfg["_train"]])
    va = np.array([pos[s] for s in cfg["_val"]])
    F_all = features(data["records"], nominal, every, scale)
    ok = np.all(np.isfinite(F_all), axis=1)
    if not ok[np.concatenate([tr, va])].all():
        bad = int((~ok[np.concatenate([tr, va])]).sum())
        raise ValueError(f"{cfg['_path']}: {bad} seeds' records are not finite (an impact before the sensing time, "
                         "or a measurement the model does not make, e.g. the temperature without the thermal model)")
    va_fit = va
    Y = np.clip(data["score"], *cfg["score_clip"])
    feas = data["feasible"].astype(bool)
    bound_tr, bound_va = tr, va  # the library's bounds: over the seeds, whatever the noise
    aug = cfg.get("noise_augment")
    if aug:  # a study's option (agents.select_noise): train and validate on records with white noise
        rng = np.random.default_rng(cfg["seed"])
        sig = np.array([aug["sigmas"][k] for k in RECORD_KEYS]) * float(aug["level"])
        recs = data["records"]
        r_tr = np.concatenate([recs[tr] + rng.standard_normal(recs[tr].shape) * sig for _ in range(int(aug["copies"]))])
        r_va = recs[va_fit] + rng.standard_normal(recs[va_fit].shape) * sig
        F_all = np.concatenate([features(r_tr, nominal, every, scale), features(r_va, nominal, every, scale)])
        Y = np.concatenate([np.tile(Y[tr], (int(aug["copies"]), 1)), Y[va_fit]])
        feas = np.concatenate([np.tile(feas[tr], (int(aug["copies"]), 1)), feas[va_fit]])
        tr, va_fit = np.arange(len(r_tr)), len(r_tr) + np.arange(len(r_va))
        bound = data["feasible"].astype(bool)
    else:
        bound = feas
    mean, std = F_all[tr].mean(axis=0), F_all[tr].std(axis=0) + 1e-9
    Z = (F_all - mean) / std
    # the training records' principal subspace: the out-of-distribution gate's reference
    _, sv, Vt = np.linalg.svd(Z[tr], full_matrices=False)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    for key in ("ood_components", "input_components"):
        if cfg[key] > rank:
            raise ValueError(f"{cfg['_path']}: {key}: {cfg[key]} principal components, but the training features have "
                             f"rank {rank} (the training records, noisy copies included)")
    basis = Vt[:cfg["ood_components"]]
    # the network's inputs: the leading principal components, whitened (0: the features themselves)
    k_in = cfg["input_components"]
    if k_in:
        in_basis = Vt[:k_in]
        in_scale = (Z[tr] @ in_basis.T).std(axis=0)
        X = (Z @ in_basis.T) / in_scale
    else:
        X = Z

    def residual(idx):
        x = Z[idx]
        return np.sqrt(np.mean((x - (x @ basis.T) @ basis) ** 2, axis=1))

    layers, curve = _fit(X[tr], Y[tr], feas[va_fit], X[va_fit], Y[va_fit], cfg["hidden"], cfg["epochs"],
                         cfg["learning_rate"], cfg["weight_decay"], cfg["batch_size"], cfg["seed"], progress)
    t_fit = time.perf_counter() - t0 - t_data
    out.mkdir(parents=True, exist_ok=True)
    arrays = {f"W{i}": W for i, (W, _) in enumerate(layers)} | {f"b{i}": b for i, (_, b) in enumerate(layers)}
    np.savez(out / MODEL_FILE, n_layers=len(layers), members=knots, nominal_record=nominal,
             record_keys=np.array(RECORD_KEYS), key_scale=scale, feature_mean=mean, feature_std=std,
             feature_every=every, sense_time_s=cfg["sense_time_s"], vmax_m_s=vmax, ood_basis=basis,
             input_abs_max=np.abs(X[tr]).max(axis=0),
             **({"input_basis": in_basis, "input_scale": in_scale} if k_in else {}), **arrays)
    best = max(curve, key=lambda c: (c["val_selection_rate"], -c["val_loss"]))
    # what the data itself allows: some member within limits (the library's bound), the best single member
    bound = {"val_library_bound": float(np.mean(bound[bound_va].any(axis=1))),
             "train_library_bound": float(np.mean(bound[bound_tr].any(axis=1))),
             "val_best_single_member": float(np.max(bound[bound_va].mean(axis=0))),
             "val_nominal_train_best_member": float(np.mean(bound[bound_va, int(np.argmax(bound[bound_tr].mean(axis=0)))]))}
    log = {"best_epoch": best["epoch"], "val_selection_rate": best["val_selection_rate"], **bound,
           "train_seeds": [cfg["_train"][0], cfg["_train"][-1] + 1], "val_seeds": [cfg["_val"][0], cfg["_val"][-1] + 1],
           "members": len(members), "features": int(Z.shape[1]), "data": str(data_path),
           "record_residual_max": {"train": float(residual(tr).max()), "val": float(residual(va_fit).max())},
           "wall_s": {"data": t_data, "fit": t_fit, "total": time.perf_counter() - t0}, "curve": curve}
    (out / "train_log.json").write_text(json.dumps(log, indent=1))
    keep = {k: v for k, v in cfg.items() if not k.startswith("_")}
    for key in ("library", "fallback"):  # the run names the files it was made with wherever it is read
        if keep.get(key) is not None:
            keep[key] = portable_name(find_beside(cfg["_path"], keep[key]))
    (out / "config.yaml").write_text(yaml.safe_dump(keep, sort_keys=False))
    (out / "command.txt").write_text(shlex.join([sys.executable, "-m", "agents.train_select", *sys.argv[1:]]) + "\n")
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    (out / "git_commit.txt").write_text(commit + "\n")
    _plot(curve, bound, out / "curve.png")
    return log


def _plot(curve, bound, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = [c["epoch"] for c in curve]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    a.plot(ep, [c["train_loss"] for c in curve], label="train")
    a.plot(ep, [c["val_loss"] for c in curve], label="validation")
    a.set_yscale("log")
    a.set_xlabel("epoch")
    a.set_ylabel("MSE of the clipped robust score")
    a.legend()
    b.plot(ep, [c["val_selection_rate"] for c in curve], label="network's pick")
    b.axhline(bound["val_library_bound"], color="k", ls="--", label="library bound (some member)")
    b.axhline(bound["val_nominal_train_best_member"], color="grey", ls=":", label="best single member (train)")
    b.set_xlabel("epoch")
    b.set_ylabel("validation seeds within limits")
    b.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (--help: the flags)\n")


def build_parser() -> argparse.ArgumentParser:
    """The command's argument parser (the CLI reference is generated from it)."""
    ap = _Parser(prog="python -m agents.train_select", description=__doc__.split("\n")[0])
    ap.add_argument("--config", required=True, help="training config (YAML; configs/select/)")
    ap.add_argument("--out", required=True, help="run directory to write")
    ap.add_argument("--seed", type=int, default=None, help="the network's initialisation and batching seed")
    ap.add_argument("--data", default=None, help="the flown data's cache (.npz; default runs/select/<config>.npz)")
    ap.add_argument("--no-progress", action="store_true")
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    try:
        cfg = load_config(a.config)
        if a.seed is not None:
            if a.seed < 0:
                raise ValueError(f"--seed: {a.seed} must be >= 0")
            cfg["seed"] = a.seed
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        log = train(cfg, Path(a.out), a.data, progress=not a.no_progress)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"best epoch {log['best_epoch']}: validation seeds within limits {log['val_selection_rate']:.3f} "
          f"(library bound {log['val_library_bound']:.3f}, best single member {log['val_nominal_train_best_member']:.3f}); "
          f"data {log['wall_s']['data']:.0f} s, fit {log['wall_s']['fit']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
