"""The open field: flat and rolling ground, no obstacle, targets at four bearings and three heights."""

from __future__ import annotations

import math

import numpy as np

from fwcli.world import geometry as geo
from fwcli.world.generators.base import (
    TURN_RADIUS_M,
    GeneratedScene,
    finish_mesh,
    lane_path,
)
from fwcli.world.mission import MissionPath

OPEN_BEARINGS_DEG = (0.0, 45.0, 90.0, 135.0)
"""Target bearings off the start heading (east) in the open-field suite."""
OPEN_ALTITUDES_M = (20.0, 40.0, 80.0)
OPEN_DISTANCE_M = 1100.0


def turn_then_straight(start: np.ndarray, target: np.ndarray, radius_m: float) -> np.ndarray:
    """From ``start`` heading east: a left turn of ``radius_m`` until the target is dead ahead,
    then straight to it (the shortest flyable path for a target to the left)."""
    centre = start + np.array([0.0, radius_m])
    points = [start]
    for a in np.radians(np.arange(2.0, 180.0, 2.0)):
        p = centre + radius_m * np.array([math.sin(a), -math.cos(a)])
        points.append(p)
        to_target = target - p
        if math.atan2(to_target[1], to_target[0]) <= a + 1e-9:
            break
    return np.vstack([*points, target])


def open_field(seed: int = 0) -> GeneratedScene:
    """Ground and nothing else: flat in the south half, rolling (bumps of at most 5 m) in the
    north. From one start in each half, heading east, targets 1100 m away at 0, 45, 90 and 135
    deg to the left, each flown at 20, 40 and 80 m: 24 flight paths, the sanity check every
    method must pass before it meets an obstacle."""
    rng = np.random.default_rng(seed)
    margin = 2.5 * TURN_RADIUS_M  # a wide pass still has room to come back
    d = OPEN_DISTANCE_M
    starts = {"flat": np.array([0.0, -d - margin]), "rolling": np.array([0.0, margin])}
    x0, x1 = float(-d - margin), float(d + margin)
    y0, y1 = float(starts["flat"][1] - margin), float(starts["rolling"][1] + d + margin)
    phase = rng.uniform(0.0, 2 * math.pi, 2)

    def ground(x, y):  # 0 in the flat half, bumps of up to 5 m in the rolling one
        return 2.5 * (np.sin(x / 70.0 + phase[0]) + np.cos(y / 90.0 + phase[1])) * geo.smoothstep(y / 100.0)

    xs = np.arange(x0 - 20.0, x1 + 21.0, 20.0)
    ys = np.arange(y0 - 20.0, y1 + 21.0, 20.0)
    gx, gy = np.meshgrid(xs, ys)
    paths = []
    for kind, start in starts.items():
        for bearing in OPEN_BEARINGS_DEG:
            b = math.radians(bearing)
            target = start + d * np.array([math.cos(b), math.sin(b)])
            expected = (turn_then_straight(start, target, 1.2 * TURN_RADIUS_M) if bearing
                        else np.vstack([start, target]))
            for altitude in OPEN_ALTITUDES_M:  # above the start's ground
                p = lane_path(f"{kind}-b{bearing:g}-{altitude:g}m", expected)
                above = round(altitude + float(ground(*start)), 1)
                paths.append(MissionPath(p.name, p.start_xy, 0.0, p.target_xy, p.expected, above))
    return GeneratedScene(
        name="open", generator="open", seed=seed, mesh=finish_mesh([geo.heightfield(xs, ys, ground(gx, gy))]),
        bounds_min=(x0, y0, -10.0), bounds_max=(x1, y1, 300.0), altitude_m=min(OPEN_ALTITUDES_M),
        paths=tuple(paths),
        description="Open field: flat and rolling ground, no obstacle; targets at 0-135 deg off the "
        "start heading, at 20, 40 and 80 m.",
        episodes=4 * len(paths), path_choice="cycle",
    )
