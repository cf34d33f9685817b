"""Held-out accuracy of a monocular depth model (a training checkpoint or shipped weights) on
frames of the shipped scenes: AbsRel, RMSE and delta < 1.25 per scene.

    python benchmarks/mono_heldout.py runs/perception/mono_depth.ckpt runs/perception/heldout.npz
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from fwcli.perception.mono import MonoConfig, MonoDepthNet, depth_errors


def main(model_path: str, frames_path: str) -> None:
    net = MonoDepthNet(MonoConfig())
    path = Path(model_path)
    state = torch.load(path, map_location="cpu", weights_only=True)
    epochs = None
    if "model" in state:  # a training checkpoint
        epochs = len(state["train"])
        state = state["model"]
    net.load_state_dict(state)
    net.eval()
    frames = np.load(frames_path)
    print(f"model {path} ({'epochs trained: ' + str(epochs) if epochs else 'weights'}), frames {frames_path}")
    print(f"{'scene':14s} {'frames':>6s} {'AbsRel':>7s} {'RMSE m':>7s} {'d<1.25':>7s}")
    with torch.no_grad():
        for s, name in enumerate(frames["scene_names"]):
            idx = np.flatnonzero(frames["scene"] == s)
            pred = np.concatenate([net(torch.from_numpy(frames["rgb"][idx[i:i + 16]]).permute(0, 3, 1, 2).float())[:, 0].numpy()
                                   for i in range(0, len(idx), 16)])
            e = depth_errors(pred, frames["depth"][idx].astype(np.float32))
            print(f"{str(name):14s} {len(idx):6d} {e['abs_rel']:7.3f} {e['rmse_m']:7.2f} {e['delta_1.25']:7.3f}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
