"""Plots of a simulation's time series (matplotlib, Agg backend: no screen needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: every file plot_result may write (what ``simulate --out --overwrite`` replaces)
PLOT_FILES = ("altitude.png", "eccentricity.png", "tension.png", "libration.png", "temperature.png",
              "tension_profile.png", "temperature_profile.png", "heat_fluxes.png", "lateral_wave.png")


def _flat(a: np.ndarray) -> bool:
    """Whether ``a`` holds one value (or none): a colour map of it would be one colour."""
    finite = a[np.isfinite(a)]
    return finite.size == 0 or float(finite.min()) == float(finite.max())


def plot_result(result, out_dir: str | Path, skipped: dict | None = None) -> list[Path]:
    """Write the standard PNG plots of a :class:`~tether_env.simulate.SimulationResult`.

    Always: ``altitude.png`` (probe and centre of mass), ``eccentricity.png``, ``tension.png``
    (orbiter and probe ends, strength), ``libration.png``, ``temperature.png`` (when the thermal
    model is on). Lumped model: ``tension_profile.png``, ``temperature_profile.png`` (thermal model
    on), ``heat_fluxes.png`` (probe end, Fig. 14b-c; thermal model on), ``lateral_wave.png``
    (Fig. 11). A plot of a quantity the run does not have (the temperatures without the thermal
    model) or that holds one value throughout is not drawn; ``skipped``, when given, receives
    ``{file name: why}`` for each.
    """
    skipped = {} if skipped is None else skipped
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    s = result.series
    summ = result.summary
    t = s["t_s"]
    title = f"{summ['scenario']} - {summ['model']} - {summ['outcome']}"
    files: list[Path] = []

    def save(fig, name):
        fig.suptitle(title, fontsize=9)
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=90)
        plt.close(fig)
        files.append(path)

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, s["probe_altitude_m"] / 1e3, label="probe")
    ax.plot(t, s["cm_altitude_m"] / 1e3, label="centre of mass")
    ax.set(xlabel="time [s]", ylabel="altitude [km]")
    ax.legend()
    ax.grid(alpha=0.3)
    save(fig, "altitude.png")

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, s["eccentricity"])
    ax.axhline(1.0, color="k", lw=0.6, ls="--")
    ax.set(xlabel="time [s]", ylabel="eccentricity of the centre of mass")
    ax.set_ylim(min(0.99, np.min(s["eccentricity"])) - 1e-3, max(1.01, s["eccentricity"][0]) + 1e-3)
    ax.grid(alpha=0.3)
    save(fig, "eccentricity.png")

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, s["tension_orbiter_N"], label="orbiter end")
    ax.plot(t, s["tension_probe_N"], label="probe end")
    ax.axhline(summ["strength_N"], color="r", ls="--", lw=0.8, label="strength")
    ax.set(xlabel="time [s]", ylabel="tension [N]")
    ax.legend()
    ax.grid(alpha=0.3)
    save(fig, "tension.png")

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, np.degrees(np.mod(s["alpha_rad"], 2 * np.pi)))
    ax.set(xlabel="time [s]", ylabel="libration angle alpha [deg]")
    ax.grid(alpha=0.3)
    save(fig, "libration.png")

    thermal = summ.get("max_temperature_K") is not None
    no_thermal = "the thermal model is off: the tether stays at its reference temperature"
    if not thermal:
        skipped["temperature.png"] = no_thermal
    else:
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.plot(t, s["temperature_max_K"], label="max")
        ax.plot(t, s["temperature_mean_K"], label="mean")
        ax.axhline(summ["melting_temperature_K"], color="r", ls="--", lw=0.8, label="melting")
        ax.set(xlabel="time [s]", ylabel="tether temperature [K]")
        ax.legend()
        ax.grid(alpha=0.3)
        save(fig, "temperature.png")

    if "tension_profile_N" in s:
        n_seg = s["tension_profile_N"].shape[1]
        pos = (np.arange(n_seg) + 0.5) / n_seg
        for key, name, label in (("tension_profile_N", "tension_profile.png", "tension [N]"),
                                 ("temperature_profile_K", "temperature_profile.png", "temperature [K]")):
            if key == "temperature_profile_K" and not thermal:
                skipped[name] = no_thermal
                continue
            if _flat(s[key]):
                skipped[name] = f"{key} holds one value throughout ({float(np.nanmax(s[key])):g})" if np.isfinite(
                    s[key]).any() else f"{key} was not recorded (no finite values)"
                continue
            fig, ax = plt.subplots(figsize=(6, 3.5))
            im = ax.pcolormesh(pos, t, s[key], shading="nearest", cmap="viridis")
            fig.colorbar(im, ax=ax, label=label)
            ax.set(xlabel="position along tether (probe 0 -> orbiter 1)", ylabel="time [s]")
            save(fig, name)
        fig, ax = plt.subplots(figsize=(6, 3.5))
        lat = s["lateral_displacement_m"]
        im = ax.pcolormesh(np.linspace(0, 1, lat.shape[1]), t, lat, shading="nearest", cmap="RdBu_r")
        fig.colorbar(im, ax=ax, label="lateral displacement from chord [m]")
        ax.set(xlabel="position along tether (probe 0 -> orbiter 1)", ylabel="time [s]")
        save(fig, "lateral_wave.png")
        if not thermal:
            skipped["heat_fluxes.png"] = no_thermal
        else:
            from tether_env.physics.thermal import FLUX_NAMES

            fig, ax = plt.subplots(figsize=(6, 3.5))
            fl = s["flux_probe_W_m"]
            for i, name in enumerate(FLUX_NAMES):
                ax.plot(t, fl[:, i], label=name)
            ax.set_yscale("symlog", linthresh=1e-2)
            ax.set(xlabel="time [s]", ylabel="heat flux at probe end [W/m]")
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3)
            save(fig, "heat_fluxes.png")
    return files
