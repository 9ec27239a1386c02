"""Plots for the CLI (matplotlib, the optional ``plot`` extra). Each function writes one PNG."""

from __future__ import annotations

import numpy as np

__all__ = [
    "PlotsUnavailable",
    "plot_map",
    "plot_replay",
    "plot_simulation",
    "plot_stability",
    "plot_study",
    "plot_wheel_modes",
]


class PlotsUnavailable(ImportError):
    """matplotlib is not installed."""


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise PlotsUnavailable("--plot needs matplotlib: pip install 'squeal_ros[plot]'") from None
    plt.rcParams.update({"font.size": 11, "axes.grid": True, "grid.alpha": 0.3, "figure.dpi": 110})
    return plt


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path)
    import matplotlib.pyplot as plt

    plt.close(fig)


def _operating_point_title(point) -> str:
    return (
        f"α = {1e3 * point.alpha_rad:.1f} mrad, V = {3.6 * point.speed_m_s:.0f} km/h, "
        f"N = {point.load_n / 1e3:.1f} kN, "
        f"μs = {point.mu_s:g}, γ = {point.gamma_s_per_m:g} s/m"
    )


def plot_stability(result, path) -> None:
    """Growth rate per mode (dB/s), unstable modes in red, the predicted one labelled."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    growth = result.growth_rate_db_s
    colours = ["tab:red" if g > 0 else "tab:blue" for g in growth]
    labels = [f"{n}\n{f:.0f} Hz" for n, f in zip(result.names, result.frequency_hz)]
    ax.bar(labels, growth, color=colours)
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_ylabel("growth rate Δ (dB/s)")
    ax.set_xlabel("wheel mode (damped frequency)")
    from matplotlib.patches import Patch

    ax.legend(
        handles=[
            Patch(color="tab:red", label="unstable (Δ > 0): may squeal"),
            Patch(color="tab:blue", label="stable (Δ ≤ 0)"),
        ],
        loc="upper left",
        fontsize=9,
        ncol=2,
    )
    low, high = min(growth.min(), 0.0), max(growth.max(), 0.0)
    ax.set_ylim(low - 0.05 * (high - low), high + 0.2 * (high - low))  # room for the legend
    verdict = (
        f"squeal: {result.predicted_mode} at {result.predicted_frequency_hz:.0f} Hz"
        if result.is_unstable
        else "stable"
    )
    ax.set_title(
        f"{verdict} ({result.method})\n{_operating_point_title(result.operating_point)}",
        fontsize=11,
    )
    _save(fig, path)


def plot_study(
    param: str, values, results, path, unit: str = "", scale: float = 1.0, marked=()
) -> None:
    """α_c and every mode's growth rate against the swept parameter
    (shown in ``unit`` = SI × ``scale``).

    ``results`` at ``values`` are drawn as curves; ``marked`` (value, label) pairs, e.g.
    Table 1's minimum, reference and maximum, as labelled points on them.
    """
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    x = scale * np.asarray(values, dtype=float)
    dense = len(x) > 12
    style = "-" if dense else "o-"
    alpha_c = [np.nan if r.alpha_c_rad is None else 1e3 * r.alpha_c_rad for r in results]
    top.plot(x, alpha_c, style, color="black")
    top.set_ylabel("critical angle α_c (mrad)")
    growth = np.array([r.growth_rate_db_s for r in results])
    for i, name in enumerate(results[0].names):
        bottom.plot(x, growth[:, i], style, label=name)
    for value, label in marked:
        for axis in (top, bottom):
            axis.axvline(scale * value, color="grey", linewidth=0.8, linestyle=":")
        top.annotate(
            label,
            (scale * value, 1.0),
            xycoords=("data", "axes fraction"),
            ha="center",
            va="bottom",
            fontsize=9,
        )
    bottom.axhline(0, color="black", linewidth=0.8)
    bottom.set_ylabel("growth rate Δ (dB/s)")
    bottom.set_xlabel(f"{param} ({unit})" if unit else param)
    bottom.legend(ncol=4, fontsize=9)
    fig.suptitle(f"parameter study: {param} ({results[0].method}), others at the reference")
    _save(fig, path)


def plot_map(alpha, speed, max_growth, alpha_c, path, title="") -> None:
    """Stability map: colour = max growth rate (dB/s) over α × V_x, with the α_c line."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    from matplotlib.colors import TwoSlopeNorm

    low, high = np.nanmin(max_growth), np.nanmax(max_growth)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=min(low, -1e-3), vmax=max(high, 1e-3))
    mesh = ax.pcolormesh(
        3.6 * speed, 1e3 * alpha, max_growth, cmap="RdBu_r", norm=norm, shading="auto"
    )
    bar = fig.colorbar(
        mesh, ax=ax, label="largest growth rate Δ (dB/s): red squeals, blue is stable"
    )
    bar.set_ticks(sorted({*np.linspace(norm.vmin, 0.0, 5), *np.linspace(0.0, norm.vmax, 5)}))
    bar.ax.yaxis.set_major_formatter("{x:.0f}")
    ax.plot(3.6 * speed, 1e3 * alpha_c, color="black", linewidth=2, label="α_c (critical angle)")
    ax.set_xlabel("rolling speed V_x (km/h)")
    ax.set_ylabel("angle of attack α (mrad)")
    ax.set_ylim(1e3 * alpha[0], 1e3 * alpha[-1])
    ax.legend(loc="upper right")
    ax.set_title(title or "stability map", fontsize=12)
    _save(fig, path)


def plot_simulation(result, path) -> None:
    """Time history of v_y, modal levels (Fig. 8), the limit cycle v_y–f_y/N (Fig. 9),
    spectrum (Fig. 10)."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    history, levels, cycle, spectrum = axes.ravel()
    history.plot(result.time_s, result.vy_m_s, linewidth=0.5, color="black")
    history.set_xlabel("time (s)")
    history.set_ylabel("lateral contact velocity v_y (m/s)")
    history.set_title("time history of v_y (Fig. 6)")
    _zoom(history, result)
    levels.plot(result.window_time_s, result.level_db, color="black", linewidth=2, label="v_y")
    for i, name in enumerate(result.names):
        style = "-o" if name == result.dominant_mode else "--"
        levels.plot(
            result.window_time_s,
            result.modal_level_db[:, i],
            style,
            markevery=max(len(result.window_time_s) // 15, 1),
            markersize=4,
            linewidth=1,
            label=name,
        )
    levels.set_xlabel("time (s)")
    levels.set_ylabel("level (dB re 1e-9 m/s)")
    every = np.concatenate([result.level_db.ravel(), result.modal_level_db.ravel()])
    every = every[np.isfinite(every)]
    top_level = every.max()
    levels.set_ylim(max(every.min(), top_level - 150.0) - 5.0, top_level + 5.0)
    levels.set_title("short-time levels: v_y and modal contributions (Fig. 8)")
    levels.legend(ncol=3, fontsize=8)
    settled = result.time_s >= result.analysis_start_s
    cycle.plot(result.vy_m_s[settled], result.force_ratio[settled], linewidth=0.6)
    cycle.set_xlabel("v_y (m/s)")
    cycle.set_ylabel("creep-friction coefficient f_y / N")
    cycle.set_title(
        "limit cycle (Fig. 9)" if result.limit_cycle else "last part of the run (no settled cycle)"
    )
    positive = result.spectrum_psd > 0
    peak = result.spectrum_psd[positive].max() if positive.any() else 1.0
    spectrum.plot(
        result.spectrum_hz[positive],
        10 * np.log10(result.spectrum_psd[positive] / peak),
        linewidth=0.8,
    )
    spectrum.set_xlabel("frequency (Hz)")
    spectrum.set_ylabel("PSD of v_y (dB re peak)")
    spectrum.set_ylim(-100, 5)
    spectrum.set_xlim(0, min(result.spectrum_hz[-1], 12000.0))
    spectrum.set_title(
        f"spectrum of v_y (Fig. 10): fundamental {result.fundamental_hz or 0:.0f} Hz"
    )
    fig.suptitle(_operating_point_title(result.operating_point), fontsize=11)
    _save(fig, path)


def _zoom(history, result, cycles=5) -> None:
    """Split the history's axes: the whole run above, its last few cycles below (the whole
    run at kHz is a solid band that hides the waveform)."""
    outer = history.get_subplotspec().subgridspec(2, 1, height_ratios=[2, 1], hspace=0.8)
    history.set_subplotspec(outer[0])
    zoom = history.figure.add_subplot(outer[1])
    period = (
        1.0 / result.fundamental_hz
        if result.fundamental_hz
        else 0.01 * (result.time_s[-1] - result.time_s[0])
    )
    shown = result.time_s >= result.time_s[-1] - cycles * period
    zoom.plot(1e3 * result.time_s[shown], result.vy_m_s[shown], linewidth=0.9, color="black")
    zoom.set_xlabel("time (ms)")
    zoom.set_ylabel("v_y (m/s)")
    zoom.set_title(f"the last {cycles} cycles", fontsize=10)


def plot_replay(
    path, name: str, start_s: float, assessments: dict, summary: dict, heard, audio
) -> None:
    """One replayed bag: the audio's spectrogram with the detected tone and the predicted
    frequency, and the risk with the predicted and heard episodes, on one time axis
    (s from ``start_s``).

    ``assessments``: arrays ``stamp_s``, ``risk``, ``predicted_frequency_hz``; ``summary``: the
    replay's; ``heard``: :class:`squeal_ros.offline.audio_input.HeardSqueal` or None; ``audio``:
    (time s from ``start_s``, frequency Hz, level dB per bin) or None."""
    plt = _pyplot()
    fig, axes = plt.subplots(
        2, 2, figsize=(11, 7), gridspec_kw={"height_ratios": [3, 1.3], "width_ratios": [40, 1]}
    )
    (top, bar), (bottom, spare) = axes
    bottom.sharex(top)
    spare.axis("off")  # the colour bar's column, so that both panels have the same width
    t = assessments["stamp_s"] - start_s
    predicted = np.where(
        assessments["predicted_frequency_hz"] > 0, assessments["predicted_frequency_hz"], np.nan
    )
    if audio is not None:
        time, frequency, level = audio
        top_db = float(np.nanmax(level[np.isfinite(level)])) if np.isfinite(level).any() else 0.0
        image = top.pcolormesh(
            time,
            frequency,
            level,
            shading="nearest",
            cmap="magma",
            vmin=top_db - 70,
            vmax=top_db,
            rasterized=True,
        )
        fig.colorbar(image, cax=bar, label=f"level per bin ({heard.settings.level_unit})")
        tones = np.concatenate(
            [predicted, heard.frames.frequency_hz if heard.frames is not None else []]
        )
        highest = np.nanmax(tones) if np.isfinite(tones).any() else heard.settings.band_high_hz
        top.set_ylim(0, min(float(frequency[-1]), max(3.2 * highest, 2000.0)))
    else:
        bar.axis("off")
        top.set_ylim(0, 1.25 * np.nanmax(np.append(predicted, 1000.0)))
        top.text(0.99, 0.97, "no audio", transform=top.transAxes, ha="right", va="top")
    top.plot(
        t,
        predicted,
        ".",
        color="white" if audio is not None else "black",
        markersize=2,
        zorder=4,
        label="predicted frequency (nominal)",
    )  # dots: the nominal mode may jump between two frequencies
    if heard is not None and heard.frames is not None:
        frames = heard.frames
        top.plot(
            frames.time_s[frames.squeal] - start_s,
            frames.frequency_hz[frames.squeal],
            ".",
            color="cyan",
            markersize=4,
            label="heard squeal (detected tone)",
        )
    top.set_ylabel("frequency (Hz)")
    top.tick_params(labelbottom=False)
    top.grid(False)
    top.legend(loc="upper left", facecolor="0.2", labelcolor="white", framealpha=0.8)
    acoustic = (summary.get("validation") or {}).get("acoustic")
    title = f"{name}: predicted against heard squeal"
    if acoustic and acoustic["matches"]:
        m = acoustic["matches"][0]
        title += (
            f" — predicted {m['predicted_mode']} {m['predicted_frequency_hz']:.0f} Hz, "
            f"heard {m['observed_frequency_hz']:.0f} Hz ({m['observed_mode']}), "
            f"{acoustic['hits']} hit(s), {acoustic['misses']} miss(es), "
            f"{acoustic['false_alarms']} false alarm(s)"
        )
    top.set_title(title, fontsize=10)
    bottom.plot(t, assessments["risk"], color="tab:red", label="risk")
    for k, episode in enumerate(summary["episodes"]):
        bottom.axvspan(
            episode["start_s"] - start_s,
            episode["end_s"] - start_s,
            ymin=0.0,
            ymax=1.0,
            color="tab:orange",
            alpha=0.25,
            label="predicted episode (WARN/ERROR)" if k == 0 else None,
        )
    for k, episode in enumerate(acoustic["observed_episodes"] if acoustic else []):
        bottom.plot(
            [episode["start_s"] - start_s, episode["end_s"] - start_s],
            [1.08, 1.08],
            color="tab:cyan",
            linewidth=6,
            solid_capstyle="butt",
            label="heard episode" if k == 0 else None,
        )
    bottom.set_ylim(-0.02, 1.15)
    bottom.set_ylabel("risk")
    bottom.set_xlabel(
        f"time (s) from {np.datetime64(int(start_s * 1e9), 'ns').astype('datetime64[ms]')} UTC"
    )
    bottom.legend(loc="lower right", fontsize=9, framealpha=0.8)
    _save(fig, path)


def plot_wheel_modes(result, path, columns: int = 6) -> None:
    """The cross-section's mesh with the contact point, then each mode's deformed section
    (U_r, U_z in the plane, colour |U| with U_θ) labelled with its name and frequency."""
    plt = _pyplot()
    from matplotlib.tri import Triangulation

    r, z = result.points
    panels = len(result.modes) + 1
    rows = -(-panels // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(2.4 * columns, 2.9 * rows), squeeze=False)
    outline = np.vstack([result.profile.points, result.profile.points[:1]])
    size = max(np.ptp(r), np.ptp(z))
    mesh_axes = axes[0][0]
    mesh_axes.triplot(Triangulation(z, r, result.triangles.T), lw=0.3, color="0.3")
    mesh_axes.plot(result.contact_m[1], result.contact_m[0], "o", color="tab:red", ms=4)
    mesh_axes.set_title(
        f"mesh: {result.triangles.shape[1]} triangles\n"
        f"{result.mass_kg:.0f} kg, bore {result.bore}",
        fontsize=8,
    )
    for index, (mode, shape) in enumerate(zip(result.modes, result.shapes), start=1):
        ax = axes[index // columns][index % columns]
        magnitude = np.sqrt((shape**2).sum(axis=0))
        scale = 0.08 * size / magnitude.max()
        deformed = Triangulation(z + scale * shape[2], r + scale * shape[0], result.triangles.T)
        ax.plot(outline[:, 1], outline[:, 0], color="0.7", lw=0.6)
        ax.tripcolor(deformed, magnitude, shading="gouraud", cmap="viridis")
        ax.set_title(
            f"{mode.name}  n = {mode.harmonic}\n{mode.natural_frequency_hz:.0f} Hz", fontsize=8
        )
    for ax in axes.ravel():
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
    for ax in axes.ravel()[panels:]:
        ax.set_visible(False)
    fig.suptitle(
        "cross-section (z across, r up) and mode shapes of the cos nθ twin at θ = 0", fontsize=10
    )
    _save(fig, path)
