"""The forward depth camera: a pinhole ray cast into the scene mesh with Embree (embreex).

Rays are cast with directions whose forward component is 1 in the body frame, so Embree's hit
distance along the ray is the metric z-depth itself; the initial ``tfar`` of every ray is the
maximum range, so a ray that hits nothing within range returns exactly the maximum range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from fwcli.world.frames import body_to_scene
from fwcli.world.raycast import RayCaster


@dataclass(frozen=True)
class CameraConfig:
    """Pinhole camera looking along the body x axis."""

    width_px: int = 224
    height_px: int = 224
    fov_deg: float = 90.0
    """Horizontal field of view."""
    max_range_m: float = 200.0
    """Depth beyond this (or no hit) reads as this value."""

    def __post_init__(self) -> None:
        if self.width_px < 2 or self.height_px < 2:
            raise ValueError("camera needs at least 2 x 2 pixels")
        if not 1.0 <= self.fov_deg < 179.0:
            raise ValueError(f"fov_deg must be in [1, 179), got {self.fov_deg}")
        if self.max_range_m <= 0:
            raise ValueError("max_range_m must be positive")

    @property
    def focal_px(self) -> float:
        """Focal length in pixels (square pixels: the same for both axes)."""
        return 0.5 * self.width_px / math.tan(math.radians(self.fov_deg) / 2.0)

    @property
    def centre_px(self) -> tuple[float, float]:
        """Principal point (cx, cy): the image centre, pixel centres at integer + 0.5."""
        return 0.5 * self.width_px, 0.5 * self.height_px

    def pixel_rays_body(self) -> np.ndarray:
        """(H*W, 3) float64 ray directions in the body frame with forward component 1.

        Row-major over the image: pixel (v, u) is row v * W + u; u grows to the right, v down.
        """
        f = self.focal_px
        cx, cy = self.centre_px
        u = np.arange(self.width_px) + 0.5
        v = np.arange(self.height_px) + 0.5
        uu, vv = np.meshgrid(u, v)
        right = (uu - cx) / f
        down = (vv - cy) / f
        # body frame: x forward, y left, z up
        return np.stack([np.ones_like(right), -right, -down], axis=-1).reshape(-1, 3)


class DepthCamera:
    """Renders metric z-depth images of one scene mesh from any UAV pose."""

    def __init__(self, mesh: trimesh.Trimesh, config: CameraConfig = CameraConfig()):
        self.config = config
        self.caster = RayCaster(mesh)
        """Its scene's Embree set-up, shared with whoever else casts rays there."""
        self._scene = self.caster.scene
        self._rays_body = config.pixel_rays_body()
        n = len(self._rays_body)
        self._origins = np.empty((n, 3), dtype=np.float32)
        self._tfar = np.full(n, config.max_range_m, dtype=np.float32)

    def rays(self, roll_rad: float, pitch_rad: float, heading_rad: float) -> np.ndarray:
        """(H*W, 3) float32 scene-frame ray directions for a body attitude."""
        rotation = body_to_scene(roll_rad, pitch_rad, heading_rad)
        return (self._rays_body @ rotation.T).astype(np.float32)

    def render(
        self,
        position: tuple[float, float, float] | np.ndarray,
        roll_rad: float = 0.0,
        pitch_rad: float = 0.0,
        heading_rad: float = 0.0,
    ) -> np.ndarray:
        """Depth image from a pose.

        Returns
        -------
        depth : (H, W) float32, metres, z-depth along the body x axis, in (0, max_range_m]
        """
        self._origins[:] = position
        # DISTANCE: Embree's tfar alone, without the hit records (faces, normals) nobody reads here.
        depth = self._scene.run(self._origins, self.rays(roll_rad, pitch_rad, heading_rad),
                                dists=self._tfar.copy(), query="DISTANCE")
        return depth.reshape(self.config.height_px, self.config.width_px)
