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


def test_onto_the_winds_course_the_view_turns_by_the_drift_angle_alone(town):
    """'wind': yawed onto the course the told steady wind makes of the heading. Told calm air, a
    turn's sideslip (course 4 deg off the heading) leaves the frame as the camera gave it; told
    10 m/s from the north across an eastward heading, the yaw is the drift angle, atan(10 / 30)
    right of the nose, whatever the measured course says."""
    from fwcli.flight.wind import toward_en
    from fwcli.mdp import Observation

    roll, pitch, heading = 0.0, math.radians(2.0), 0.0
    depth = town.render((0.0, 0.0, 25.0), roll, pitch, heading)
    obs = Observation(depth=depth, t_s=0.0, position=(0.0, 0.0, 25.0), course_rad=math.radians(4.0),
                      heading_rad=heading, bank_rad=roll, pitch_rad=pitch, airspeed_mps=30.0, target_xy=(500.0, 0.0),
                      goal_radius_m=30.0)
    onto_wind = CourseView(CAM, "wind")
    assert onto_wind.of(obs) is depth and CourseView(CAM).of(obs) is not depth
    drift = -math.atan2(10.0, 30.0)  # the air moves south: the track lies right of (below) the heading
    expected = CourseView(CAM)(depth, roll, pitch, heading, drift)
    np.testing.assert_array_equal(onto_wind.of(obs, toward_en(10.0, 0.0)), expected)
    with pytest.raises(ValueError, match="course must be one of"):
        CourseView(CAM, "air")
