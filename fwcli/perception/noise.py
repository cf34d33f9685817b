"""An error model of monocular depth: per-frame scale error, blur, and dropout.

Learned monocular depth is mostly right up to a scale that varies from frame to frame, is
blurred at depth edges, and has holes. ``NoisyDepth`` reproduces the three with parameters:
the depth is multiplied by exp(e), e ~ N(0, scale_sigma) once per frame; blurred with a Gaussian
of ``blur_px``; and a fraction ``dropout`` of pixels (in square blobs of ``blob_px``) becomes NaN,
"no estimate", which the planner treats as unknown and the env's observation as 0.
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
