"""Depth (and RGB) frames for training perception, from scenes the shipped ones never see.

``collect``: poses along each mission's expected paths with seeded offsets (position, heading,
bank, pitch, altitude) in scenes generated with seeds other than the shipped one (0), so the
shipped scenes stay a held-out test. The frames methods see while flying are collected by
``fwcli.learning.collect``, which flies them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fwcli.world.build import generate, mission_from, scene_name
from fwcli.world.camera import CameraConfig
from fwcli.world.collision import CollisionWorld
from fwcli.world.frames import body_to_scene
from fwcli.world.generators import SCENE_KINDS
from fwcli.world.render import Appearance, RgbCamera


@dataclass(frozen=True)
class CollectConfig:
    kinds: tuple[str, ...] = SCENE_KINDS
    seeds: tuple[int, ...] = (1, 2, 3)
    """Generator seeds of the training worlds (0 is the shipped scene: never in training)."""
    frames_per_scene: int = 300
    lateral_m: float = 30.0
    heading_deg: float = 35.0
    bank_deg: float = 35.0
    pitch_deg: float = 6.0
    altitude_m: float = 8.0
    sample_seed: int = 0
    appearance: str = "shipped"
    """How the worlds look: ``shipped`` (one palette per kind, as before) or ``drawn`` (each
    world's own, ``Appearance.for_world``: palette, texture, sun, haze, exposure, noise, blur)."""


APPEARANCES = ("shipped", "drawn")


def collect(config: CollectConfig, camera: CameraConfig = CameraConfig(),
            on_frame: Callable[[int], None] | None = None) -> dict[str, np.ndarray]:
    """Render frames; returns arrays depth (N, H, W) float16, rgb (N, H, W, 3) uint8, the scene
    index and pose of each frame, and each scene's name and look (``Appearance.record``, JSON)."""
    depth, rgb, scene_ids, poses, names, looks = [], [], [], [], [], []
    rng = np.random.default_rng(config.sample_seed)
    for kind in config.kinds:
        for seed in config.seeds:
            gen = generate(kind, seed)
            mission = mission_from(gen, scene_name(kind, seed), scene_name(kind, seed))
            world = CollisionWorld(gen.mesh)
            look = Appearance.for_world(kind, seed) if config.appearance == "drawn" else None
            cam = RgbCamera(gen.mesh, camera, kind=kind, seed=seed, appearance=look)
            names.append(scene_name(kind, seed))
            looks.append(json.dumps(cam.appearance.record()))
            made = 0
            while made < config.frames_per_scene:
                pose = _pose(rng, mission, config)
                x, y, z, roll, pitch, heading = pose
                if world.clearance((x, y, z), body_to_scene(roll, pitch, heading)) < 3.0:
                    continue
                image, d = cam.render((x, y, z), roll, pitch, heading)
                depth.append(d.astype(np.float16))
                rgb.append(image)
                scene_ids.append(len(names) - 1)
                poses.append(pose)
                made += 1
                if on_frame is not None:
                    on_frame(1)
    return {"depth": np.stack(depth), "rgb": np.stack(rgb), "scene": np.array(scene_ids, np.int16),
            "pose": np.array(poses, np.float32), "scene_names": np.array(names), "appearance": np.array(looks)}


def _pose(rng: np.random.Generator, mission, c: CollectConfig) -> tuple[float, ...]:
    path = mission.paths[int(rng.integers(len(mission.paths)))]
    e = path.expected_array
    i = int(rng.integers(len(e) - 1))
    d = e[i + 1] - e[i]
    along = math.atan2(d[1], d[0])
    u = rng.random()
    p = e[i] + u * d
    normal = np.array([-math.sin(along), math.cos(along)])
    p = p + rng.uniform(-c.lateral_m, c.lateral_m) * normal
    return (float(p[0]), float(p[1]), float(mission.altitude_m + rng.uniform(-c.altitude_m, c.altitude_m)),
            math.radians(rng.uniform(-c.bank_deg, c.bank_deg)), math.radians(rng.uniform(-c.pitch_deg, c.pitch_deg)),
            along + math.radians(rng.uniform(-c.heading_deg, c.heading_deg)))
