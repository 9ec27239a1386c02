"""Plots for the CLI (matplotlib, the optional ``plot`` extra). Each function writes one PNG."""
from __future__ import annotations

import numpy as np

__all__ = ["plot_map", "plot_stability", "plot_study"]


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RuntimeError("plots need matplotlib: pip install 'squeal_ros[plot]'") from None
    plt.rcParams.update({"font.size": 11, "axes.grid": True, "grid.alpha": 0.3, "figure.dpi": 110})
    return plt


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path)
    import matplotlib.pyplot as plt

    plt.close(fig)


def _operating_point_title(point) -> str:
    return (
        f"α = {1e3 * point.alpha_rad:.1f} mrad, V = {3.6 * point.speed_m_s:.0f} km/h, N = {point.load_n / 1e3:.1f} kN, "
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
    verdict = f"squeal: {result.predicted_mode} at {result.predicted_frequency_hz:.0f} Hz" if result.is_unstable else "stable"
    ax.set_title(f"{verdict} ({result.method}); red = unstable\n{_operating_point_title(result.operating_point)}", fontsize=10)
    _save(fig, path)


def plot_study(param: str, values, results, path, unit: str = "", scale: float = 1.0) -> None:
    """α_c and every mode's growth rate against the swept parameter (shown in ``unit`` = SI × ``scale``)."""
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    x = scale * np.asarray(values, dtype=float)
    alpha_c = [np.nan if r.alpha_c_rad is None else 1e3 * r.alpha_c_rad for r in results]
    top.plot(x, alpha_c, "o-", color="black")
    top.set_ylabel("critical angle α_c (mrad)")
    growth = np.array([r.growth_rate_db_s for r in results])
    for i, name in enumerate(results[0].names):
        bottom.plot(x, growth[:, i], "o-", label=name)
    bottom.axhline(0, color="black", linewidth=0.8)
    bottom.set_ylabel("growth rate Δ (dB/s)")
    bottom.set_xlabel(f"{param} ({unit})" if unit else param)
    bottom.legend(ncol=4, fontsize=9)
    top.set_title(f"parameter study: {param} ({results[0].method}), others at the reference")
    _save(fig, path)


def plot_map(alpha, speed, max_growth, alpha_c, path, title="") -> None:
    """Stability map: colour = max growth rate (dB/s) over α × V_x, with the α_c line."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    from matplotlib.colors import TwoSlopeNorm

    low, high = np.nanmin(max_growth), np.nanmax(max_growth)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=min(low, -1e-3), vmax=max(high, 1e-3))
    mesh = ax.pcolormesh(3.6 * speed, 1e3 * alpha, max_growth, cmap="RdBu_r", norm=norm, shading="auto")
    fig.colorbar(mesh, ax=ax, label="largest growth rate Δ (dB/s)")
    ax.plot(3.6 * speed, 1e3 * alpha_c, color="black", linewidth=2, label="α_c (critical angle)")
    ax.set_xlabel("rolling speed V_x (km/h)")
    ax.set_ylabel("angle of attack α (mrad)")
    ax.set_ylim(1e3 * alpha[0], 1e3 * alpha[-1])
    ax.legend(loc="upper right")
    ax.set_title(title or "stability map (red: squeal, blue: stable)", fontsize=10)
    _save(fig, path)
