"""``npc``: a numerical predictor-corrector for the reel (rate mode), the aerocapture guidance
engineer's closed-loop baseline.

At each decision (every ``decision_dt_s``, 20 s by default, from ``first_decision_s``: before it
the reel flies the base schedule alone) the **predictor** flies the fast 2-D
dumbbell (:class:`tether_env.physics.dumbbell.DumbbellModel`, RK4 at ``pred_dt_s``) from the
current estimated state to the end of the drag pulse with the reel command ``base(t) + u``: the
open-loop-optimized schedule (``configs/policies/open_loop_optimized.yaml``) plus a constant bias
``u`` held to the end, and returns the exit eccentricity and the peak tension. (A plain constant
speed is a poor parameterisation here: the good open-loop profile pays out, reels in, pays out
through the pulse and reels in, and NPC with constant u escapes even on the nominal case.) The
**corrector** picks the bias in ``[-bias_range, +bias_range]`` that drives the predicted exit
eccentricity to ``e_target`` while keeping the predicted peak tension under ``tension_margin`` x the
working limit (a tension limiter on the measured tension backs it up, see :meth:`NPC.command`): it
minimises::

    J(u) = max(e(u) - e_target, 0) / 0.01 + max(T(u) / (margin T_work) - 1, 0) / 0.02

on a coarse grid of ``n_grid`` speeds, then refines by bisection of the bracketing interval around the
best grid point (``n_refine`` steps); when the constraint is inactive this is the secant/bisection
root-finding of e(u) = e_target in the classic NPC. Each prediction is one numba call per 2 s of
flight (RK4 at 0.4 s, 10 drag elements: ~3 ms a prediction; 0.2 s and 40 elements gave the same
outcomes and eccentricities on the first 12 evaluation seeds, peak tensions within 11 N, at ~3x the
cost), and a decision costs ~9 predictions.

**State estimate** (a documented approximation; the policy sees only the measurements):

- centre of mass: R, Rdot from the measured radius and radial velocity, thetadot from the measured
  specific energy (v^2 = 2 (E + mu/R), v_t^2 = v^2 - Rdot^2); theta is irrelevant (a spherical
  atmosphere) and kept from the on-board model;
- reel: the measured deployed length and reel speed; the average temperature from the measured
  hottest one;
- libration angle, its rate and the stretch: from an **on-board dumbbell** propagated at every control
  step with the commands actually sent, its centre of mass and reel re-synchronised to the
  measurements each step (libration is not measured; its error grows with the alpha0 / alphadot0
  dispersions);
- density scale (the dominant dispersion): estimated online from the ratio of the measured to the
  on-board model's specific-energy loss over each control step in the atmosphere (weighted by that
  loss), starting from the scenario's value; the predictor flies the current estimate.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np

from agents.common import OPEN_LOOP_OPTIMIZED, command_range
from tether_env.envs.open_loop import CONTROL_BENCHMARK_SCHEDULE
from tether_env.physics.dumbbell import (
    I_L,
    I_LDEP,
    I_R,
    I_RD,
    I_T,
    I_THD,
    I_VREEL,
    DumbbellModel,
    body_positions,
    fly_rate_schedule,
    spring_tension,
)
from tether_env.physics.orbit import orbit_elements
from tether_env.physics.registry import ignored_keys
from tether_env.policies import Policy, Schedule


def _cm_energy(mu: float, y: np.ndarray) -> float:
    return 0.5 * (y[I_RD] ** 2 + (y[I_R] * y[I_THD]) ** 2) - mu / y[I_R]


class NPC(Policy):
    """Numerical predictor-corrector (module docstring). Parameters: decision period (s), target exit
    eccentricity, tension margin (fraction of the working limit), grid and refinement sizes, the
    predictor's RK4 step (s) and the probe altitude (km) above which, outbound, the pass is over;
    ``n_elements``: drag elements of the on-board dumbbells (10: the same outcomes as 40 on the
    first 12 evaluation seeds, one peak tension 11 N apart, at half the cost; paper Fig. 4: five
    already represent the drag)."""

    mode = "rate"
    name = "npc"
    #: flown as lanes by agents.evaluate (the default per-lane copies: Policy.reset_batch), beside
    #: the other policies on the same seeds, sharing their lanes while it commands what they do
    #: (before its first decision); its predictor, about half the physics of an episode, runs in
    #: each lane's copy, and the evaluation's worker processes share the seeds out over the cores
    batchable = True

    def __init__(self, decision_dt_s: float = 20.0, e_target: float = 0.97, tension_margin: float = 0.85,
                 n_grid: int = 5, n_refine: int = 2, pred_dt_s: float = 0.4, exit_altitude_km: float = 140.0,
                 horizon_s: float = 700.0, bias_range_m_s: float = 8.0, base_schedule=None,
                 limiter_fraction: float = 0.85, limiter_gain_m_s: float = 100.0, n_elements: int = 10,
                 tension_calibration_tau_s: float = 0.0, sensing_altitude_km: float = 110.0,
                 first_decision_s: float = 0.0, base_selection=None):
        if not (math.isfinite(first_decision_s) and first_decision_s >= 0.0):
            raise ValueError(f"first_decision_s: {first_decision_s!r} must be a finite number >= 0")
        self.first_decision = float(first_decision_s)
        # base_selection: a DragScheduled whose table picks the base schedule at its sensing time
        # (the reel holds before); the corrector then biases the picked member
        self.selection = base_selection
        if base_selection is not None:
            if base_schedule is not None:
                raise ValueError("base_schedule and base_selection: give one base, not both")
            if self.first_decision < base_selection.sense_t:
                raise ValueError(f"first_decision_s: {first_decision_s!r} must be >= the base selection's "
                                 f"sense_time_s ({base_selection.sense_t}): the base is not known before")
            base_schedule = Schedule("time_s", "rate_m_s", [[0.0, 0.0], [1.0, 0.0]])
        self.n_elements = int(n_elements)
        self.cal_tau = float(tension_calibration_tau_s)
        self.sense_alt = float(sensing_altitude_km) * 1e3
        self.limiter_fraction, self.limiter_gain = float(limiter_fraction), float(limiter_gain_m_s)
        if base_schedule is None:
            if OPEN_LOOP_OPTIMIZED.exists():
                base_schedule = Schedule.from_file(OPEN_LOOP_OPTIMIZED)
            else:
                base_schedule = Schedule("time_s", "rate_m_s", CONTROL_BENCHMARK_SCHEDULE)
        if base_schedule.kind != "rate_m_s" or base_schedule.versus != "time_s":
            raise ValueError("NPC: the base schedule must be rate_m_s versus time_s")
        self.base_t = np.ascontiguousarray(base_schedule.x, dtype=float)
        self.base_v = np.ascontiguousarray(base_schedule.values, dtype=float)
        self.bias_range = float(bias_range_m_s)
        self.decision_dt = float(decision_dt_s)
        self.e_target = float(e_target)
        self.margin = float(tension_margin)
        self.n_grid, self.n_refine = int(n_grid), int(n_refine)
        self.pred_dt = float(pred_dt_s)
        self.exit_alt = float(exit_altitude_km) * 1e3
        self.horizon = float(horizon_s)
        self.n_predictions = 0

    #: the keys a parameter file may set (the constructor's keywords; base_schedule a schedule file)
    FILE_KEYS = ("method", "decision_dt_s", "e_target", "tension_margin", "n_grid", "n_refine", "pred_dt_s",
                 "exit_altitude_km", "horizon_s", "bias_range_m_s", "base_schedule", "limiter_fraction",
                 "limiter_gain_m_s", "n_elements", "tension_calibration_tau_s", "sensing_altitude_km",
                 "first_decision_s", "base_selection")

    @classmethod
    def from_file(cls, path) -> NPC:
        """An NPC with the parameters of a YAML file (``npc:<file.yaml>``): a mapping of
        :attr:`FILE_KEYS`; ``base_schedule`` is a schedule file, relative to the parameter file's
        folder or the repository root. ValueError naming the file and key for anything else."""

        from agents.common import find_beside, read_parameter_file

        path, raw = read_parameter_file(path, "npc", f"NPC parameters ({', '.join(cls.FILE_KEYS)})")
        method = raw.pop("method", "bias")
        if method == "identify_select":  # identify the draw, predict a library, fly the best
            from agents.policies.npc_select import IdentifySelect

            fallback = None
            if "fallback" in raw:  # an npc file of its own, beside this one or from the root
                found = find_beside(path, raw["fallback"])
                if found is None:
                    raise ValueError(f"{path}: fallback {raw['fallback']!r}: no such npc parameter file")
                # checked before it is loaded: an identify_select fallback (this file itself, say)
                # would load its own fallback in turn
                _, fb_raw = read_parameter_file(found, "npc", "NPC parameters")
                if fb_raw.get("method", "bias") != "bias":
                    raise ValueError(f"{path}: fallback {raw['fallback']!r}: must be an npc file of method 'bias', "
                                     f"not {fb_raw.get('method')!r}")
                fallback = cls.from_file(found)
            return IdentifySelect.from_mapping(path, {"method": method, **raw}, fallback=fallback)
        if method != "bias":
            raise ValueError(f"{path}: method {method!r}: expected 'bias' (this class: the base schedule plus a "
                             "corrected bias) or 'identify_select' (agents.policies.npc_select)")

        def find(key: str, value, what: str) -> Path:  # beside the parameter file, else from the root
            found = find_beside(path, value)
            if found is None:
                raise ValueError(f"{path}: {key} {value!r}: no such {what} file")
            return found

        kw = {}
        for key, value in raw.items():
            if key not in cls.FILE_KEYS:
                raise ValueError(f"{path}: unknown NPC parameter {key!r}; allowed: {', '.join(cls.FILE_KEYS)}")
            if key == "base_schedule":
                kw[key] = Schedule.from_file(find(key, value, "schedule"))
            elif key == "base_selection":
                from agents.policies.scheduled import DragScheduled

                kw[key] = DragScheduled.from_file(find(key, value, "drag-scheduled"))
            elif key in ("n_grid", "n_refine", "n_elements"):
                if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                    raise ValueError(f"{path}: {key} must be a positive integer, got {value!r}")
                kw[key] = value
            else:
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise ValueError(f"{path}: {key} must be a finite number, got {value!r}")
                kw[key] = float(value)
        try:
            pol = cls(**kw)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
        pol.name = f"npc:{path.name}"
        return pol

    # --- set-up --------------------------------------------------------------------------------
    def reset(self, scenario) -> None:
        # the on-board dumbbell leaves the keys it does not use at their defaults (a lumped scenario's
        # damping or tilt does not exist for it)
        scn = scenario.replace(**{**ignored_keys("dumbbell"), "model.kind": "dumbbell",
                                  "model.n_elements": self.n_elements})
        self.model = DumbbellModel(scn)  # the on-board observer
        self.pred = DumbbellModel(scn)  # the predictor (own command, own density scale)
        self.mu = self.model.mu
        self.r_planet = scn.planet.radius_m
        self.lo, self.hi = command_range(scn, "rate")
        self.t_work = scn.mission.tension_limit_fraction * scn.tether.strength_N
        self.y = self.model.initial_state()
        self.obs_dt = min(self.model.default_dt(), 0.1)
        self.scale0 = scn.atmosphere.density_scale
        self.scale = self.scale0
        self._num = self._den = 0.0
        self.t = 0.0
        self.cmd = 0.0
        self.bias = 0.0
        self.next_decision = self.first_decision
        self.last_e = None
        self._thermal = bool(scn.thermal.enabled)
        self.k_tension = 1.0  # measured load-cell tension / the on-board dumbbell's (filtered)
        self._t_last = 0.0
        self._sel = None
        if self.selection is not None:
            self.base_t, self.base_v = np.array([0.0, 1.0]), np.zeros(2)  # the reel holds until the pick
            self._sel = copy.deepcopy(self.selection)
            self._sel.reset(scenario)

    def _set_scale(self, model: DumbbellModel, s: float) -> None:
        model.atm = model.atm._replace(density_scale=float(s))

    # --- state estimate ------------------------------------------------------------------------
    def _propagate_observer(self, t_now: float) -> None:
        dt = t_now - self.t
        if dt <= 0:
            return
        n = max(1, math.ceil(dt / self.obs_dt - 1e-9))
        self._set_scale(self.model, self.scale)
        self.model.set_command("rate", self.cmd)
        if not self.model.advance(self.y, self.t, dt / n, n):
            self.y = self.model.initial_state()  # a blown-up estimate: restart it (never seen)
        self.t = t_now

    def _sync(self, m: dict) -> None:
        y = self.y
        R = m["cm_radius_m"]
        rd = m["radial_velocity_m_s"]
        v2 = 2.0 * (m["specific_energy_J_kg"] + self.mu / R)
        y[I_R], y[I_RD] = R, rd
        y[I_THD] = math.sqrt(max(v2 - rd * rd, 0.0)) / R
        dl = m["deployed_length_m"] - y[I_LDEP]
        y[I_LDEP] += dl
        y[I_L] += dl
        y[I_VREEL] = m["reel_speed_m_s"]
        if self._thermal and math.isfinite(m["temperature_max_K"]):
            y[I_T] = m["temperature_max_K"]

    def _update_density(self, m: dict, e_prev_meas: float, e_pred: float) -> None:
        d_pred = e_pred - e_prev_meas
        d_meas = m["specific_energy_J_kg"] - e_prev_meas
        if m["probe_altitude_m"] < self.sense_alt and d_pred < 0.0:
            # dE_meas ~ (s / s_model) dE_model in the atmosphere; weight by the model's loss
            w = -d_pred
            self._num += w * self.scale * d_meas / d_pred
            self._den += w
            self.scale = float(np.clip(self._num / self._den, 0.3 * self.scale0, 3.0 * self.scale0))

    # --- predictor / corrector -----------------------------------------------------------------
    def predict(self, y0: np.ndarray, t0: float, u: float) -> tuple[float, float]:
        """(exit eccentricity, peak tension N) of the dumbbell from ``y0`` at ``t0`` with rate ``u``:
        the pass flown by the compiled :func:`~tether_env.physics.dumbbell.fly_rate_schedule` (the
        same operations as :meth:`predict_python`, which it replaced: ~5x faster)."""
        self.n_predictions += 1
        model = self.pred
        self._set_scale(model, self.scale)
        y = y0.copy()
        chunk = 2.0
        n = max(1, round(chunk / self.pred_dt))
        status, t_peak = fly_rate_schedule(y, float(t0), float(self.horizon), chunk, n, self.base_t, self.base_v,
                                           float(u), float(self.lo), float(self.hi), float(self.exit_alt),
                                           float(self.r_planet), model.p, model.atm, model.tp, model.dp,
                                           model._work)
        if status != 0:
            return math.inf, math.inf
        r, v = model.cm_state(y)
        return orbit_elements(self.mu, r, v)["eccentricity"], t_peak * self.k_tension

    def predict_python(self, y0: np.ndarray, t0: float, u: float) -> tuple[float, float]:
        """:meth:`predict` as a Python loop over the chunks (the reference its kernel is tested against)."""
        model = self.pred
        p = model.p
        self._set_scale(model, self.scale)
        y = y0.copy()
        t = t0
        t_peak = 0.0
        chunk = 2.0
        n = max(1, round(chunk / self.pred_dt))
        h = chunk / n
        passed = False
        while t < t0 + self.horizon:
            model.set_command("rate", self._rate(t + 0.5 * chunk, u))
            if not model.advance(y, t, h, n):
                return math.inf, math.inf
            t += chunk
            # the spring tension stands for the peak (the dumbbell's end tensions differ by the
            # end bodies' drag, a few per cent); numba calls only, no dicts, in the hot loop
            t_peak = max(t_peak, spring_tension(y[I_L], y[I_T], y[I_LDEP], p))
            pos = body_positions(y, p)
            h_probe = math.sqrt(pos[0, 0] ** 2 + pos[0, 1] ** 2 + pos[0, 2] ** 2) - self.r_planet
            if h_probe <= 0.0:
                return math.inf, math.inf
            passed = passed or y[I_RD] > 0.0
            if passed and h_probe > self.exit_alt:
                break
        r, v = model.cm_state(y)
        return orbit_elements(self.mu, r, v)["eccentricity"], t_peak * self.k_tension

    def _calibrate_tension(self, m: dict, dt: float) -> None:
        """Filter the ratio of the measured load-cell tension to the on-board dumbbell's spring
        tension (the same commands flown): the lumped tether's axial waves and reel transients load
        it more than the dumbbell predicts, so the predictor's peaks are scaled by this ratio (never
        below 1)."""
        if self.cal_tau <= 0.0 or dt <= 0.0 or m["probe_altitude_m"] > self.sense_alt:
            return
        model_t = spring_tension(self.y[I_L], self.y[I_T], self.y[I_LDEP], self.model.p)
        if model_t < 0.3 * self.t_work:
            return
        ratio = m["tension_reel_N"] / model_t
        a = min(dt / self.cal_tau, 1.0)
        self.k_tension = max(1.0, (1.0 - a) * self.k_tension + a * ratio)

    def _rate(self, t: float, u: float) -> float:
        """The predicted command: the base schedule plus the bias ``u``, within the reel's range."""
        return min(max(float(np.interp(t, self.base_t, self.base_v)) + u, self.lo), self.hi)

    def _cost(self, e: float, tpk: float) -> float:
        if not math.isfinite(e):
            return 1e9
        return max(e - self.e_target, 0.0) / 0.01 + max(tpk / (self.margin * self.t_work) - 1.0, 0.0) / 0.02

    def correct(self, y0: np.ndarray, t0: float) -> float:
        grid = np.linspace(-self.bias_range, self.bias_range, self.n_grid)
        costs = []
        for u in grid:
            e, tp = self.predict(y0, t0, float(u))
            # ties (both constraints met): prefer less tension, then the smallest reel effort
            costs.append(self._cost(e, tp) + 1e-3 * tp / self.t_work + 1e-3 * abs(u) / self.bias_range)
        k = int(np.argmin(costs))
        best_u, best_c = float(grid[k]), costs[k]
        lo, hi = -self.bias_range, self.bias_range
        a = float(grid[max(k - 1, 0)])
        b = float(grid[min(k + 1, len(grid) - 1)])
        for _ in range(self.n_refine):  # bisection around the best point
            for u in (0.5 * (a + best_u), 0.5 * (best_u + b)):
                if abs(u - best_u) < 1e-9:
                    continue
                e, tp = self.predict(y0, t0, u)
                c = self._cost(e, tp) + 1e-3 * tp / self.t_work + 1e-3 * abs(u) / self.bias_range
                if c < best_c:
                    best_u, best_c = u, c
            half = 0.25 * (b - a)
            a, b = max(best_u - half, lo), min(best_u + half, hi)
        return best_u

    # --- the policy ----------------------------------------------------------------------------
    def _select_base(self, m: dict) -> None:
        """Feed the base selection its measurements; at its pick, fly the picked member as the base."""
        sel = self._sel
        had = sel.member
        sel.command(m)  # its reading and pick (its own limiter's command is not used)
        if sel.member >= 0 and had < 0:
            pts = sel.family[sel.member]
            self.base_t = np.ascontiguousarray(pts[:, 0], dtype=float)
            self.base_v = np.ascontiguousarray(pts[:, 1], dtype=float)

    def command(self, m: dict) -> float:
        t = m["t_s"]
        if self._sel is not None:
            self._select_base(m)
        e_before = _cm_energy(self.mu, self.y)
        self._propagate_observer(t)
        if t > 0.0:
            self._update_density(m, e_before, _cm_energy(self.mu, self.y))
            self._calibrate_tension(m, t - self._t_last)
        self._t_last = t
        self._sync(m)
        if t >= self.next_decision - 1e-6:
            self.next_decision += self.decision_dt
            passed = m["radial_velocity_m_s"] > 0.0 and m["probe_altitude_m"] > self.exit_alt
            self.bias = 0.0 if passed else self.correct(self.y, t)
        self.cmd = self._rate(t, self.bias)
        # tension limiter on the load cell: the dumbbell misses the lumped tether's reel-in tension
        # spikes, so above limiter_fraction x T_work pay out in proportion to the excess
        excess = m["tension_reel_N"] / (self.limiter_fraction * self.t_work) - 1.0
        if excess > 0.0:
            self.cmd = min(max(self.cmd, self.limiter_gain * excess), self.hi)
        return self.cmd
