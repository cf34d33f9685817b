"""The geofence drawn into the depth frame: the mission's bounds as walls the policy sees.

An episode ends out of bounds when the UAV leaves the mission's area, which an autopilot knows
as its geofence, but one depth frame does not show it: in dense clutter a student that goes round
a stand on the wrong side flies on until it leaves (5 of the default's 9 failures on fresh clutter
worlds). Drawing the fence's vertical walls into the frame, where nearer than what the camera
sees, turns the rule into an obstacle, which every policy here has learned to fly round.

Each pixel's ray has forward component 1 in the body frame, so the distance along it to where
it leaves the box is its z-depth: the smaller of the exits through the x and the y walls.
"""

from __future__ import annotations

import numpy as np

from fwcli.world.camera import CameraConfig
from fwcli.world.frames import body_to_scene


class Geofence:
    """Draws the walls of an axis-aligned area into depth frames of ``camera``."""

    def __init__(self, camera: CameraConfig = CameraConfig()):
        self.camera = camera
        self._rays = camera.pixel_rays_body()

    def __call__(self, depth: np.ndarray, position, roll_rad: float, pitch_rad: float, heading_rad: float,
                 bounds_xy: tuple[float, float, float, float]) -> np.ndarray:
        """(H, W) float32: ``depth`` with the walls x = x_lo, x_hi and y = y_lo, y_hi where they are
        nearer (NaN pixels, which a noisy source leaves without an estimate, stay NaN unless a
        wall is in range there: the fence is known, not sensed)."""
        walls = self.wall_depth(position, roll_rad, pitch_rad, heading_rad, bounds_xy)
        nearer = (walls < self.camera.max_range_m) & ~(depth <= walls)
        return np.where(nearer, walls, depth).astype(np.float32)

    def wall_depth(self, position, roll_rad: float, pitch_rad: float, heading_rad: float,
                   bounds_xy: tuple[float, float, float, float]) -> np.ndarray:
        """(H, W) float32 z-depth of the fence alone, max_range_m where it is out of range."""
        r = self._rays @ body_to_scene(roll_rad, pitch_rad, heading_rad).T
        x_lo, y_lo, x_hi, y_hi = bounds_xy
        exits = np.full(len(r), np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            for axis, lo, hi in ((0, x_lo, x_hi), (1, y_lo, y_hi)):
                d = r[:, axis]
                t = np.where(d > 0, (hi - position[axis]) / d, np.where(d < 0, (lo - position[axis]) / d, np.inf))
                exits = np.minimum(exits, t)
        # Outside the area already: the wall is at the camera.
        exits = np.maximum(exits, 0.0)
        out = np.minimum(exits, self.camera.max_range_m)
        return out.reshape(self.camera.height_px, self.camera.width_px).astype(np.float32)

    def of(self, obs) -> np.ndarray:
        """An ``Observation``'s frame with its geofence drawn in (as seen if it carries none)."""
        if obs.bounds_xy is None:
            return obs.depth
        return self(obs.depth, obs.position, obs.bank_rad, obs.pitch_rad, obs.heading_rad, obs.bounds_xy)
