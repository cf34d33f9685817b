"""The colour camera's drawn appearance: deterministic per world, and each of its parameters
moves the frame as set (against closed forms on a flat ground)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
import trimesh

from fwcli.world.camera import CameraConfig
from fwcli.world.render import Appearance, RgbCamera

CAM = CameraConfig(64, 48, 90.0, 200.0)
GROUND = trimesh.Trimesh([[-5000, -5000, 0], [5000, -5000, 0], [5000, 5000, 0], [-5000, 5000, 0]],
                         [[0, 1, 2], [0, 2, 3]])
PLAIN = Appearance({"ground": (0.5, 0.4, 0.3), "steep": (0.5, 0.5, 0.5), "high": (0.5, 0.5, 0.5),
                    "thin": (0.5, 0.5, 0.5)}, jitter=0.0, texture_contrast=0.0, haze_m=1e12)
"""A flat ground of one colour without jitter, texture or haze: each pixel is its colour times
the sun's shading, so the frame has closed forms."""


def frame(appearance: Appearance, seed: int = 0, pose=((0.0, 0.0, 30.0), 0.0, -0.3, 0.0)) -> np.ndarray:
    return RgbCamera(GROUND, CAM, appearance=appearance, seed=seed).render(*pose)[0].astype(float)


def ground_pixels(rgb: np.ndarray) -> np.ndarray:
    return rgb[-10:].reshape(-1, 3)  # the bottom rows see the ground


def test_each_world_draws_its_own_look_and_always_the_same_one():
    a, b = Appearance.for_world("city", 7), Appearance.for_world("city", 7)
    assert a == b and a != Appearance.for_world("city", 8) and a != Appearance.for_world("valley", 7)
    assert set(a.palette) == {"ground", "roof", "facade"} and set(Appearance.for_world("valley", 7).palette) == {
        "ground", "steep", "high", "thin"}
    # Sensor noise included, two cameras of one world render the same frames in the same order.
    look = replace(Appearance.for_world("valley", 3), noise_sigma=0.02)
    assert np.array_equal(frame(look, seed=3), frame(look, seed=3))
    draws = [Appearance.draw(np.random.default_rng(s)) for s in range(200)]
    elevations = [math.degrees(math.asin(d.sun[2])) for d in draws]
    assert 15.0 <= min(elevations) and max(elevations) <= 80.0
    assert all(abs(np.linalg.norm(d.sun) - 1) < 1e-9 for d in draws)
    assert 0.6 <= min(d.exposure for d in draws) and max(d.exposure for d in draws) <= 1.5
    # What a frame set records of each world's look: every field, the sun in degrees too.
    record = json.loads(json.dumps(a.record()))
    assert record["sun_elevation_deg"] == pytest.approx(math.degrees(math.asin(a.sun[2])), abs=0.01)
    assert record["palette"]["facade"] == list(a.palette["facade"]) and record["exposure"] == a.exposure
    shipped = json.loads(json.dumps(Appearance.shipped("valley").record()))
    assert shipped["sun_elevation_deg"] == pytest.approx(60.1, abs=0.1) and shipped["haze_m"] == 350.0


@pytest.mark.parametrize("elevation_deg", [20.0, 45.0, 75.0])
def test_a_flat_ground_is_its_colour_times_ambient_plus_the_sun_on_it(elevation_deg):
    e = math.radians(elevation_deg)
    look = replace(PLAIN, sun=(math.cos(e), 0.0, math.sin(e)), ambient=0.3)
    expected = 255.0 * np.array(PLAIN.palette["ground"]) * (0.3 + 0.7 * math.sin(e))
    assert np.abs(ground_pixels(frame(look)) - expected).max() <= 0.51


def test_exposure_scales_and_noise_and_blur_are_as_set():
    clean = frame(PLAIN)
    # Each side rounded to 8 bits: within half a level, and 1.4 halves of the clean one's.
    assert np.allclose(ground_pixels(frame(replace(PLAIN, exposure=1.4))), 1.4 * ground_pixels(clean), atol=1.21)
    noisy = frame(replace(PLAIN, noise_sigma=0.02))
    assert (noisy - clean)[-10:].std() / 255.0 == pytest.approx(0.02, rel=0.1)
    # Blur spreads the horizon's edge: fewer rows jump, and by less.
    sharp_jump = np.abs(np.diff(clean[:, :, 2], axis=0)).max()
    blurred = frame(replace(PLAIN, blur_px=1.5))
    assert np.abs(np.diff(blurred[:, :, 2], axis=0)).max() < 0.6 * sharp_jump


def test_haze_turns_far_ground_to_the_horizons_colour_by_its_law():
    look = replace(PLAIN, haze_m=100.0, sun=(0.0, 0.0, 1.0), ambient=0.0)  # the ground's colour itself
    cam = RgbCamera(GROUND, CAM, appearance=look)
    rgb, depth = cam.render((0.0, 0.0, 30.0), 0.0, -0.3, 0.0)
    row = -1  # the nearest ground; its distance along each ray from the depth and the ray's length
    rays = cam.depth_camera.rays(0.0, -0.3, 0.0).reshape(CAM.height_px, CAM.width_px, 3)
    distance = depth[row] * np.linalg.norm(rays[row], axis=1)
    haze = 1.0 - np.exp(-distance / 100.0)
    expected = np.outer(1.0 - haze, look.palette["ground"]) + np.outer(haze, look.sky_horizon)
    assert np.abs(rgb[row].astype(float) - 255.0 * expected).max() <= 0.51
