"""Scene maps and depth previews (``fwcli scene show``) and the map layer other plots reuse."""

from __future__ import annotations

from itertools import cycle
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# Not the outcome colours of the flight plots (green, red, purple, orange, black).
PATH_COLOURS = ("tab:blue", "tab:cyan", "tab:olive", "tab:pink", "tab:brown")


def draw_map(ax, z: np.ndarray, extent, altitude_m: float | None = None) -> None:
    """Height map in grey, with what stands above the flight altitude shaded dark."""
    ax.imshow(z, extent=extent, origin="lower", cmap="Greys", alpha=0.85,
              vmin=np.nanmin(z), vmax=np.nanmax(z) * 1.1)
    if altitude_m is not None:
        blocked = np.where(z >= altitude_m, 1.0, np.nan)
        ax.imshow(blocked, extent=extent, origin="lower", cmap="Reds", alpha=0.35, vmin=0, vmax=1.5)
    ax.set(xlabel="x east (m)", ylabel="y north (m)")
    ax.set_aspect("equal")


def draw_paths(ax, paths, goal_radius_m: float | None = None) -> None:
    for colour, p in zip(cycle(PATH_COLOURS), paths):
        e = p.expected_array
        ax.plot(e[:, 0], e[:, 1], "--", color=colour, lw=1.2, label=f"{p.name} (expected)")
        ax.plot(*p.start_xy, "^", color=colour, ms=8)
        ax.plot(*p.target_xy, "*", color=colour, ms=12)
        if goal_radius_m:
            ax.add_patch(plt.Circle(p.target_xy, goal_radius_m, fill=False, color=colour, lw=0.8))


def plot_scene_map(z, extent, mission, out_png: Path, title: str) -> Path:
    width = extent[1] - extent[0]
    height = extent[3] - extent[2]
    fig, ax = plt.subplots(figsize=(11, max(4.0, 11 * height / width)), constrained_layout=True)
    draw_map(ax, z, extent, mission.altitude_m)
    draw_paths(ax, mission.paths, mission.goal_radius_m)
    ax.set_title(f"{title}: red = above the {mission.altitude_m:g} m flight altitude; "
                 "^ start, * target")
    ax.legend(loc="upper right", fontsize=8)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png


def plot_depth(depth: np.ndarray, max_range_m: float, out_png: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(6, 5.4), constrained_layout=True)
    im = ax.imshow(depth, cmap="viridis_r", vmin=0.0, vmax=max_range_m)
    fig.colorbar(im, ax=ax, label="z-depth (m); max range = no hit")
    ax.set_title(title, fontsize=10)
    ax.set_xticks([])
    ax.set_yticks([])
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png
