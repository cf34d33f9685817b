"""Seeded generators of the paper's three kinds of scene: city, line-cruising, valley.

Each generator returns the mesh and three flight paths. A flight path is a lane: a centreline
with obstacles placed across it, and an expected path that sidesteps each obstacle with a
raised-cosine offset whose width is sized from the X8's turn radius at 30 m/s and 45 deg bank
(R = 92 m), so every path is flyable by construction; the tests sweep the UAV body along each
expected path to prove it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from fwcli.world import geometry as geo

AIRSPEED_MPS = 30.0
BANK_LIMIT_DEG = 45.0
TURN_RADIUS_M = geo.turn_radius_m(AIRSPEED_MPS, BANK_LIMIT_DEG)  # 91.7 m


@dataclass(frozen=True)
class FlightPath:
    """One predefined flight: start, heading, target and the expected path between them."""

    name: str
    start_xy: tuple[float, float]
    heading_deg: float
    target_xy: tuple[float, float]
    expected: np.ndarray = field(repr=False)
    """(N, 2) polyline, metres."""
    altitude_m: float | None = None
    """Its own flight altitude; None: the scene's."""


@dataclass(frozen=True)
class GeneratedScene:
    name: str
    generator: str
    seed: int
    mesh: trimesh.Trimesh
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    altitude_m: float
    paths: tuple[FlightPath, ...]
    description: str
    episodes: int = 100
    path_choice: str = "uniform"
    """How episodes pick their path: a seeded draw, or 'cycle' (each path equally often)."""


@dataclass(frozen=True)
class Obstacle:
    s_m: float
    """Arc length along the lane's centreline."""
    side: int
    """+1: the obstacle sits left of the centreline (the path steps right), -1: the reverse."""
    offset_m: float
    """How far left (side +1) of the centreline the obstacle's centre is."""
    path_offset_m: float
    """How far the expected path steps away from it."""


def _expected_path(centreline: np.ndarray, obstacles: list[Obstacle], radius_m: float = TURN_RADIUS_M) -> np.ndarray:
    s = geo.arc_length(centreline)
    normals = geo.left_normals(centreline)
    offset = np.zeros(len(centreline))
    for ob in obstacles:
        w = geo.sidestep_half_width_m(ob.path_offset_m, radius_m)
        offset -= ob.side * ob.path_offset_m * geo.bump((s - ob.s_m) / w)
    return centreline + offset[:, None] * normals


def _obstacle_xy(centreline: np.ndarray, ob: Obstacle) -> np.ndarray:
    s = geo.arc_length(centreline)
    i = int(np.searchsorted(s, ob.s_m))
    return centreline[i] + ob.side * ob.offset_m * geo.left_normals(centreline)[i]


# No sidestep starts in the first RUN_UP_M of a lane: an obstacle first seen at the start has
# the design's V t_d + L + margin (~150 m) of room, and more.
RUN_UP_M, RUN_OUT_M = 100.0, 30.0


def _spread(rng: np.random.Generator, n: int, length_m: float, path_offset_m: float,
            radius_m: float = TURN_RADIUS_M) -> list[float]:
    """Arc lengths of n obstacles, one per equal cell of the lane, jittered within the cell so
    that each sidestep (2 w long) stays inside it: sidesteps never overlap, none leaves the lane."""
    w = geo.sidestep_half_width_m(path_offset_m, radius_m)
    cell = (length_m - RUN_UP_M - RUN_OUT_M) / n
    if cell < 2 * w:
        raise ValueError(f"{n} obstacles do not fit in {length_m:.0f} m with sidesteps {2 * w:.0f} m long")
    slack = 0.5 * cell - w
    return [float(RUN_UP_M + (i + 0.5) * cell + rng.uniform(-slack, slack)) for i in range(n)]


def _path(name: str, expected: np.ndarray) -> FlightPath:
    expected = geo.resample(expected, 10.0)
    d = expected[1] - expected[0]
    return FlightPath(
        name=name,
        start_xy=(float(expected[0, 0]), float(expected[0, 1])),
        heading_deg=math.degrees(math.atan2(d[1], d[0])),
        target_xy=(float(expected[-1, 0]), float(expected[-1, 1])),
        expected=expected,
    )


def _ground(x0: float, x1: float, y0: float, y1: float) -> trimesh.Trimesh:
    v = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
    return trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)


def finish_mesh(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    mesh = trimesh.util.concatenate(parts)
    # Round to the millimetre so a regenerated scene hashes identically across platforms.
    return trimesh.Trimesh(np.round(mesh.vertices, 3), mesh.faces, process=False)


# --- City -------------------------------------------------------------------------------


def city(seed: int = 0, towers: tuple[int, int, int] = (1, 2, 3), tall_fraction: float = 0.8,
         tower_height_m: tuple[float, float] = (60.0, 120.0)) -> GeneratedScene:
    """1000 m x 600 m of streets and buildings 15-150 m tall; three avenues, one per path.

    Avenues are 140 m between building faces: room for a 33 m sidestep around a tower standing
    across the centreline with 28 m clearance to the tower and 37 m to the facades. Towers
    along an avenue are spaced by at least two sidestep half-widths (2 x 137 m).
    """
    rng = np.random.default_rng(seed)
    altitude = 40.0
    avenues = {"sparse": (100.0, towers[0]), "medium": (300.0, towers[1]), "dense": (500.0, towers[2])}
    half_width = 70.0
    sidestep = 33.0
    parts = [_ground(-100, 1100, -100, 700)]
    # Building blocks between and beside the avenues, cut by north-south side streets.
    rows = [(0.0, 30.0), (170.0, 230.0), (370.0, 430.0), (570.0, 600.0)]
    for y0, y1 in rows:
        x = rng.uniform(0, 15)
        while x < 1000:
            width = rng.uniform(40, 80)
            x1 = min(x + width, 1000.0)
            # Most roofs above the 40 m flight altitude; some low buildings to see over.
            height = rng.uniform(50, 150) if rng.random() < tall_fraction else rng.uniform(15, 35)
            depth_split = rng.random() < 0.4 and (y1 - y0) >= 60
            if depth_split:
                ym = 0.5 * (y0 + y1)
                for a, b in ((y0, ym - 5), (ym + 5, y1)):
                    h = rng.uniform(15, 150)
                    parts.append(geo.box(((x + x1) / 2, (a + b) / 2, h / 2), (x1 - x, b - a, h)))
            else:
                parts.append(geo.box(((x + x1) / 2, (y0 + y1) / 2, height / 2), (x1 - x, y1 - y0, height)))
            x = x1 + rng.uniform(15, 25)
    paths = []
    for name, (yc, n_towers) in avenues.items():
        centreline = np.column_stack([np.linspace(20, 980, 481), np.full(481, yc)])
        length = 960.0
        obstacles = [
            Obstacle(s, int(rng.choice([-1, 1])), 10.0, sidestep)
            for s in (_spread(rng, n_towers, length, sidestep) if n_towers else [])
        ]
        for ob in obstacles:
            cx, cy = _obstacle_xy(centreline, ob)
            h = rng.uniform(*tower_height_m)
            parts.append(geo.box((cx, cy, h / 2), (30.0, 30.0, h)))
        paths.append(_path(name, _expected_path(centreline, obstacles)))
    assert half_width - sidestep >= 30.0  # the sidestep keeps 30 m from the avenue's faces
    return GeneratedScene(
        name="city", generator="city", seed=seed, mesh=finish_mesh(parts),
        bounds_min=(0.0, 0.0, 0.0), bounds_max=(1000.0, 600.0, 300.0), altitude_m=altitude,
        paths=tuple(paths),
        description="Urban block: three east-west avenues with 1, 2 and 3 towers across them; "
        "flight at 40 m, below most roofs.",
    )


# --- Line-cruising ------------------------------------------------------------------------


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
    xs = np.arange(-50.0, length + 51.0, 10.0)
    ys = np.arange(-50.0, width + 51.0, 10.0)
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
        spots = _spread(rng, n_obstacles, lane_len, 24.0) if n_obstacles else []
        for s, kind in zip(spots, kinds, strict=False):
            if kind == "ridge":
                # A spur ridge from the nearer hills: its flank crosses the lane at flight level.
                ob = Obstacle(s, outward, 45.0, 24.0)
                rx, ry = _obstacle_xy(centreline, ob)
                z += 100.0 * np.exp(-(((gx - rx) / 30.0) ** 2) - ((gy - ry) / 40.0) ** 2)
            else:
                ob = Obstacle(s, -outward, 5.0, 24.0)
                poles.append(_obstacle_xy(centreline, ob))
            obstacles.append(ob)
        paths.append(_path(name, _expected_path(centreline, obstacles)))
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
        bounds_min=(0.0, 0.0, -10.0), bounds_max=(length, width, 300.0), altitude_m=altitude,
        paths=tuple(paths),
        description="Mountain valley with a power line (pylons, catenary cables at flight level); "
        "paths follow the line at 55 and 110 m with poles and spur ridges on the way.",
    )


# --- Valley -------------------------------------------------------------------------------


def valley(seed: int = 0, amplitude_m: float | None = None, wavelength_m: float = 700.0,
           pillar_height_m: tuple[float, float] = (90.0, 110.0)) -> GeneratedScene:
    """A winding desert canyon, 100 m wide at the floor (about 120 m at flight level) and
    120-135 m deep, with rock pillars standing out from its walls.

    The bends are as tight as the X8 allows with a margin: the centreline's curvature peaks at
    A (2 pi / lambda)^2, a radius of at least 1.15 R (R = 92 m at 45 deg bank), so the UAV must
    bank ~40 deg through each bend, below the rim, seeing only as far as the next wall. The
    pillars narrow the canyon without crossing the centreline, which is the expected path.
    """
    rng = np.random.default_rng(seed)
    altitude = 50.0
    length, width = 1200.0, 700.0
    phase = rng.uniform(-0.5, 0.5)
    amplitude = 105.0 + rng.uniform(-5, 5) if amplitude_m is None else amplitude_m
    wavelength = wavelength_m
    bend_radius = 1.0 / (amplitude * (2 * np.pi / wavelength) ** 2)
    assert bend_radius >= 1.15 * TURN_RADIUS_M, bend_radius

    def centre_y(x):
        return 350.0 + amplitude * np.sin(2 * np.pi * x / wavelength + phase)

    dense_x = np.linspace(-200.0, length + 200.0, 4001)
    tree = cKDTree(np.column_stack([dense_x, centre_y(dense_x)]))
    xs = np.arange(-20.0, length + 21.0, 5.0)
    ys = np.arange(-20.0, width + 21.0, 5.0)
    gx, gy = np.meshgrid(xs, ys)
    lateral, _ = tree.query(np.column_stack([gx.ravel(), gy.ravel()]))
    lateral = lateral.reshape(gx.shape)
    rim = 120.0 + 15.0 * np.sin(gx / 83.0 + 2 * phase) * np.cos(gy / 61.0)
    z = rim * geo.smoothstep((lateral - 50.0) / 22.0) + 1.5 * np.sin(gx / 37.0) * np.cos(gy / 29.0)
    parts = [geo.heightfield(xs, ys, z)]
    cx = np.linspace(10.0, length - 10.0, 1191)
    centreline = np.column_stack([cx, centre_y(cx)])
    lane_len = float(geo.arc_length(centreline)[-1])
    cells = np.linspace(0.0, lane_len, 5)
    for s0, s1 in pairwise(cells):
        # One pillar per quarter of the canyon, against a wall: its inner face is ~28 m from
        # the centreline, which stays clear.
        ob = Obstacle(rng.uniform(s0 + 60.0, s1 - 60.0), int(rng.choice([-1, 1])), 38.0, 0.0)
        rx, ry = _obstacle_xy(centreline, ob)
        parts.append(geo.rock(rng, (rx, ry), rng.uniform(8.0, 10.0), rng.uniform(*pillar_height_m)))
    full = centreline
    s = geo.arc_length(full)
    middle = full[(s > 0.2 * s[-1]) & (s < 0.8 * s[-1])]
    paths = (_path("west-east", full), _path("east-west", full[::-1]), _path("middle", middle))
    return GeneratedScene(
        name="valley", generator="valley", seed=seed, mesh=finish_mesh(parts),
        bounds_min=(0.0, 0.0, -10.0), bounds_max=(length, width, 300.0), altitude_m=altitude,
        paths=paths,
        description="Winding canyon with bends of ~1.2 R and four rock pillars; flight at 50 m, "
        "below the rim, turning with the canyon.",
    )


# --- Open field --------------------------------------------------------------------------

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
                p = _path(f"{kind}-b{bearing:g}-{altitude:g}m", expected)
                above = round(altitude + float(ground(*start)), 1)
                paths.append(FlightPath(p.name, p.start_xy, 0.0, p.target_xy, p.expected, above))
    return GeneratedScene(
        name="open", generator="open", seed=seed, mesh=finish_mesh([geo.heightfield(xs, ys, ground(gx, gy))]),
        bounds_min=(x0, y0, -10.0), bounds_max=(x1, y1, 300.0), altitude_m=min(OPEN_ALTITUDES_M),
        paths=tuple(paths),
        description="Open field: flat and rolling ground, no obstacle; targets at 0-135 deg off the "
        "start heading, at 20, 40 and 80 m.",
        episodes=4 * len(paths), path_choice="cycle",
    )


GENERATORS: dict[str, Callable[[int], GeneratedScene]] = {
    "city": city,
    "line-cruising": line_cruising,
    "valley": valley,
    "open": open_field,
}
SCENE_KINDS = ("city", "line-cruising", "valley")
"""The paper's kinds of scene, which policies train and are validated on (the open field is a
sanity check, not a training world)."""
