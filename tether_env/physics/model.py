"""The interface every tether model (rigid, dumbbell, lumped) offers to the drivers.

``simulate``, the Gymnasium environment and the benchmarks only talk to a model through this
interface, so one driver serves every fidelity and no physics is copied between them.

A model owns its kernel parameters (built once from a :class:`~tether_env.scenario.Scenario`)
and a flat float64 state vector ``y``. The numba kernels do the work; the class only orchestrates.
"""

from __future__ import annotations

import abc
import math
from typing import Any, ClassVar, NamedTuple

import numpy as np

from tether_env.physics.deployer import MODES

#: Diagnostics every model reports (scalars, SI). Models may add more (profiles as arrays).
COMMON_DIAGNOSTICS = (
    "tension_orbiter_N",  # tether tension at the orbiter end
    "tension_probe_N",  # tether tension at the probe end
    "tension_max_N",  # largest tension anywhere along the tether at this instant
    "temperature_max_K",  # hottest tether temperature (NaN when the thermal model is off)
    "temperature_mean_K",  # mean tether temperature (NaN when the thermal model is off)
    "probe_altitude_m",  # probe distance from the planet's centre minus the planet's radius
    "orbiter_altitude_m",
    "alpha_rad",  # in-plane libration angle of the probe-to-orbiter chord from the local vertical
    "length_m",  # chord length probe to orbiter
)
#: the reel's diagnostics, also required (simulate's measurements and summary read them)
REEL_DIAGNOSTICS = (
    "deployed_length_m",  # deployed rest length
    "reel_speed_m_s",  # + paying out
    "reel_work_J",  # work done by the reel on the tether
    "tension_reel_N",  # tension at the deployer
)


class StateLayout(NamedTuple):
    """Where the drivers find things in a model's flat state vector ``y`` (indices)."""

    n_state: int  # length of y
    deployed_length: int  # L_d, the deployed rest length, m
    reel_speed: int  # v_reel, m/s (+ paying out)
    reel_work: int  # W_reel, the work done by the reel, J


class ModelKernels(NamedTuple):
    """The compiled kernels a model offers the environment, one set per model class. Each takes the
    model's per-lane arguments ``args`` (:meth:`TetherModel.lane_args`, one tuple per model: its
    kernel parameters and workspace) and the reel command ``cmd`` ((2,) float64 [mode, value],
    :data:`tether_env.physics.deployer.MODES`) as explicit arguments:

    - ``advance(y, dt, n_steps, cmd, args) -> int``: ``n_steps`` RK4 steps of ``dt`` (s) in place on
      ``y``; 0, or 1 if the state went non-finite (``y`` then holds the last finite state): what
      :meth:`TetherModel.advance` does with ``cmd`` held;
    - ``measure(out, y, cmd, args)``: the measurement row of ``y`` into ``out``
      (:mod:`tether_env.physics.measure`), including ``M_TENSION_PEAK``: the largest tension at
      the integration steps since the previous ``measure`` call (``advance`` accumulates it in the
      lane's work arrays, ``measure`` reads and resets it; the environment never lets it read below
      ``M_TENSION_MAX``, so a model that does not track it is checked at the control steps only);
    - ``step_lanes(ys, cmds, out, dt, n_steps, lane_args, active, status)``: for every ``active[i]``
      in parallel (``prange``), ``status[i] = advance(ys[i], dt, n_steps, cmds[i], lane_args[i]) != 0``
      then ``measure(out[i], ys[i], cmds[i], lane_args[i])``; ``lane_args`` a numba typed List.
      One batched kernel per model module, calling its kernels by name, so that numba caches it on
      disk (a kernel taking other kernels as arguments is recompiled in every process).

    Optional, for ``simulate`` (:mod:`tether_env.physics.recording`; without them it records
    through :meth:`TetherModel.diagnostics` in Python, one sample at a time):

    - ``record(row, t, y, cmd, args)``: the row ``simulate`` records at time ``t`` for ``y``, bit
      for bit the Python row (:meth:`TetherModel.record_layout` names its columns);
    - ``sample(y, cmd, args, rows, states, dt, dt_out, max_time, r_start, settle, ctrl_every)``:
      ``simulate``'s sampling loop as a numba generator that yields at every control step (the
      caller's policy sets ``cmd``), so Python is entered once per command, not once per sample.

    The recording kernels mirror the class's own :meth:`TetherModel.diagnostics` and
    :meth:`TetherModel.cm_state`: a subclass that changes either sets ``record`` and ``sample`` to
    None (``kernels._replace(record=None, sample=None)``).
    """

    advance: Any
    measure: Any
    step_lanes: Any
    record: Any = None
    sample: Any = None


class TetherModel(abc.ABC):
    """Base class: a tether model built from a scenario.

    The contract with the drivers (``simulate``, the environment): the state (:meth:`initial_state`,
    :attr:`layout`), the time step (:attr:`dt_stability_s`, :meth:`check_dt`), the physics
    (:meth:`advance` holding :attr:`cmd`, :meth:`rhs`) and the outputs (:meth:`cm_state`,
    :meth:`diagnostics` with at least :data:`COMMON_DIAGNOSTICS`, :meth:`bead_positions`,
    :meth:`deployer_state`) and two parameter sets: ``tp`` (:class:`~tether_env.physics.thermal.
    ThermalParams`, ``thermal.params_from_scenario``: the environment reads the resolved
    ``reference_temperature_K``) and ``dp`` (:class:`~tether_env.physics.deployer.DeployerParams`,
    ``deployer.from_config``). A model with compiled kernels also sets :attr:`kernels` and
    :meth:`lane_args`; without them (``kernels = None``) the environment steps it through
    :meth:`advance` and measures it through :func:`tether_env.physics.measure.measure_python`.
    docs/adding-a-model.md walks through a new model.
    """

    #: thermal kernel parameters (set by the subclass)
    tp: Any
    #: deployer kernel parameters (set by the subclass)
    dp: Any

    #: model name as in ``model.kind``
    kind: str = ""
    #: the compiled kernels of the model class (None: the environment uses the Python interface)
    kernels: ClassVar[ModelKernels | None] = None

    def __init__(self, scenario):
        self.scenario = scenario
        self.mu = scenario.planet.mu_m3_s2
        #: the reel command [mode, value] that :meth:`advance` holds (:meth:`set_command`)
        self.cmd = np.zeros(2)

    def lane_args(self) -> tuple:
        """The per-lane argument tuple of :attr:`kernels` (kernel parameters and workspace, built
        from the model as it is now: everything but the state and the command)."""
        raise NotImplementedError(f"the {self.kind} model has no compiled kernels")

    @property
    @abc.abstractmethod
    def layout(self) -> StateLayout:
        """Where the state vector keeps what the drivers read (:class:`StateLayout`)."""

    # --- state -------------------------------------------------------------------------------
    @abc.abstractmethod
    def initial_state(self) -> np.ndarray:
        """The state at t = 0 (Table 1 and docs/physics.md's ``tether.initial_stretch``)."""

    @abc.abstractmethod
    def state_scale(self) -> np.ndarray:
        """A typical magnitude of each state component (for DOP853's absolute tolerance)."""

    # --- time stepping -------------------------------------------------------------------------
    @property
    @abc.abstractmethod
    def dt_stability_s(self) -> float:
        """The largest RK4 step that is stable for this discretisation, s."""

    def default_dt(self) -> float:
        """``integrator.step_fraction`` x the stability limit, s."""
        return self.scenario.integrator.step_fraction * self.dt_stability_s

    def check_dt(self, dt: float) -> None:
        """Refuse a step above the RK4 stability limit, naming the limit."""
        if not np.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"integrator.dt_s: value {dt!r} must be a positive number of seconds")
        if dt > self.dt_stability_s:
            raise ValueError(
                f"integrator.dt_s: value {dt:.6g} s is above the RK4 stability limit "
                f"{self.dt_stability_s:.6g} s of the {self.kind} model (highest axial mode); "
                f"choose dt_s <= {self.dt_stability_s:.6g} s (default {self.default_dt():.6g} s)")

    def spin_limit_error(self, m_star_kg: float):
        """The error for an equilibrium start (``tether.initial_stretch: equilibrium``) whose spin is
        too fast for the tether: the centrifugal tension ``m* l w^2`` of a tether of reduced mass
        ``m*`` spinning at ``w`` grows with the stretch faster than the tether's stiffness ``EA / L``
        resists once ``w^2 > EA / (L m*)``, so no stretched equilibrium exists (the dumbbell's
        equilibrium ``l = L / (1 - m* L w^2 / EA)``; the lumped chain's limit is close to it).
        Returns a :class:`~tether_env.scenario.ScenarioError` (a ValueError) naming the keys and the
        limit."""
        from tether_env.errors import ScenarioError

        scn = self.scenario
        tet = scn.tether
        orbital = self.orbital_rate_rad_s()
        w = orbital + tet.alphadot0_rad_s
        w_max = math.sqrt(tet.axial_stiffness_N / (tet.length_m * m_star_kg))
        return ScenarioError(
            f"{scn.source}: keys 'tether.alphadot0_rad_s' (value {tet.alphadot0_rad_s:g}) and "
            f"'tether.youngs_modulus_GPa' (value {tet.youngs_modulus_Pa / 1e9:g}): the spin is too fast for the "
            f"tether to hold: at {abs(w):.4g} rad/s (alphadot0 plus the orbital rate {orbital:.3g} rad/s) the "
            f"centrifugal tension grows with the stretch faster than the tether's stiffness "
            f"EA = {tet.axial_stiffness_N:.4g} N resists, so no stretched equilibrium exists "
            f"(tether.initial_stretch: equilibrium). The limit is about |spin| < sqrt(EA / (L m*)) = "
            f"{w_max:.4g} rad/s for this tether (L = tether.length_km, m* = {m_star_kg:.4g} kg its reduced "
            f"mass), i.e. tether.alphadot0_rad_s inside about [{-w_max - orbital:.4g}, {w_max - orbital:.4g}]; "
            f"lower |tether.alphadot0_rad_s|, raise tether.youngs_modulus_GPa, or start "
            f"tether.initial_stretch: unstretched")

    def orbital_rate_rad_s(self) -> float:
        """The centre of mass's angular rate at the start, rad/s (|r x v| / r^2)."""
        from tether_env.physics.orbit import hyperbola_state

        ap = self.scenario.approach
        r, v, _ = hyperbola_state(self.mu, ap.semi_major_axis_m, ap.eccentricity, ap.initial_radius_m,
                                  ap.inclination_rad)
        return float(np.linalg.norm(np.cross(r, v)) / np.dot(r, r))

    def set_command(self, mode: str, value: float) -> None:
        """Hold a reel command over the next steps: ``mode`` "rate" (m/s, + = pay out) or
        "tension" (N at the orbiter). The value is used as given: clip it first
        (:func:`tether_env.physics.deployer.clip_command`)."""
        if mode not in MODES:
            raise ValueError(f"deployer mode {mode!r} is not one of {', '.join(MODES)}")
        if not math.isfinite(value):
            raise ValueError(f"deployer command {value!r} is not a finite number")
        self.cmd[0] = MODES[mode]
        self.cmd[1] = value

    def deployer_state(self, y: np.ndarray) -> tuple[float, float, float]:
        """(deployed rest length m, reel speed m/s, work done by the reel J)."""
        lay = self.layout
        return float(y[lay.deployed_length]), float(y[lay.reel_speed]), float(y[lay.reel_work])

    def stowed_elastic_energy(self, y: np.ndarray) -> float:
        """Elastic energy of the tether stowed on the reel at its winding tension, J (0 for an
        unstrained store; :mod:`tether_env.physics.deployer`)."""
        from tether_env.physics.deployer import stowed_elastic_energy

        return stowed_elastic_energy(self.deployer_state(y)[0], self.dp)

    def post_step(self, y: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Called after each output interval of an integrator that owns its steps (DOP853): models
        that remesh (the lumped tether's reel) do it here. In place; no-op by default."""

    @abc.abstractmethod
    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """dy/dt (allocates; for scipy's solve_ivp reference integrator)."""

    @abc.abstractmethod
    def advance(self, y: np.ndarray, t: float, dt: float, n_steps: int) -> bool:
        """Take ``n_steps`` RK4 steps of ``dt`` in place on ``y``; False if the state became
        non-finite (the state is then left as it was when that happened)."""

    # --- outputs -----------------------------------------------------------------------------
    @abc.abstractmethod
    def cm_state(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre-of-mass position and velocity (inertial, m and m/s), each shape (3,)."""

    @abc.abstractmethod
    def bead_positions(self, y: np.ndarray) -> np.ndarray:
        """Inertial positions of the model's point masses, probe first, orbiter last, (N, 3), m."""

    @abc.abstractmethod
    def diagnostics(self, t: float, y: np.ndarray) -> dict:
        """At least :data:`COMMON_DIAGNOSTICS` and :data:`REEL_DIAGNOSTICS`; arrays for profiles are
        allowed (``tension_profile_N``: the tension along the tether, for its minimum)."""

    def record_layout(self) -> tuple[tuple[str, tuple], ...]:
        """The diagnostic columns of the compiled ``record`` kernel (:class:`ModelKernels`): (key,
        shape of one sample) in the order of :meth:`diagnostics`. Only models with that kernel."""
        raise NotImplementedError(f"the {self.kind} model has no compiled recording")

    @abc.abstractmethod
    def energy(self, y: np.ndarray) -> float:
        """Total mechanical energy: kinetic + gravitational + elastic, J."""

    @abc.abstractmethod
    def angular_momentum(self, y: np.ndarray) -> np.ndarray:
        """Total angular momentum about the planet's centre, kg m^2/s, shape (3,)."""
