"""Held-out accuracy of a monocular depth model (a training checkpoint or shipped weights) on
frames of the shipped scenes: AbsRel, RMSE and delta < 1.25 per scene, and the sign of the
error where it matters to a planner: the median log ratio estimate / truth over pixels whose
true depth is under 100 m (negative: obstacles look nearer than they are); and what a policy
needs most, the nearest surface in each of the probe's 16 column bands (``nearest_per_band``):
of the bands whose nearest surface is within 60 m, the share the estimate also puts within 60 m
(recall) and the median relative error of its nearest; then the same over all frames.

    python benchmarks/mono_heldout.py runs/perception/mono_depth.ckpt runs/perception/heldout.npz
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

from fwcli.perception.mono import MonoConfig, MonoDepthNet, depth_errors
from fwcli.perception.probe import nearest_per_band


def main(model_path: str, frames_path: str) -> None:
    path = Path(model_path)
    manifest = path.with_suffix(".json")  # shipped weights name their config (a checkpoint: the default's)
    config = MonoConfig.from_dict(json.loads(manifest.read_text())["config"]) if manifest.is_file() else MonoConfig()
    net = MonoDepthNet(config)
    state = torch.load(path, map_location="cpu", weights_only=True)
    epochs = None
    if "model" in state:  # a training checkpoint
        epochs = len(state["train"])
        state = state["model"]
    net.load_state_dict(state)
    net.eval()
    frames = np.load(frames_path)
    print(f"model {path} ({'epochs trained: ' + str(epochs) if epochs else 'weights'}), frames {frames_path}")
    print(f"{'scene':18s} {'frames':>6s} {'AbsRel':>7s} {'RMSE m':>7s} {'d<1.25':>7s} {'bias<100m':>9s} {'nearer':>7s} "
          f"{'band<60 recall':>14s} {'band err':>8s}")
    everything = []
    with torch.no_grad():
        for s, name in enumerate(frames["scene_names"]):
            idx = np.flatnonzero(frames["scene"] == s)
            batches = (torch.from_numpy(frames["rgb"][idx[i:i + 16]]).permute(0, 3, 1, 2).float()
                       for i in range(0, len(idx), 16))
            pred = np.concatenate([net(b)[:, 0].numpy() for b in batches])
            true = frames["depth"][idx].astype(np.float32)
            e = depth_errors(pred, true)
            near = true < 100.0
            log_ratio = np.log(np.maximum(pred[near], 1e-3) / true[near])
            everything.append((pred, true))
            print(f"{str(name):18s} {len(idx):6d} {e['abs_rel']:7.3f} {e['rmse_m']:7.2f} {e['delta_1.25']:7.3f} "
                  f"{np.median(log_ratio):9.3f} {np.mean(log_ratio < 0):7.1%} {bands(pred, true)}")
    pred, true = (np.concatenate(x) for x in zip(*everything, strict=True))
    e = depth_errors(pred, true)
    print(f"{'all':18s} {len(true):6d} {e['abs_rel']:7.3f} {e['rmse_m']:7.2f} {e['delta_1.25']:7.3f} "
          f"{'':9s} {'':7s} {bands(pred, true)}")


def bands(pred: np.ndarray, true: np.ndarray, near_m: float = 60.0) -> str:
    """Recall and median relative error of the nearest surface per column band, where within near_m."""
    p, t = nearest_per_band(pred, 200.0), nearest_per_band(true, 200.0)
    near = t < near_m
    if not near.any():
        return f"{'-':>14s} {'-':>8s}"
    return f"{np.mean(p[near] < near_m):14.1%} {np.median(np.abs(p[near] - t[near]) / t[near]):8.3f}"


if __name__ == "__main__":
    main(*sys.argv[1:3])
