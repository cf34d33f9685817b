"""Line-cruising: power lines on poles and pylons across the lanes; its hard tier, taller and denser."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import trimesh

from fwcli.world import geometry as geo
from fwcli.world.generators.base import (
    TARGET_MARGIN_M,
    GeneratedScene,
    Obstacle,
    bounds_around,
    finish_mesh,
    grid_axis,
    lane_path,
    obstacle_xy,
    sidestep_path,
    spread_along,
)


def line_cruising(seed: int = 0, obstacles: tuple[int, int, int] = (1, 2, 3), sag_m: tuple[float, float] = (6.0, 10.0),
                  pylon_gap_m: tuple[float, float] = (150.0, 300.0), pole_height_m: float = 60.0) -> GeneratedScene:
    """Mountainous terrain with a power line: pylons every 150-300 m, sagging cables between
    them, spur ridges and poles. The three paths follow the line at an offset."""
    rng = np.random.default_rng(seed)
    altitude = 40.0
    length, width = 1500.0, 600.0
    phase = rng.uniform(0, 2 * np.pi)

    def line_y(x):
        return 300.0 + 25.0 * np.sin(2 * np.pi * x / length + phase)

    lanes = {"near-left": (-55.0, obstacles[0]), "near-right": (55.0, obstacles[1]), "far-left": (-110.0, obstacles[2])}
    targets = [(length - 20.0, float(line_y(length - 20.0)) + off) for off, _ in lanes.values()]
    lo, hi = bounds_around(targets, (0.0, 0.0, -10.0), (length, width, 300.0), TARGET_MARGIN_M)
    xs = grid_axis(lo[0], hi[0], 50.0, 10.0, -50.0)
    ys = grid_axis(lo[1], hi[1], 50.0, 10.0, -50.0)
    gx, gy = np.meshgrid(xs, ys)
    lateral = gy - line_y(gx)
    z = 4.0 + 3.0 * np.sin(gx / 130.0 + phase) * np.cos(gy / 170.0)
    z += 140.0 * geo.smoothstep((np.abs(lateral) - 150.0) / 90.0) * (1.0 + 0.2 * np.sin(gx / 97.0))
    parts = []
    paths = []
    poles = []
    for name, (lane_offset, n_obstacles) in lanes.items():
        cx = np.linspace(20.0, length - 20.0, 731)
        centreline = np.column_stack([cx, line_y(cx) + lane_offset])
        lane_len = float(geo.arc_length(centreline)[-1])
        outward = -1 if lane_offset < 0 else 1  # towards the hills, in the lane's left-normal sense
        kinds = ["pole", "ridge", "pole"][:n_obstacles] if name != "far-left" else ["ridge", "pole", "ridge"]
        obstacles = []
        spots = spread_along(rng, n_obstacles, lane_len, 24.0) if n_obstacles else []
        for s, kind in zip(spots, kinds, strict=False):
            if kind == "ridge":
                # A spur ridge from the nearer hills: its flank crosses the lane at flight level.
                ob = Obstacle(s, outward, 45.0, 24.0)
                rx, ry = obstacle_xy(centreline, ob)
                z += 100.0 * np.exp(-(((gx - rx) / 30.0) ** 2) - ((gy - ry) / 40.0) ** 2)
            else:
                ob = Obstacle(s, -outward, 5.0, 24.0)
                poles.append(obstacle_xy(centreline, ob))
            obstacles.append(ob)
        paths.append(lane_path(name, sidestep_path(centreline, obstacles)))
    terrain = geo.heightfield(xs, ys, z)
    parts.append(terrain)

    def ground(x, y):
        return float(np.interp(y, ys, [np.interp(x, xs, row) for row in z]))

    for px, py in poles:
        h0 = ground(px, py)
        parts.append(trimesh.creation.cylinder(radius=1.5, segment=[(px, py, h0 - 2), (px, py, h0 + pole_height_m)],
                                               sections=8))
    # Pylons and cables.
    pylon_x = [60.0]
    while pylon_x[-1] < length - 60.0:
        pylon_x.append(pylon_x[-1] + rng.uniform(*pylon_gap_m))
    tops = []
    for x in pylon_x:
        y = float(line_y(x))
        h0 = ground(x, y)
        parts.append(geo.box((x, y, h0 + 22.5 - 2), (3.0, 3.0, 49.0)))
        parts.append(geo.box((x, y, h0 + 42.0), (1.0, 12.0, 1.0)))
        tops.append((x, y, h0 + 41.5))
    for (x0, y0, z0), (x1, y1, z1) in pairwise(tops):
        sag = rng.uniform(*sag_m)
        for dy in (-5.0, 5.0):
            pts = geo.catenary(np.array([x0, y0 + dy, z0]), np.array([x1, y1 + dy, z1]), sag)
            parts.extend(geo.tube(pts, 0.15))
    return GeneratedScene(
        name="line-cruising", generator="line_cruising", seed=seed, mesh=finish_mesh(parts),
        bounds_min=lo, bounds_max=hi, altitude_m=altitude,
        paths=tuple(paths),
        description="Mountain valley with a power line (pylons, catenary cables at flight level); "
        "paths follow the line at 55 and 110 m with poles and spur ridges on the way.",
    )


def hard_line_cruising(seed: int = 0, difficulty: float = 1.0) -> GeneratedScene:
    """The power line's hard tier: cables at several heights, pylons close to the lanes, ridges.

    Besides the main line (as in the shipped scene), each lane meets three obstacles at
    difficulty above 0.5 (two up to it): spurs (a branch line that ends at a pylon 5 m inside the lane, its
    three cables at and around flight level running back to the main line, or out to the hills
    from the far lane, so the path steps round the pylon's free side) and spur ridges from the
    hills (the path steps inward); the near lanes run 55 - 5 d m from the line; and two low lines
    cross the whole floor, their poles 28 m or more from the lanes and their cables 8-22 m above
    the ground, under the flight level: seen in the depth image, not in the way.
    """
    if not 0.0 < difficulty <= 1.0:
        raise ValueError(f"difficulty must be in (0, 1], got {difficulty}")
    rng = np.random.default_rng([seed, 18])
    altitude = 40.0
    length, width = 1500.0, 600.0
    phase = rng.uniform(0, 2 * np.pi)
    n_obstacles = 3 if difficulty > 0.5 else 2
    sidestep = 28.0

    def line_y(x):
        return 300.0 + 25.0 * np.sin(2 * np.pi * x / length + phase)

    near = 55.0 - 5.0 * difficulty
    # (A ridge for the near-left lane would stand across the far-left one: it meets spurs only.)
    lanes = {"near-left": (-near, ("spur", "spur", "spur")), "near-right": (near, ("ridge", "spur", "ridge")),
             "far-left": (-110.0, ("ridge", "spur", "ridge"))}
    cx = np.linspace(20.0, length - 20.0, 731)
    ends = [(x, float(line_y(x)) + off) for off, _ in lanes.values() for x in (cx[0], cx[-1])]
    lo, hi = bounds_around(ends, (0.0, 0.0, -10.0), (length, width, 300.0), TARGET_MARGIN_M)
    xs = np.arange(lo[0] - 50.0, hi[0] + 51.0, 10.0)
    ys = np.arange(lo[1] - 50.0, hi[1] + 51.0, 10.0)
    gx, gy = np.meshgrid(xs, ys)
    lateral = gy - line_y(gx)
    z = 4.0 + 3.0 * np.sin(gx / 130.0 + phase) * np.cos(gy / 170.0)
    z += 140.0 * geo.smoothstep((np.abs(lateral) - 150.0) / 90.0) * (1.0 + 0.2 * np.sin(gx / 97.0))
    paths, spurs = [], []
    for name, (lane_offset, kinds) in lanes.items():
        centreline = np.column_stack([cx, line_y(cx) + lane_offset])
        lane_len = float(geo.arc_length(centreline)[-1])
        outward = -1 if lane_offset < 0 else 1  # towards the hills, in the lane's left-normal sense
        # A near lane's spurs run back to the main line; the far lane's out to the hills (across
        # the near lane they would close it).
        towards = -outward if abs(lane_offset) < 100.0 else outward
        obstacles = []
        # The last sidestep ends 150 m short of the target: time to line up on it.
        for s, kind in zip(spread_along(rng, n_obstacles, lane_len, sidestep, run_out_m=150.0), kinds, strict=False):
            if kind == "ridge":
                ob = Obstacle(s, outward, 45.0, sidestep)
                rx, ry = obstacle_xy(centreline, ob)
                z += 100.0 * np.exp(-(((gx - rx) / 30.0) ** 2) - ((gy - ry) / 40.0) ** 2)
            else:
                ob = Obstacle(s, towards, 5.0, sidestep)
                px, py = obstacle_xy(centreline, ob)
                foot_y = float(line_y(px)) + (0.0 if towards == -outward else lane_offset + outward * 90.0)
                spurs.append(((px, py), (px, foot_y)))
            obstacles.append(ob)
        paths.append(lane_path(name, sidestep_path(centreline, obstacles)))
    parts = [geo.heightfield(xs, ys, z)]

    def ground(x, y):
        return float(np.interp(y, ys, [np.interp(x, xs, row) for row in z]))

    def pylon(x, y, height):
        h0 = ground(x, y)
        parts.append(geo.box((x, y, h0 + height / 2 - 2), (3.0, 3.0, height + 4)))
        return h0

    # The main line, as in the shipped scene: pylons every 150-300 m, two cables per span.
    pylon_x = [60.0]
    while pylon_x[-1] < length - 60.0:
        pylon_x.append(pylon_x[-1] + rng.uniform(150.0, 300.0))
    tops = []
    for x in pylon_x:
        y = float(line_y(x))
        h0 = pylon(x, y, 45.0)
        parts.append(geo.box((x, y, h0 + 42.0), (1.0, 12.0, 1.0)))
        tops.append((x, y, h0 + 41.5))
    for (x0, y0, z0), (x1, y1, z1) in pairwise(tops):
        sag = rng.uniform(6.0, 10.0)
        for dy in (-5.0, 5.0):
            parts.extend(geo.tube(geo.catenary(np.array([x0, y0 + dy, z0]), np.array([x1, y1 + dy, z1]), sag), 0.15))
    # Spurs: from a pylon in the lane straight to the main line (or the hillside), three cables
    # 6 m apart, the middle one at flight level above the lane's pylon.
    for (px, py), foot in spurs:
        h0 = pylon(px, py, 55.0)
        h1 = pylon(*foot, 55.0 + max(h0 - ground(*foot), 0.0))
        for dz in (-6.0, 0.0, 6.0):
            a = np.array([px, py, h0 + altitude + dz + 2.0])
            b = np.array([foot[0], foot[1], max(h1, h0) + altitude + dz + 2.0])
            parts.extend(geo.tube(geo.catenary(a, b, 2.0), 0.15))
    # Low lines across the floor, between the lanes' obstacles: poles 22 m tall, three cables.
    pole_lateral = (-165.0, -78.0, -20.0, 20.0, 90.0)
    for x in (length / 3 + rng.uniform(-60, 60), 2 * length / 3 + rng.uniform(-60, 60)):
        feet = [(x, float(line_y(x)) + d) for d in pole_lateral]
        heights = [pylon(fx, fy, 22.0) for fx, fy in feet]
        for (fa, ha), (fb, hb) in pairwise(zip(feet, heights, strict=True)):
            for top in (10.0, 16.0, 22.0):
                a, b = np.array([*fa, ha + top]), np.array([*fb, hb + top])
                parts.extend(geo.tube(geo.catenary(a, b, 2.0), 0.15))
    return GeneratedScene(
        name="line-cruising-hard" if difficulty == 1.0 else f"line-cruising-d{difficulty:g}",
        generator="line_cruising", seed=seed, mesh=finish_mesh(parts), bounds_min=lo, bounds_max=hi,
        altitude_m=altitude, paths=tuple(paths),
        description=f"Hard power line (difficulty {difficulty:g}): spurs with cables at flight level ending in "
        "the lanes, spur ridges, low lines crossing under the flight level, lanes close to the main line; "
        "flight at 40 m.",
        difficulty=difficulty,
    )
