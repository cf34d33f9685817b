"""The plot of one obstacle-free flight (``fwcli fly``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402


def plot_flight(
    trajectory: pd.DataFrame,
    waypoints: Sequence[tuple[float, float]],
    out_png: Path,
    capture_radius_m: float | None = None,
) -> Path:
    """Ground track, altitude, airspeed and bank against time, on one page."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), constrained_layout=True)
    ax = axes[0, 0]
    ax.plot(trajectory.x_m, trajectory.y_m, lw=1.5, label="flown")
    wx, wy = zip(*waypoints, strict=True)
    ax.plot(wx, wy, "o--", color="tab:red", ms=6, lw=0.8, label="waypoints")
    ax.plot(trajectory.x_m.iloc[0], trajectory.y_m.iloc[0], "k^", label="start")
    if capture_radius_m:
        for x, y in waypoints:
            ax.add_patch(plt.Circle((x, y), capture_radius_m, fill=False, color="tab:red", lw=0.6))
    ax.set(xlabel="x east (m)", ylabel="y north (m)", title="Ground track")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    for ax, col, label in (
        (axes[0, 1], "z_m", "altitude (m)"),
        (axes[1, 0], "airspeed_mps", "airspeed (m/s)"),
        (axes[1, 1], "bank_deg", "bank (deg)"),
    ):
        ax.plot(trajectory.t_s, trajectory[col], lw=1.2)
        ax.set(xlabel="time (s)", ylabel=label)
        ax.grid(alpha=0.3)
    axes[0, 0].grid(alpha=0.3)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png
