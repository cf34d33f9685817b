"""Kinds held out of training and of checkpoint choice by rule (``fwcli.learning.worlds``):
fresh worlds of them measure what a policy does with a scene unlike any it learned from.

Each asks something no training kind asks, not merely other parameters of one:

- ``canyons``: a plateau above the flight level cut by a branching canyon: the way to the target
  and dead-end branches too narrow to turn round in, leaving it at forks. The Valley is one
  channel; here a wrong turn cannot be undone, so the choice must be made at the fork.
- ``arches``: bridges on piers, arches and gantries across the way, their decks and beams above,
  at or just below the flight level: what to fly under, what to fly round. No training kind has
  mass overhead with free air below it.
- ``aerostats``: tethered balloons and blimps floating about the flight level, alone, in curtains
  across the way and in clusters, held by thin tethers: obstacles with nothing below them but a
  line, where every training obstacle stands on the ground.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from fwcli.world import geometry as geo
from fwcli.world.drawn import START_SECTOR_M, DrawnMission
from fwcli.world.generators import TURN_RADIUS_M
from fwcli.world.relief import CELL_M, Relief, fractal_surface, level_near

HELD_OUT_AGL_M = (25.0, 100.0)
FOOT_M = -15.0
"""Where the arches' piers and legs stand: below their gentle ground's lowest dip."""


# -- canyons -----------------------------------------------------------------------------------


def _distance_to_polyline(px: np.ndarray, py: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance from each point to the polyline (segment by segment, the nearest)."""
    best = np.full(px.shape, np.inf)
    for a, b in zip(line[:-1], line[1:], strict=True):
        ab = b - a
        t = np.clip(((px - a[0]) * ab[0] + (py - a[1]) * ab[1]) / max(float(ab @ ab), 1e-9), 0.0, 1.0)
        best = np.minimum(best, np.hypot(px - a[0] - t * ab[0], py - a[1] - t * ab[1]))
    return best


def _meander(line: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``line`` with a lateral sine of drawn wavelength, its amplitude capped so that a bend's
    radius (lambda^2 / (4 pi^2 A)) stays >= 1.3 R, faded out at both ends."""
    pts = geo.resample(line, 10.0)
    s = geo.arc_length(pts)
    wavelength = float(rng.uniform(500.0, 900.0))
    amplitude = float(rng.uniform(0.0, 1.0)) * wavelength**2 / (4 * math.pi**2 * 1.3 * TURN_RADIUS_M)
    fade = geo.smoothstep(s / 250.0) * geo.smoothstep((s[-1] - s) / 250.0)
    offset = amplitude * np.sin(2 * math.pi * s / wavelength + rng.uniform(0, 2 * math.pi)) * fade
    return pts + geo.left_normals(pts) * offset[:, None]


def canyons_world(rng: np.random.Generator, m: DrawnMission) -> tuple[list[trimesh.Trimesh], float, dict, np.ndarray]:
    """(parts, altitude, params, the main channel's track) of a ``canyons`` world."""
    half_width = float(rng.uniform(70.0, 130.0))
    """Of the channels at the flight level."""
    floor = -float(rng.uniform(15.0, 40.0))
    plateau = float(rng.uniform(20.0, 80.0))
    """Relative to the flight level (0)."""
    wall_m = float(rng.uniform(20.0, 80.0))
    main = _meander(m.expected(), rng)
    # Carry the channel on past the target, so that it is not approached into a wall.
    end_dir = (main[-1] - main[-2]) / np.linalg.norm(main[-1] - main[-2])
    main = np.vstack([main, main[-1] + end_dir * 150.0])
    branches = []
    s = geo.arc_length(main)
    for fork_s in np.sort(rng.uniform(200.0, max(s[-1] - 300.0, 250.0), int(rng.integers(2, 5)))):
        i = int(np.searchsorted(s, fork_s))
        tangent = main[min(i + 1, len(main) - 1)] - main[max(i - 1, 0)]
        base = math.atan2(tangent[1], tangent[0])
        length = float(rng.uniform(150.0, 400.0))
        for side in rng.permutation([-1.0, 1.0]):
            a = base + side * math.radians(float(rng.uniform(35.0, 75.0)))
            end = main[i] + length * np.array([math.cos(a), math.sin(a)])
            # A dead end leads away from the target: the target's bearing never points into one.
            if np.linalg.norm(end - m.target) > np.linalg.norm(main[i] - m.target) and m.clear_of_ends(end, half_width):
                branches.append(np.vstack([main[i], end]))
                break
    xs, ys = m.grid(CELL_M)
    gx, gy = np.meshgrid(xs, ys)
    d = _distance_to_polyline(gx, gy, main)
    for b in branches:
        d = np.minimum(d, _distance_to_polyline(gx, gy, b))
    # The wall crosses the flight level at half_width: a ramp from the floor to the plateau.
    d_floor = half_width - wall_m * (0.0 - floor) / (plateau - floor)
    z = floor + (plateau - floor) * np.clip((d - d_floor) / wall_m, 0.0, 1.0)
    z = z + 2.0 * fractal_surface(rng, z.shape, CELL_M, 2.5, 300.0)
    params = {"half_width_m": round(half_width, 1), "floor_m": round(floor, 1), "plateau_m": round(plateau, 1),
              "wall_m": round(wall_m, 1), "dead_ends": len(branches)}
    # Heights relative to the start's ground, as every drawn world's.
    return [geo.heightfield(xs, ys, z - floor)], -floor, params, main[:-1]


# -- arches ------------------------------------------------------------------------------------


def _bridge(rng, c: np.ndarray, d: np.ndarray, altitude: float) -> list[trimesh.Trimesh]:
    """A deck across ``d`` on piers, its underside from 6 m below to 20 m above the flight level."""
    length, width, thick = float(rng.uniform(120.0, 400.0)), float(rng.uniform(8.0, 25.0)), float(rng.uniform(2.0, 5.0))
    under = altitude + float(rng.uniform(-6.0, 20.0))
    yaw = math.atan2(d[1], d[0])
    parts = [geo.box((c[0], c[1], under + thick / 2), (length, width, thick), yaw)]
    step = float(rng.uniform(30.0, 80.0))
    offsets = np.arange(-length / 2 + 5.0, length / 2 - 4.9, step) + float(rng.uniform(0.0, step))
    r = float(rng.uniform(1.5, 4.0))
    for o in offsets[np.abs(offsets) < length / 2 - 2.0]:
        q = c + d * o
        parts.append(trimesh.creation.cylinder(radius=r, segment=[(*q, FOOT_M), (*q, under + 0.5)], sections=12))
    return parts


def _arch(rng, c: np.ndarray, d: np.ndarray, altitude: float) -> list[trimesh.Trimesh]:
    """A parabolic arch across ``d``: its apex 5-60 m above the flight level, so the opening at
    the flight level is ``span * sqrt(1 - altitude / apex)`` wide."""
    span, apex = float(rng.uniform(80.0, 250.0)), altitude + float(rng.uniform(5.0, 60.0))
    depth, thick = float(rng.uniform(4.0, 10.0)), float(rng.uniform(3.0, 8.0))
    u = np.linspace(-1.0, 1.0, 25)
    pts = np.column_stack([c[0] + d[0] * u * span / 2, c[1] + d[1] * u * span / 2,
                           FOOT_M + (apex - FOOT_M) * (1.0 - u**2)])
    parts = []
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        seg = b - a
        length = float(np.linalg.norm(seg))
        box = trimesh.creation.box(extents=(length + thick * 0.5, depth, thick))
        box.apply_transform(_frame(seg / length, np.array([-d[1], d[0], 0.0])))
        box.apply_translation((a + b) / 2)
        parts.append(box)
    return parts


def _gantry(rng, c: np.ndarray, d: np.ndarray, altitude: float) -> list[trimesh.Trimesh]:
    """Two legs and a beam across ``d``, the beam from 5 m below to 25 m above the flight level."""
    span, beam_z = float(rng.uniform(40.0, 120.0)), altitude + float(rng.uniform(-5.0, 25.0))
    w, h = float(rng.uniform(1.5, 5.0)), float(rng.uniform(2.0, 6.0))
    yaw = math.atan2(d[1], d[0])
    parts = [geo.box((c[0], c[1], beam_z + h / 2), (span + 2 * w, w, h), yaw)]
    for side in (-1, 1):
        q = c + d * side * span / 2
        parts.append(geo.box((q[0], q[1], (beam_z + FOOT_M) / 2), (w, w, beam_z - FOOT_M), yaw))
    return parts


def _frame(x_axis: np.ndarray, y_hint: np.ndarray) -> np.ndarray:
    """A rotation whose x axis is ``x_axis`` and whose y axis is ``y_hint`` made orthogonal to it."""
    y = y_hint - x_axis * float(x_axis @ y_hint)
    y /= np.linalg.norm(y)
    out = np.eye(4)
    out[:3, :3] = np.column_stack([x_axis, y, np.cross(x_axis, y)])
    return out


STRUCTURES = {"bridge": _bridge, "arch": _arch, "gantry": _gantry}


def arches_world(rng: np.random.Generator, m: DrawnMission) -> tuple[list[trimesh.Trimesh], float, dict]:
    """2-6 structures across the way from start to target, 150 m apart at least, on gentle ground."""
    altitude = m.agl_m
    line = m.target - m.start
    length = float(np.linalg.norm(line))
    n = int(rng.integers(2, 7))
    fractions = np.sort(rng.uniform(0.2, 0.9, n))
    kept = [f for i, f in enumerate(fractions) if i == 0 or (f - fractions[i - 1]) * length >= 150.0]
    parts: list[trimesh.Trimesh] = []
    counts = dict.fromkeys(STRUCTURES, 0)
    for f in kept:
        name = str(rng.choice(list(STRUCTURES)))
        c = m.start + line * f + m.across() * float(rng.normal(0.0, 40.0))
        a = math.atan2(m.across()[1], m.across()[0]) + math.radians(float(rng.uniform(-30.0, 30.0)))
        if m.clear_of_ends(c, 60.0):
            parts += STRUCTURES[name](rng, c, np.array([math.cos(a), math.sin(a)]), altitude)
            counts[name] += 1
    xs, ys = m.grid(CELL_M)
    z = np.minimum(Relief.draw(rng, float(rng.uniform(0.0, 3.0))).heights(rng, xs, ys), 0.0)
    z = level_near(z, xs, ys, m.start, 0.0, START_SECTOR_M, START_SECTOR_M + 200.0)  # gentle, above every foot
    plural = {"bridge": "bridges", "arch": "arches", "gantry": "gantries"}
    return [geo.heightfield(xs, ys, z), *parts], altitude, {plural[k]: v for k, v in counts.items()}


# -- aerostats ---------------------------------------------------------------------------------


def _aerostat(rng, anchor: np.ndarray, altitude: float) -> list[trimesh.Trimesh]:
    """A balloon (sphere, r 3-12 m) or a blimp (3:1 ellipsoid, 15-45 m long) centred within 25 m
    of the flight level, tethered to ``anchor`` by a line of 0.3 m, the body drifted off the
    anchor by up to a third of its height."""
    z = altitude + float(rng.uniform(-25.0, 25.0))
    drift = rng.uniform(-1.0, 1.0, 2) * z / 3.0
    centre = np.array([anchor[0] + drift[0], anchor[1] + drift[1], z])
    body = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    if rng.random() < 0.5:
        r = float(rng.uniform(3.0, 12.0))
        body.apply_scale(r)
        bottom = z - r
    else:
        length = float(rng.uniform(15.0, 45.0))
        body.apply_scale((length / 2, length / 6, length / 6))
        body.apply_transform(trimesh.transformations.rotation_matrix(float(rng.uniform(0, math.pi)), (0, 0, 1)))
        bottom = z - length / 6
    body.apply_translation(centre)
    tether = trimesh.creation.cylinder(radius=0.3, segment=[(*anchor, -2.0), (centre[0], centre[1], bottom + 0.5)],
                                       sections=6)
    return [body, tether]


def aerostats_world(rng: np.random.Generator, m: DrawnMission) -> tuple[list[trimesh.Trimesh], float, dict]:
    """Aerostats alone, in curtains across the way (3-10, 30-90 m apart) and in clusters (5-15),
    2-15 groups per square kilometre, half of them near the way, over flat ground."""
    altitude = m.agl_m
    density = float(rng.uniform(2.0, 15.0))
    parts: list[trimesh.Trimesh] = []
    counts = {"alone": 0, "curtain": 0, "cluster": 0, "aerostats": 0}
    for _ in range(int(rng.poisson(density * float(np.prod(m.hi - m.lo)) / 1e6))):
        group = str(rng.choice(["alone", "curtain", "cluster"]))
        c = m.spot(rng)
        if group == "alone":
            anchors = c[None, :]
        elif group == "curtain":
            k, step = int(rng.integers(3, 11)), float(rng.uniform(30.0, 90.0))
            anchors = c + m.across() * ((np.arange(k) - (k - 1) / 2) * step)[:, None]
        else:
            anchors = c + rng.normal(0.0, float(rng.uniform(30.0, 60.0)), (int(rng.integers(5, 16)), 2))
        # 100 m: the body may drift 70 m off its anchor.
        placed = [p for a in anchors if m.clear_of_ends(a, 100.0) for p in _aerostat(rng, a, altitude)]
        counts[group] += bool(placed)
        counts["aerostats"] += len(placed) // 2
        parts += placed
    xs, ys = m.grid(CELL_M)
    ground = geo.heightfield(xs, ys, np.zeros((len(ys), len(xs))))
    return [ground, *parts], altitude, {"groups_per_km2": round(density, 2), **counts}
