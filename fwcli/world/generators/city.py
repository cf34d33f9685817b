"""The city: avenues between buildings 15-150 m tall; its hard tier blocks every avenue."""

from __future__ import annotations

import math

import numpy as np

from fwcli.world import geometry as geo
from fwcli.world.generators.base import (
    TARGET_MARGIN_M,
    TURN_RADIUS_M,
    GeneratedScene,
    Obstacle,
    bounds_around,
    finish_mesh,
    ground_plane,
    lane_path,
    obstacle_xy,
    sidestep_path,
    spread_along,
)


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
            for s in (spread_along(rng, n_towers, length, sidestep) if n_towers else [])
        ]
        for ob in obstacles:
            cx, cy = obstacle_xy(centreline, ob)
            h = rng.uniform(*tower_height_m)
            parts.append(geo.box((cx, cy, h / 2), (30.0, 30.0, h)))
        paths.append(lane_path(name, sidestep_path(centreline, obstacles)))
    assert half_width - sidestep >= 30.0  # the sidestep keeps 30 m from the avenue's faces
    lo, hi = bounds_around([p.target_xy for p in paths], (0.0, 0.0, 0.0), (1000.0, 600.0, 300.0), TARGET_MARGIN_M)
    # Ground 100 m beyond the bounds all round: what the camera sees past the edge.
    parts.insert(0, ground_plane(lo[0] - 100, hi[0] + 100, lo[1] - 100, hi[1] + 100))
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
        paths.append(lane_path(name, turtle((20.0, y), 0.0, moves)))
    lo, hi = bounds_around([p.target_xy for p in paths], lo, hi, TARGET_MARGIN_M)
    parts = [ground_plane(lo[0] - 100, hi[0] + 100, lo[1] - 100, hi[1] + 100)]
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
