"""Tether thermal model, section IV: six heat fluxes per unit length (W/m) and eq. (25).

INTERFACE STUB -- being implemented. Signatures and docstrings are the contract.

All kernels are ``@njit(cache=True)``, SI, pure functions on floats and arrays.
"""

from __future__ import annotations

from typing import NamedTuple

from numba import njit

# indices into a flux vector (out[0..5])
SOLAR, IR, ALBEDO, AERO, COND, RAD = 0, 1, 2, 3, 4, 5
FLUX_NAMES = ("solar", "ir", "albedo", "aero", "conduction", "radiation")


class ThermalParams(NamedTuple):
    """Kernel-side thermal parameters (SI)."""

    diameter_m: float
    solar_absorptivity: float  # a_s
    ir_absorptivity: float  # a_IR
    emissivity: float  # epsilon
    conductivity_W_m_K: float  # k
    specific_heat_J_kg_K: float  # c_m
    linear_density_kg_m: float  # rho_tether (mass per unit length)
    expansion_coefficient_per_K: float  # xi
    reference_temperature_K: float  # T_ref
    solar_constant_W_m2: float  # I_s
    albedo: float  # a
    planet_temperature_K: float  # T_e
    planet_radius_m: float  # R_Mars
    sun_x: float  # unit vector toward the sun
    sun_y: float
    sun_z: float


@njit(cache=True)
def view_factor(r_m, planet_radius_m):
    """Eq. (28)."""
    raise NotImplementedError


@njit(cache=True)
def element_fluxes(center, axis, v_rel, rho, T, tp, out):
    """Eqs. (26), (27)-(28), (29), (30), (32) for one element; out[COND] = 0."""
    raise NotImplementedError
