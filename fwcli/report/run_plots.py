"""Plots of a run directory, from its files: trajectories over the scene map, X and Y trends."""

from __future__ import annotations

from itertools import cycle
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fwcli.report.scene_plot import PATH_COLOURS, draw_map  # noqa: E402


def load_scene_map(run_dir: Path) -> dict:
    with np.load(run_dir / "scene_map.npz") as data:
        out = {k: data[k] for k in data.files}
    out["paths"] = {str(name): out[f"expected_{name}"] for name in out["path_names"]}
    return out


def _trajectory(run_dir: Path, episode: int) -> pd.DataFrame | None:
    path = run_dir / "trajectories" / f"ep{episode:05d}.csv"
    if not path.is_file():
        return None
    t = pd.read_csv(path)
    return t if len(t) else None


def plot_trajectories(run_dir: Path, episodes: pd.DataFrame, title: str) -> Path:
    """Top-down trajectories over the scene map with the expected paths; failures end in x."""
    m = load_scene_map(run_dir)
    extent = tuple(m["extent"])
    width, height = extent[1] - extent[0], extent[3] - extent[2]
    fig, ax = plt.subplots(figsize=(12, max(4.0, 12 * height / width)), constrained_layout=True)
    draw_map(ax, m["z"], extent, float(m["altitude_m"]))
    for colour, (name, expected) in zip(cycle(PATH_COLOURS), m["paths"].items()):
        ax.plot(expected[:, 0], expected[:, 1], "--", color=colour, lw=1.5, label=f"{name} expected")
        target = m[f"target_{name}"]
        ax.add_patch(plt.Circle(target, float(m["goal_radius_m"]), fill=False, color=colour, lw=1.0))
    for row in episodes.itertuples():
        t = _trajectory(run_dir, row.episode)
        if t is None:
            continue
        ok = row.outcome == "success"
        ax.plot(t.x_m, t.y_m, color="tab:green" if ok else "tab:red", lw=0.6, alpha=0.5)
        if not ok:
            ax.plot(t.x_m.iloc[-1], t.y_m.iloc[-1], "x", color="tab:red", ms=5)
    ax.plot([], [], color="tab:green", label="success")
    ax.plot([], [], color="tab:red", label="failure (x: where it ended)")
    ax.legend(loc="upper right", fontsize=8)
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
            for row in episodes[episodes.path == name].itertuples():
                t = _trajectory(run_dir, row.episode)
                if t is None:
                    continue
                colour = "tab:green" if row.outcome == "success" else "tab:red"
                ax.plot(t.t_s, t.x_m if k == 0 else t.y_m, color=colour, lw=0.6, alpha=0.5)
            ax.plot(t_exp, expected[:, k], "k--", lw=1.5, label="expected at airspeed")
            ax.set(xlabel="time (s)", ylabel=label, title=f"{name}: {label.split()[0].upper()}")
            ax.grid(alpha=0.3)
        axes[r, 0].legend(loc="best", fontsize=8)
    out = run_dir / "xy_trend.png"
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
