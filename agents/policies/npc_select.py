"""``npc`` with ``method: identify_select``: a predictor-corrector that first *identifies* the
episode's draw from what the spacecraft measured, then *predicts* every schedule of a library on
the on-board model with that draw and flies the best (rate mode).

Why this shape (measured on training seeds): the per-seed optima are narrow (the
optimum of the nearest other draw flies 38-42 of 60 seeds), so no reading of the density alone
maps to a schedule; but a library of 120 schedules holds one within limits for 51 of 60 seeds
without the seed's own optimum, and the lumped model started from the right state with the right
density and drag coefficients predicts 99 % of the library's verdicts. What was missing was the
state and the draw; both are in the first 150 s of measurements.

1. **Hold and listen** (t < ``identify_time_s``, 150 s): the reel holds (every library member
   does), and the policy records the measured specific energy, probe altitude, load-cell tension,
   hottest temperature, centre-of-mass radius and radial velocity once per control step.
2. **Identify** (at ``identify_time_s``): a batch least-squares fit of the dispersed scenario keys
   (``keys``: density scale, entry radius, libration phase and rate, the three drag coefficients,
   emissivity) to that record, the classic batch orbit determination: Gauss-Newton on the residuals
   weighted by ``measurement_sigmas``, with the dispersion widths as the Gaussian prior (a MAP
   estimate; the widths come from the scenario's own dispersion table, so the prior is the one the
   draw comes from). The model is the on-board copy of the simulator (the lumped tether of the
   environment's scenario, no dispersions), flown in lanes of a vector environment: one lane at the
   current estimate and one per key displaced by ``fd_step_z`` prior sigmas (the finite-difference
   Jacobian), ``iterations`` times.
3. **Predict and select**: every library member is flown from t = 0 on the on-board model with the
   identified draw to the end of the episode, and the member with the best robust score (the per-seed
   optimum's objective: inside every limit by the largest scaled margin, else the smallest
   violation; :func:`agents.design.fit_scheduled.robust_score`) is flown from ``identify_time_s`` on.

4. **Model validation** (``max_misfit_rms``, ``fallback``): the rms of the weighted residuals at the
   fitted draw says whether the on-board model explains the record at all (0.02-0.60 on nominal
   training seeds, hundreds on ``gram`` ones, whose altitude-varying density one scale cannot
   describe). Above the gate the predictions are not trusted and the ``fallback`` policy (an npc
   file, fed every measurement from the start and told the hold that was sent) flies on exactly as
   it would have alone. Optionally (``refine_budget``) a CMA-ES search on the on-board model
   refines the knots after the fit where no member is predicted within limits.

What it assumes, stated because a flight system would not have it: the on-board model *is* the
simulator (no model-form error) and the measurements are noise free (the environment has no
sensor noise). Under those assumptions the fit recovers the density scale, entry radius, libration
and emissivity to the printed digits and the drag coefficients to ~1 %; the noted numbers are
therefore the value of identification with a perfect model, not of a flight-ready filter.

Cost: ``iterations`` x (len(keys) + 1) lanes x 150 s for the fit plus len(library) lanes x one
episode for the prediction, per episode (``batchable = False``: agents.evaluation.evaluate flies it per
episode in its process pool).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from agents.policies.hold_pick import HoldThenPick
from tether_env import dispersions as disp
from tether_env.policies import Policy

#: the dispersed keys the fit estimates (the ``nominal`` set's, less the expansion coefficient: a
#: 1e-6/K scatter moves no verdict and is not observable in 150 s)
IDENTIFY_KEYS = ("atmosphere.density_scale", "approach.initial_radius_km", "tether.alpha0_deg",
                 "tether.alphadot0_rad_s", "probe.drag_coefficient", "orbiter.drag_coefficient",
                 "tether.drag_coefficient", "thermal.emissivity")
#: measured quantity -> its weight in the fit (the sigma a residual is divided by, SI)
MEASUREMENT_SIGMAS = {"specific_energy_J_kg": 0.05, "probe_altitude_m": 1.0, "tension_reel_N": 0.5,
                      "temperature_max_K": 0.05, "cm_radius_m": 1.0, "radial_velocity_m_s": 0.01}


_ENVS: dict = {}  # per process: (scenario fingerprint, lanes) -> vector env (built once, reused)


class IdentifySelect(HoldThenPick):
    """Identify the draw from the first ``identify_time_s`` of measurements, predict the library on
    the on-board model, fly the best member (module docstring). ``library``: the members, each a
    list of ``[time_s, rate_m_s]`` knots (holding, 0 m/s, until ``identify_time_s``)."""

    name = "npc-identify-select"
    batchable = False

    def __init__(self, library, identify_time_s: float = 150.0, iterations: int = 3, fd_step_z: float = 0.1,
                 keys=IDENTIFY_KEYS, measurement_sigmas=None, refine_budget: int = 0, refine_below_score: float = 0.0,
                 fallback: Policy | None = None, max_misfit_rms: float = math.inf):
        if not library:
            raise ValueError("library: at least one member schedule is needed")
        if isinstance(identify_time_s, bool) or not isinstance(identify_time_s, (int, float)) or not (
                math.isfinite(identify_time_s) and 10.0 <= identify_time_s <= 400.0):
            raise ValueError(f"identify_time_s: {identify_time_s!r} must be a number in [10, 400] s")
        self.library = [np.asarray(m, dtype=float) for m in library]
        from agents.policies.select_data import check_holds

        check_holds(self.library, float(identify_time_s))  # the fit flies the held reel
        if isinstance(iterations, bool) or not isinstance(iterations, int) or not 1 <= iterations <= 10:
            raise ValueError(f"iterations: {iterations!r} must be an integer in [1, 10]")
        if isinstance(fd_step_z, bool) or not isinstance(fd_step_z, (int, float)) or not (
                math.isfinite(fd_step_z) and 1e-3 <= fd_step_z <= 1.0):
            raise ValueError(f"fd_step_z: {fd_step_z!r} must be in [0.001, 1] prior sigmas")
        known = {k for k, _, _ in disp.DISPERSIONS["nominal"]}
        for k in keys:
            if k not in known:
                raise ValueError(f"keys: {k!r} is not a dispersed key; allowed: {', '.join(sorted(known))}")
        if measurement_sigmas is not None and (not isinstance(measurement_sigmas, dict) or not measurement_sigmas):
            raise ValueError(f"measurement_sigmas: {measurement_sigmas!r} must be a non-empty mapping of "
                             "measurement -> sigma (SI)")
        sig = dict(MEASUREMENT_SIGMAS if measurement_sigmas is None else measurement_sigmas)
        from tether_env.policies import MEASUREMENTS

        for k, v in sig.items():
            if k not in MEASUREMENTS or k == "t_s":
                raise ValueError(f"measurement_sigmas: {k!r} is not a measurement; allowed: {', '.join(MEASUREMENTS[1:])}")
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"measurement_sigmas: {k}: {v!r} must be a finite number > 0")
        if isinstance(refine_budget, bool) or not isinstance(refine_budget, int) or not 0 <= refine_budget <= 2000:
            raise ValueError(f"refine_budget: {refine_budget!r} must be an integer in [0, 2000] episodes")
        if isinstance(refine_below_score, bool) or not isinstance(refine_below_score, (int, float)) or not (
                math.isfinite(refine_below_score) and -10.0 <= refine_below_score <= 10.0):
            raise ValueError(f"refine_below_score: {refine_below_score!r} must be a number in [-10, 10]")
        if isinstance(max_misfit_rms, bool) or not isinstance(max_misfit_rms, (int, float)) or not max_misfit_rms > 0:
            raise ValueError(f"max_misfit_rms: {max_misfit_rms!r} must be a number > 0 (inf: always trust the fit)")
        if fallback is not None and fallback.mode != "rate":
            raise ValueError(f"fallback: {fallback.name} commands mode {fallback.mode!r}; a rate policy is needed")
        self.fallback = fallback
        self.max_misfit = float(max_misfit_rms)
        self.refine_budget = int(refine_budget)
        self.refine_below = float(refine_below_score)
        self.t_id = float(identify_time_s)
        self._library0 = list(self.library)  # each episode starts from it (a refined member is per episode)
        self.iterations = int(iterations)
        self.dz = float(fd_step_z)
        self.keys = tuple(keys)
        self.m_keys = tuple(sig)
        self.m_sigma = np.array([float(sig[k]) for k in self.m_keys])
        self.z = None
        self.member = -1

    # --- set-up --------------------------------------------------------------------------------
    def reset(self, scenario) -> None:
        from tether_env.scenario import to_dict

        self.scenario = scenario
        raw = to_dict(scenario)
        self._prior = disp.prior_table(scenario, self.keys)  # per key: (key, kind, nominal value, width)
        self._fp = json.dumps(raw, sort_keys=True, default=str)  # the per-process env cache's key
        self.reset_hold(scenario)
        self.library = list(self._library0)
        self.refined = None
        self.misfit_rms = math.nan
        self.z = None
        self.predicted: list[dict] | None = None

    def _env(self, n: int):
        key = (self._fp, n)
        if key not in _ENVS:
            from tether_env.envs.vector import TetherAerocaptureVectorEnv

            _ENVS[key] = TetherAerocaptureVectorEnv(num_envs=n, scenario=self.scenario, dispersions="none",
                                                    action_mode="rate")
        return _ENVS[key]

    def _flyer(self):
        key = (self._fp, "flyer")
        if key not in _ENVS:
            from agents.policies.flyer import BatchFlyer

            _ENVS[key] = BatchFlyer(self.scenario, "none", self.scenario.model.kind)
        return _ENVS[key]

    @property
    def pick_time_s(self) -> float:  # HoldThenPick's names for the fit's time and measurements
        return self.t_id

    @property
    def record_keys(self) -> tuple:
        return self.m_keys

    # --- the draw, in prior sigmas ---------------------------------------------------------------
    def values(self, z) -> dict:
        """File-unit overrides of the draw ``z`` (prior sigmas per key; a uniform width w has sigma
        w / sqrt 3), clipped to the keys' allowed ranges as the dispersion draw clips them."""
        return disp.from_z(self._prior, z)

    def _histories(self, zs: list, lanes: int | None = None) -> np.ndarray:
        """The measurement records of the draws ``zs`` flown with the reel held for the recorded
        steps, one lane each: shape (len(zs), steps, measurements)."""
        from agents.policies.select_data import fly_held

        env = self._env(len(self.keys) + 1 if lanes is None else lanes)
        for i in range(env.num_envs):
            env.reset_lane(i, seed=0, options={"overrides": self.values(zs[min(i, len(zs) - 1)])})
        return fly_held(env, len(self.history), self.m_keys)[:len(zs)]

    def identify(self) -> np.ndarray:
        """The MAP draw (prior sigmas per key) of the recorded measurements (module docstring, 2.)."""
        data = np.asarray(self.history, dtype=float)
        finite = np.isfinite(data)  # e.g. the temperature without the thermal model
        n_k = len(self.keys)
        z = np.zeros(n_k)
        eye = np.eye(n_k)
        for _ in range(self.iterations):
            H = self._histories([z] + [z + self.dz * eye[j] for j in range(n_k)])
            if not np.all(np.isfinite(H[0][finite])):
                break  # the estimate left the flyable range: keep the last one
            r0 = np.where(finite, (H[0] - data) / self.m_sigma, 0.0).ravel()
            J = np.stack([np.where(finite, (H[j + 1] - H[0]) / self.m_sigma, 0.0).ravel() / self.dz
                          for j in range(n_k)], axis=1)
            J[~np.isfinite(J)] = 0.0
            # Gauss-Newton on |r(z)|^2 + |z|^2 (the prior): [J; I] dz = -[r0; z]
            step = np.linalg.lstsq(np.vstack([J, eye]), -np.concatenate([r0, z]), rcond=None)[0]
            if not np.all(np.isfinite(step)):
                break
            z = np.clip(z + step, -6.0, 6.0)
        # how well the fitted draw explains the record (rms of the weighted residuals; noise-free
        # measurements: ~0.01-1 where the model is the truth, hundreds where it cannot be)
        H = self._histories([z], lanes=1)[0]
        r = np.where(finite, (H - data) / self.m_sigma, np.nan)[finite]
        self.misfit_rms = float(np.sqrt(np.mean(r ** 2))) if np.all(np.isfinite(r)) else math.inf
        return z

    def _knots(self, m: np.ndarray) -> np.ndarray:
        """A member as the flyer flies it: its rate at the knot times, as a fraction of the top speed."""
        from agents.policies.flyer import KNOT_TIMES

        return np.clip(np.interp(KNOT_TIMES, m[:, 0], m[:, 1], left=0.0) / self._flyer().cfg.command_range[1], -1.0, 1.0)

    def predict(self, z) -> list[dict]:
        """Every library member flown from t = 0 on the on-board model with the draw ``z``."""
        X = np.array([self._knots(m) for m in self.library])
        return self._flyer().fly(X, [0] * len(X), lane_overrides=[self.values(z)] * len(X))

    def member_command(self, t: float) -> float:
        from agents.policies.flyer import KNOT_TIMES

        # the member as predict() flew it
        return float(np.interp(t, KNOT_TIMES, self._flown)) * self._flyer().cfg.command_range[1]

    # --- the policy (agents.policies.hold_pick.HoldThenPick: hold, record, pick or hand over) -----------------
    def pick(self, record: np.ndarray) -> int | None:
        """Identify the draw from ``record`` (the policy's ``history``), predict the library, the best
        member; None where the fit's misfit is above the gate and a fallback is there to fly."""
        from agents.policies.flyer import robust_score

        self.z = self.identify()
        if self.misfit_rms > self.max_misfit and self._fb is not None:
            # the on-board model cannot explain the record (e.g. an altitude-varying density, which
            # one scale does not describe): its predictions are not trusted, the fallback flies
            return None
        self.predicted = self.predict(self.z)
        scores = [robust_score(r) for r in self.predicted]
        member = int(np.argmin(scores))
        if self.refine_budget > 0 and scores[member] > self.refine_below:
            member = self._refine(self.z, member, scores[member])
        self._flown = self._knots(self.library[member])
        return member

    def _refine(self, z, start: int, start_score: float) -> int:
        """CMA-ES on the on-board model with the draw ``z`` (the per-seed optimum's search, agents.
        fit_scheduled.optimum_members, with the estimated draw in place of the known one): the knots
        after ``identify_time_s`` free, from the best predicted member, ``refine_budget`` episodes
        at most, stopping at the first predicted within every limit by more than
        ``-refine_below_score`` (scaled margin). The result replaces the member if it predicts better:
        the member index to fly."""
        import cma

        from agents.policies.flyer import KNOT_TIMES, POPSIZE, robust_score

        flyer = self._flyer()
        vmax = flyer.cfg.command_range[1]
        k = int(np.searchsorted(KNOT_TIMES, self.t_id, side="right"))
        x0 = self._knots(self.library[start])
        ov = self.values(z)
        es = cma.CMAEvolutionStrategy(x0[k:], 0.2, {"bounds": [-1.0, 1.0], "popsize": POPSIZE, "seed": 1,
                                                    "verbose": -9, "tolx": 1e-4})
        best_x, best_s, used = None, start_score, 0
        while not es.stop() and used + POPSIZE <= self.refine_budget:
            Z = np.asarray(es.ask())
            X = np.zeros((len(Z), len(KNOT_TIMES)))
            X[:, k:] = Z
            res = flyer.fly(X, [0] * len(X), lane_overrides=[ov] * len(X))
            used += len(X)
            sc = [robust_score(r) for r in res]
            es.tell(list(Z), sc)
            j = int(np.argmin(sc))
            if sc[j] < best_s:
                best_x, best_s = X[j], sc[j]
            if best_s <= self.refine_below:
                break
        self.refined = {"episodes": used, "score": best_s, "from_member": start, "start_score": start_score}
        if best_x is None:
            return start
        # fly the refined knots: a new member at the end of the library
        self.library = [*self.library, np.c_[KNOT_TIMES, best_x * vmax]]
        return len(self.library) - 1

    # --- file ------------------------------------------------------------------------------------
    FILE_KEYS = ("method", "library", "members", "identify_time_s", "iterations", "fd_step_z", "measurement_sigmas",
                 "refine_budget", "refine_below_score", "fallback", "max_misfit_rms")

    @classmethod
    def from_mapping(cls, path: Path, raw: dict, fallback: Policy | None = None) -> IdentifySelect:
        """From an ``npc:`` parameter file with ``method: identify_select``: ``library`` a JSON file
        with a ``family`` list of members (``configs/policies/scheduled_optima_study.json``),
        ``members`` the indices flown (all when absent); ``fallback``: the policy of the file's
        ``fallback`` key, loaded by :meth:`agents.policies.npc.NPC.from_file` (which reads this file)."""
        from agents.common import find_beside

        for key in raw:
            if key not in cls.FILE_KEYS:
                raise ValueError(f"{path}: unknown identify_select parameter {key!r}; allowed: {', '.join(cls.FILE_KEYS)}")
        if "library" not in raw:
            raise ValueError(f"{path}: library: a JSON file with a 'family' list of member schedules is needed")
        lib = find_beside(path, raw["library"])
        if lib is None:
            raise ValueError(f"{path}: library {raw['library']!r}: no such file")
        try:
            family = json.loads(lib.read_text())["family"]
            if not isinstance(family, list):
                raise TypeError
        except (ValueError, KeyError, TypeError):
            raise ValueError(f"{path}: library {lib}: expected JSON with a 'family' list of member schedules") from None
        members = raw.get("members", list(range(len(family))))
        if (not isinstance(members, list) or not members
                or any(isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(family) for i in members)):
            raise ValueError(f"{path}: members must be a non-empty list of indices in [0, {len(family) - 1}]")
        kw = {k: raw[k] for k in ("identify_time_s", "iterations", "fd_step_z", "measurement_sigmas", "refine_budget",
                                  "refine_below_score", "max_misfit_rms") if k in raw}
        if "fallback" in raw:  # an npc parameter file flown when the fit does not explain the record
            if fallback is None:
                raise ValueError(f"{path}: fallback {raw['fallback']!r}: load the file with agents.policies.npc.NPC.from_file")
            kw["fallback"] = fallback
        try:
            pol = cls([family[i] for i in members], **kw)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{path}: {exc}") from None
        pol.name = f"npc:{path.name}"
        return pol
