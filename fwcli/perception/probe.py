"""What the encoder's latent keeps: a linear probe from it to the nearest obstacle in each
column band of the depth image, on frames of validation worlds (``fwcli.learning.collect``).

If a linear read-out of the latent cannot say how near the nearest surface is, column by
column, no policy on top of it can avoid that surface. The same probe on the depth image pooled
to as many numbers as the latent has is the reference: what a 256-number summary of the frame
keeps without any learning.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

BANDS = 16
NEAR_M = 60.0
"""A band 'has an obstacle' when its nearest surface is nearer than this (a few seconds away)."""


def nearest_per_band(depth: np.ndarray, max_range_m: float, bands: int = BANDS) -> np.ndarray:
    """(N, bands): the nearest surface in each vertical band of columns, over the image's upper
    half and its middle row (no return: max range). In level flight those rows look at or above
    flight level, so what they see is in the way; the ground below would otherwise be the
    nearest surface of most bands."""
    d = np.nan_to_num(depth.astype(np.float32), nan=max_range_m)
    d = np.where(d <= 0, max_range_m, np.minimum(d, max_range_m))
    d = d[:, :d.shape[1] // 2 + 1]
    n, _, w = d.shape
    edges = np.linspace(0, w, bands + 1).astype(int)
    return np.stack([d[:, :, a:b].min(axis=(1, 2)) for a, b in zip(edges[:-1], edges[1:], strict=True)], axis=1)


def pooled(depth: np.ndarray, size: int) -> np.ndarray:
    """(N, size * size): the depth image averaged over a size x size grid of blocks."""
    d = np.nan_to_num(depth.astype(np.float32), nan=0.0)
    n, h, w = d.shape
    d = d[:, :h - h % size, :w - w % size]
    return d.reshape(n, size, d.shape[1] // size, size, d.shape[2] // size).mean(axis=(2, 4)).reshape(n, -1)


def ridge(x_train: np.ndarray, y_train: np.ndarray, alpha: float) -> Callable[[np.ndarray], np.ndarray]:
    """The closed-form ridge regression of y on standardised x (with an intercept)."""
    mu, sd = x_train.mean(axis=0), x_train.std(axis=0) + 1e-6
    z = (x_train - mu) / sd
    ym = y_train.mean(axis=0)
    w = np.linalg.solve(z.T @ z + alpha * np.eye(z.shape[1]), z.T @ (y_train - ym))
    return lambda x: ((x - mu) / sd) @ w + ym


@dataclass(frozen=True)
class ProbeResult:
    features: str
    mae_m: float
    r2: float
    near_recall: float
    """Of the bands with a surface nearer than NEAR_M, the share the probe also puts that near."""
    near_precision: float


def probe(features: np.ndarray, target: np.ndarray, train: np.ndarray, name: str, alpha: float = 10.0) -> ProbeResult:
    """Fit on the ``train`` rows, score on the others."""
    predict = ridge(features[train], target[train], alpha)
    y, p = target[~train], predict(features[~train])
    ss_res = ((y - p) ** 2).sum(axis=0)
    ss_tot = ((y - y.mean(axis=0)) ** 2).sum(axis=0) + 1e-9
    near, said = y < NEAR_M, p < NEAR_M
    return ProbeResult(name, float(np.abs(y - p).mean()), float(np.mean(1 - ss_res / ss_tot)),
                       float((near & said).sum() / max(near.sum(), 1)), float((near & said).sum() / max(said.sum(), 1)))


def latents(encoder, frames: np.ndarray, batch: int = 64) -> np.ndarray:
    """The encoder's latent of every frame, in batches."""
    import torch

    out = []
    with torch.no_grad():
        for i in range(0, len(frames), batch):
            x = torch.from_numpy(np.nan_to_num(frames[i:i + batch].astype(np.float32), nan=0.0))[:, None]
            out.append(encoder.encoder(x).numpy())
    return np.concatenate(out)


def probe_encoder(frames: np.ndarray, world: np.ndarray, worlds_per_kind: int, max_range_m: float,
                  encoders: tuple[str | None, ...] = (None,)) -> tuple[list[ProbeResult], dict]:
    """The probe of each encoder's latent (a shipped one's name or a weights path; None: the
    shipped 'encoder') and of the pooled-depth reference, trained on the frames
    (``validation_frames``) of half the worlds of each kind, scored on the rest."""
    from fwcli.perception.models import encoder_stem, load_encoder

    target = nearest_per_band(frames, max_range_m)
    train = (world % worlds_per_kind) < worlds_per_kind / 2
    results = []
    for name in encoders:
        encoder = load_encoder(encoder_stem(name))
        results.append(probe(latents(encoder, frames), target, train,
                             f"{encoder.stem.name} latent ({encoder.latent_dim})"))
    size = int(round(np.sqrt(encoder.latent_dim)))
    results.append(probe(pooled(frames, size), target, train, f"depth pooled {size}x{size} ({size * size})"))
    info = {"frames": len(frames), "train_frames": int(train.sum()), "near_share": float((target < NEAR_M).mean())}
    return results, info
