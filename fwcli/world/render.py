"""A colour camera over the same rays as the depth camera, so monocular depth has real cues.

Per-surface colours (ground, walls, roofs, rock, vegetation by slope and height), a procedural
texture tied to world coordinates (window rows on walls, a tile pattern on the ground), Lambert
shading from a sun direction, a sky gradient, distance haze that thickens with range, and the
sensor's exposure, noise and blur: an ``Appearance``, the shipped one or one drawn per world.
"""

from __future__ import annotations

import colorsys
from dataclasses import asdict, dataclass

import cv2
import numpy as np
import trimesh

from fwcli.world.camera import CameraConfig, DepthCamera

SUN = np.array([0.4, -0.3, 0.87])
SUN = SUN / np.linalg.norm(SUN)
SKY_TOP = (0.35, 0.55, 0.85)
SKY_HORIZON = (0.78, 0.84, 0.9)
HAZE_M = 350.0
"""Distance over which haze covers 63% of a surface's colour."""
URBAN, NATURAL = ("ground", "roof", "facade"), ("ground", "steep", "high", "thin")
"""The surface classes of the two schemes: a city's (asphalt, roofs, facades) and the rest's
(ground, steep faces, high ground, thin parts such as cables and poles)."""
SHIPPED_PALETTES = {
    "city": {"ground": (0.32, 0.33, 0.35), "roof": (0.45, 0.43, 0.42), "facade": (0.62, 0.58, 0.52)},
    "line-cruising": {"ground": (0.36, 0.45, 0.25), "steep": (0.5, 0.44, 0.38), "high": (0.46, 0.5, 0.36),
                      "thin": (0.2, 0.2, 0.22)},
    "generic": {"ground": (0.76, 0.6, 0.42), "steep": (0.66, 0.42, 0.28), "high": (0.8, 0.66, 0.5),
                "thin": (0.2, 0.2, 0.22)},
}
"""The looks every shipped frame and the shipped depth network were made with (the Valley's and
every other kind's is the generic one)."""


@dataclass(frozen=True)
class Appearance:
    """How a world looks to the colour camera: its surfaces' palette and texture, the light,
    the air and the sensor. ``shipped`` is the one look the bench had; ``draw`` draws one per
    world from a seed, so that a depth network meets many."""

    palette: dict[str, tuple[float, float, float]]
    """Base colour (linear 0-1 RGB) of each surface class of the scheme (``URBAN`` or ``NATURAL``)."""
    jitter: float = 0.15
    """Each face's brightness is its class colour times uniform(1 - jitter, 1 + jitter)."""
    texture_contrast: float = 1.0
    """Scales how much darker the pattern's dark cells are (window rows, ground tiles); 0: none."""
    tile_m: float = 8.0
    """The ground pattern's cell."""
    sun: tuple[float, float, float] = tuple(SUN)
    """Unit vector towards the sun (x east, y north, z up)."""
    ambient: float = 0.45
    """Brightness of a face the sun does not reach; a face square to the sun is 1."""
    sky_top: tuple[float, float, float] = SKY_TOP
    sky_horizon: tuple[float, float, float] = SKY_HORIZON
    haze_m: float = HAZE_M
    exposure: float = 1.0
    """Multiplies the image before it is clipped to 8 bits."""
    noise_sigma: float = 0.0
    """Standard deviation of the sensor's per-pixel Gaussian noise, in units of full scale."""
    blur_px: float = 0.0
    """Standard deviation of the optics' Gaussian blur, pixels; 0: sharp."""

    @staticmethod
    def shipped(kind: str = "generic") -> Appearance:
        return Appearance(SHIPPED_PALETTES.get(kind, SHIPPED_PALETTES["generic"]))

    @staticmethod
    def draw(rng: np.random.Generator, kind: str = "generic") -> Appearance:
        """A look drawn from ``rng``: any hue for every surface class at a plausible saturation
        and value, texture from none to double, the sun from 15 to 80 deg up at any azimuth,
        haze from 150 m to 1.5 km, exposure 0.6-1.5, sensor noise up to 3 % and blur up to 1.5 px."""
        classes = URBAN if kind == "city" else NATURAL
        palette = {c: _hsv(rng.uniform(0, 1), rng.uniform(0.0, 0.55), rng.uniform(0.15, 0.85)) for c in classes}
        elevation, azimuth = np.radians(rng.uniform(15.0, 80.0)), rng.uniform(0.0, 2 * np.pi)
        sun = (float(np.cos(elevation) * np.cos(azimuth)), float(np.cos(elevation) * np.sin(azimuth)),
               float(np.sin(elevation)))
        top = _hsv(rng.uniform(0.5, 0.7), rng.uniform(0.0, 0.6), rng.uniform(0.55, 0.95))
        horizon = tuple(float(0.5 * t + 0.5 * rng.uniform(0.7, 0.95)) for t in top)
        return Appearance(palette, jitter=float(rng.uniform(0.03, 0.25)),
                          texture_contrast=float(rng.uniform(0.0, 2.0)), tile_m=float(rng.uniform(3.0, 20.0)),
                          sun=sun, ambient=float(rng.uniform(0.25, 0.65)), sky_top=top, sky_horizon=horizon,
                          haze_m=float(np.exp(rng.uniform(np.log(150.0), np.log(1500.0)))),
                          exposure=float(rng.uniform(0.6, 1.5)), noise_sigma=float(rng.uniform(0.0, 0.03)),
                          blur_px=float(rng.uniform(0.0, 1.5)))

    @staticmethod
    def for_world(kind: str, seed: int) -> Appearance:
        """The look drawn for world ``seed`` of ``kind``: the same world always looks the same."""
        return Appearance.draw(np.random.default_rng([seed, *kind.encode(), 0xA99]), kind)

    def record(self) -> dict:
        """For manifests: every field, the sun also as elevation and azimuth in degrees."""
        x, y, z = self.sun
        return {**asdict(self), "sun_elevation_deg": round(float(np.degrees(np.arcsin(z))), 2),
                "sun_azimuth_deg": round(float(np.degrees(np.arctan2(y, x))) % 360.0, 2)}


def _hsv(h: float, s: float, v: float) -> tuple[float, float, float]:
    return tuple(float(c) for c in colorsys.hsv_to_rgb(h, s, v))


def scene_kind(scene) -> str:
    """The palette a scene is rendered with: its generator's kind, else generic."""
    generator = str(scene.meta.get("generator") or "")
    return generator.replace("_", "-") if generator else "generic"


def face_colours(mesh: trimesh.Trimesh, kind: str = "generic", seed: int = 0,
                 appearance: Appearance | None = None) -> np.ndarray:
    """(F, 3) float32 base colour per triangle from its class (orientation, height, size) in the
    appearance's palette (default: the kind's shipped one) and a seeded jitter."""
    appearance = appearance or Appearance.shipped(kind)
    palette = appearance.palette
    rng = np.random.default_rng(seed)
    n = np.asarray(mesh.face_normals)
    c = np.asarray(mesh.triangles_center)
    up = n[:, 2]
    z = c[:, 2]
    base = np.empty((len(n), 3))
    flat = up > 0.9
    if set(palette) == set(URBAN):
        ground = flat & (z < 1.0)
        roof = flat & ~ground
        base[:] = palette["facade"]
        base[roof] = palette["roof"]
        base[ground] = palette["ground"]                   # asphalt
    else:
        steep = up < 0.55
        base[:] = palette["ground"]
        base[steep] = palette["steep"]
        high = z > 60.0
        base[high & ~steep] = palette["high"]
        thin = np.asarray(mesh.area_faces) < 2.0                # cables and small parts
        base[thin] = palette["thin"]
    jitter = rng.uniform(1.0 - appearance.jitter, 1.0 + appearance.jitter, size=(len(n), 1))
    return np.clip(base * jitter, 0.0, 1.0).astype(np.float32)


class RgbCamera:
    """Renders (H, W, 3) uint8 colour images and the matching depth from any pose."""

    def __init__(self, mesh: trimesh.Trimesh, config: CameraConfig = CameraConfig(), kind: str = "generic",
                 seed: int = 0, depth_camera: DepthCamera | None = None, appearance: Appearance | None = None):
        # A depth camera of the same mesh and config may be shared (its Embree scene is the costly part).
        self.depth_camera = depth_camera or DepthCamera(mesh, config)
        self.config = config
        self.appearance = appearance or Appearance.shipped(kind)
        self._colours = face_colours(mesh, kind, seed, self.appearance)
        self._normals = np.asarray(mesh.face_normals, dtype=np.float32)
        self.reseed(seed)

    def reseed(self, seed: int | list[int]) -> None:
        """Restart the sensor noise's draws (one stream per camera, in the order frames are
        rendered): a simulation reseeds it per episode, so that its frames do not depend on
        which episodes a worker flew before."""
        self._noise = np.random.default_rng([*np.atleast_1d(seed).tolist(), 0x4E01])

    def render(self, position, roll_rad: float = 0.0, pitch_rad: float = 0.0, heading_rad: float = 0.0):
        """Returns (rgb (H, W, 3) uint8, depth (H, W) float32 metres)."""
        a = self.appearance
        sun, top, horizon = (np.asarray(v, dtype=np.float64) for v in (a.sun, a.sky_top, a.sky_horizon))
        cam = self.depth_camera
        rays = cam.rays(roll_rad, pitch_rad, heading_rad)
        cam._origins[:] = position
        hits = cam._scene.run(cam._origins, rays, dists=cam._tfar.copy(), output=1)
        face = hits["primID"]
        t = hits["tfar"]
        hit = face >= 0
        unit = rays / np.linalg.norm(rays, axis=1, keepdims=True)
        elevation = np.clip(unit[:, 2], -1.0, 1.0)[:, None]
        sky = horizon + (top - horizon) * np.clip(elevation * 2.5, 0.0, 1.0)
        colour = sky.copy()
        f = face[hit]
        normals = self._normals[f]
        # Light the side of a face the ray sees (walls of extruded boxes face outwards anyway).
        facing = np.where((normals * unit[hit]).sum(1, keepdims=True) > 0, -normals, normals)
        shade = a.ambient + (1.0 - a.ambient) * np.clip(facing @ sun, 0.0, 1.0)[:, None]
        point = np.asarray(position, dtype=np.float32) + t[hit, None] * rays[hit]
        texture = _texture(point, facing, a.texture_contrast, a.tile_m)
        surface = self._colours[f] * shade * texture
        distance = t[hit, None] * np.linalg.norm(rays[hit], axis=1, keepdims=True)
        haze = 1.0 - np.exp(-distance / a.haze_m)
        colour[hit] = surface * (1.0 - haze) + horizon * haze
        h, w = self.config.height_px, self.config.width_px
        colour = colour.reshape(h, w, 3)
        if a.blur_px > 0:
            colour = cv2.GaussianBlur(colour, (0, 0), a.blur_px)
        if a.exposure != 1.0:
            colour = colour * a.exposure
        if a.noise_sigma > 0:
            colour = colour + self._noise.normal(0.0, a.noise_sigma, colour.shape)
        rgb = (np.clip(colour, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        return rgb, t.reshape(h, w)


def _texture(point: np.ndarray, normal: np.ndarray, contrast: float = 1.0, tile_m: float = 8.0) -> np.ndarray:
    """Procedural brightness pattern in world coordinates: window rows and columns on walls,
    a coarse tile pattern on flat ground, so apparent texture size shrinks with distance."""
    wall = np.abs(normal[:, 2]) < 0.5
    x, y, z = point[:, 0], point[:, 1], point[:, 2]
    floors = (np.mod(z, 3.5) < 1.2) & (np.mod(x + y, 4.0) < 2.2)
    tiles = (np.mod(np.floor(x / tile_m) + np.floor(y / tile_m), 2.0) == 0)
    pattern = np.where(wall, np.where(floors, 1.0 - 0.2 * contrast, 1.0), np.where(tiles, 1.0 - 0.08 * contrast, 1.0))
    return pattern[:, None].astype(np.float32)
