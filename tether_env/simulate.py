"""``simulate``: fly a scenario from the approach hyperbola through the atmospheric pass.

One driver for every model (rigid, dumbbell, lumped): it steps the model's RK4 kernel (or
scipy's DOP853 as the reference) in chunks of ``run.output_dt_s``, records the time series and
stops when the centre of mass is back at its initial radius outbound (plus ``run.settle_time_s``).
Strength and melting limits are *reported*, not enforced, so paper studies run through; the run
ends early only on a numerical blow-up or an impact with the surface.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tether_env import outcomes as OUT
from tether_env import policies
from tether_env.physics import deployer
from tether_env.physics import recording as rec
from tether_env.physics.model import TetherModel
from tether_env.physics.orbit import orbit_elements
from tether_env.physics.registry import make_model  # noqa: F401 - re-exported (tether_env.make_model)
from tether_env.policies import Policy
from tether_env.scenario import FIXED_STEP_METHODS, Scenario, load_scenario

#: simulate warns when the estimated recording is larger than this, bytes
RECORD_WARN_BYTES = 500e6


class RecordingSizeWarning(UserWarning):
    """The time series that simulate would record is very large (``run.output_dt_s`` small)."""


def json_safe(obj):
    """``obj`` with every non-finite float (NaN, inf) replaced by None, recursively, so that
    ``json.dumps(..., allow_nan=False)`` gives valid JSON (null) instead of ``NaN``."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    return obj


def dumps_json(obj, **kwargs) -> str:
    """Valid JSON (non-finite numbers as null, see :func:`json_safe`)."""
    import json

    return json.dumps(json_safe(obj), allow_nan=False, **kwargs)


def expected_pass_time_s(scn: Scenario) -> float:
    """Time of flight on the approach hyperbola from the initial radius inbound back to it outbound
    (Kepler, hyperbolic anomaly ``F``: ``t = sqrt(-a^3 / mu) (e sinh F - F)``), plus
    ``run.settle_time_s``, capped at ``run.max_time_s``, s: how long a pass records for."""
    ap = scn.approach
    a, e, r = ap.semi_major_axis_m, ap.eccentricity, ap.initial_radius_m
    mu = scn.planet.mu_m3_s2
    cosh_f = max((1.0 - r / a) / e, 1.0)
    f = math.acosh(cosh_f)
    t = 2.0 * math.sqrt(-a**3 / mu) * (e * math.sinh(f) - f)
    return min(t + scn.run.settle_time_s, scn.run.max_time_s)


#: the recording's peak memory over its size: the sampled blocks and their joined copy
RECORD_PEAK_FACTOR = 2.0


def available_memory_bytes() -> float | None:
    """The memory this machine can give a new allocation now, bytes (psutil's ``available`` when
    installed, else Linux's MemAvailable, else the free physical pages); None if none can be read."""
    try:
        import psutil

        return float(psutil.virtual_memory().available)
    except ImportError:
        pass
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def recording_bytes(scn: Scenario, n_values: int) -> tuple[float, float]:
    """(samples, bytes) of the time series a pass of ``scn`` records with ``n_values`` floats a
    sample: the expected pass (:func:`expected_pass_time_s`) over ``run.output_dt_s``."""
    n = expected_pass_time_s(scn) / scn.run.output_dt_s + 1.0
    return n, 8.0 * n_values * n


def model_record_values(model: TetherModel, record_states: bool = False) -> int | None:
    """The floats one recorded sample of ``model`` holds (the orbit keys, the model's own record,
    the command; plus the state vector with ``record_states``); None for a model without a
    declared record (:meth:`~tether_env.physics.model.TetherModel.record_layout`), whose sample is
    known once the first one is recorded."""
    try:
        layout = model.record_layout()
    except NotImplementedError:
        return None
    n = len(rec.ORBIT_KEYS) + sum(math.prod(shape) for _, shape in layout) + 1
    return n + (model.layout.n_state if record_states else 0)


def check_recording(scn: Scenario, n_values: int, parallel: int = 1) -> None:
    """Refuse before any step a pass whose recording (``n_values`` floats a sample, ``parallel``
    passes at once) cannot fit in the memory available now (ValueError naming run.output_dt_s,
    with the estimate); warn (RecordingSizeWarning) above RECORD_WARN_BYTES."""
    n, size = recording_bytes(scn, n_values)
    text = (f"{scn.source}: key 'run.output_dt_s': value {scn.run.output_dt_s:g} s records about {n:.3g} samples "
            f"of {8 * n_values / 1e3:.3g} kB over the pass, about {size / 1e9:.3g} GB in memory and in timeseries.npz")
    need = RECORD_PEAK_FACTOR * size * max(1, int(parallel))
    avail = available_memory_bytes()
    if avail is not None and need > avail:
        runs = f" for each of {parallel} runs at once" if parallel > 1 else ""
        raise ValueError(f"{text}; with the copy made as it is assembled that needs about {need / 1e9:.3g} GB{runs}, "
                         f"more than the {avail / 1e9:.3g} GB of memory available; a larger run.output_dt_s "
                         f"records less (about {scn.run.output_dt_s * need / avail:.3g} s or more fits)")
    if size > RECORD_WARN_BYTES:
        warnings.warn(f"{text} (warning above {RECORD_WARN_BYTES / 1e6:.0f} MB); a larger run.output_dt_s records less",
                      RecordingSizeWarning, stacklevel=3)




@dataclass
class SimulationResult:
    """What :func:`simulate` returns: the summary (JSON-ready) and the time series."""

    summary: dict
    series: dict[str, np.ndarray]
    scenario: Scenario
    final_state: np.ndarray = field(repr=False, default=None)
    #: the model that ran (for interpreting recorded states)
    model: TetherModel | None = field(repr=False, default=None)

    def save(self, out_dir: str | Path) -> Path:
        """Write ``timeseries.npz`` (one array per series key, SI units; ``t_s`` first axis)
        and ``summary.json``; returns the directory."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out / "timeseries.npz", **self.series)
        (out / "summary.json").write_text(dumps_json(self.summary, indent=2) + "\n")
        return out


class Integrator:
    """Steps a model over successive output intervals with RK4 (fixed step) or DOP853."""

    def __init__(self, model: TetherModel, y0: np.ndarray, method: str, dt: float | None,
                 rtol: float, atol: float, t_max: float, max_step: float = 1.0):
        self.model = model
        self.y = y0.copy()
        self.t = 0.0
        self.method = method
        if method in FIXED_STEP_METHODS:
            if dt is None:
                # the default step, shortened so that a whole number of steps fills each output
                # interval (n_substeps derived, never typed; one kernel call per interval)
                dt = max_step / math.ceil(max_step / model.default_dt() - 1e-9)
            self.dt = dt
            model.check_dt(self.dt)
        elif method == "dop853":
            self.dt = math.nan
            self._rtol, self._atol = rtol, atol * model.state_scale()
            self._max_step = max_step
            self._h = None
        else:
            raise ValueError(f"integrator.method: {method!r} is not one of 'rk4', 'verlet', 'dop853'")

    def step_to(self, t_next: float) -> bool:
        """Advance to ``t_next``; False on a non-finite state or a solver failure."""
        if self.method in FIXED_STEP_METHODS:
            # n whole steps then one shorter step: the output grid is hit exactly
            n = int(math.floor((t_next - self.t) / self.dt * (1.0 + 1e-12)))
            ok = True
            if n > 0:
                ok = self.model.advance(self.y, self.t, self.dt, n)
            rest = t_next - (self.t + n * self.dt)
            if ok and rest > 1e-12 * self.dt:
                ok = self.model.advance(self.y, self.t + n * self.dt, rest, 1)
            self.t = t_next
            return ok
        from scipy.integrate import DOP853

        # One solver per output interval, bounded at t_next: the reel command may change between
        # intervals, so no step may straddle a boundary. max_step: an adaptive step taken from the
        # smooth approach could otherwise jump clean over the short drag pulse.
        s = DOP853(self.model.rhs, self.t, self.y, t_next, rtol=self._rtol, atol=self._atol,
                   max_step=self._max_step, first_step=self._h)
        while s.status == "running":
            msg = s.step()
            if s.status == "failed" or msg is not None:
                return False
        self._h = min(s.step_size, self._max_step) if s.step_size else None
        self.y = s.y.copy()
        self.model.post_step(self.y)
        self.t = t_next
        return bool(np.all(np.isfinite(self.y)))


def simulate(scenario: Scenario | str | Path, overrides: dict | list | None = None,
             policy: str | Policy | None = None, progress: bool = False,
             record_states: bool = False) -> SimulationResult:
    """Run ``scenario`` through its atmospheric pass.

    Parameters
    ----------
    scenario : a :class:`Scenario`, a path, or the name of a file in ``configs/scenarios``
    overrides : ``{"section.key": value}`` (file units) or ``["section.key=value", ...]``
    policy : the reel policy: a :class:`~tether_env.policies.Policy` or a spec string
        (``passive``, ``rate:<m/s>``, ``tension:<N>``, ``schedule:<file.yaml>``, and the agents'
        ``npc``, ``ppo:<run dir>``, ... of :mod:`agents.evaluation.registry`); default passive.
        It is asked for a command every ``run.ctrl_dt_s`` (default ``run.output_dt_s``); commands outside the deployer's
        limits are clipped and counted (``commands_clipped``).
    progress : show a progress bar (tqdm) over simulated time
    record_states : also keep the full state vector at every sample (``series["state"]``)

    Notes
    -----
    With RK4 and a model with compiled recording kernels (``model.kernels.sample``; the lumped and
    dumbbell models) the sampling loop runs compiled (:mod:`tether_env.physics.recording`) and
    Python is entered once per control step, for the policy; otherwise (DOP853, a model without
    kernels) one sample at a time through :meth:`~tether_env.physics.model.TetherModel.diagnostics`.
    Both record the same numbers, bit for bit.
    """
    scn = load_scenario(scenario, overrides)
    pol = policies.from_spec(policy)
    pol.reset(scn)
    wall0 = time.perf_counter()
    model = make_model(scn)
    # before any step: a recording that cannot fit in memory is refused, with its estimate (a
    # model without a declared record: at its first sample, _sample_python)
    n_values = model_record_values(model, record_states)
    if n_values is not None:
        check_recording(scn, n_values)
    limits = {mode: deployer.command_range(scn.deployer, scn.tether, mode) for mode in deployer.MODES}
    y = model.initial_state()
    ig = scn.integrator
    integ = Integrator(model, y, ig.method, ig.dt_s, ig.rtol, ig.atol, scn.run.max_time_s,
                       max_step=scn.run.output_dt_s)
    n_clipped = 0
    what = f"policy {pol.name} command"

    last = [0.0, False]  # the last command and whether it was clipped

    def command(meas: dict | None) -> float:
        """The policy's command for ``meas``, clipped (and counted) and held by the model. ``None``:
        a constant policy's (:attr:`~tether_env.policies.Policy.constant`) last command again,
        without building the measurements or calling the policy."""
        nonlocal n_clipped
        if meas is None and pol.constant:
            n_clipped += last[1]
            return last[0]
        if meas is None:
            raise ValueError("command(None) is only for a constant policy")
        mode = pol.mode
        lo, hi = limits[mode]
        value, clipped = deployer.clip_command(pol.command(meas), lo, hi, name=what)
        n_clipped += clipped
        model.set_command(mode, value)
        last[0], last[1] = value, clipped
        return value

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=None, unit="sim-s", desc=f"simulate {scn.name} ({scn.model.kind})")
    kern = model.kernels
    compiled = integ.method in FIXED_STEP_METHODS and kern is not None and kern.sample is not None
    try:
        if compiled:
            series, outcome = _sample_compiled(scn, model, integ, command, bar, record_states, pol.constant)
        else:
            series, outcome = _sample_python(scn, model, integ, command, bar, record_states)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - wall0

    summary = _summary(scn, model, series, integ, outcome, wall)
    summary["policy"] = pol.name
    summary["commands_clipped"] = int(n_clipped)
    return SimulationResult(summary=summary, series=series, scenario=scn, final_state=integ.y.copy(),
                            model=model)


def _control_every(scn: Scenario) -> int:
    """The policy is asked every run.ctrl_dt_s: a whole number of output intervals (default one)."""
    return max(1, round(scn.run.control_dt_s / scn.run.output_dt_s))


def _sample_python(scn: Scenario, model: TetherModel, integ: Integrator, command, bar,
                   record_states: bool) -> tuple[dict[str, np.ndarray], str | None]:
    """simulate's sampling loop in Python, one sample at a time: the reference, and the path of
    DOP853 and of models without compiled recording. Returns (series, outcome or None)."""
    r_planet = scn.planet.radius_m
    r_start = scn.approach.initial_radius_m
    mu = model.mu
    dt_out = scn.run.output_dt_s
    ctrl_every = _control_every(scn)
    rows: list[dict] = []

    def record(t: float, y: np.ndarray) -> dict:
        r_cm, v_cm = model.cm_state(y)
        el = orbit_elements(mu, r_cm, v_cm)
        row = {"t_s": t, "cm_radius_m": float(np.linalg.norm(r_cm)),
               "cm_altitude_m": float(np.linalg.norm(r_cm) - r_planet),
               "eccentricity": el["eccentricity"], "specific_energy_J_kg": el["specific_energy_J_kg"],
               "radial_velocity_m_s": float(r_cm @ v_cm / np.linalg.norm(r_cm))}
        row.update(model.diagnostics(t, y))
        if record_states:
            row["state"] = y.copy()
        rows.append(row)
        return row

    def apply_policy(row: dict) -> None:
        row["command"] = command({k: row[k] for k in policies.MEASUREMENTS})

    row = record(0.0, integ.y)
    if model_record_values(model, record_states) is None:  # checked by simulate() otherwise
        check_recording(scn, sum(np.size(v) for v in row.values()))
    apply_policy(row)
    outcome = None
    t_exit = math.nan  # the exit time (tether_env.outcomes.track_exit), NaN until the pass is out
    k = 0
    passed_periapsis = False
    while True:
        k += 1
        t_next = k * dt_out
        if t_next > scn.run.max_time_s + 1e-9:
            outcome = OUT.SIMULATE_NAMES[OUT.TIME_LIMIT]
            break
        ok = integ.step_to(t_next)
        if bar is not None:
            bar.update(dt_out)
        if not ok:
            outcome = OUT.SIMULATE_NAMES[OUT.NUMERICAL_FAILURE]
            break
        row = record(t_next, integ.y)
        if OUT.is_impact(row["probe_altitude_m"], row["orbiter_altitude_m"]):
            row["command"] = model.cmd[1]
            outcome = OUT.SIMULATE_NAMES[OUT.IMPACT]
            break
        passed_periapsis, t_exit = OUT.track_exit(passed_periapsis, t_exit, t_next, row["radial_velocity_m_s"],
                                                  row["cm_radius_m"], r_start)
        if OUT.pass_over(t_next, t_exit, scn.run.settle_time_s):
            row["command"] = model.cmd[1]
            break
        if k % ctrl_every == 0:
            apply_policy(row)
        else:
            row["command"] = model.cmd[1]  # held over the control step
    return _stack(rows), outcome


#: the compiled sampling loop's row buffer holds the expected pass, at most this many bytes (a
#: longer run copies full buffers out and goes on)
SAMPLE_BUFFER_BYTES = 64e6


def _sample_compiled(scn: Scenario, model: TetherModel, integ: Integrator, command, bar,
                     record_states: bool, constant: bool = False) -> tuple[dict[str, np.ndarray], str | None]:
    """simulate's sampling loop compiled (the model's ``kernels.sample`` generator,
    :mod:`tether_env.physics.recording`): the same steps, rows and commands as
    :func:`_sample_python`, with Python entered once per control step (the policy; a ``constant``
    one is asked once and repeated by ``command(None)``) or full buffer. Returns (series, outcome
    or None)."""
    dt_out = scn.run.output_dt_s
    layout = [(k, ()) for k in rec.ORBIT_KEYS] + list(model.record_layout()) + [("command", ())]
    sizes = [math.prod(shape) for _, shape in layout]
    width = sum(sizes)
    n_state = model.layout.n_state
    per_row = 8 * (width + (n_state if record_states else 0))
    expected = int(expected_pass_time_s(scn) / dt_out) + 2
    cap = max(16, min(expected, int(SAMPLE_BUFFER_BYTES / per_row)))
    rows = np.zeros((cap, width))
    states = np.zeros((cap if record_states else 0, n_state))
    columns = {}
    c = 0
    for (key, shape), size in zip(layout, sizes, strict=True):
        columns[key] = (c, size, shape)
        c += size
    meas_keys = policies.MEASUREMENTS
    meas_cols = np.array([columns[key][0] for key in meas_keys])
    last = width - 1
    row_blocks, state_blocks = [], []
    gen = model.kernels.sample(integ.y, model.cmd, model.lane_args(), rows, states, integ.dt, dt_out,
                               scn.run.max_time_s, scn.approach.initial_radius_m, scn.run.settle_time_s,
                               _control_every(scn))
    end, n_rows, k_seen = OUT.RUNNING, 0, 0  # k: the output intervals stepped so far
    asked = False  # a constant policy is asked at t = 0 only (command(None) repeats it)
    for code, j, k in gen:
        if bar is not None and k > k_seen:
            bar.update((k - k_seen) * dt_out)
        k_seen = k
        if code == rec.SAMPLE_CONTROL and constant and asked:
            rows[j, last] = command(None)
        elif code == rec.SAMPLE_CONTROL:
            rows[j, last] = command(dict(zip(meas_keys, rows[j].take(meas_cols).tolist(), strict=True)))
            asked = True
        elif code == rec.SAMPLE_FULL:
            row_blocks.append(rows.copy())
            state_blocks.append(states.copy())
        else:
            end, n_rows = code, j + 1
    integ.t = k_seen * dt_out
    row_blocks.append(rows[:n_rows])
    state_blocks.append(states[:n_rows])
    table = np.concatenate(row_blocks) if len(row_blocks) > 1 else row_blocks[0]
    series = {}
    for key, (c, size, shape) in columns.items():
        if key == "command" and record_states:
            series["state"] = np.concatenate(state_blocks) if len(state_blocks) > 1 else state_blocks[0].copy()
        block = table[:, c:c + size]
        series[key] = np.ascontiguousarray(block.reshape((table.shape[0],) + shape))
    outcome = None if end == OUT.RUNNING else OUT.SIMULATE_NAMES[end]
    return series, outcome


def _stack(rows: list[dict]) -> dict[str, np.ndarray]:
    keys = rows[0].keys()
    return {k: np.asarray([r[k] for r in rows], dtype=float) for k in keys}


def _nanmax(a: np.ndarray) -> float | None:
    a = np.asarray(a, dtype=float)
    return None if a.size == 0 or np.all(np.isnan(a)) else float(np.nanmax(a))


def _summary(scn: Scenario, model: TetherModel, s: dict, integ: Integrator, outcome: str | None,
             wall: float) -> dict:
    mu = model.mu
    r_cm, v_cm = model.cm_state(integ.y)
    el = orbit_elements(mu, r_cm, v_cm)
    e_final = el["eccentricity"]
    captured = bool(e_final < 1.0) and outcome is None
    if outcome is None:
        outcome = OUT.SIMULATE_NAMES[OUT.CAPTURED if e_final < 1.0 else OUT.ESCAPED]
    km = 1e-3
    strength = scn.tether.strength_N
    max_t = _nanmax(s["tension_max_N"])
    max_temp = _nanmax(s["temperature_max_K"]) if scn.thermal.enabled else None
    bound = captured and el["apoapsis_m"] is not None and el["apoapsis_m"] < scn.planet.soi_radius_m
    # an impact or a numerical failure ends the pass early: its limits were never shown to hold
    ended_early = (OUT.SIMULATE_NAMES[OUT.IMPACT], OUT.SIMULATE_NAMES[OUT.NUMERICAL_FAILURE])
    within = (outcome not in ended_early and max_t is not None and max_t <= strength
              and (max_temp is None or max_temp <= scn.tether.melting_temperature_K))
    return {
        "scenario": scn.name,
        "model": scn.model.kind,
        "integrator": integ.method,
        "dt_s": None if math.isnan(integ.dt) else integ.dt,
        "outcome": outcome,
        "captured": captured,
        "bound_orbit": bool(bound),
        # the hard limits (breaking strength, melting point), not the mission's working limits
        # that the environment's costs and the evaluation's "within limits" use
        "within_hard_limits": bool(within),
        "captured_within_hard_limits": bool(bound and within),
        "within_limits": bool(within),  # alias of within_hard_limits (the documented key)
        "captured_within_limits": bool(bound and within),  # alias of captured_within_hard_limits
        "e_min": float(np.min(s["eccentricity"])),
        "e_final": float(e_final),
        "periapsis_km": float(el["periapsis_m"] * km),
        "apoapsis_km": None if el["apoapsis_m"] is None else float(el["apoapsis_m"] * km),
        "max_tension_N": max_t,
        "max_tension_orbiter_N": _nanmax(s["tension_orbiter_N"]),
        "max_tension_probe_N": _nanmax(s["tension_probe_N"]),
        # the slackest the tether got anywhere: along the profile where the model has one
        "min_tension_N": float(np.nanmin(s["tension_profile_N"]) if "tension_profile_N" in s
                               else min(np.nanmin(s["tension_probe_N"]), np.nanmin(s["tension_orbiter_N"]))),
        "strength_N": strength,
        "exceeds_strength": bool(max_t is not None and max_t > strength),
        "max_temperature_K": max_temp,
        "melting_temperature_K": scn.tether.melting_temperature_K,
        "exceeds_melting": bool(max_temp is not None and max_temp > scn.tether.melting_temperature_K),
        "min_probe_altitude_km": float(np.min(s["probe_altitude_m"]) * km),
        "tether_length_final_km": float(s["deployed_length_m"][-1] * km),
        "max_reel_speed_m_s": float(np.max(np.abs(s["reel_speed_m_s"]))),
        "deployer_work_J": float(s["reel_work_J"][-1]),
        "sim_time_s": float(s["t_s"][-1]),
        "wall_time_s": wall,
    }
