"""The depth camera against closed-form depth of planes, and its mounting on the body."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from fwcli.world.camera import CameraConfig, DepthCamera

CONFIG = CameraConfig(width_px=64, height_px=48, fov_deg=90.0, max_range_m=200.0)


def pixel_offsets(config: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """(right, down) of each pixel's ray per unit of forward distance, by hand."""
    f = (config.width_px / 2) / math.tan(math.radians(config.fov_deg / 2))
    u = np.arange(config.width_px) + 0.5 - config.width_px / 2
    v = np.arange(config.height_px) + 0.5 - config.height_px / 2
    right, down = np.meshgrid(u / f, v / f)
    return right, down


def wall(distance_m: float, angle_rad: float = 0.0) -> trimesh.Trimesh:
    """A thick slab whose near face is the plane n . p = distance, n = (cos a, sin a, 0)."""
    slab = trimesh.creation.box(extents=(10.0, 4000.0, 4000.0))
    slab.apply_translation((distance_m + 5.0, 0.0, 0.0))
    slab.apply_transform(trimesh.transformations.rotation_matrix(angle_rad, (0, 0, 1)))
    return slab


def test_shape_dtype_and_no_hit_is_max_range():
    cam = DepthCamera(wall(50.0), CONFIG)
    depth = cam.render((0.0, 0.0, 0.0), heading_rad=math.pi)  # looking away from the wall
    assert depth.shape == (48, 64) and depth.dtype == np.float32
    assert np.all(depth == np.float32(200.0))


def test_frontal_wall_gives_constant_z_depth():
    depth = DepthCamera(wall(73.5), CONFIG).render((0.0, 0.0, 0.0))
    # z-depth, not ray length: a plane facing the camera is equally deep at every pixel.
    assert np.allclose(depth, 73.5, atol=1e-3)


@pytest.mark.parametrize("angle_deg", [20.0, -35.0])
def test_oblique_wall_matches_closed_form_pixel_by_pixel(angle_deg):
    a = math.radians(angle_deg)
    distance = 60.0
    depth = DepthCamera(wall(distance, a), CONFIG).render((0.0, 0.0, 0.0))
    right, _ = pixel_offsets(CONFIG)
    # Ray (1, -right, -down) in x-forward / y-left / z-up meets n . p = D at t = D / (n . ray).
    expected = distance / (math.cos(a) - right * math.sin(a))
    expected = np.where((expected > 0) & (expected <= 200.0), expected, 200.0)
    np.testing.assert_allclose(depth, expected, rtol=1e-4, atol=2e-3)


def test_wall_beyond_range_reads_max_range():
    depth = DepthCamera(wall(250.0), CONFIG).render((0.0, 0.0, 0.0))
    assert np.all(depth == np.float32(200.0))


@pytest.mark.parametrize("roll_deg", [0.0, 20.0, -30.0])
def test_roll_rolls_the_ground_plane_as_the_closed_form_says(roll_deg):
    height = 30.0
    ground = trimesh.Trimesh([[-5000, -5000, 0], [5000, -5000, 0], [5000, 5000, 0], [-5000, 5000, 0]],
                             [[0, 1, 2], [0, 2, 3]])
    phi = math.radians(roll_deg)
    depth = DepthCamera(ground, CONFIG).render((0.0, 0.0, height), roll_rad=phi)
    right, down = pixel_offsets(CONFIG)
    # Banked right by phi, a ray's downward component is down cos(phi) + right sin(phi).
    descent = down * math.cos(phi) + right * math.sin(phi)
    with np.errstate(divide="ignore"):
        expected = np.where(descent > 0, height / descent, np.inf)
    expected = np.where(expected <= 200.0, expected, 200.0)
    np.testing.assert_allclose(depth, expected, rtol=1e-4, atol=2e-3)


def test_right_bank_raises_the_horizon_on_the_right_and_pitch_up_lowers_it():
    ground = trimesh.Trimesh([[-5000, -5000, 0], [5000, -5000, 0], [5000, 5000, 0], [-5000, 5000, 0]],
                             [[0, 1, 2], [0, 2, 3]])
    cam = DepthCamera(ground, CameraConfig(64, 48, 90.0, 2000.0))
    banked = cam.render((0, 0, 30.0), roll_rad=math.radians(20)) < 2000.0
    assert banked[:, 32:].sum() > banked[:, :32].sum()  # more ground seen on the right
    level = (cam.render((0, 0, 30.0)) < 2000.0).sum()
    nose_up = (cam.render((0, 0, 30.0), pitch_rad=math.radians(10)) < 2000.0).sum()
    assert nose_up < level


def test_heading_turns_the_camera():
    box = trimesh.creation.box(extents=(10, 10, 10))
    box.apply_translation((0.0, 80.0, 0.0))  # due north
    cam = DepthCamera(box, CONFIG)
    assert np.all(cam.render((0, 0, 0), heading_rad=0.0) == 200.0)
    facing = cam.render((0, 0, 0), heading_rad=math.pi / 2)
    assert facing[24, 32] == pytest.approx(75.0, abs=1e-3)


def test_depth_is_embrees_hit_distance_to_the_bit():
    from fwcli.world.scene import load_scene

    scene = load_scene("city")
    cam = DepthCamera(scene.mesh)
    rng = np.random.default_rng(0)
    lo, hi = scene.bounds_min, scene.bounds_max
    for _ in range(5):
        pose = (rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), lo[2] + rng.uniform(20.0, 80.0))
        attitude = (rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2), rng.uniform(-math.pi, math.pi))
        rays = cam.rays(*attitude)
        origins = np.tile(np.asarray(pose, dtype=np.float32), (len(rays), 1))
        # The full hit records' tfar (what render read before it asked Embree for distances only).
        hits = cam._scene.run(origins, rays, dists=np.full(len(rays), 200.0, np.float32), output=1)
        depth = cam.render(pose, *attitude)
        assert (depth.ravel() == hits["tfar"]).all() and (hits["primID"] >= 0).any()
