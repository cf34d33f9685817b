"""The stream's rough kinds: procedural terrain flown low, and clutter composed on it.

``terrain``: a fractal height field (``fwcli.world.relief``) whose relief is drawn against the
flight height, so that hills, ridges and long rises climb above the flight level (the X8 holds
its altitude: rising ground is flown round, as in the Valley), flown at 12-150 m above the
start's ground, log-uniform, so that low flight is as common as high. ``clutter``: gentler
terrain with groups of parts (``fwcli.world.clutter``) alone, in rows and in stands, at a drawn
density from sparse to dense. Both keep a plain round the start and the target.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import trimesh

from fwcli.world import clutter
from fwcli.world import geometry as geo
from fwcli.world.drawn import START_SECTOR_M, DrawnMission
from fwcli.world.relief import CELL_M, Relief, level_near, sample

LOW_AGL_M = (12.0, 150.0)
"""Height above the start's ground of the rough kinds (log-uniform)."""
TERRAIN_SIGMA = (0.4, 1.6)
"""The terrain's relief (standard deviation) as a multiple of the flight height."""
CLUTTER_SIGMA = (0.0, 0.5)
GROUPS_PER_KM2 = (3.0, 60.0)
"""The clutter's density: groups per square kilometre, log-uniform (a group is one part, a row
of 3-12 or a stand of 5-40)."""
PART_SHARES = {"pole": 0.13, "column": 0.12, "block": 0.13, "conifer": 0.12, "broadleaf": 0.12, "beam": 0.06,
               "mast": 0.06, "cable": 0.1, "wall": 0.08, "fence": 0.08}
ARRANGEMENT_SHARES = {"alone": 0.4, "row": 0.3, "stand": 0.3}
TOP_ABOVE_LEVEL_M = (-25.0, 50.0)
"""A part's top relative to the flight level: some are flown over."""


def ground_grid(rng: np.random.Generator, m: DrawnMission, sigma_m: float):
    """The drawn relief round mission ``m``: (xs, ys, z, relief), z = 0 at the start, a plain round
    the start, and one round the target no higher than the start's."""
    relief = Relief.draw(rng, sigma_m)
    xs, ys = m.grid(CELL_M)
    z = relief.heights(rng, xs, ys)
    z -= sample(z, xs, ys, *m.start)
    # Flat over the whole start sector, so the first obstacle is one a policy can turn from.
    z = level_near(z, xs, ys, m.start, 0.0, START_SECTOR_M + 10.0, START_SECTOR_M + 260.0)
    z = level_near(z, xs, ys, m.target, min(sample(z, xs, ys, *m.target), 0.0), 60.0, 250.0)
    return xs, ys, z, relief


def terrain_world(rng: np.random.Generator, m: DrawnMission) -> tuple[list[trimesh.Trimesh], float, dict]:
    """(mesh parts, flight altitude, params) of a ``terrain`` world round ``m``."""
    xs, ys, z, relief = ground_grid(rng, m, m.agl_m * float(rng.uniform(*TERRAIN_SIGMA)))
    return [geo.heightfield(xs, ys, z)], m.agl_m, {**relief.record(), **_above_level(z, m.agl_m)}


def clutter_world(rng: np.random.Generator, m: DrawnMission) -> tuple[list[trimesh.Trimesh], float, dict]:
    """(mesh parts, flight altitude, params) of a ``clutter`` world round ``m``."""
    xs, ys, z, relief = ground_grid(rng, m, m.agl_m * float(rng.uniform(*CLUTTER_SIGMA)))

    def ground(x: float, y: float) -> float:
        return sample(z, xs, ys, x, y)

    altitude = m.agl_m
    density = float(math.exp(rng.uniform(*np.log(GROUPS_PER_KM2))))
    n_groups = int(rng.poisson(density * float(np.prod(m.hi - m.lo)) / 1e6))
    parts: list[trimesh.Trimesh] = [geo.heightfield(xs, ys, z)]
    counts = dict.fromkeys(PART_SHARES, 0)
    names, shares = list(PART_SHARES), np.array(list(PART_SHARES.values()))
    arrangements, arrangement_p = list(ARRANGEMENT_SHARES), np.array(list(ARRANGEMENT_SHARES.values()))
    for _ in range(n_groups):
        name = str(rng.choice(names, p=shares / shares.sum()))
        arrangement = str(rng.choice(arrangements, p=arrangement_p))
        centre = m.spot(rng)
        if name in clutter.SPANS:
            placed = _spans(rng, name, arrangement, centre, m, ground, altitude)
        else:
            placed = []
            for p in clutter.group_points(rng, arrangement, centre):
                if m.clear_of_ends(p, 15.0):
                    h0 = ground(*p)
                    top = max(altitude + float(rng.uniform(*TOP_ABOVE_LEVEL_M)), h0 + 3.0)
                    placed += clutter.PARTS[name](rng, p, h0, top, float(rng.uniform(0.0, 2 * math.pi)))
        counts[name] += bool(placed)
        parts += placed
    params = {**relief.record(), **_above_level(z, altitude), "groups_per_km2": round(density, 2),
              **{f"groups_{k}": v for k, v in counts.items()}}
    return parts, altitude, params


def _spans(rng, name: str, arrangement: str, centre: np.ndarray, m: DrawnMission, ground, altitude: float):
    """One span across the way (70 %) or any way, or a chain of them (a row: a line of poles)."""
    yaw = float(rng.uniform(0.0, math.pi))
    d = m.across() if rng.random() < 0.7 else np.array([math.cos(yaw), math.sin(yaw)])
    length = float(rng.uniform(40.0, 300.0))
    n = 1 if arrangement != "row" else int(rng.integers(2, 6))
    ends = centre + d * (np.arange(n + 1) - n / 2)[:, None] * length / n
    if not all(m.clear_of_ends(a + (b - a) * t, 10.0) for a, b in zip(ends[:-1], ends[1:], strict=True)
               for t in np.linspace(0, 1, 9)):
        return []
    out = []
    for a, b in zip(ends[:-1], ends[1:], strict=True):
        out += clutter.span(rng, name, a, b, ground, altitude)
    return out


def _above_level(z: np.ndarray, altitude: float) -> dict[str, Any]:
    """How much of the ground rises into the expert's slab (12 m below flight level) or above it."""
    return {"ground_within_12m_share": round(float(np.mean(z >= altitude - 12.0)), 3),
            "ground_above_level_share": round(float(np.mean(z >= altitude)), 3)}
