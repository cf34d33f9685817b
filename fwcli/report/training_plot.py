"""Training curves and perception previews."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_curve(curve: dict[str, list[float]], out_png: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    epochs = np.arange(1, len(curve["train"]) + 1)
    ax.plot(epochs, curve["train"], "o-", label="train")
    ax.plot(epochs, curve["val"], "s-", label="validation (held-out frames of the training worlds)")
    ax.set(xlabel="epoch", ylabel="loss", title=title, yscale="log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png


def plot_perception(rgb, depth, estimate, reconstruction, out_png: Path, title: str,
                    max_range_m: float = 200.0) -> Path:
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.4), constrained_layout=True)
    axes[0].imshow(rgb)
    axes[0].set_title("rendered RGB")
    names = ("true depth (ray cast)", "monocular estimate", "autoencoder reconstruction")
    for ax, img, name in zip(axes[1:], (depth, estimate, reconstruction), names, strict=True):
        ax.set_title(name)
        if img is None:  # the decoder is in the zoo, not in the wheel
            ax.text(0.5, 0.5, "decoder not installed:\nit is in the repository's zoo/", ha="center", va="center",
                    transform=ax.transAxes)
            continue
        im = ax.imshow(img, cmap="viridis_r", vmin=0, vmax=max_range_m)
    fig.colorbar(im, ax=axes[1:], label="depth (m)", shrink=0.85)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=100)
    plt.close(fig)
    return out_png


def plot_reward_curves(logs: dict[str, Path], out_png: Path, title: str) -> Path:
    """Mean return and success rate against training episodes; several runs of one label
    (seeds) are drawn as their mean with a min-max band."""
    import pandas as pd

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    groups: dict[str, list[pd.DataFrame]] = {}
    for label, path in logs.items():
        groups.setdefault(label.split("#")[0], []).append(pd.read_csv(path))
    for label, frames in groups.items():
        grid = np.linspace(0, min(f["episodes"].max() for f in frames), 50)
        for ax, col in zip(axes, ("mean_return", "success_rate"), strict=True):
            ys = np.array([np.interp(grid, f["episodes"], f[col].rolling(5, min_periods=1).mean()) for f in frames])
            (line,) = ax.plot(grid, ys.mean(0), label=f"{label} ({len(frames)} seed{'s' if len(frames) > 1 else ''})")
            if len(frames) > 1:  # the band in its line's colour (fill_between would take the next one)
                ax.fill_between(grid, ys.min(0), ys.max(0), color=line.get_color(), alpha=0.2)
    axes[0].set(xlabel="training episodes", ylabel="mean episode return")
    axes[1].set(xlabel="training episodes", ylabel="success rate (per update)", ylim=(0, 1))
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png
