"""What every scene generator builds with: the scene it returns, a lane's obstacles and the
path that sidesteps them, the ground, the bounds around the targets.

A flight path is a lane: a centreline with obstacles placed across it, and an expected path that
sidesteps each obstacle with a raised-cosine offset whose width is sized from the X8's turn
radius at 30 m/s and 45 deg bank (R = 92 m), so every path is flyable by construction; the tests
sweep the UAV body along each expected path to prove it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from fwcli.world import geometry as geo
from fwcli.world.mission import MissionPath

AIRSPEED_MPS = 30.0
BANK_LIMIT_DEG = 45.0
TURN_RADIUS_M = geo.turn_radius_m(AIRSPEED_MPS, BANK_LIMIT_DEG)  # 91.7 m


@dataclass(frozen=True)
class GeneratedScene:
    name: str
    generator: str
    seed: int
    mesh: trimesh.Trimesh
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    altitude_m: float
    paths: tuple[MissionPath, ...]
    """Each with its expected path at full precision (a mission written from the scene rounds it)."""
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


def sidestep_path(centreline: np.ndarray, obstacles: list[Obstacle], radius_m: float = TURN_RADIUS_M) -> np.ndarray:
    s = geo.arc_length(centreline)
    normals = geo.left_normals(centreline)
    offset = np.zeros(len(centreline))
    for ob in obstacles:
        w = geo.sidestep_half_width_m(ob.path_offset_m, radius_m)
        offset -= ob.side * ob.path_offset_m * geo.bump((s - ob.s_m) / w)
    return centreline + offset[:, None] * normals


def obstacle_xy(centreline: np.ndarray, ob: Obstacle) -> np.ndarray:
    s = geo.arc_length(centreline)
    i = int(np.searchsorted(s, ob.s_m))
    return centreline[i] + ob.side * ob.offset_m * geo.left_normals(centreline)[i]


# No sidestep starts in the first RUN_UP_M of a lane: an obstacle first seen at the start has
# the design's V t_d + L + margin (~150 m) of room, and more.
RUN_UP_M, RUN_OUT_M = 100.0, 30.0


def spread_along(rng: np.random.Generator, n: int, length_m: float, path_offset_m: float,
            radius_m: float = TURN_RADIUS_M, run_out_m: float = RUN_OUT_M) -> list[float]:
    """Arc lengths of n obstacles, one per equal cell of the lane, jittered within the cell so
    that each sidestep (2 w long) stays inside it: sidesteps never overlap, none leaves the lane."""
    w = geo.sidestep_half_width_m(path_offset_m, radius_m)
    cell = (length_m - RUN_UP_M - run_out_m) / n
    if cell < 2 * w:
        raise ValueError(f"{n} obstacles do not fit in {length_m:.0f} m with sidesteps {2 * w:.0f} m long")
    slack = 0.5 * cell - w
    return [float(RUN_UP_M + (i + 0.5) * cell + rng.uniform(-slack, slack)) for i in range(n)]


def lane_path(name: str, expected: np.ndarray) -> MissionPath:
    """The path along ``expected`` (resampled every 10 m), heading along its first step."""
    expected = geo.resample(expected, 10.0)
    d = expected[1] - expected[0]
    return MissionPath(
        name=name,
        start_xy=(float(expected[0, 0]), float(expected[0, 1])),
        heading_deg=math.degrees(math.atan2(d[1], d[0])),
        target_xy=(float(expected[-1, 0]), float(expected[-1, 1])),
        expected=polyline(expected),
    )


def polyline(points: np.ndarray) -> tuple[tuple[float, float], ...]:
    """(N, 2) points as a path's ``expected``: a tuple of (x, y), the same floats."""
    return tuple((float(x), float(y)) for x, y in points.tolist())


def ground_plane(x0: float, x1: float, y0: float, y1: float) -> trimesh.Trimesh:
    v = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
    return trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)


def finish_mesh(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    mesh = trimesh.util.concatenate(parts)
    # Round to the millimetre so a regenerated scene hashes identically across platforms.
    return trimesh.Trimesh(np.round(mesh.vertices, 3), mesh.faces, process=False)



TARGET_MARGIN_M = 2.1 * TURN_RADIUS_M
"""Every scene's bounds stand this far beyond each of its targets, so a wide pass can come back."""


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
