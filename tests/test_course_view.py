"""The depth frame re-projected onto the course: against the ray-cast frame of a camera that
looks along the course."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from fwcli.perception.course_view import CourseView
from fwcli.world.camera import CameraConfig, DepthCamera

CAM = CameraConfig()


@pytest.fixture(scope="module")
def town():
    """Ground and a few boxes of several heights and distances ahead of the origin."""
    parts = [trimesh.creation.box(extents=(600.0, 600.0, 2.0), transform=trimesh.transformations.translation_matrix(
        (150.0, 0.0, -1.0)))]
    for x, y, w, h in ((60.0, 10.0, 12.0, 60.0), (90.0, -35.0, 20.0, 40.0), (130.0, 30.0, 8.0, 80.0),
                       (45.0, -12.0, 6.0, 30.0), (150.0, -5.0, 40.0, 25.0)):
        box = trimesh.creation.box(extents=(w, w, h))
        box.apply_translation((x, y, h / 2))
        parts.append(box)
    return DepthCamera(trimesh.util.concatenate(parts), CAM)


@pytest.mark.parametrize(("heading_deg", "course_deg", "roll_deg"), [(19.5, 0.0, 0.0), (-12.0, 8.0, 0.0),
                                                                     (15.0, 0.0, 20.0)])
def test_the_course_view_is_what_a_camera_along_the_course_sees(town, heading_deg, course_deg, roll_deg):
    position, pitch = (0.0, 0.0, 25.0), math.radians(2.0)
    roll, heading, course = (math.radians(a) for a in (roll_deg, heading_deg, course_deg))
    real = town.render(position, roll, pitch, heading)
    truth = town.render(position, roll, pitch, course)
    seen = CourseView(CAM)(real, roll, pitch, heading, course)
    # Where the real camera saw the virtual pixel, a few degrees in from the replicated band: a
    # column at angle a right of the virtual axis looks along yaw course - a.
    a = np.arctan((np.arange(CAM.width_px) + 0.5 - CAM.width_px / 2) / CAM.focal_px)
    margin = math.radians(3.0 + abs(roll_deg) / 2)
    inside = np.broadcast_to(np.abs(course - a - heading) < math.radians(CAM.fov_deg / 2) - margin, real.shape)
    err = np.abs(seen - truth)[inside] / truth[inside]
    # Nearest-pixel sampling moves depth edges by up to a pixel, and the near ground changes
    # ~4 % a row at the image's foot: those pixels differ by a few per cent, the rest agree.
    assert np.median(err) < 0.005 and np.mean(err < 0.05) > 0.98, (np.median(err), np.mean(err < 0.05))
    assert seen.dtype == np.float32 and seen.max() <= CAM.max_range_m


def test_in_calm_air_the_frame_is_untouched():
    depth = np.random.default_rng(0).uniform(5, 200, (CAM.height_px, CAM.width_px)).astype(np.float32)
    assert CourseView(CAM)(depth, 0.1, 0.02, 0.5, 0.5) is depth
