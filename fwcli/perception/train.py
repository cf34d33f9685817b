"""Training loops for the depth autoencoder and the monocular depth network.

Both are plain supervised loops with a held-out split, a checkpoint after every epoch (a killed
run resumes where it stopped) and a per-epoch curve for the manifest and the loss plot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 8
    batch: int = 16
    lr: float = 2e-3
    seed: int = 0
    val_fraction: float = 0.1


def split(n: int, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    idx = np.random.default_rng(seed).permutation(n)
    k = max(1, int(round(n * fraction)))
    return idx[k:], idx[:k]


def ae_loss(model: nn.Module, depth: torch.Tensor) -> torch.Tensor:
    """L1 of the reconstruction, in units of the camera's range."""
    return nn.functional.l1_loss(model(depth), depth) / model.encoder.config.max_range_m


def mono_loss(model: nn.Module, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
    """L1 on log depth: relative errors count the same near and far."""
    return nn.functional.l1_loss(torch.log(model(rgb)), torch.log(depth.clamp(min=model.config.min_depth_m)))


def fit(
    model: nn.Module,
    batches: Callable[[np.ndarray], tuple[torch.Tensor, ...]],
    loss_fn: Callable[..., torch.Tensor],
    n: int,
    config: TrainConfig,
    checkpoint: Path | None = None,
    on_batch: Callable[[int, float], None] | None = None,
) -> dict[str, list[float]]:
    """Train ``model``; ``batches(idx)`` returns the tensors of frames ``idx``. Returns the curve."""
    torch.manual_seed(config.seed)
    train_idx, val_idx = split(n, config.val_fraction, config.seed)
    opt = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=1e-4)
    steps_per_epoch = math.ceil(len(train_idx) / config.batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=config.lr, total_steps=config.epochs * steps_per_epoch)
    curve: dict[str, list[float]] = {"train": [], "val": []}
    start = 0
    if checkpoint is not None and checkpoint.is_file():
        state = torch.load(checkpoint, map_location="cpu", weights_only=True)
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["opt"])
        sched.load_state_dict(state["sched"])
        curve = {"train": list(state["train"]), "val": list(state["val"])}
        start = len(curve["train"])
    for epoch in range(start, config.epochs):
        order = np.random.default_rng([config.seed, epoch]).permutation(train_idx)
        model.train()
        total = 0.0
        for b in range(steps_per_epoch):
            idx = np.sort(order[b * config.batch:(b + 1) * config.batch])
            loss = loss_fn(model, *batches(idx))
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += loss.item() * len(idx)
            if on_batch is not None:
                on_batch(epoch, loss.item())
        curve["train"].append(total / len(train_idx))
        curve["val"].append(evaluate(model, batches, loss_fn, val_idx, config.batch))
        if checkpoint is not None:
            torch.save({"model": model.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
                        "train": curve["train"], "val": curve["val"]}, checkpoint)
    return curve


def evaluate(model: nn.Module, batches, loss_fn, idx: np.ndarray, batch: int) -> float:
    model.eval()
    total = 0.0
    with torch.no_grad():
        for b in range(0, len(idx), batch):
            part = np.sort(idx[b:b + batch])
            total += float(loss_fn(model, *batches(part))) * len(part)
    return total / max(len(idx), 1)


def depth_batches(depth: np.ndarray) -> Callable[[np.ndarray], tuple[torch.Tensor]]:
    def get(idx: np.ndarray) -> tuple[torch.Tensor]:
        return (torch.from_numpy(depth[idx].astype(np.float32))[:, None],)
    return get


def rgb_depth_batches(rgb: np.ndarray, depth: np.ndarray) -> Callable[[np.ndarray], tuple[torch.Tensor, torch.Tensor]]:
    def get(idx: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        x = torch.from_numpy(rgb[idx]).permute(0, 3, 1, 2).float()
        return x, torch.from_numpy(depth[idx].astype(np.float32))[:, None]
    return get
