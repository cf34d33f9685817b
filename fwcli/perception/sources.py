"""Depth sources: what turns the ray-cast depth into the depth a method sees (oracle, noisy, mono).

A source is called once per observation with the ray-cast depth, the camera pose, the episode's
own seeded generator and a renderer of the RGB frame at that pose; it never sees the simulation.
``fwcli.simulation.Simulation`` builds the one it is asked for by name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from fwcli.errors import UserError

DEPTH_SOURCES = {
    "oracle": "the ray-cast depth itself",
    "noisy": "ray-cast depth through the monocular error model (scale error, blur, dropout)",
    "mono": "our network's estimate from the rendered RGB frame (trained under the shipped looks)",
    "mono-drawn": "our network trained under drawn looks (any palette, sun, haze, exposure, sensor), at half the "
                  "frame's resolution: for scenes that look unlike ours",
}
RGB_SOURCES = ("mono", "mono-drawn")
"""The sources that read the rendered RGB frame (and so its look, ``--set look``)."""

WORLD_LOOKS = ("shipped", "drawn")
"""How a world's RGB frame looks to a mono source: its kind's shipped palette, or its own look
drawn from its seed (``Appearance.for_world``), as no training world's is."""

Pose = tuple[tuple[float, float, float], float, float, float]
"""(position, roll, pitch, heading) of the camera, scene frame, radians."""


class DepthSource(Protocol):
    def __call__(self, depth: np.ndarray, pose: Pose, rng: np.random.Generator,
                 rgb: Callable[[], np.ndarray]) -> np.ndarray:
        """(H, W) float32 depth in metres (NaN: no estimate) from the ray-cast ``depth``;
        ``rgb()`` renders the (H, W, 3) uint8 colour frame at ``pose`` when a source needs it."""
        ...


def check_depth_source(name: str) -> None:
    if name not in DEPTH_SOURCES:
        raise UserError(f"unknown depth source '{name}' (choose from {', '.join(DEPTH_SOURCES)})")


def check_looks(looks: str, depth_source: str, flag: str = "--looks") -> None:
    """A look setting (``WORLD_LOOKS``) that the depth source reads: drawn looks need an RGB source."""
    if looks not in WORLD_LOOKS:
        raise UserError(f"{flag} must be one of {', '.join(WORLD_LOOKS)}, got '{looks}'")
    if looks != "shipped" and depth_source not in RGB_SOURCES:
        raise UserError(f"{flag} {looks} sets how RGB frames look, which only --depth-source "
                        f"{' or '.join(RGB_SOURCES)} reads")


def make_depth_source(name: str) -> DepthSource | None:
    """The source called ``name``, or None for the oracle (the ray-cast depth as it is)."""
    check_depth_source(name)
    if name == "noisy":
        from fwcli.perception.noise import NoisyDepth

        return NoisyDepth()
    if name in RGB_SOURCES:
        import torch

        from fwcli.perception.models import MONO_DRAWN_STEM, MONO_STEM, load_mono
        from fwcli.perception.mono import MonoDepth

        torch.set_num_threads(1)  # one worker per core (see fwcli.methods.policy.load_policy)
        return MonoDepth(load_mono(MONO_STEM if name == "mono" else MONO_DRAWN_STEM))
    return None

