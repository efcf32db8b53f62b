"""``scheduled:<file.yaml>``: drag-scheduled schedule selection, a closed-loop classical baseline.

The policy flies a common prefix (the reel holds) until ``sense_time_s``, reads how much specific
orbital energy the pass has taken from the centre of mass so far (the orbiter's navigation: the
``specific_energy_J_kg`` measurement, an accelerometer-integrated quantity in flight), and picks one
reel schedule from a small family by that reading; it flies the pick open loop from then on, with a
load-cell limiter as the backstop. It is *gain-scheduled open-loop guidance*: what a flight
engineer builds when the dominant dispersion (the atmosphere's density, the drag coefficients) shows
up early in the pass as one number, the drag the vehicle has felt, and the corridor's answer to
that number has been tabulated beforehand with the full model.

Why this family (measured on training seeds 0-39): on the 14 seeds that no
hold-ramp-hold level (t_on 150 or 200 s) flies within limits, the per-seed optimum (the ceiling's
CMA-ES, 240 episodes) is within limits on 12 with the whole schedule free and on 11 with its first
100 s fixed at zero (the reel holds until the drag is sensed): acting late costs little. The late
optima have two shapes: a thin atmosphere wants a hard pay-out (35-50 m/s) through the drag pulse,
eased after it; a thick one wants the reel held through periapsis and paying out after it. The
family holds both (:func:`agents.design.fit_scheduled.family_members`).

The file (written by ``python -m agents.fit_scheduled``)::

    sense_time_s: 150.0          # when the reading is taken
    family: [[[t_s, v_m_s], ...], ...]  # each member piecewise linear, 0 m/s before its first point
    table: [[ln_energy_lost, member index], ...]  # sorted; nearest reading below wins
    limiter_fraction: 0.9        # pay out above this fraction of the working tension limit
    limiter_gain_m_s: 100.0

``ln_energy_lost`` is ``ln(-(E(t_sense) - E(0)) / (1 J/kg))``; readings below the first entry take the
first member, above the last the last one.
"""

from __future__ import annotations

import math

import numpy as np

from agents.common import command_range, plan_mean, read_parameter_file
from tether_env.policies import Policy

FILE_KEYS = ("sense_time_s", "family", "table", "limiter_fraction", "limiter_gain_m_s")


class DragScheduled(Policy):
    """Hold, read the energy lost at ``sense_time_s``, fly the tabulated family member (module
    docstring). Per-lane state is two numbers, so the evaluation flies it as lanes (``batchable``)."""

    mode = "rate"
    name = "scheduled"
    batchable = True

    def __init__(self, family, table, sense_time_s: float = 150.0,
                 limiter_fraction: float = 0.9, limiter_gain_m_s: float = 100.0):
        fam = []
        for i, member in enumerate(family):
            pts = np.asarray(member, dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)) \
                    or np.any(np.diff(pts[:, 0]) <= 0):
                raise ValueError(f"family[{i}]: expected >= 2 [t_s, v_m_s] points with increasing times, got {member!r}")
            fam.append(pts)
        if not fam:
            raise ValueError("family: no member")
        tab = np.asarray(table, dtype=float)
        if tab.ndim != 2 or tab.shape[1] != 2 or len(tab) < 1:
            raise ValueError(f"table: expected a list of [ln_energy_lost, member] pairs, got shape {tab.shape}")
        if not np.all(np.isfinite(tab)):
            raise ValueError("table: every entry must be a finite number")
        if np.any(np.diff(tab[:, 0]) <= 0):
            raise ValueError("table: the readings (first column) must increase strictly")
        idx = tab[:, 1]
        if np.any(idx != np.round(idx)) or idx.min() < 0 or idx.max() >= len(fam):
            raise ValueError(f"table: member indices must be integers in [0, {len(fam) - 1}]")
        if not (math.isfinite(sense_time_s) and sense_time_s > 0.0):
            raise ValueError(f"sense_time_s: {sense_time_s!r} must be a finite number > 0")
        if any(pts[0, 0] < sense_time_s or pts[0, 1] != 0.0 for pts in fam):
            raise ValueError(f"family: every member must start at 0 m/s at or after sense_time_s ({sense_time_s}): "
                             "the reel holds until the pick")
        if not (0.0 < limiter_fraction <= 1.0):
            raise ValueError(f"limiter_fraction: {limiter_fraction!r} must lie in (0, 1]")
        self.family, self.table = fam, tab
        self.sense_t = float(sense_time_s)
        self.limiter_fraction, self.limiter_gain = float(limiter_fraction), float(limiter_gain_m_s)

    @classmethod
    def from_file(cls, path) -> DragScheduled:
        path, raw = read_parameter_file(path, "scheduled", f"keys {', '.join(FILE_KEYS)}")
        bad = [k for k in raw if k not in FILE_KEYS]
        if bad:
            raise ValueError(f"{path}: unknown key {bad[0]!r}; allowed: {', '.join(FILE_KEYS)}")
        for key in ("family", "table"):
            if key not in raw:
                raise ValueError(f"{path}: missing key {key!r}")
        kw = {k: raw[k] for k in ("sense_time_s", "limiter_fraction", "limiter_gain_m_s") if k in raw}
        for k, v in kw.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{path}: {k} must be a finite number, got {v!r}")
        try:
            pol = cls(raw["family"], raw["table"], **{k: float(v) for k, v in kw.items()})
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
        pol.name = f"scheduled:{path.name}"
        return pol

    def pick(self, energy_lost_J_kg: float) -> int:
        """The family member for an energy reading (J/kg lost, > 0)."""
        x = math.log(max(energy_lost_J_kg, 1e-300))
        k = int(np.searchsorted(self.table[:, 0], x, side="right")) - 1
        return int(self.table[max(k, 0), 1])

    def reset(self, scenario) -> None:
        self.lo, self.hi = command_range(scenario, "rate")
        self.t_work = scenario.mission.tension_limit_fraction * scenario.tether.strength_N
        self.e0 = None
        self.member = -1

    def rate(self, t: float) -> float:
        """The scheduled command at ``t`` (before the pick: the prefix, 0)."""
        if self.member < 0:
            return 0.0
        pts = self.family[self.member]
        return float(np.interp(t, pts[:, 0], pts[:, 1], left=0.0))

    def rate_mean(self, t0: float, dt: float, n: int = 21) -> float:
        """The plan's mean command over [t0, t0 + dt] (:func:`agents.common.plan_mean`, as a schedule's
        in :func:`agents.policies.residual.schedule_mean`): what a residual agent's control step adds to."""
        if self.member < 0:
            return 0.0
        pts = self.family[self.member]
        return float(plan_mean(pts[:, 0], pts[:, 1], t0, dt, n, left=0.0))

    def command(self, m: dict) -> float:
        t = m["t_s"]
        if self.e0 is None:
            self.e0 = m["specific_energy_J_kg"]
        if self.member < 0 and t >= self.sense_t - 1e-9:
            self.member = self.pick(self.e0 - m["specific_energy_J_kg"])
        cmd = min(max(self.rate(t), self.lo), self.hi)
        excess = m["tension_reel_N"] / (self.limiter_fraction * self.t_work) - 1.0
        if excess > 0.0:  # the load cell backs the table up: the reel yields before the tether does
            cmd = min(max(cmd, self.limiter_gain * excess), self.hi)
        return cmd
