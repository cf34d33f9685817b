"""Plots of a run directory, from its files: trajectories over the scene map, X and Y trends."""

from __future__ import annotations

import functools
from itertools import cycle
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib import patheffects  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from fwcli.report.scene_plot import PATH_COLOURS, draw_map  # noqa: E402


def load_scene_map(run_dir: Path) -> dict:
    with np.load(run_dir / "scene_map.npz") as data:
        out = {k: data[k] for k in data.files}
    out["paths"] = {str(name): out[f"expected_{name}"] for name in out["path_names"]}
    return out


@functools.lru_cache(maxsize=1024)  # a run's report draws each flight in three panels
def _trajectory(run_dir: Path, episode: int) -> pd.DataFrame | None:
    path = run_dir / "trajectories" / f"ep{episode:05d}.csv"
    if not path.is_file():
        return None
    t = pd.read_csv(path)
    return t if len(t) else None


OUTCOME_STYLE = {  # colour and end marker of each outcome, in every plot of flights
    "success": ("tab:green", None),
    "collision": ("tab:red", "x"),
    "out_of_bounds": ("tab:purple", "s"),
    "timeout": ("tab:orange", "o"),
    "sim_error": ("black", "D"),
}


def draw_flights(ax, run_dir: Path, episodes: pd.DataFrame, y: str = "y_m", x: str = "x_m") -> None:
    """Every episode's track coloured by its outcome, a marker where a failure ended."""
    # One collection of lines and one set of markers per outcome: a hundred flights as a hundred
    # artists each would take most of a report's time to build and draw.
    for outcome, group in episodes.groupby("outcome", sort=False):
        tracks = [t for t in (_trajectory(run_dir, e) for e in group.episode) if t is not None]
        if not tracks:
            continue
        colour, marker = OUTCOME_STYLE.get(outcome, ("grey", "."))
        ax.add_collection(LineCollection([t[[x, y]].to_numpy() for t in tracks], colors=colour, lw=0.6,
                                         alpha=0.45, zorder=2))
        if marker is not None:
            ends = np.array([t[[x, y]].to_numpy()[-1] for t in tracks])
            ax.plot(ends[:, 0], ends[:, 1], marker, ls="none", color=colour, ms=5, zorder=3,
                    mfc="none" if marker != "x" else None)
    ax.autoscale_view()


def draw_expected(ax, m: dict) -> None:
    """Expected paths and goal circles, above the flights (a white edge keeps them readable)."""
    halo = [patheffects.withStroke(linewidth=3.5, foreground="white")]
    for colour, (name, expected) in zip(cycle(PATH_COLOURS), m["paths"].items()):
        ax.plot(expected[:, 0], expected[:, 1], "--", color=colour, lw=1.6, zorder=5, path_effects=halo,
                label=f"{name}: expected path")
        ax.add_patch(plt.Circle(m[f"target_{name}"], float(m["goal_radius_m"]), fill=False, color=colour, lw=1.4,
                                zorder=5))


def outcome_handles(episodes: pd.DataFrame) -> list:
    """Legend entries of the outcomes present, with their counts."""
    counts = episodes["outcome"].value_counts()
    handles = []
    for outcome, (colour, marker) in OUTCOME_STYLE.items():
        if counts.get(outcome, 0):
            hollow = "none" if marker not in (None, "x") else None
            handles.append(Line2D([], [], color=colour, marker=marker, mfc=hollow,
                                  label=f"{outcome.replace('_', ' ')} ({counts[outcome]})"))
    return handles


def map_handles(m: dict, altitude: bool = True) -> list:
    """Legend entries of the map: the goal circles and what the shading means (``altitude``:
    name the flight altitude, for a plot of one scene)."""
    level = f"the {float(m['altitude_m']):g} m flight altitude" if altitude else "the flight altitude"
    return [Line2D([], [], color="grey", marker="o", ls="none", mfc="none", ms=9,
                   label=f"goal: within {float(m['goal_radius_m']):g} m of the target"),
            Patch(facecolor="grey", alpha=0.6, label="terrain and buildings: darker is higher"),
            Patch(facecolor="tab:red", alpha=0.35, label=f"stands above {level}")]


def plot_trajectories(run_dir: Path, episodes: pd.DataFrame, title: str) -> Path:
    """Top-down trajectories over the scene map, coloured by outcome, with the expected paths and
    goal circles drawn over them."""
    m = load_scene_map(run_dir)
    extent = tuple(m["extent"])
    width, height = extent[1] - extent[0], extent[3] - extent[2]
    fig, ax = plt.subplots(figsize=(12, max(4.0, 12 * height / width)), constrained_layout=True)
    draw_map(ax, m["z"], extent, float(m["altitude_m"]))
    draw_flights(ax, run_dir, episodes)
    draw_expected(ax, m)
    handles = ax.get_legend_handles_labels()[0] + outcome_handles(episodes) + map_handles(m)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              title="failures end in a marker", title_fontsize=8)
    ax.set_title(title)
    out = run_dir / "trajectories.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_xy_trend(run_dir: Path, episodes: pd.DataFrame, airspeed_mps: float) -> Path:
    """X and Y against time for each path, against the expected path flown at the airspeed."""
    m = load_scene_map(run_dir)
    names = list(m["paths"])
    fig, axes = plt.subplots(len(names), 2, figsize=(12, 3.2 * len(names)), squeeze=False, constrained_layout=True)
    for r, name in enumerate(names):
        expected = m["paths"][name]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(expected, axis=0), axis=1))])
        t_exp = s / airspeed_mps
        for c, (k, label) in enumerate(((0, "x east (m)"), (1, "y north (m)"))):
            ax = axes[r, c]
            draw_flights(ax, run_dir, episodes[episodes.path == name], y="x_m" if k == 0 else "y_m", x="t_s")
            ax.plot(t_exp, expected[:, k], "k--", lw=1.5, zorder=5, label="expected path flown at the airspeed")
            ax.set(xlabel="time (s)", ylabel=label, title=f"{name}: {label.split()[0].upper()}")
            ax.grid(alpha=0.3)
    handles = [Line2D([], [], color="k", ls="--", label="expected path flown at the airspeed"),
               *outcome_handles(episodes)]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    out = run_dir / "xy_trend.png"
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
