"""An error model of monocular depth: per-frame scale error, blur, and dropout.

Learned monocular depth is mostly right up to a scale that varies from frame to frame, is
blurred at depth edges, and has holes. ``NoisyDepth`` reproduces the three with parameters:
the depth is multiplied by exp(e), e ~ N(0, scale_sigma) once per frame; blurred with a Gaussian
of ``blur_px``; and a fraction ``dropout`` of pixels (in square blobs of ``blob_px``) becomes NaN,
"no estimate", which the planner treats as unknown; a learned method's encoder reads each hole
as the nearest surface around it (``fill_holes``).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class NoiseConfig:
    scale_sigma: float = 0.10
    """Standard deviation of the per-frame log scale error."""
    blur_px: float = 1.5
    """Gaussian blur sigma in pixels (0: none)."""
    dropout: float = 0.05
    """Fraction of pixels with no estimate."""
    blob_px: int = 4
    """Dropouts come in square blobs of this size."""
    max_range_m: float = 200.0

    def __post_init__(self) -> None:
        if self.scale_sigma < 0 or self.blur_px < 0 or not 0 <= self.dropout < 1 or self.blob_px < 1:
            raise ValueError("scale_sigma, blur_px >= 0, 0 <= dropout < 1, blob_px >= 1")


class NoisyDepth:
    """Depth source 'noisy': ray-cast depth through the error model. The draws come from the
    generator it is given (the episode's own), so noise is the same for any worker count."""

    def __init__(self, config: NoiseConfig = NoiseConfig()):
        self.config = config

    def __call__(self, depth: np.ndarray, _pose, rng: np.random.Generator, _rgb=None) -> np.ndarray:
        c = self.config
        out = depth.astype(np.float32) * np.float32(np.exp(rng.normal(0.0, c.scale_sigma)))
        if c.blur_px > 0:
            out = cv2.GaussianBlur(out, (0, 0), c.blur_px, borderType=cv2.BORDER_REPLICATE)
        out = np.minimum(out, c.max_range_m)
        if c.dropout > 0:
            h, w = out.shape
            gh, gw = -(-h // c.blob_px), -(-w // c.blob_px)
            blobs = rng.random((gh, gw)) < c.dropout
            mask = np.kron(blobs, np.ones((c.blob_px, c.blob_px), bool))[:h, :w]
            out[mask] = np.nan
        return out


@dataclass(frozen=True)
class DrawnNoise:
    """The most a training episode's depth error may be (``fwcli train --depth-noise``): each
    episode is clean with probability ``clean_share``, else flies ``NoisyDepth`` with its scale
    error, blur and dropout each drawn uniform up to these, so that a student does not lean on
    the oracle's exactness."""

    scale_sigma: float = 0.15
    blur_px: float = 2.0
    dropout: float = 0.08
    clean_share: float = 0.25

    def draw(self, rng: np.random.Generator) -> NoiseConfig | None:
        if rng.random() < self.clean_share:
            return None
        return NoiseConfig(scale_sigma=float(rng.uniform(0.0, self.scale_sigma)),
                           blur_px=float(rng.uniform(0.0, self.blur_px)), dropout=float(rng.uniform(0.0, self.dropout)))

    def record(self) -> dict:
        return {"scale_sigma_max": self.scale_sigma, "blur_px_max": self.blur_px, "dropout_max": self.dropout,
                "clean_share": self.clean_share}


def fill_holes(depth: np.ndarray, max_range_m: float = 200.0) -> np.ndarray:
    """``depth`` with each pixel of no estimate (NaN) given the nearest surface around it: the
    least known depth in its 3 x 3 neighbourhood, grown inwards until every hole is filled (a
    frame of no estimate at all reads as max range). The encoders never saw a hole; read as 0 m,
    as they once were, a 5 % dropout was a screen of walls touching the camera. A hole across an
    edge takes its nearer side, so what is unknown is never read as farther than what bounds it.
    A frame without holes is returned as it is."""
    holes = np.isnan(depth)
    if not holes.any():
        return depth
    out = np.where(holes, np.inf, depth).astype(np.float32)
    kernel = np.ones((3, 3), np.uint8)
    left = holes
    while left.any():
        grown = cv2.erode(out, kernel, borderType=cv2.BORDER_REPLICATE)
        if not np.isfinite(grown[left]).any():  # nothing known anywhere
            out[left] = max_range_m
            break
        out[left] = grown[left]
        left = np.isinf(out)
    return out
