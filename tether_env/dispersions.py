"""Named, seeded dispersion sets: random perturbations of a scenario for robust control and
Monte Carlo studies. One table serves the Gymnasium environment and ``tether-aerocapture sweep``.

Each entry perturbs a scenario key (file units) about the scenario's own value:

====================================  ============  ===================================================
key                                   distribution  why
====================================  ============  ===================================================
atmosphere.density_scale              lognormal,    Mars's upper-atmosphere density varies by tens of
                                      sigma_ln      percent with season, dust and time of day; this
                                      from the      dominates the outcome (docs/physics.md); the width
                                      dispersion    is the scenario's own (default 0.15; benchmark v1
                                      section       sets its own, see its file)
atmosphere.perturbation               ``gram`` set  Mars-GRAM's density waves: altitude-varying,
(``gram`` only, instead of            only: GRAM    sigma_ln 0.085 at 60 km, 0.21 at 90 km, 0.31 at
density_scale)                        profile k or  100 km, correlation exp(-dh / 8.7 km); a pass
                                      fitted model  sees them as it descends
approach.initial_radius_km            normal,       navigation: where the pass starts (a few hundred
                                      sigma 0.2 km  metres)
tether.alpha0_deg                     normal,       libration phase at the start
                                      sigma 1 deg
tether.alphadot0_rad_s                normal, 1 %   spin-rate knowledge
probe.drag_coefficient                normal, 5 %   free-molecular CD of the bodies and tether
orbiter.drag_coefficient              normal, 5 %
tether.drag_coefficient               normal, 5 %
thermal.emissivity                    uniform       coating ageing
                                      +-0.05
thermal.expansion_coefficient_per_K   normal,       material scatter
                                      sigma 1e-6/K
====================================  ============  ===================================================

``nominal`` draws the table above. ``none`` draws nothing. Two more sets:

* ``gram``: the Mars-GRAM density profiles plus the other nominal dispersions. The lognormal
  ``atmosphere.density_scale`` is replaced by an altitude-varying perturbation
  ``exp(delta(h))`` (``atmosphere.perturbation``, docs/physics.md "Density perturbation"). An
  **evaluation** episode (``eval_index`` k given: the environment passes it for a reset with the
  evaluation seed ``EVAL_SEED_BASE + k``, the k-th entry of the evaluation seed list) flies Mars-GRAM
  profile ``k mod 200`` (``perturbation: gram``, ``gram_profile: k mod 200``); any other episode a
  fresh sample of the model fitted to the profiles (``perturbation: gauss_markov``,
  ``perturbation_seed`` drawn from ``rng``). Training never sees the real profiles. The seed is drawn
  in either case, so the other keys' draws do not depend on whether the episode is an evaluation.
* ``hard``: ``nominal`` with the density's sigma_ln ``dispersion.hard_density_sigma_ln`` (default
  0.25) and the entry radius's sigma 0.5 km.

Values are clipped to the scenario's allowed ranges where a tail could leave them (emissivity to
(0, 1], drag coefficients and density scale to >= 0); an angle outside its range is the same angle a
turn away (:data:`ANGLES`: ``tether.alpha0_deg`` 360.14 is 0.14); the normal draws are truncated at
:data:`TAIL` sigmas. So every draw lies in a range known before the first one, and :func:`check`
(the environment calls it at make) refuses a scenario whose value sits so near a limit of its key
that a draw could leave what the scenario allows, naming the key: a legal scenario never fails at
a reset.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing

import numpy as np

from tether_env.physics.density_perturbation import N_PROFILES as N_GRAM_PROFILES
from tether_env.scenario import Scenario, ScenarioError, to_dict

#: name -> list of (scenario key, kind, parameter); kinds: "lognormal" (sigma of ln), "normal_abs"
#: (sigma in the key's unit), "normal_rel" (sigma as a fraction of the value), "uniform_abs" (half-width),
#: "gram" (key atmosphere.perturbation: a Mars-GRAM profile or a fitted-model sample; parameter unused)
#: a parameter given as a string names the scenario's own width (``dispersion.<key>``, SI), so a
#: benchmark can set its dispersion widths in its file (:class:`tether_env.scenario.DispersionConfig`)
_NOMINAL: list[tuple[str, str, float | str]] = [
    ("atmosphere.density_scale", "lognormal", "dispersion.density_sigma_ln"),
    ("approach.initial_radius_km", "normal_abs", 0.2),
    ("tether.alpha0_deg", "normal_abs", 1.0),
    ("tether.alphadot0_rad_s", "normal_rel", 0.01),
    ("probe.drag_coefficient", "normal_rel", 0.05),
    ("orbiter.drag_coefficient", "normal_rel", 0.05),
    ("tether.drag_coefficient", "normal_rel", 0.05),
    ("thermal.emissivity", "uniform_abs", 0.05),
    ("thermal.expansion_coefficient_per_K", "normal_abs", 1e-6),
]
_WIDER = {"atmosphere.density_scale": "dispersion.hard_density_sigma_ln", "approach.initial_radius_km": 0.5}
DISPERSIONS: dict[str, list[tuple[str, str, float | str]]] = {
    "none": [],
    "nominal": _NOMINAL,
    "gram": [("atmosphere.perturbation", "gram", 0.0) if key == "atmosphere.density_scale" else (key, kind, par)
             for key, kind, par in _NOMINAL],
    "hard": [(key, kind, _WIDER.get(key, par)) for key, kind, par in _NOMINAL],
}

#: the fitted-model seeds the ``gram`` set draws lie in [0, GRAM_SEED_RANGE)
GRAM_SEED_RANGE = 2**32

#: the allowed range (file units) a drawn value is clipped to, per key where a tail could leave it
BOUNDS = {
    "thermal.emissivity": (1e-3, 1.0),
    "atmosphere.density_scale": (0.0, 100.0),
    "probe.drag_coefficient": (0.0, math.inf),
    "orbiter.drag_coefficient": (0.0, math.inf),
    "tether.drag_coefficient": (0.0, math.inf),
}


#: angle keys and their period (file units): a drawn angle outside the scenario's allowed range is
#: wrapped into it by whole turns (the same libration phase)
ANGLES = {"tether.alpha0_deg": 360.0}

#: normal draws (``normal_abs``, ``normal_rel``) are truncated at this many sigmas (a draw beyond
#: it, one in 5e8, is set to it): the range :func:`check` validates at make is then every draw's
TAIL = 6.0


def _truncated(dev: float, sigma: float) -> float:
    """A normal deviate of width ``sigma`` limited to +-TAIL sigma (unchanged inside, to the bit)."""
    lim = TAIL * sigma
    return dev if abs(dev) <= lim else math.copysign(lim, dev)


@functools.lru_cache(maxsize=None)
def _allowed_range(key: str) -> tuple[float, float]:
    """The range (file units) the scenario schema allows for ``key`` (-inf, inf where unbounded)."""
    section, name = key.split(".")
    for f in dataclasses.fields(typing.get_type_hints(Scenario)[section]):
        if f.metadata["key"] == name:
            lo, hi = f.metadata["lo"], f.metadata["hi"]
            return (-math.inf if lo is None else float(lo)), (math.inf if hi is None else float(hi))
    raise KeyError(key)  # pragma: no cover - table is static


def legal(key: str, value: float) -> float:
    """A drawn ``value`` of ``key`` made one the scenario allows where a tail could leave it: an
    angle (:data:`ANGLES`) wrapped by whole turns into the key's range, the keys of :data:`BOUNDS`
    clipped to them; a value already inside is returned as it is."""
    period = ANGLES.get(key)
    if period is not None:
        lo, hi = _allowed_range(key)
        if value > hi:
            value -= period * math.ceil((value - hi) / period)
        elif value < lo:
            value += period * math.ceil((lo - value) / period)
    lo, hi = BOUNDS.get(key, (-math.inf, math.inf))
    return float(min(max(value, lo), hi))


def offset(key: str, value: float, base: float) -> float:
    """``value - base``, for an angle the shorter way round (a wrapped draw is near its base)."""
    d = value - base
    period = ANGLES.get(key)
    if period is not None and abs(d) > 0.5 * period:
        d = (d + 0.5 * period) % period - 0.5 * period
    return d


def draw_range(scenario, key: str, kind: str, par: float | str) -> tuple[float, float]:
    """The smallest and largest value (file units) a draw of ``key`` (``kind``, ``par``: a table
    entry) can take about the scenario's value, before :func:`legal`."""
    raw = scenario.raw if scenario.raw else to_dict(scenario)
    section, field = key.split(".")
    base, w = float(raw[section][field]), width(scenario, par)
    ends = {"lognormal": (base * math.exp(-TAIL * w), base * math.exp(TAIL * w)),
            "normal_abs": (base - TAIL * w, base + TAIL * w),
            "normal_rel": (base * (1.0 - TAIL * w), base * (1.0 + TAIL * w)),
            "uniform_abs": (base - w, base + w)}[kind]
    return min(ends), max(ends)


def check(name: str, scenario, build=None) -> None:
    """ScenarioError naming the key unless every draw of set ``name`` gives a scenario ``scenario``
    allows: each key at either end of its :func:`draw_range` (made :func:`legal`), the others at
    the scenario's values, validated as a file is (the schema's ranges and the cross-field checks,
    each of which bounds one key from one side, so the ends decide). ``build``: also called on
    each end's scenario (the environment builds its model and initial state there: a spin too fast
    for the tether to hold is the model's limit, not the schema's); its ScenarioError or ValueError
    is reported the same way."""
    if name not in DISPERSIONS:
        raise ValueError(f"dispersions: {name!r} is not one of {', '.join(DISPERSIONS)}")
    for key, kind, par in DISPERSIONS[name]:
        if kind == "gram":
            continue
        lo, hi = draw_range(scenario, key, kind, par)
        for end in (lo, hi):
            try:
                at_end = scenario.replace(**{key: legal(key, end)})
                if build is not None:
                    build(at_end)
            except (ScenarioError, ValueError) as exc:
                what = {"lognormal": "lognormal", "normal_abs": "normal", "normal_rel": "normal",
                        "uniform_abs": "uniform"}[kind]
                reach = f" (+-{TAIL:g} sigma)" if kind != "uniform_abs" else ""
                raise ScenarioError(
                    f"dispersions {name!r}: key '{key}' is drawn {what} about the scenario's value, from "
                    f"{lo:g} to {hi:g}{reach}, and the scenario does not allow all of it ({exc}); move "
                    f"the value away from the limit, or use dispersions='none'") from None


def names() -> list[str]:
    return list(DISPERSIONS)


def width(scenario, par: float | str) -> float:
    """A table parameter's value for ``scenario``: a number as it stands, a ``"dispersion.<key>"``
    string read from the scenario's ``dispersion`` section."""
    if isinstance(par, str):
        section, key = par.split(".")
        obj = getattr(scenario, section)
        for f in dataclasses.fields(obj):
            if f.metadata["key"] == key:
                return float(getattr(obj, f.name))
        raise KeyError(par)  # pragma: no cover - table is static
    return float(par)


def draw(name: str, rng: np.random.Generator, scenario, eval_index: int | None = None
         ) -> dict[str, float | int | str]:
    """Draw one perturbation of ``scenario`` (file-unit overrides ``{"section.key": value}``).

    ``rng`` is the caller's generator (the environment's ``self.np_random``): seeds flow one way.
    ``eval_index``: k for the evaluation episode with the k-th evaluation seed, None otherwise; only
    the ``gram`` set reads it (profile ``k mod 200`` for evaluation, the fitted model otherwise).
    """
    if name not in DISPERSIONS:
        raise ValueError(f"dispersions: {name!r} is not one of {', '.join(DISPERSIONS)}")
    if eval_index is not None and not (isinstance(eval_index, (int, np.integer)) and eval_index >= 0):
        raise ValueError(f"eval_index: {eval_index!r} is not a non-negative integer or None")
    raw = scenario.raw if scenario.raw else to_dict(scenario)
    out: dict[str, float | int | str] = {}
    for key, kind, par in DISPERSIONS[name]:
        if kind == "gram":
            seed = int(rng.integers(0, GRAM_SEED_RANGE))  # drawn either way: the stream does not fork
            if eval_index is not None:
                out["atmosphere.perturbation"] = "gram"
                out["atmosphere.gram_profile"] = int(eval_index) % N_GRAM_PROFILES
            else:
                out["atmosphere.perturbation"] = "gauss_markov"
                out["atmosphere.perturbation_seed"] = seed
            continue
        section, field = key.split(".")
        base = float(raw[section][field])
        par = width(scenario, par)
        if kind == "lognormal":
            value = base * math.exp(rng.normal(0.0, par))
        elif kind == "normal_abs":
            value = base + _truncated(rng.normal(0.0, par), par)
        elif kind == "normal_rel":
            value = base * (1.0 + _truncated(rng.normal(0.0, par), par))
        elif kind == "uniform_abs":
            value = base + rng.uniform(-par, par)
        else:  # pragma: no cover - table is static
            raise ValueError(kind)
        out[key] = legal(key, value)
    return out


def prior_table(scenario, keys, dispersions: str = "nominal") -> list[tuple[str, str, float, float]]:
    """Per key of ``keys``: (key, distribution kind, nominal value in file units, width), the
    ``dispersions`` set's entries for ``scenario`` (its own widths: ``hard``'s are wider). The rows
    :func:`to_z` and :func:`from_z` read."""
    if dispersions not in DISPERSIONS:
        raise ValueError(f"dispersions: {dispersions!r} is not one of {', '.join(DISPERSIONS)}")
    raw = scenario.raw if scenario.raw else to_dict(scenario)  # the base draw() perturbs
    table = {key: (kind, par) for key, kind, par in DISPERSIONS[dispersions] if kind != "gram"}
    out = []
    for key in keys:
        if key not in table:
            raise ValueError(f"keys: {key!r} is not a dispersed key; allowed: {', '.join(table)}")
        kind, par = table[key]
        section, field = key.split(".")
        out.append((key, kind, float(raw[section][field]), width(scenario, par)))
    return out


def from_z(prior, z) -> dict[str, float]:
    """File-unit overrides of the draw ``z`` (prior sigmas per row of ``prior``, :func:`prior_table`;
    a uniform half-width w has sigma w / sqrt 3), made :func:`legal` as :func:`draw` makes its
    values (clipped to :data:`BOUNDS`, an angle wrapped)."""
    out = {}
    for (key, kind, base, w), zi in zip(prior, z, strict=True):
        zi = float(zi)
        if kind == "lognormal":
            v = base * math.exp(w * zi)
        elif kind == "normal_abs":
            v = base + w * zi
        elif kind == "normal_rel":
            v = base * (1.0 + w * zi)
        else:  # uniform_abs
            v = base + w / math.sqrt(3.0) * zi
        out[key] = legal(key, v)
    return out


def to_z(prior, values: dict) -> np.ndarray:
    """The draw ``values`` (file units) in prior sigmas per row of ``prior`` (:func:`prior_table`);
    the inverse of :func:`from_z` inside :data:`BOUNDS`."""
    z = []
    for key, kind, base, w in prior:
        v = float(values[key])
        if kind == "lognormal":
            z.append(math.log(v / base) / w)
        elif kind == "normal_abs":
            z.append(offset(key, v, base) / w)
        elif kind == "normal_rel":
            z.append((v / base - 1.0) / w)
        else:  # uniform_abs
            z.append((v - base) / (w / math.sqrt(3.0)))
    return np.array(z)
