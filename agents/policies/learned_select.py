"""``select:<run dir>``: the learned selector, identify-and-select amortised into a network.

The identify-and-select predictor-corrector (:mod:`agents.policies.npc_select`) holds the reel for 150 s,
fits the episode's draw to the measurements, flies 40 library schedules on the on-board model with
that draw and flies the best: 0.840 within limits on the evaluation seeds, at ~7 CPU-s an episode.
This policy learns the same map, from the 150 s measurement record straight to each member's
robust score (:func:`agents.policies.flyer.robust_score`: the smallest scaled margin, or the violation), so
that at run time the whole decision is one small network evaluation (microseconds, no on-board
simulation): it flies as lanes of the vector environment beside the cheap policies.

1. **Hold and listen** (t < ``sense_time_s``): the reel holds (every member does) and the policy
   records :data:`agents.policies.select_data.RECORD_KEYS` once per control step.
2. **Select** (at ``sense_time_s``): the features (the record every ``feature_every_s`` s, as a
   difference from the nominal draw's record, standardised as on the training set, projected on
   the training features' 16 leading principal components and whitened) go through the network
   (:class:`MLP`, trained by ``python -m agents.train_select``); the member with the lowest
   predicted score flies from then on, open loop.
3. **Out of distribution** (``max_record_residual``): the training tier's records lie on a thin
   manifold of the feature space (eight dispersed numbers make 90 features: the standardised
   training features' first 10 principal components leave an rms residual of at most ~0.007). A
   record off it (its residual beyond ``max_record_residual``: e.g. a Mars-GRAM profile, 0.12 and
   up, which no density scale of the training tier produces) is not one the network has learned,
   and the ``fallback`` policy (an npc file, fed every measurement and told the hold that was sent)
   flies on, as :mod:`agents.policies.npc_select`'s misfit gate does. A per-feature bound would not do: the
   Mars-GRAM records' features are no larger than the nominal ones, only inconsistent. Beside it
   (``max_input_ratio``) a bound on the network's whitened inputs against their training range:
   the residual gate sees the leading 10 components, the network 16, whose last ones are small and,
   whitened, large for a record the residual accepts.

A run directory (``agents/pretrained/select_v1``) holds ``model.npz`` (weights, the feature
standardisation, the members' knots, the nominal record) and ``config.yaml`` (the training
config, ``fallback`` and ``max_record_residual`` among it).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from agents.policies.flyer import KNOT_TIMES
from agents.policies.hold_pick import HoldThenPick
from tether_env.policies import Policy

MODEL_FILE = "model.npz"


class MLP:
    """A fully connected network in numpy (tanh hidden layers, linear output): the inference side of
    the torch model ``agents.training.select`` fits. ``layers``: [(W, b), ...], W of shape (in, out)."""

    def __init__(self, layers):
        self.layers = [(np.asarray(W, dtype=float), np.asarray(b, dtype=float)) for W, b in layers]
        for i, (W, b) in enumerate(self.layers):
            if W.ndim != 2 or b.shape != (W.shape[1],):
                raise ValueError(f"layer {i}: weights {W.shape} and bias {b.shape} do not fit")
            if i and W.shape[0] != self.layers[i - 1][0].shape[1]:
                raise ValueError(f"layer {i}: takes {W.shape[0]} inputs, the layer before gives "
                                 f"{self.layers[i - 1][0].shape[1]}")

    @property
    def n_in(self) -> int:
        return self.layers[0][0].shape[0]

    @property
    def n_out(self) -> int:
        return self.layers[-1][0].shape[1]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, dtype=float)
        for W, b in self.layers[:-1]:
            h = np.tanh(h @ W + b)
        W, b = self.layers[-1]
        return h @ W + b


def features(record: np.ndarray, nominal: np.ndarray, every: int, scale: np.ndarray) -> np.ndarray:
    """The raw feature vector of a held record (steps, keys): every ``every``-th step (the last one
    included), as a difference from the nominal draw's record, divided per key by ``scale`` (SI
    units made comparable before the standardisation); shape (..., n_points * keys)."""
    rec = np.asarray(record, dtype=float)
    if rec.shape[-2:] != nominal.shape:
        raise ValueError(f"features: a record of shape {rec.shape[-2:]} against a nominal record of {nominal.shape} "
                         "(another control step, sensing time or measurement list)")
    n = rec.shape[-2]
    idx = np.arange(n - 1, -1, -every)[::-1]
    return ((rec[..., idx, :] - nominal[idx, :]) / scale).reshape(*rec.shape[:-2], -1)


class LearnedSelect(HoldThenPick):
    """Hold, record, pick the member the network scores best at ``sense_time_s`` (module docstring)."""

    name = "select"
    batchable = True

    def __init__(self, net: MLP, members: np.ndarray, nominal_record: np.ndarray, record_keys, key_scale,
                 feature_mean, feature_std, feature_every: int, sense_time_s: float = 150.0,
                 vmax_m_s: float = 50.0, ood_basis=None, max_record_residual: float = math.inf,
                 fallback: Policy | None = None, input_basis=None, input_scale=None, input_abs_max=None,
                 max_input_ratio: float = math.inf):
        self.net = net
        self.members = np.asarray(members, dtype=float)  # (M, N_KNOTS), fractions of vmax at KNOT_TIMES
        if self.members.ndim != 2 or self.members.shape[1] != len(KNOT_TIMES):
            raise ValueError(f"members: expected shape (M, {len(KNOT_TIMES)}) knots, got {self.members.shape}")
        if net.n_out != len(self.members):
            raise ValueError(f"the network scores {net.n_out} members, the file holds {len(self.members)}")
        if not (isinstance(sense_time_s, (int, float)) and math.isfinite(sense_time_s) and 10.0 <= sense_time_s <= 400.0):
            raise ValueError(f"sense_time_s: {sense_time_s!r} must be a number in [10, 400] s")
        # held through the first knot at or after sense_time_s (the flown ramp starts at the knot before)
        k = int(np.searchsorted(KNOT_TIMES, sense_time_s - 1e-9, side="left")) + 1
        if np.any(self.members[:, :k] != 0.0):
            raise ValueError(f"members: every member must hold (0 m/s) at the knots through the first at or after "
                             f"sense_time_s ({sense_time_s:g} s)")
        from tether_env.policies import MEASUREMENTS

        bad = [k for k in record_keys if str(k) not in MEASUREMENTS]
        if bad:
            raise ValueError(f"record_keys: {bad[0]!r} is not a measurement; allowed: {', '.join(MEASUREMENTS[1:])}")
        if isinstance(feature_every, bool) or int(feature_every) < 1:
            raise ValueError(f"feature_every: {feature_every!r} must be an integer >= 1 (control steps)")
        self.nominal = np.asarray(nominal_record, dtype=float)
        self.keys = tuple(str(k) for k in record_keys)
        self.key_scale = np.asarray(key_scale, dtype=float)
        self.mean = np.asarray(feature_mean, dtype=float)
        self.std = np.asarray(feature_std, dtype=float)
        self.every = int(feature_every)
        if self.nominal.ndim != 2 or self.nominal.shape[1] != len(self.keys):
            raise ValueError(f"nominal record: shape {self.nominal.shape} for {len(self.keys)} keys")
        if self.key_scale.shape != (len(self.keys),) or not np.all(self.key_scale > 0):
            raise ValueError(f"key_scale: shape {self.key_scale.shape}, expected {len(self.keys)} positive numbers")
        n_feat = len(self.mean)
        n_points = len(range(self.nominal.shape[0] - 1, -1, -self.every))
        if n_feat != n_points * len(self.keys):
            raise ValueError(f"feature standardisation: {n_feat} features, the record gives {n_points} points x "
                             f"{len(self.keys)} measurements")
        if input_basis is None:
            self.in_basis, self.in_scale = None, None
            if n_feat != net.n_in:
                raise ValueError(f"feature standardisation: {n_feat} features for {net.n_in} inputs")
        else:
            self.in_basis, self.in_scale = np.asarray(input_basis, dtype=float), np.asarray(input_scale, dtype=float)
            if self.in_basis.shape != (net.n_in, n_feat) or self.in_scale.shape != (net.n_in,):
                raise ValueError(f"input_basis: shape {self.in_basis.shape} (scale {self.in_scale.shape}) for "
                                 f"{n_feat} features and {net.n_in} inputs")
        if self.std.shape != (n_feat,):
            raise ValueError(f"feature standardisation: {self.mean.shape} / {self.std.shape}")
        self.basis = np.zeros((0, n_feat)) if ood_basis is None else np.asarray(ood_basis, dtype=float)
        if self.basis.ndim != 2 or self.basis.shape[1] != n_feat:
            raise ValueError(f"ood_basis: shape {self.basis.shape} for {n_feat} features")
        if (isinstance(max_record_residual, bool) or not isinstance(max_record_residual, (int, float))
                or not max_record_residual > 0):
            raise ValueError(f"max_record_residual: {max_record_residual!r} must be a number > 0 "
                             "(inf or null: always trust the network)")
        self.in_abs_max = None if input_abs_max is None else np.asarray(input_abs_max, dtype=float)
        if self.in_abs_max is not None and self.in_abs_max.shape != (net.n_in,):
            raise ValueError(f"input_abs_max: shape {self.in_abs_max.shape} for {net.n_in} inputs")
        if isinstance(max_input_ratio, bool) or not isinstance(max_input_ratio, (int, float)) or not max_input_ratio > 0:
            raise ValueError(f"max_input_ratio: {max_input_ratio!r} must be a number > 0 (inf or null: no bound)")
        if math.isfinite(max_input_ratio) and self.in_abs_max is None:
            raise ValueError("max_input_ratio: the model file holds no input_abs_max (retrain with agents.train_select)")
        if (math.isfinite(max_record_residual) or math.isfinite(max_input_ratio)) and fallback is None:
            raise ValueError("max_record_residual / max_input_ratio: a gate needs a fallback policy to hand over to")
        self.max_input_ratio = float(max_input_ratio)
        if fallback is not None and fallback.mode != "rate":
            raise ValueError(f"fallback: {fallback.name} commands mode {fallback.mode!r}; a rate policy is needed")
        self.sense_t = float(sense_time_s)
        self.vmax = float(vmax_m_s)
        self.max_residual = float(max_record_residual)
        self.fallback = fallback
        self.member = -1

    # --- file ------------------------------------------------------------------------------------
    @classmethod
    def from_run(cls, run) -> LearnedSelect:
        """From a run directory of ``agents.training.select`` (its ``model.npz`` and ``config.yaml``)."""
        import yaml

        from agents.common import find_beside

        run = Path(run)
        if run.is_file():
            run = run.parent
        path = run / MODEL_FILE
        if not path.is_file():
            raise ValueError(f"select:{run}: no {MODEL_FILE}; expected a run directory of agents.training.select")
        cfg_path = run / "config.yaml"
        if not cfg_path.is_file():
            raise ValueError(f"select:{run}: no config.yaml (its gate and fallback); expected a run directory of "
                             "agents.training.select")
        cfg = yaml.safe_load(cfg_path.read_text())
        if not isinstance(cfg, dict):
            raise ValueError(f"{cfg_path}: expected a mapping")
        d = np.load(path)
        try:
            n_layers = int(d["n_layers"])
            net = MLP([(d[f"W{i}"], d[f"b{i}"]) for i in range(n_layers)])
            need = ("members", "nominal_record", "record_keys", "key_scale", "feature_mean", "feature_std",
                    "feature_every", "sense_time_s", "vmax_m_s")
            missing = [k for k in need if k not in d.files]
            if missing:
                raise KeyError(missing[0])
        except KeyError as exc:
            raise ValueError(f"select:{run}: {MODEL_FILE} lacks {exc.args[0]!r}; retrain with agents.train_select") from None
        fallback = None
        fb = cfg.get("fallback")
        if fb is not None:
            from agents.policies.npc import NPC

            fb_path = find_beside(cfg_path, fb)
            if fb_path is None:
                raise ValueError(f"{cfg_path}: fallback {fb!r}: no such file")
            fallback = NPC.from_file(fb_path)
        max_r = cfg.get("max_record_residual", math.inf)
        max_in = cfg.get("max_input_ratio", math.inf)
        try:
            pol = cls(net, d["members"], d["nominal_record"], d["record_keys"], d["key_scale"], d["feature_mean"],
                      d["feature_std"], int(d["feature_every"]), float(d["sense_time_s"]), float(d["vmax_m_s"]),
                      d["ood_basis"] if "ood_basis" in d else None, math.inf if max_r is None else max_r, fallback,
                      d["input_basis"] if "input_basis" in d else None, d["input_scale"] if "input_scale" in d else None,
                      d["input_abs_max"] if "input_abs_max" in d else None, math.inf if max_in is None else max_in)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"select:{run}: {exc}") from None
        pol.name = f"select:{run.name}"
        return pol

    # --- the policy ----------------------------------------------------------------------------
    def reset(self, scenario) -> None:
        self.reset_hold(scenario)
        self.scores = None
        self.record_residual = math.nan
        self.input_ratio = math.nan

    def standardised(self, record: np.ndarray) -> np.ndarray:
        """The network's input for a held record (steps, keys)."""
        return (features(record, self.nominal, self.every, self.key_scale) - self.mean) / self.std

    def select(self, record: np.ndarray) -> int:
        """The member the network scores lowest for ``record`` (also sets ``scores`` and
        ``record_residual``, the rms of the standardised features off the training records' principal
        subspace)."""
        if record.shape != self.nominal.shape:
            raise ValueError(f"{self.name}: a record of {record.shape[0]} steps where the network was trained on "
                             f"{self.nominal.shape[0]} (another control step, or sense_time_s)")
        x = self.standardised(record)
        if not np.all(np.isfinite(x)):  # a measurement the network was trained on is missing here
            bad = [k for j, k in enumerate(self.keys) if not np.all(np.isfinite(record[:, j]))]
            raise ValueError(f"{self.name}: the record's {', '.join(bad)} is not finite (e.g. the temperature "
                             "without the thermal model); the network was trained on it")
        self.record_residual = float(np.sqrt(np.mean((x - (x @ self.basis.T) @ self.basis) ** 2)))
        # the network's inputs: the leading principal components of the training features, whitened
        u = x if self.in_basis is None else (self.in_basis @ x) / self.in_scale
        # how far outside the training inputs' range (per input: |u| over the training maximum)
        self.input_ratio = float(np.max(np.abs(u) / self.in_abs_max)) if self.in_abs_max is not None else math.nan
        self.scores = self.net(u)
        return int(np.argmin(self.scores))

    # HoldThenPick (agents.policies.hold_pick): hold and record until sense_time_s, then pick or hand over
    @property
    def pick_time_s(self) -> float:
        return self.sense_t

    @property
    def record_keys(self) -> tuple:
        return self.keys

    def pick(self, record: np.ndarray) -> int | None:
        """The network's member for ``record``; None where the record is out of distribution (either
        gate) and a fallback is there to fly."""
        member = self.select(record)
        out = self.record_residual > self.max_residual or self.input_ratio > self.max_input_ratio
        return None if out and self._fb is not None else member

    def member_command(self, t: float) -> float:
        # the member as the training data's flyer flew it (agents.policies.flyer.BatchFlyer)
        return float(np.interp(t, KNOT_TIMES, self.members[self.member])) * self.vmax
