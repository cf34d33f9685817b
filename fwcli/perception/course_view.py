"""The depth frame seen along the ground course: a virtual camera yawed from the heading.

In a crosswind the autopilot holds the course over the ground, so the X8 crabs: at 10 m/s across
30 m/s the nose, and the body-fixed camera with it, points asin(1/3) = 19.5 deg upwind of the
track the actions turn from. A policy trained in calm air, where the two agree, then reads an
obstacle dead ahead on its track as one 19 deg to the side. Re-projecting the frame into a
camera that differs from the real one only by that yaw about the vertical gives it the view it
learned on; the band the real camera never saw (on the downwind edge) repeats the nearest column.

A pure rotation needs no depth to warp: a virtual pixel's ray r_v (forward component 1), rotated
into the real camera, r = M r_v, lands on the real pixel it projects to, and the same point has
virtual z-depth z_real / r_x (its forward coordinate in the virtual frame).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from fwcli.flight.wind import ground_course
from fwcli.world.camera import CameraConfig
from fwcli.world.frames import body_to_scene

COURSES = (True, "wind")
"""Which course the view is yawed onto (a policy config's ``course_view``): the ground course the
autopilot measures (True), or the one the told steady wind makes of the heading ('wind')."""


class CourseView:
    """Re-projects depth frames of ``camera`` into the camera yawed onto the course.

    ``course`` True: onto the measured ground course, which in calm air differs from the heading
    by the sideslip of a turn (up to ~4.5 deg in the City); 'wind': onto the course the steady
    wind the policy is told (as the planner is) makes of the heading, so that in calm air the
    frame is the camera's own, as the calm-air policy trained on it, and in wind it is yawed by
    the drift angle alone."""

    def __init__(self, camera: CameraConfig = CameraConfig(), course: bool | str = True):
        if course not in COURSES:
            raise ValueError(f"course must be one of {COURSES}, got {course!r}")
        self.camera = camera
        self.course = course
        self._rays = camera.pixel_rays_body()  # (H*W, 3): virtual pixel rays, forward component 1

    def __call__(self, depth: np.ndarray, roll_rad: float, pitch_rad: float, heading_rad: float,
                 course_rad: float) -> np.ndarray:
        """(H, W) float32 z-depth as a camera on the same body, yawed by course - heading about
        the vertical, would see it (NaN where the real frame has no estimate)."""
        delta = math.atan2(math.sin(course_rad - heading_rad), math.cos(course_rad - heading_rad))
        if abs(delta) < 1e-4:
            return depth
        cam = self.camera
        real = body_to_scene(roll_rad, pitch_rad, heading_rad)
        virtual = body_to_scene(roll_rad, pitch_rad, course_rad)
        r = self._rays @ (real.T @ virtual).T  # each virtual ray in the real body frame
        forward = np.maximum(r[:, 0], 1e-6)
        f = cam.focal_px
        cx, cy = cam.centre_px
        # Pixel coordinates in the real image (u right, v down), as cv2.remap reads them: centres at integers.
        map_u = (f * -r[:, 1] / forward + cx - 0.5).reshape(depth.shape).astype(np.float32)
        map_v = (f * -r[:, 2] / forward + cy - 0.5).reshape(depth.shape).astype(np.float32)
        behind = (r[:, 0] <= 1e-6).reshape(depth.shape)
        # Nearest, not linear: a depth edge must not blend a wall into the sky behind it.
        sampled = cv2.remap(depth.astype(np.float32), map_u, map_v, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
        out = np.minimum(sampled / forward.reshape(depth.shape).astype(np.float32), cam.max_range_m)
        # Nothing within range of the real camera: nothing within the virtual one's either (as far
        # as is known; a hit 160-200 m off along an edge ray lies beyond the real camera's reach).
        out[(sampled >= cam.max_range_m) | behind] = cam.max_range_m
        return out.astype(np.float32)

    def of(self, obs, wind_en: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """The course view of an ``Observation``'s frame, from its own attitude and its course
        (measured, or made by the told steady wind ``wind_en``, east and north, m/s)."""
        course = (obs.course_rad if self.course is True
                  else float(ground_course(obs.heading_rad, obs.airspeed_mps, *wind_en)))
        return self(obs.depth, obs.bank_rad, obs.pitch_rad, obs.heading_rad, course)
