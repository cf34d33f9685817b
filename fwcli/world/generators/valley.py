"""The valley: a winding canyon; its hard tier, tighter bends and sills across the floor."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
from scipy.spatial import cKDTree

from fwcli.world import geometry as geo
from fwcli.world.generators.base import (
    TARGET_MARGIN_M,
    TURN_RADIUS_M,
    GeneratedScene,
    Obstacle,
    bounds_around,
    finish_mesh,
    grid_axis,
    lane_path,
    obstacle_xy,
)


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
        rx, ry = obstacle_xy(centreline, ob)
        parts.append(geo.rock(rng, (rx, ry), rng.uniform(8.0, 10.0), rng.uniform(*pillar_height_m)))
    paths = (lane_path("west-east", centreline), lane_path("east-west", centreline[::-1]), lane_path("middle", middle))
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


HARD_SILL_M = 25.0
"""Height of the sills across a hard canyon's floor at difficulty 1 (25 m below flight level)."""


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
