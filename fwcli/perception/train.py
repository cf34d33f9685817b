"""Training loops for the depth autoencoder and the monocular depth network.

Both are plain supervised loops with a held-out split, a checkpoint after every epoch (a killed
run resumes where it stopped) and a per-epoch curve for the manifest and the loss plot.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
import torch
from torch import nn

from fwcli.perception.encoder import EncoderConfig
from fwcli.perception.mono import MonoConfig


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 8
    batch: int = 16
    lr: float = 2e-3
    seed: int = 0
    val_fraction: float = 0.1
    band_weight: float = 1.0
    """The encoder's band read-out loss against its reconstruction loss (with ``bands`` > 0)."""


def split(n: int, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    idx = np.random.default_rng(seed).permutation(n)
    k = max(1, int(round(n * fraction)))
    return idx[k:], idx[:k]


def ae_loss(model: nn.Module, depth: torch.Tensor, bands: torch.Tensor | None = None,
            band_weight: float = 1.0) -> torch.Tensor:
    """L1 of the reconstruction (of the frame the network sees), in units of the camera's range;
    with ``bands`` (the log of each column band's nearest surface), plus the band read-out's L1
    in units of log(range), weighted by ``band_weight``."""
    from fwcli.perception.encoder import nearest_pool

    c = model.encoder.config
    z = model.encoder(depth)
    loss = nn.functional.l1_loss(model.decoder(z), nearest_pool(depth, c.input_pool)) / c.max_range_m
    if bands is not None:
        loss = loss + band_weight * nn.functional.l1_loss(model.bands(z), bands) / math.log(c.max_range_m)
    return loss


def band_targets(depth: np.ndarray, config) -> np.ndarray:
    """(N, bands) float32: the log of the nearest surface in each column band (the probe's
    target, ``nearest_per_band``), clipped to 1 m .. the range."""
    from fwcli.perception.probe import nearest_per_band

    out = [nearest_per_band(depth[i:i + 256], config.max_range_m, config.bands) for i in range(0, len(depth), 256)]
    return np.log(np.clip(np.concatenate(out), 1.0, config.max_range_m)).astype(np.float32)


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


def depth_batches(depth: np.ndarray, bands: np.ndarray | None = None
                  ) -> Callable[[np.ndarray], tuple[torch.Tensor, ...]]:
    def get(idx: np.ndarray) -> tuple[torch.Tensor, ...]:
        x = torch.from_numpy(np.nan_to_num(depth[idx].astype(np.float32), nan=0.0))[:, None]
        return (x,) if bands is None else (x, torch.from_numpy(bands[idx]))
    return get


def rgb_depth_batches(rgb: np.ndarray, depth: np.ndarray) -> Callable[[np.ndarray], tuple[torch.Tensor, torch.Tensor]]:
    def get(idx: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        x = torch.from_numpy(rgb[idx]).permute(0, 3, 1, 2).float()
        return x, torch.from_numpy(depth[idx].astype(np.float32))[:, None]
    return get


def load_frames(files: Sequence[Path], rgb: bool = False) -> dict[str, np.ndarray]:
    """The frames of ``files`` (from ``fwcli perception collect``) as one set: depth (and rgb if
    asked), each frame's world index counted over all files, and the worlds' names."""
    from fwcli.errors import UserError

    parts = []
    for f in files:
        if not f.is_file():
            raise UserError(f"{f}: no such data file (make one with 'fwcli perception collect')")
        with np.load(f) as frames:
            if rgb and "rgb" not in frames:
                raise UserError(f"{f}: no RGB frames (collect them with --worlds fixed)")
            parts.append({k: frames[k] for k in ("depth", "scene", "scene_names") + (("rgb",) if rgb else ())})
    offsets = np.cumsum([0] + [len(p["scene_names"]) for p in parts[:-1]])
    out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0] if k != "scene"}
    out["scene"] = np.concatenate([p["scene"] + o for p, o in zip(parts, offsets, strict=True)]).astype(np.int32)
    return out


def train_model(kind: str, data: Sequence[Path], held_out: Path | None, config: TrainConfig, out: Path,
                on_batch: Callable[[int, float], None] | None = None,
                encoder_config: EncoderConfig = EncoderConfig(),
                mono_config: MonoConfig | None = None) -> tuple[list[Path], dict]:
    """Train the encoder (``kind`` 'encoder', as a depth autoencoder, of ``encoder_config``) or
    the monocular depth net ('mono') on the frames of ``data`` (files from ``fwcli perception
    collect``, taken as one set); write ``out`` .pt / .json (and the decoder beside the encoder;
    the loss curve is in the manifest). Returns the files written and the metrics."""
    from fwcli.perception.encoder import AutoEncoder, parameter_count
    from fwcli.perception.mono import MonoDepthNet, depth_errors
    from fwcli.perception.weights import save_weights
    from fwcli.provenance import file_sha256, provenance

    frames = load_frames(data, rgb=kind != "encoder")
    depth = frames["depth"]
    torch.manual_seed(config.seed)
    if kind == "encoder":
        model = AutoEncoder(encoder_config)
        bands = band_targets(depth, encoder_config) if encoder_config.bands else None
        batches = depth_batches(depth, bands)
        loss = partial(ae_loss, band_weight=config.band_weight)
    else:
        model = MonoDepthNet(mono_config or MonoConfig())
        batches, loss = rgb_depth_batches(frames["rgb"], depth), mono_loss
    out.parent.mkdir(parents=True, exist_ok=True)
    checkpoint = out.with_suffix(".ckpt")
    curve = fit(model, batches, loss, len(depth), config, checkpoint, on_batch=on_batch)
    metrics: dict = {"val_loss": curve["val"][-1]}
    if held_out is not None:
        test = np.load(held_out)
        model.eval()
        with torch.no_grad():
            if kind == "encoder":
                metrics["held_out_l1_m"] = float(evaluate(model, depth_batches(test["depth"]), loss,
                                                          np.arange(len(test["depth"])), config.batch)
                                                 * encoder_config.max_range_m)
            else:
                by_scene = {}
                for s, name in enumerate(test["scene_names"]):
                    idx = np.flatnonzero(test["scene"] == s)
                    pred = np.concatenate([
                        model(torch.from_numpy(test["rgb"][idx[i:i + 16]]).permute(0, 3, 1, 2).float())[:, 0].numpy()
                        for i in range(0, len(idx), 16)])
                    by_scene[str(name)] = depth_errors(pred, test["depth"][idx].astype(np.float32))
                metrics["held_out"] = by_scene
    module = model.encoder if kind == "encoder" else model
    manifest = {
        **provenance(), "seed": config.seed,
        "data": {"files": [{"file": str(f), "sha256": file_sha256(f)} for f in data], "frames": int(len(depth)),
                 "scenes": [str(s) for s in frames["scene_names"]]},
        "held_out_data": None if held_out is None else {"file": str(held_out), "sha256": file_sha256(held_out)},
        "train_config": config.__dict__, "config": module.config.to_dict(),
        "parameters": parameter_count(module), "curve": curve, "metrics": metrics,
    }
    pt, js = save_weights(module, out, manifest)
    if kind == "encoder":
        # The decoder ships beside the encoder only so reconstructions can be shown.
        from fwcli.perception.models import decoder_stem

        save_weights(model.decoder, decoder_stem(out), {**manifest, "config": model.decoder.config.to_dict(),
                                                                "parameters": parameter_count(model.decoder)})
    checkpoint.unlink(missing_ok=True)
    return [pt, js], metrics


def steps_per_run(frames: int, config: TrainConfig) -> int:
    """Optimiser steps of a whole run, for a progress bar."""
    return config.epochs * math.ceil(frames * (1 - config.val_fraction) / config.batch)
