"""Reel policies: one small interface shared by ``simulate``, the Gymnasium environment and
``agents/``.

A policy sees the spacecraft's measurements (a dict, SI units, see :data:`MEASUREMENTS`) at each
control step and returns a command for the deployer in physical units: a reel speed (m/s,
positive = pay out) in mode ``"rate"``, or an orbiter-end tension (N) in mode ``"tension"``.
The driver clips the command to the deployer's limits (and counts the clipping).

Spec strings (the CLI's ``--policy``)::

    passive                 no reeling (the paper's baseline; the default)
    rate:<m/s>              constant commanded reel speed
    tension:<N>             constant commanded tension at the orbiter
    schedule:<file.yaml>    piecewise-linear rate, length or tension versus time or a measurement

and, when the agents are importable (``agents``), every
name of their registry (:mod:`agents.evaluation.registry`: ``open-loop-optimized``, ``tension-setpoint``,
``npc``, ``ppo:<run dir>``), looked up only when a spec is none of the above.
"""

from __future__ import annotations

import abc
import copy
import math
from pathlib import Path

import numpy as np

#: what a policy may read (all SI): the driver fills every key at every control step
MEASUREMENTS = (
    "t_s",  # time since the start, s
    "cm_radius_m", "cm_altitude_m",  # orbiter navigation: centre-of-mass radius and altitude, m
    "radial_velocity_m_s",  # m/s
    "eccentricity", "specific_energy_J_kg",  # osculating orbit of the centre of mass
    "deployed_length_m", "reel_speed_m_s",  # deployer encoder
    "tension_reel_N",  # tension measured at the deployer
    "temperature_max_K",  # a tether temperature (NaN without the thermal model)
    "probe_altitude_m",  # m
)


class Policy(abc.ABC):
    """A reel policy. Subclasses set :attr:`mode` and implement :meth:`command`.

    **Lanes.** :meth:`reset_batch` and :meth:`command_batch` fly ``n`` independent episodes at once
    (the lanes of :class:`tether_env.envs.vector.TetherAerocaptureVectorEnv`, as
    ``agents.evaluation.evaluate`` does): each lane has its own policy state, and lane i's commands are exactly
    those :meth:`reset` and :meth:`command` give on that lane's measurements alone. The default keeps
    one deep copy of the policy per lane and loops over them (correct for any policy); policies whose
    command is a formula vectorise it (passive, constants, schedules) or batch their expensive part
    (:class:`agents.policies.ppo.PPOPolicy`: one network call per control step for all lanes).
    """

    #: "rate" (command in m/s) or "tension" (command in N)
    mode: str = "rate"
    name: str = "policy"
    #: whether ``agents.evaluation.evaluate`` may fly this policy's seeds as lanes of a vector environment,
    #: beside the other policies on shared lanes (:func:`tether_env.envs.rollout.run_shared`): its
    #: :meth:`command_batch` gives each lane what :meth:`command` gives alone, whatever the batch;
    #: False: one episode at a time (the default, for policies this package does not know; a
    #: stochastic PPO agent, npc-identify-select)
    batchable: bool = False
    #: whether the command never changes (it ignores the measurements and time): ``simulate`` then
    #: asks once, at t = 0, and holds it, instead of returning to Python at every control step
    constant: bool = False

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # a subclass with its own command() is not constant unless it says so itself (a ramp built
        # on ConstantRate must not be held at its t = 0 command)
        if "command" in cls.__dict__ and "constant" not in cls.__dict__:
            cls.constant = False

    def reset(self, scenario) -> None:  # noqa: B027 - optional hook
        """Called once at the start of a run with the scenario."""

    @abc.abstractmethod
    def command(self, measurements: dict) -> float:
        """The command for the next control step, in physical units."""

    def reset_batch(self, scenario, n: int) -> None:
        """Start ``n`` lanes, each as :meth:`reset` with ``scenario`` (the nominal scenario: a policy
        does not know an episode's draw). Default: ``n`` deep copies of this policy, each reset, so
        that any state a policy keeps is per lane."""
        n = lane_count(n)
        lanes = self.__dict__.pop("_lane_policies", None)
        try:
            copies = [copy.deepcopy(self) for _ in range(n)]
        finally:
            if lanes is not None:
                self._lane_policies = lanes
        for p in copies:
            p.reset(scenario)
        self._lane_policies = copies

    def command_batch(self, measurements: list[dict], lanes=None) -> np.ndarray:
        """The commands (float64 array, physical units) of lanes ``lanes`` (indices into the
        :meth:`reset_batch` lanes, default all of them in order) from their measurements, one dict
        per lane in the same order. Default: each lane's copy's :meth:`command`."""
        copies = self.__dict__.get("_lane_policies")
        if copies is None:
            raise RuntimeError(f"{self.name}: command_batch() before reset_batch()")
        idx = lane_indices(lanes, measurements, len(copies))
        return np.array([copies[i].command(m) for i, m in zip(idx, measurements, strict=True)], dtype=float)


def lane_count(n) -> int:
    """``n`` as a lane count (ValueError naming ``n`` unless a positive integer)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: {n!r} is not a positive integer (the number of lanes)")
    return int(n)


def lane_indices(lanes, measurements, n: int) -> np.ndarray:
    """``lanes`` as an int64 index array (None: 0..n-1), checked against the measurements (one dict
    per lane) and the lane count ``n`` of :meth:`Policy.reset_batch` (each lane at most once: a policy
    advances a lane's state once per call)."""
    if not isinstance(measurements, (list, tuple)):
        raise ValueError(f"measurements: a list of per-lane measurement dicts is needed, got "
                         f"{type(measurements).__name__}")
    idx = np.arange(n) if lanes is None else np.asarray(lanes).reshape(-1)
    if lanes is not None and idx.size and idx.dtype.kind not in "iu":
        raise ValueError(f"lanes: {lanes!r} is not an array of lane indices (integers)")
    if len(idx) != len(measurements):
        raise ValueError(f"measurements: {len(measurements)} dicts for {len(idx)} lanes")
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        raise ValueError(f"lanes: indices must lie in [0, {n}) (the lanes of reset_batch), got {idx.min()}..{idx.max()}")
    if np.unique(idx).size != idx.size:
        raise ValueError("lanes: a lane is named more than once")
    return idx.astype(np.int64)


class StatelessPolicy(Policy):
    """A policy without per-episode state (what :meth:`reset` sets depends on the scenario only), whose
    command is a function of the measurements: its lanes need no copies (:meth:`reset_batch` resets
    it once) and :meth:`command_batch` is vectorised (:meth:`vector_command`)."""

    batchable = True

    def reset_batch(self, scenario, n: int) -> None:
        self._n_lanes = lane_count(n)
        self.reset(scenario)

    def command_batch(self, measurements: list[dict], lanes=None) -> np.ndarray:
        n = self.__dict__.get("_n_lanes")
        if n is None:
            raise RuntimeError(f"{self.name}: command_batch() before reset_batch()")
        lane_indices(lanes, measurements, n)
        return self.vector_command(measurements)

    def vector_command(self, measurements: list[dict]) -> np.ndarray:
        """The commands of the lanes, elementwise the same floating-point operations as :meth:`command`."""
        raise NotImplementedError


class Passive(StatelessPolicy):
    """The paper's case: the reel holds (rate 0)."""

    name = "passive"
    constant = True

    def command(self, measurements: dict) -> float:
        return 0.0

    def vector_command(self, measurements: list[dict]) -> np.ndarray:
        return np.zeros(len(measurements))


class ConstantRate(StatelessPolicy):
    name = "rate"
    constant = True

    def __init__(self, speed_m_s: float):
        self.speed_m_s = float(speed_m_s)
        self.name = f"rate:{speed_m_s:g}"

    def command(self, measurements: dict) -> float:
        return self.speed_m_s

    def vector_command(self, measurements: list[dict]) -> np.ndarray:
        return np.full(len(measurements), self.speed_m_s)


class ConstantTension(StatelessPolicy):
    mode = "tension"
    name = "tension"
    constant = True

    def __init__(self, tension_N: float):
        self.tension_N = float(tension_N)
        self.name = f"tension:{tension_N:g}"

    def command(self, measurements: dict) -> float:
        return self.tension_N

    def vector_command(self, measurements: list[dict]) -> np.ndarray:
        return np.full(len(measurements), self.tension_N)


#: quantities a schedule may be a function of, with the unit in the file and the SI factor
SCHEDULE_AXES = {
    "time_s": ("t_s", 1.0),
    "cm_altitude_km": ("cm_altitude_m", 1e3),
    "probe_altitude_km": ("probe_altitude_m", 1e3),
    "radial_velocity_m_s": ("radial_velocity_m_s", 1.0),
    "eccentricity": ("eccentricity", 1.0),
}
SCHEDULE_MODES = {"rate_m_s": "rate", "length_km": "rate", "tension_N": "tension"}


class Schedule(StatelessPolicy):
    """Piecewise-linear open-loop schedule read from YAML::

        # commanded reel speed (m/s) versus time (s)
        versus: time_s           # or cm_altitude_km, probe_altitude_km, radial_velocity_m_s, eccentricity
        command: rate_m_s        # rate_m_s | length_km | tension_N
        points:                  # [x, value] pairs, x strictly increasing; held flat outside
          - [0, 0]
          - [200, 10]
          - [300, -10]
        length_time_constant_s: 10   # length_km only: rate = (L_cmd - L_d) / tau

    ``length_km`` follows a commanded deployed length with a proportional rate law.
    """

    def __init__(self, versus: str, command: str, points, length_time_constant_s: float = 10.0,
                 source: str = "<schedule>"):
        if not isinstance(versus, str) or versus not in SCHEDULE_AXES:
            raise ValueError(f"{source}: key 'versus': value {versus!r} is not one of {', '.join(SCHEDULE_AXES)}")
        if not isinstance(command, str) or command not in SCHEDULE_MODES:
            raise ValueError(f"{source}: key 'command': value {command!r} is not one of "
                             f"{', '.join(SCHEDULE_MODES)}")
        expected = "expected a non-empty list of finite [x, value] number pairs"
        if not isinstance(points, (list, tuple, np.ndarray)) or len(points) == 0:
            raise ValueError(f"{source}: key 'points': {expected}, got {points!r}")
        for j, pair in enumerate(points):
            if (not isinstance(pair, (list, tuple, np.ndarray)) or len(pair) != 2
                    or not all(_is_number(v) for v in pair)):
                raise ValueError(f"{source}: key 'points': entry {j} is {pair!r}; {expected}")
        try:
            pts = np.asarray(points, dtype=float)
        except OverflowError:
            raise ValueError(f"{source}: key 'points': a value is beyond the float range; {expected}") from None
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 1 or not np.all(np.isfinite(pts)):
            raise ValueError(f"{source}: key 'points': {expected}, got {points!r}")
        if np.any(np.diff(pts[:, 0]) <= 0):
            raise ValueError(f"{source}: key 'points': x values must increase strictly")
        try:
            tau_ok = _is_number(length_time_constant_s) and math.isfinite(float(length_time_constant_s)) \
                and float(length_time_constant_s) > 0
        except OverflowError:
            tau_ok = False
        if not tau_ok:
            raise ValueError(f"{source}: key 'length_time_constant_s': value {length_time_constant_s!r} "
                             f"must be a finite number > 0 (s)")
        self.versus, self.kind = versus, command
        self.key, self.x_factor = SCHEDULE_AXES[versus]
        self.x = pts[:, 0] * self.x_factor
        self.values = pts[:, 1] * (1e3 if command == "length_km" else 1.0)
        self.tau = float(length_time_constant_s)
        self.mode = SCHEDULE_MODES[command]
        self.name = f"schedule:{Path(source).name}"

    @classmethod
    def from_file(cls, path: str | Path) -> Schedule:
        from tether_env.scenario import load_yaml_file

        path = Path(path)
        raw = load_yaml_file(path, "schedule", error=ValueError)
        if not isinstance(raw, dict):
            raise ValueError(f"{path}: a schedule is a mapping with keys versus, command, points")
        allowed = {"versus", "command", "points", "length_time_constant_s", "description"}
        unknown = set(raw) - allowed
        if unknown:
            raise ValueError(f"{path}: unknown key '{sorted(unknown)[0]}'; allowed keys: {', '.join(sorted(allowed))}")
        for key in ("versus", "command", "points"):
            if key not in raw:
                raise ValueError(f"{path}: key '{key}' is missing")
        return cls(raw["versus"], raw["command"], raw["points"], raw.get("length_time_constant_s", 10.0),
                   source=str(path))

    def command(self, measurements: dict) -> float:
        value = float(np.interp(measurements[self.key], self.x, self.values))
        if self.kind == "length_km":
            return (value - measurements["deployed_length_m"]) / self.tau
        return value

    def vector_command(self, measurements: list[dict]) -> np.ndarray:
        value = np.interp(np.array([m[self.key] for m in measurements], dtype=float), self.x, self.values)
        if self.kind == "length_km":
            return (value - np.array([m["deployed_length_m"] for m in measurements], dtype=float)) / self.tau
        return value


def _is_number(v) -> bool:
    """A real number, or a string that reads as one (PyYAML reads ``1e5`` as a string); not a bool
    or a container."""
    if isinstance(v, str):
        try:
            float(v)
        except ValueError:
            return False
        return True
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def from_spec(spec: str | Policy | None) -> Policy:
    """A policy from a spec string (see the module docstring) or an existing policy."""
    if spec is None:
        return Passive()
    if isinstance(spec, Policy):
        return spec
    text = str(spec).strip()
    name, _, arg = text.partition(":")
    if name == "passive" and not arg:
        return Passive()
    if name in ("rate", "tension"):
        try:
            value = float(arg)
        except ValueError:
            raise ValueError(f"--policy {text!r}: '{arg}' is not a number; expected {name}:<"
                             f"{'m/s' if name == 'rate' else 'N'}>") from None
        if not math.isfinite(value):
            raise ValueError(f"--policy {text!r}: the command must be finite")
        return ConstantRate(value) if name == "rate" else ConstantTension(value)
    if name == "schedule" and arg:
        from tether_env.resources import find

        return Schedule.from_file(find(arg) or arg)  # a path, or a shipped configs/... name
    agents = _agent_registry()
    if agents is not None:
        if text in agents.NAMES or (arg and f"{name}:" in {n.partition("<")[0] for n in agents.NAMES}):
            # a form the registry knows: its own message says what is wrong (a folder that does
            # not exist, a file that is not a policy), not this list of forms
            return agents.make_policy(text)
        try:
            return agents.make_policy(text)
        except ValueError:
            pass
        extra = ", " + ", ".join(agents.NAMES)
    else:
        extra = ""
    raise ValueError(f"--policy {text!r}: expected passive, rate:<m/s>, tension:<N>, schedule:<file.yaml>{extra}")


def _agent_registry():
    """The agents' policy registry (:mod:`agents.evaluation.registry`), looked
    up only when a spec is not one of this module's; None when the agents are not importable."""
    import importlib

    try:
        return importlib.import_module("agents.evaluation.registry")
    except ImportError:
        return None
