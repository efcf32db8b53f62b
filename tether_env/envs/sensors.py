"""Sensor noise: what the spacecraft's sensors add to the measurements a policy reads.

The environment's measurement row is exact (float64 physics). A flight computer does not read it:
it reads navigation, a load cell and a thermometer, each with its own error. Without noise an
observation carries differences no sensor resolves (the energy the pass has taken by 50 s differs by
0.0085 J/kg between density 0.9 and 1.1, against a flight-like 50 J/kg; README, The held ceiling),
and a learner or an optimiser will use them. ``sensor_noise=`` (make and the vector environment)
adds white Gaussian noise, drawn afresh at every control step and seeded per episode, to what a
policy sees: the observation (:data:`tether_env.envs.core.MEASURED_OBS`) and the measurement dicts
(:func:`tether_env.envs.core.measurements`, which the scripted and selecting policies read). The
reward, the costs, the limits, the termination and ``info``'s readouts keep reading the truth: the
benchmark judges the flight, not what the sensors said of it.

What is noised, per measurement key (SI):

* ``cm_radius_m``: navigation's position; ``cm_altitude_m`` carries the same error (one position);
* ``radial_velocity_m_s``: navigation's velocity along the radius;
* ``specific_energy_J_kg``: navigation's orbital energy; ``eccentricity`` is re-derived from the
  sensed energy and the angular momentum, ``e^2 = 1 + 2 eps h^2 / mu^2`` (the same orbit, so the two
  readouts carry one error, not two);
* ``tension_reel_N``: the load cell at the deployer;
* ``temperature_max_K``: the tether's hottest temperature;
* ``probe_altitude_m``: the probe's navigation;
* ``deployed_length_m``, ``reel_speed_m_s``: the reel's encoder, exact in ``"flight"`` (it resolves
  millimetres), noisy if a mapping gives them a sigma.

:data:`FLIGHT_SIGMAS` are the one-sigmas the noise studies use (``agents.select_noise``,
``agents.identifiability``): energy 50 J/kg (~1 cm/s of velocity knowledge at ~4.7 km/s),
navigation positions 100 m, radial velocity 5 cm/s, a load cell 10 N (~0.4 % of the 2.6 kN the
tether carries at 150 s), a temperature reading 2 K. White noise is the sensors' best case
(no bias, no drift, no correlation between steps): a policy that fails with it fails in flight too.

Per-episode biases (``sensor_bias=``, off by default): offsets drawn once at the reset and held for
the whole episode, beside the white noise (:data:`FLIGHT_BIASES`, :func:`resolve_bias`). A
navigation bias of ``cm_radius_m`` moves ``cm_altitude_m`` with it and one of
``specific_energy_J_kg`` re-derives ``eccentricity`` from the biased energy, exactly as the noise
does (the sensed row is the truth plus the noise plus the bias through
:func:`tether_env.envs.kernels.sense_lanes`); the load cell has an offset and a scale-factor error,
``tension_reel_N`` read as ``(1 + s) T + b``; the thermometer an offset. The biases come from their
own generator, seeded from the same per-episode seed as the noise's generator on another stream
(:data:`BIAS_STREAM`), so the white noise of a seed is the same with and without them; without
noise, the episode's seed is drawn from the environment's generator as the noise's is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tether_env.physics import measure as K

#: the flight-like one-sigmas, SI, per measurement key (module docstring)
FLIGHT_SIGMAS = {"specific_energy_J_kg": 50.0, "probe_altitude_m": 100.0, "tension_reel_N": 10.0,
                 "temperature_max_K": 2.0, "cm_radius_m": 100.0, "radial_velocity_m_s": 0.05}

#: the measurement keys a sensor model may give a sigma, and their measurement columns (cm_altitude_m
#: and eccentricity follow cm_radius_m and specific_energy_J_kg: module docstring)
NOISE_COLUMNS = {"cm_radius_m": K.M_RADIUS, "radial_velocity_m_s": K.M_RADIAL_VELOCITY,
                 "specific_energy_J_kg": K.M_ENERGY, "tension_reel_N": K.M_TENSION_REEL,
                 "temperature_max_K": K.M_TEMPERATURE_MAX, "probe_altitude_m": K.M_PROBE_ALTITUDE,
                 "deployed_length_m": K.M_DEPLOYED_LENGTH, "reel_speed_m_s": K.M_REEL_SPEED}

#: the named sensor models
NAMED = {"flight": FLIGHT_SIGMAS}

#: a bound on |z| of any deviate ``numpy.random.Generator.standard_normal`` returns: its ziggurat's
#: tail is r + x with r = 3.654 and x = -ln(1 - U) / r for a 53-bit U, so |z| < 3.654 + 36.74 / 3.654
#: = 13.71. A sigma times it must be a finite float, or the sensed value can be infinite.
MAX_DEVIATE = 14.0
_MAX_SIGMA = float(np.finfo(np.float64).max) / MAX_DEVIATE


@dataclass(frozen=True)
class SensorModel:
    """Resolved sensor noise: the one-sigma (SI) of each noised measurement column."""

    name: str  # "flight" or "custom"
    level: float  # the multiplier the sigmas were scaled by
    sigmas: dict  # measurement key -> one-sigma, SI, the level applied (keys with a zero sigma left out)
    columns: np.ndarray  # int64, the measurement columns of ``sigmas``, in its order
    scale: np.ndarray  # float64, their sigmas

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One control step's noise, SI, shape ``(len(columns),)``. An episode draws a row at the
        reset (step 0) and one at each control step after it, in order, from its own generator
        (:class:`tether_env.envs.core.Batch`); ``standard_normal`` fills an array in order, so
        these rows are those of one ``(n_steps + 1, len(columns))`` table drawn at the reset, with
        nothing held for the steps not yet flown."""
        return rng.standard_normal(self.columns.shape[0]) * self.scale

    def to_dict(self) -> dict:
        """The JSON form (recorded with results)."""
        return {"name": self.name, "level": self.level, "sigmas": dict(self.sigmas)}


def _nonnegative(name: str, value, what: str) -> float:
    """``value`` as a float if it is a finite number >= 0, else ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(value)) or value < 0:
        raise ValueError(f"{name}: {value!r} must be a finite number >= 0 ({what})")
    return float(value)


def resolve(sensor_noise, level=1.0) -> SensorModel | None:
    """The sensor model of the environment arguments ``sensor_noise`` (None or "none": exact
    measurements; "flight": :data:`FLIGHT_SIGMAS`; or a mapping of measurement key to one-sigma, SI)
    and ``sensor_noise_level`` (a multiplier >= 0). None when nothing is noised (the environment is
    then exactly as without the argument). ValueError naming the argument and the allowed values."""
    level = _nonnegative("sensor_noise_level", level, "a multiplier of the sigmas")
    if sensor_noise is None or (isinstance(sensor_noise, str) and sensor_noise == "none"):
        if level != 1.0:
            raise ValueError(f"sensor_noise_level: {level:g} given without sensor_noise (use 'flight' or a mapping)")
        return None
    if isinstance(sensor_noise, str):
        if sensor_noise not in NAMED:
            raise ValueError(f"sensor_noise: {sensor_noise!r} is not one of 'none', {', '.join(map(repr, NAMED))} "
                             "or a mapping of measurement key to one-sigma (SI)")
        name, base = sensor_noise, NAMED[sensor_noise]
    elif isinstance(sensor_noise, dict):
        name, base = "custom", {}
        for key, sig in sensor_noise.items():
            if key not in NOISE_COLUMNS:
                raise ValueError(f"sensor_noise: unknown measurement {key!r}; noisable: {', '.join(NOISE_COLUMNS)}")
            base[key] = _nonnegative(f"sensor_noise[{key!r}]", sig, "a one-sigma, SI")
    else:
        raise ValueError(f"sensor_noise: {sensor_noise!r} is not None, 'none', 'flight' or a mapping of "
                         "measurement key to one-sigma (SI)")
    sigmas = {k: s * level for k, s in base.items() if s * level > 0.0}
    huge = [k for k, s in sigmas.items() if not math.isfinite(s)]
    if huge:
        raise ValueError(f"sensor_noise_level: {level:g} makes the sigma of {huge[0]} infinite")
    huge = [k for k, s in sigmas.items() if not math.isfinite(s * MAX_DEVIATE)]
    if huge:
        what = "sensor_noise_level" if name != "custom" else f"sensor_noise[{huge[0]!r}]" + (
            f" with sensor_noise_level {level:g}" if level != 1.0 else "")
        raise ValueError(f"{what}: the sigma of {huge[0]}, {sigmas[huge[0]]:g}, is too large: its noise (up to "
                         f"{MAX_DEVIATE:g} sigma) overflows a float; expected a sigma <= {_MAX_SIGMA:g}")
    if not sigmas:
        return None
    cols = np.array([NOISE_COLUMNS[k] for k in sigmas], dtype=np.int64)
    return SensorModel(name=name, level=level, sigmas=sigmas, columns=cols,
                       scale=np.array(list(sigmas.values()), dtype=np.float64))


#: the flight-like one-sigmas of the per-episode biases, SI (the load cell's scale factor: a fraction)
FLIGHT_BIASES = {
    # navigation's orbital energy: DSN-class approach orbit determination knows the velocity to
    # ~1 cm/s, and v dv at ~4.7 km/s is ~50 J/kg. An energy error of the orbit estimate is held
    # along a Keplerian arc (energy is a constant of the motion), so a bias, not only noise
    "specific_energy_J_kg": 50.0,
    # navigation's position: a few hundred metres of radial knowledge at the last orbit-
    # determination update before the pass, propagated on board through it
    "cm_radius_m": 250.0,
    # the probe's own navigation, the same class of knowledge as the orbiter's
    "probe_altitude_m": 250.0,
    # a strain-gauge load cell's zero offset, 0.5 % of a full scale of the ~8.5 kN breaking strength
    "tension_reel_N": 40.0,
    # its scale factor (sensitivity) error: 0.5 %, a calibrated strain-gauge cell over a flight's
    # temperature range
    "tension_reel_scale": 0.005,
    # the temperature sensor's offset: a few K (a class-1 thermocouple's tolerance is 1.5 K or
    # 0.4 % of the reading, a calibrated pyrometer's a few K at 1000-1500 K)
    "temperature_max_K": 3.0,
}

#: the keys a bias model may give a sigma: each noisable measurement's offset (SI), and the load
#: cell's scale factor error ``tension_reel_scale`` (a fraction of the reading)
BIAS_KEYS = (*NOISE_COLUMNS, "tension_reel_scale")

#: the named bias models
NAMED_BIASES = {"flight": FLIGHT_BIASES}

#: the spawn key of the biases' generator, ``SeedSequence(seed, spawn_key=(BIAS_STREAM,))``, beside
#: the noise's ``default_rng(seed)`` of the same per-episode seed: independent streams
BIAS_STREAM = 1

#: the largest sigma of the load cell's scale factor error: MAX_DEVIATE of them keep ``1 + s`` > 0
#: (the load cell never reads a tension with the wrong sign)
MAX_SCALE_SIGMA = 1.0 / MAX_DEVIATE


@dataclass(frozen=True)
class BiasModel:
    """Resolved per-episode sensor biases: the one-sigma of each biased measurement column's offset
    and of the load cell's scale factor error."""

    name: str  # "flight" or "custom"
    sigmas: dict  # key -> one-sigma (SI; tension_reel_scale a fraction), keys with a zero sigma left out
    columns: np.ndarray  # int64, the measurement columns of the offsets, in the order of ``sigmas``
    scale: np.ndarray  # float64, their sigmas
    gain_sigma: float  # the load cell's scale factor error's one-sigma (0: none)

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """An episode's biases, shape ``(len(columns) + 1,)``: the offsets (SI) at ``columns``, then
        the load cell's scale factor error ``s`` (its reading is ``(1 + s) T`` plus its offset)."""
        z = rng.standard_normal(self.columns.shape[0] + 1)
        out = np.empty_like(z)
        out[:-1] = z[:-1] * self.scale
        out[-1] = z[-1] * self.gain_sigma
        return out

    def to_dict(self) -> dict:
        """The JSON form (recorded with results)."""
        return {"name": self.name, "sigmas": dict(self.sigmas)}


def episode_bias_rng(seed: int) -> np.random.Generator:
    """The biases' generator of the episode whose noise generator is ``default_rng(seed)``."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(BIAS_STREAM,)))


def resolve_bias(sensor_bias) -> BiasModel | None:
    """The bias model of the environment argument ``sensor_bias`` (None or "none": no biases;
    "flight": :data:`FLIGHT_BIASES`; or a mapping of :data:`BIAS_KEYS` to one-sigma). None when
    nothing is biased (the environment is then exactly as without the argument). ValueError naming
    the argument and the allowed values."""
    if sensor_bias is None or (isinstance(sensor_bias, str) and sensor_bias == "none"):
        return None
    if isinstance(sensor_bias, str):
        if sensor_bias not in NAMED_BIASES:
            raise ValueError(f"sensor_bias: {sensor_bias!r} is not one of 'none', {', '.join(map(repr, NAMED_BIASES))} "
                             "or a mapping of measurement key to one-sigma")
        name, base = sensor_bias, dict(NAMED_BIASES[sensor_bias])
    elif isinstance(sensor_bias, dict):
        name, base = "custom", {}
        for key, sig in sensor_bias.items():
            if key not in BIAS_KEYS:
                raise ValueError(f"sensor_bias: unknown key {key!r}; allowed: {', '.join(BIAS_KEYS)}")
            what = "a one-sigma fraction of the reading" if key == "tension_reel_scale" else "a one-sigma, SI"
            base[key] = _nonnegative(f"sensor_bias[{key!r}]", sig, what)
    else:
        raise ValueError(f"sensor_bias: {sensor_bias!r} is not None, 'none', 'flight' or a mapping of "
                         "measurement key to one-sigma")
    sigmas = {k: s for k, s in base.items() if s > 0.0}
    gain = sigmas.get("tension_reel_scale", 0.0)
    if gain > MAX_SCALE_SIGMA:
        raise ValueError(f"sensor_bias['tension_reel_scale']: {gain:g} is too large; expected a sigma in "
                         f"[0, {MAX_SCALE_SIGMA:.4g}] (so that {MAX_DEVIATE:g} sigma keep the load cell's sign)")
    huge = [k for k, s in sigmas.items() if k != "tension_reel_scale" and not math.isfinite(s * MAX_DEVIATE)]
    if huge:
        raise ValueError(f"sensor_bias[{huge[0]!r}]: {sigmas[huge[0]]:g} is too large: its bias (up to "
                         f"{MAX_DEVIATE:g} sigma) overflows a float; expected a sigma in [0, {_MAX_SIGMA:g}]")
    if not sigmas:
        return None
    offsets = {k: s for k, s in sigmas.items() if k != "tension_reel_scale"}
    cols = np.array([NOISE_COLUMNS[k] for k in offsets], dtype=np.int64)
    return BiasModel(name=name, sigmas=sigmas, columns=cols, scale=np.array(list(offsets.values()), dtype=np.float64),
                     gain_sigma=float(gain))
