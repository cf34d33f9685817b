"""A small monocular depth network (RGB -> metric depth), and the depth source that uses it.

The network is a compact U-Net: five strided conv stages down to 7 x 7, then upsampling with skip
connections. It predicts log depth (metric: the camera, altitude band and haze are fixed, so
scale is learnable from the ground plane and the haze), trained with an L1 loss on log depth.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn


@dataclass(frozen=True)
class MonoConfig:
    widths: tuple[int, ...] = (16, 32, 48, 64, 96)
    min_depth_m: float = 1.0
    max_range_m: float = 200.0
    input_pool: int = 1
    """The RGB frame is area-averaged by this factor before the network (2: 112 x 112 from the
    224 frame, a quarter of the cost); the depth comes back at the frame's size either way."""

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> MonoConfig:
        return cls(**{**d, "widths": tuple(d["widths"])})


def _block(cin: int, cout: int, stride: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
                         nn.Conv2d(cout, cout, 3, 1, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class MonoDepthNet(nn.Module):
    """(B, 3, H, W) uint8-range RGB -> (B, 1, H, W) depth in metres."""

    def __init__(self, config: MonoConfig = MonoConfig()):
        super().__init__()
        self.config = config
        w = config.widths
        self.down = nn.ModuleList([_block(3 if i == 0 else w[i - 1], w[i], 2) for i in range(len(w))])
        self.up = nn.ModuleList([_block(w[i] + w[i - 1], w[i - 1], 1) for i in range(len(w) - 1, 0, -1)])
        self.out = nn.Conv2d(w[0], 1, 3, 1, 1)
        self.log_lo, self.log_hi = math.log(config.min_depth_m), math.log(config.max_range_m)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        x = rgb / 255.0 - 0.5
        if self.config.input_pool > 1:
            x = nn.functional.avg_pool2d(x, self.config.input_pool)
        skips = []
        for stage in self.down:
            x = stage(x)
            skips.append(x)
        for stage, skip in zip(self.up, reversed(skips[:-1]), strict=True):
            x = nn.functional.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
            x = stage(torch.cat([x, skip], 1))
        x = nn.functional.interpolate(self.out(x), size=rgb.shape[-2:], mode="bilinear", align_corners=False)
        return torch.exp(self.log_lo + (self.log_hi - self.log_lo) * torch.sigmoid(x))


def depth_errors(pred: np.ndarray, true: np.ndarray, max_range_m: float = 200.0) -> dict[str, float]:
    """AbsRel, RMSE and delta < 1.25 over pixels that see a surface within range."""
    valid = (true < max_range_m - 1e-3) & (true > 0)
    p = np.asarray(pred, np.float64)[valid]
    t = np.asarray(true, np.float64)[valid]
    ratio = np.maximum(p / t, t / p)
    return {"abs_rel": float(np.mean(np.abs(p - t) / t)), "rmse_m": float(np.sqrt(np.mean((p - t) ** 2))),
            "delta_1.25": float(np.mean(ratio < 1.25)), "pixels": int(valid.sum())}


class MonoDepth:
    """Depth source 'mono': infer depth from the RGB frame rendered at the camera's pose."""

    def __init__(self, net: MonoDepthNet):
        self.net = net.eval()

    def __call__(self, _depth: np.ndarray, _pose, _rng, rgb) -> np.ndarray:
        with torch.no_grad():
            x = torch.from_numpy(rgb()).permute(2, 0, 1)[None].float()
            return self.net(x)[0, 0].numpy().astype(np.float32)
