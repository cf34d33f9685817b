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
from functools import partial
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
    difficulty: float = 0.0
    """0: the shipped tier; 1: the hard tier (each generator says what it changes)."""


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
            radius_m: float = TURN_RADIUS_M, run_out_m: float = RUN_OUT_M) -> list[float]:
    """Arc lengths of n obstacles, one per equal cell of the lane, jittered within the cell so
    that each sidestep (2 w long) stays inside it: sidesteps never overlap, none leaves the lane."""
    w = geo.sidestep_half_width_m(path_offset_m, radius_m)
    cell = (length_m - RUN_UP_M - run_out_m) / n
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
    parts = []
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
    lo, hi = bounds_around([p.target_xy for p in paths], (0.0, 0.0, 0.0), (1000.0, 600.0, 300.0), TARGET_MARGIN_M)
    # Ground 100 m beyond the bounds all round: what the camera sees past the edge.
    parts.insert(0, _ground(lo[0] - 100, hi[0] + 100, lo[1] - 100, hi[1] + 100))
    return GeneratedScene(
        name="city", generator="city", seed=seed, mesh=finish_mesh(parts),
        bounds_min=lo, bounds_max=hi, altitude_m=altitude,
        paths=tuple(paths),
        description="Urban block: three east-west avenues with 1, 2 and 3 towers across them; "
        "flight at 40 m, below most roofs.",
    )


def turtle(start: tuple[float, float], heading_deg: float, moves: list[tuple[float, float]],
           step_m: float = 2.0) -> np.ndarray:
    """A polyline of straights and circular arcs: each move is (length, turn): a straight of
    ``length`` metres when ``turn`` is 0, else an arc of radius ``length`` turning ``turn``
    degrees (positive: left)."""
    points = [np.asarray(start, dtype=float)]
    heading = math.radians(heading_deg)
    for length, turn in moves:
        arc = length * math.radians(abs(turn)) if turn else length
        n = max(int(math.ceil(arc / step_m)), 1)
        for _ in range(n):
            if turn:
                heading += math.radians(turn) / n / 2
            points.append(points[-1] + arc / n * np.array([math.cos(heading), math.sin(heading)]))
            if turn:
                heading += math.radians(turn) / n / 2
    return np.vstack(points)


JOG_TURN_DEG = 60.0
JOG_RADIUS_M = 1.2 * TURN_RADIUS_M


def jog_moves(dy_m: float) -> list[tuple[float, float]]:
    """From heading east, moves that shift the path by ``dy_m`` north (negative: south) and come
    back to east: a turn of 60 deg at 1.2 R, a straight, the turn back."""
    side = 1.0 if dy_m > 0 else -1.0
    straight = (abs(dy_m) - 2 * JOG_RADIUS_M * (1 - math.cos(math.radians(JOG_TURN_DEG)))) / math.sin(
        math.radians(JOG_TURN_DEG))
    assert straight > 0, dy_m
    return [(JOG_RADIUS_M, side * JOG_TURN_DEG), (straight, 0.0), (JOG_RADIUS_M, -side * JOG_TURN_DEG)]


def jog_length_m(dy_m: float) -> float:
    """How far east a jog of ``dy_m`` takes."""
    t = math.radians(JOG_TURN_DEG)
    straight = jog_moves(dy_m)[1][0]
    return 2 * JOG_RADIUS_M * math.sin(t) + straight * math.cos(t)


def hard_city(seed: int = 0, difficulty: float = 1.0, early_m: float = 120.0, late_m: float = 520.0,
              see_m: float = 180.0) -> GeneratedScene:
    """The city's hard tier: dense blocks, and every avenue a path flies is blocked by a building
    across it; the way on is a cross street to the next avenue, 180 m short of the block (within
    the camera's 200 m range when the turn must begin).

    ``early_m`` / ``late_m``: where the jogs begin (x, m; the training stream draws them), the
    blocks ``see_m`` beyond.

    Paths: ``a-to-b`` (the south avenue, blocked; through a cross street to the middle one),
    ``c-to-b`` (likewise from the north), ``b-a-b`` (the middle avenue, blocked early: south,
    then back north before the south one's block). Each jog turns 60 deg at 1.2 R, runs
    straight through a cross street 140 - 40 d m wide (100 m at d = 1) and turns back. Side
    streets between buildings narrow from 15-25 m to 15-25 - 10 d m; all roofs stand above flight
    level at d = 1 (80 % at d = 0).
    """
    if not 0.0 < difficulty <= 1.0:
        raise ValueError(f"difficulty must be in (0, 1], got {difficulty}")
    rng = np.random.default_rng([seed, 17])
    altitude = 40.0
    avenue_y = {"a": 100.0, "b": 300.0, "c": 500.0}
    cross_width = 140.0 - 40.0 * difficulty
    tall_fraction = 0.8 + 0.2 * difficulty
    jog = jog_length_m(200.0)
    # Where each jog starts, and the block each one avoids (see_m on, on the avenue it leaves).
    early, late = early_m, late_m
    if not (60.0 <= early and early + jog + 60.0 <= late and late + jog + 60.0 <= 980.0 and 100.0 <= see_m <= 200.0):
        raise ValueError(f"jogs at {early:.0f} and {late:.0f} m (blocks {see_m:.0f} m on) do not fit the avenues")
    jogs = {"a-to-b": [("a", "b", late)], "c-to-b": [("c", "b", late)],
            "b-a-b": [("b", "a", early), ("a", "b", late)]}
    blocks = {("b", early + see_m), ("a", late + see_m), ("c", late + see_m)}
    # Cross streets: centred where each jog crosses the row of blocks between its avenues.
    crossings = {(min(avenue_y[f], avenue_y[t]) + 100.0, x0 + jog / 2) for js in jogs.values() for f, t, x0 in js}
    lo, hi = (0.0, 0.0, 0.0), (1000.0, 600.0, 300.0)
    paths = []
    for name, js in jogs.items():
        y = avenue_y[js[0][0]]
        moves, x = [], 20.0
        for f, t, x0 in js:
            moves += [(x0 - x, 0.0), *jog_moves(avenue_y[t] - avenue_y[f])]
            x = x0 + jog
        moves.append((980.0 - x, 0.0))
        paths.append(_path(name, turtle((20.0, y), 0.0, moves)))
    lo, hi = bounds_around([p.target_xy for p in paths], lo, hi, TARGET_MARGIN_M)
    parts = [_ground(lo[0] - 100, hi[0] + 100, lo[1] - 100, hi[1] + 100)]
    rows = [(0.0, 30.0), (170.0, 230.0), (370.0, 430.0), (570.0, 600.0)]
    for y0, y1 in rows:
        gaps = [(xc - cross_width / 2, xc + cross_width / 2) for yc, xc in crossings if y0 < yc < y1]
        x = rng.uniform(0, 15)
        while x < 1000:
            x1 = min(x + rng.uniform(40, 80), 1000.0)
            gap = next((g for g in gaps if x < g[1] and x1 > g[0]), None)
            if gap is not None:  # a building would stand in a cross street: end it at the kerb
                if gap[0] - x >= 10.0:
                    x1 = gap[0]
                else:
                    x = gap[1]
                    continue
            height = rng.uniform(50, 150) if rng.random() < tall_fraction else rng.uniform(15, 35)
            parts.append(geo.box(((x + x1) / 2, (y0 + y1) / 2, height / 2), (x1 - x, y1 - y0, height)))
            x = x1 + rng.uniform(15, 25) - 10.0 * difficulty
    for avenue, x0 in sorted(blocks):
        yc = avenue_y[avenue]
        h = rng.uniform(60.0, 120.0)
        parts.append(geo.box((x0 + 20.0, yc, h / 2), (40.0, 140.0, h)))
    return GeneratedScene(
        name="city-hard" if difficulty == 1.0 else f"city-d{difficulty:g}", generator="city", seed=seed,
        mesh=finish_mesh(parts), bounds_min=lo, bounds_max=hi, altitude_m=altitude, paths=tuple(paths),
        description=f"Hard city (difficulty {difficulty:g}): dense blocks; each avenue flown is blocked by a "
        f"building, and the way on is a {cross_width:.0f} m cross street to the next avenue; flight at 40 m.",
        difficulty=difficulty,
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
        for s, kind in zip(_spread(rng, n_obstacles, lane_len, sidestep, run_out_m=150.0), kinds, strict=False):
            if kind == "ridge":
                ob = Obstacle(s, outward, 45.0, sidestep)
                rx, ry = _obstacle_xy(centreline, ob)
                z += 100.0 * np.exp(-(((gx - rx) / 30.0) ** 2) - ((gy - ry) / 40.0) ** 2)
            else:
                ob = Obstacle(s, towards, 5.0, sidestep)
                px, py = _obstacle_xy(centreline, ob)
                foot_y = float(line_y(px)) + (0.0 if towards == -outward else lane_offset + outward * 90.0)
                spurs.append(((px, py), (px, foot_y)))
            obstacles.append(ob)
        paths.append(_path(name, _expected_path(centreline, obstacles)))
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


# --- Valley -------------------------------------------------------------------------------


def valley(seed: int = 0, amplitude_m: float | None = None, wavelength_m: float = 700.0,
           pillar_height_m: tuple[float, float] = (90.0, 110.0), difficulty: float = 0.0) -> GeneratedScene:
    """A winding desert canyon, 100 m wide at the floor (about 120 m at flight level) and
    120-135 m deep, with rock pillars standing out from its walls.

    The bends are as tight as the X8 allows with a margin: the centreline's curvature peaks at
    A (2 pi / lambda)^2, a radius of at least 1.15 R (R = 92 m at 45 deg bank), so the UAV must
    bank ~40 deg through each bend, below the rim, seeing only as far as the next wall. The
    pillars narrow the canyon without crossing the centreline, which is the expected path.

    ``difficulty`` in (0, 1] (see ``hard_valley_shape``) swings the canyon further, so that each
    bend's exit lies outside a 90 deg camera's view where the turn has to begin, tightens the
    bends towards 1.13 R, narrows the floor and raises sills across it.
    """
    if not 0.0 <= difficulty <= 1.0:
        raise ValueError(f"difficulty must be in [0, 1], got {difficulty}")
    rng = np.random.default_rng(seed)
    altitude = 50.0
    width = 700.0
    phase = rng.uniform(-0.5, 0.5)
    if difficulty == 0.0:  # the shipped scene, as it was first generated
        length = 1200.0
        amplitude = 105.0 + rng.uniform(-5, 5) if amplitude_m is None else amplitude_m
        wavelength = wavelength_m
        floor_half_width = 50.0
    else:
        amplitude, wavelength = hard_valley_shape(difficulty)
        length = round(1.5 * wavelength, -1)
        floor_half_width = 50.0 - 8.0 * difficulty
    bend_radius = 1.0 / (amplitude * (2 * np.pi / wavelength) ** 2)
    assert bend_radius >= (1.15 if difficulty == 0.0 else 1.1) * TURN_RADIUS_M, bend_radius

    def centre_y(x):
        return 350.0 + amplitude * np.sin(2 * np.pi * x / wavelength + phase)

    cx = np.linspace(10.0, length - 10.0, 1191)
    centreline = np.column_stack([cx, centre_y(cx)])
    lane_len = float(geo.arc_length(centreline)[-1])
    s = geo.arc_length(centreline)
    middle = centreline[(s > 0.2 * s[-1]) & (s < 0.8 * s[-1])]
    lo, hi = (0.0, 0.0, -10.0), (length, width, 300.0)
    if difficulty > 0.0:
        ends = (centreline[0], centreline[-1], middle[0], middle[-1])
        lo, hi = bounds_around(ends, lo, hi, TARGET_MARGIN_M)
        xs = np.arange(lo[0] - 20.0, hi[0] + 21.0, 5.0)
        ys = np.arange(lo[1] - 20.0, hi[1] + 21.0, 5.0)
    else:  # beyond the targets (both ends and the middle path's), the canyon runs on
        lo, hi = bounds_around((centreline[0], centreline[-1], middle[-1]), lo, hi, TARGET_MARGIN_M)
        xs, ys = grid_axis(lo[0], hi[0], 20.0, 5.0, -20.0), grid_axis(lo[1], hi[1], 20.0, 5.0, -20.0)
    dense_x = np.linspace(lo[0] - 200.0, hi[0] + 200.0, 4001)
    dense = np.column_stack([dense_x, centre_y(dense_x)])
    tree = cKDTree(dense)
    gx, gy = np.meshgrid(xs, ys)
    lateral, nearest = tree.query(np.column_stack([gx.ravel(), gy.ravel()]))
    lateral = lateral.reshape(gx.shape)
    rim = 120.0 + 15.0 * np.sin(gx / 83.0 + 2 * phase) * np.cos(gy / 61.0)
    z = rim * geo.smoothstep((lateral - floor_half_width) / 22.0) + 1.5 * np.sin(gx / 37.0) * np.cos(gy / 29.0)
    if difficulty > 0.0:
        # Sills across the floor, between the bends, from a generator of their own (the
        # shipped scene's draws stay as they were).
        sill_rng = np.random.default_rng([seed, 16])
        s_along = geo.arc_length(dense)
        s_dense = s_along[nearest].reshape(gx.shape) - float(np.interp(10.0, dense_x, s_along))  # from the start
        for s_sill in np.linspace(0.0, lane_len, 6)[1:-1] + sill_rng.uniform(-40.0, 40.0, 4):
            z += HARD_SILL_M * difficulty * geo.bump((s_dense - s_sill) / 40.0) * (lateral < floor_half_width + 22.0)
    parts = [geo.heightfield(xs, ys, z)]
    cells = np.linspace(0.0, lane_len, 5)
    for s0, s1 in pairwise(cells):
        # One pillar per quarter of the canyon, against a wall: its inner face is ~28 m from
        # the centreline, which stays clear.
        ob = Obstacle(rng.uniform(s0 + 60.0, s1 - 60.0), int(rng.choice([-1, 1])), floor_half_width - 12.0, 0.0)
        rx, ry = _obstacle_xy(centreline, ob)
        parts.append(geo.rock(rng, (rx, ry), rng.uniform(8.0, 10.0), rng.uniform(*pillar_height_m)))
    paths = (_path("west-east", centreline), _path("east-west", centreline[::-1]), _path("middle", middle))
    if difficulty == 0.0:
        name, description = "valley", ("Winding canyon with bends of ~1.2 R and four rock pillars; flight at 50 m, "
                                       "below the rim, turning with the canyon.")
    else:
        name = "valley-hard" if difficulty == 1.0 else f"valley-d{difficulty:g}"
        description = (f"Hard canyon (difficulty {difficulty:g}): bends of {bend_radius / TURN_RADIUS_M:.2f} R whose "
                       f"exits lie outside the camera's view where the turn begins, sills up to "
                       f"{HARD_SILL_M * difficulty:.0f} m on the floor, four rock pillars; flight at 50 m.")
    return GeneratedScene(
        name=name, generator="valley", seed=seed, mesh=finish_mesh(parts),
        bounds_min=lo, bounds_max=hi, altitude_m=altitude, paths=paths, description=description,
        difficulty=difficulty,
    )


TARGET_MARGIN_M = 2.1 * TURN_RADIUS_M
"""Every scene's bounds stand this far beyond each of its targets, so a wide pass can come back."""
HARD_SILL_M = 25.0
"""Height of the sills across a hard canyon's floor at difficulty 1 (25 m below flight level)."""


def bounds_around(points, lo: tuple[float, float, float], hi: tuple[float, float, float],
                  margin_m: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The bounds grown (never shrunk) to hold ``margin_m`` around every (x, y) point, rounded
    out to the metre."""
    xy = np.asarray(points, dtype=float).reshape(-1, 2)
    x0, y0 = np.floor(np.minimum(lo[:2], xy.min(axis=0) - margin_m))
    x1, y1 = np.ceil(np.maximum(hi[:2], xy.max(axis=0) + margin_m))
    return (float(x0), float(y0), lo[2]), (float(x1), float(y1), hi[2])


def grid_axis(lo: float, hi: float, pad_m: float, step_m: float, anchor: float) -> np.ndarray:
    """Grid coordinates every ``step_m`` through ``anchor``, covering [lo - pad, hi + pad]: a
    heightfield over grown bounds keeps the points it had (the terrain inside is unchanged)."""
    first = anchor - step_m * math.ceil((anchor - (lo - pad_m)) / step_m - 1e-9)
    last = anchor + step_m * math.ceil((hi + pad_m - anchor) / step_m - 1e-9)
    return np.arange(first, last + 0.5 * step_m, step_m)


def hard_valley_shape(difficulty: float) -> tuple[float, float]:
    """Amplitude and wavelength of a canyon of the given difficulty.

    The centreline y = A sin(2 pi x / lambda) leaves each inflection at a heading psi with
    tan psi = A k (k = 2 pi / lambda), and its tightest radius is r = 1 / (A k^2). From one
    inflection, where the turn has to begin, the next (the bend's exit) lies straight along the
    canyon's axis: psi off the heading, out of a 90 deg camera's view once psi > 45 deg. Difficulty
    d sets psi = 43 + 13 d deg (the shipped canyon swings 43 deg) and r = (1.29 - 0.16 d) R (it
    has 1.29 R), so d = 1 puts the exit 11 deg beyond the view's edge at 1.13 R (the sampled path
    measures at least 1.1 R).
    """
    psi = math.radians(43.0 + 13.0 * difficulty)
    radius = (1.29 - 0.16 * difficulty) * TURN_RADIUS_M
    k = 1.0 / (radius * math.tan(psi))
    return math.tan(psi) / k, 2 * math.pi / k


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
    "city-hard": hard_city,
    "line-cruising-hard": hard_line_cruising,
    "valley-hard": partial(valley, difficulty=1.0),
}
HARD_KINDS = ("city-hard", "line-cruising-hard", "valley-hard")
"""The hard tier: scenes built to tell methods apart (``difficulty`` 1 of each generator)."""


def generate_with_difficulty(kind: str, seed: int, difficulty: float) -> GeneratedScene:
    """A paper kind's scene at any difficulty: 0 is the shipped tier, 1 the hard one."""
    if difficulty == 0.0:
        return GENERATORS[kind](seed)
    if kind == "valley":
        return valley(seed, difficulty=difficulty)
    return {"city": hard_city, "line-cruising": hard_line_cruising}[kind](seed, difficulty=difficulty)
SCENE_KINDS = ("city", "line-cruising", "valley")
"""The paper's kinds of scene, which policies train and are validated on (the open field is a
sanity check, not a training world)."""
