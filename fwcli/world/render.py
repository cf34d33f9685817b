"""A colour camera over the same rays as the depth camera, so monocular depth has real cues.

Per-surface colours (ground, walls, roofs, rock, vegetation by slope and height), a procedural
texture tied to world coordinates (window rows on walls, a tile pattern on the ground), Lambert
shading from a sun direction, a sky gradient, and distance haze that thickens with range.
"""

from __future__ import annotations

import numpy as np
import trimesh

from fwcli.world.camera import CameraConfig, DepthCamera

SUN = np.array([0.4, -0.3, 0.87])
SUN = SUN / np.linalg.norm(SUN)
SKY_TOP = np.array([0.35, 0.55, 0.85])
SKY_HORIZON = np.array([0.78, 0.84, 0.9])
HAZE_M = 350.0
"""Distance over which haze covers 63% of a surface's colour."""


def scene_kind(scene) -> str:
    """The palette a scene is rendered with: its generator's kind, else generic."""
    generator = str(scene.meta.get("generator") or "")
    return generator.replace("_", "-") if generator else "generic"


def face_colours(mesh: trimesh.Trimesh, kind: str = "generic", seed: int = 0) -> np.ndarray:
    """(F, 3) float32 base colour per triangle from its orientation, height and a seeded jitter."""
    rng = np.random.default_rng(seed)
    n = np.asarray(mesh.face_normals)
    c = np.asarray(mesh.triangles_center)
    up = n[:, 2]
    z = c[:, 2]
    base = np.empty((len(n), 3))
    flat = up > 0.9
    if kind == "city":
        ground = flat & (z < 1.0)
        roof = flat & ~ground
        base[:] = [0.62, 0.58, 0.52]                       # facades
        base[roof] = [0.45, 0.43, 0.42]
        base[ground] = [0.32, 0.33, 0.35]                  # asphalt
    else:
        steep = up < 0.55
        base[:] = [0.36, 0.45, 0.25] if kind == "line-cruising" else [0.76, 0.6, 0.42]
        base[steep] = [0.5, 0.44, 0.38] if kind == "line-cruising" else [0.66, 0.42, 0.28]
        high = z > 60.0
        base[high & ~steep] = [0.46, 0.5, 0.36] if kind == "line-cruising" else [0.8, 0.66, 0.5]
        thin = np.asarray(mesh.area_faces) < 2.0                # cables and small parts
        base[thin] = [0.2, 0.2, 0.22]
    jitter = rng.uniform(0.85, 1.15, size=(len(n), 1))
    return np.clip(base * jitter, 0.0, 1.0).astype(np.float32)


class RgbCamera:
    """Renders (H, W, 3) uint8 colour images and the matching depth from any pose."""

    def __init__(self, mesh: trimesh.Trimesh, config: CameraConfig = CameraConfig(), kind: str = "generic",
                 seed: int = 0, depth_camera: DepthCamera | None = None):
        # A depth camera of the same mesh and config may be shared (its Embree scene is the costly part).
        self.depth_camera = depth_camera or DepthCamera(mesh, config)
        self.config = config
        self._colours = face_colours(mesh, kind, seed)
        self._normals = np.asarray(mesh.face_normals, dtype=np.float32)

    def render(self, position, roll_rad: float = 0.0, pitch_rad: float = 0.0, heading_rad: float = 0.0):
        """Returns (rgb (H, W, 3) uint8, depth (H, W) float32 metres)."""
        cam = self.depth_camera
        rays = cam.rays(roll_rad, pitch_rad, heading_rad)
        cam._origins[:] = position
        hits = cam._scene.run(cam._origins, rays, dists=cam._tfar.copy(), output=1)
        face = hits["primID"]
        t = hits["tfar"]
        hit = face >= 0
        unit = rays / np.linalg.norm(rays, axis=1, keepdims=True)
        elevation = np.clip(unit[:, 2], -1.0, 1.0)[:, None]
        sky = SKY_HORIZON + (SKY_TOP - SKY_HORIZON) * np.clip(elevation * 2.5, 0.0, 1.0)
        colour = sky.copy()
        f = face[hit]
        normals = self._normals[f]
        # Light the side of a face the ray sees (walls of extruded boxes face outwards anyway).
        facing = np.where((normals * unit[hit]).sum(1, keepdims=True) > 0, -normals, normals)
        shade = 0.45 + 0.55 * np.clip(facing @ SUN, 0.0, 1.0)[:, None]
        point = np.asarray(position, dtype=np.float32) + t[hit, None] * rays[hit]
        texture = _texture(point, facing)
        surface = self._colours[f] * shade * texture
        distance = t[hit, None] * np.linalg.norm(rays[hit], axis=1, keepdims=True)
        haze = 1.0 - np.exp(-distance / HAZE_M)
        colour[hit] = surface * (1.0 - haze) + SKY_HORIZON * haze
        h, w = self.config.height_px, self.config.width_px
        rgb = (np.clip(colour, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8).reshape(h, w, 3)
        return rgb, t.reshape(h, w)


def _texture(point: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Procedural brightness pattern in world coordinates: window rows and columns on walls,
    a coarse tile pattern on flat ground, so apparent texture size shrinks with distance."""
    wall = np.abs(normal[:, 2]) < 0.5
    x, y, z = point[:, 0], point[:, 1], point[:, 2]
    floors = (np.mod(z, 3.5) < 1.2) & (np.mod(x + y, 4.0) < 2.2)
    tiles = (np.mod(np.floor(x / 8.0) + np.floor(y / 8.0), 2.0) == 0)
    pattern = np.where(wall, np.where(floors, 0.8, 1.0), np.where(tiles, 0.92, 1.0))
    return pattern[:, None].astype(np.float32)
