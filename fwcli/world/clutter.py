"""Clutter composed from parts: primitives of many shapes and sizes, alone, in rows and in stands.

A part is drawn at a point on the ground with a top height relative to the flight level, so that
what it asks of a policy (pass beside it, over it, between it and its neighbour) does not depend
on the terrain below. ``PARTS`` are the shapes; an arrangement (``place_group``) repeats one
shape along a line or round a centre. The density of a world is drawn by the caller.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import trimesh

from fwcli.world import geometry as geo

Ground = Callable[[float, float], float]
SUNK_M = 2.0
"""Parts start this far below the ground, so no gap shows on a slope."""


def _cylinder(a, b, radius: float, sections: int = 10) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, segment=[a, b], sections=sections)


def pole(rng, p, h0, top, yaw) -> list[trimesh.Trimesh]:
    """A thin vertical cylinder: lamp post, mast, tree trunk."""
    return [_cylinder((*p, h0 - SUNK_M), (*p, top), float(rng.uniform(0.2, 1.0)), 8)]


def column(rng, p, h0, top, yaw) -> list[trimesh.Trimesh]:
    """A thick vertical cylinder: silo, chimney, tank."""
    return [_cylinder((*p, h0 - SUNK_M), (*p, top), float(rng.uniform(2.0, 14.0)), 14)]


def block(rng, p, h0, top, yaw) -> list[trimesh.Trimesh]:
    """A box of any aspect: slab, shed, tower (sides log-uniform 2-60 m)."""
    size = np.exp(rng.uniform(math.log(2.0), math.log(60.0), 2))
    return [geo.box((p[0], p[1], (h0 - SUNK_M + top) / 2), (size[0], size[1], top - h0 + SUNK_M), yaw)]


def conifer(rng, p, h0, top, yaw) -> list[trimesh.Trimesh]:
    """A cone on a trunk."""
    crown_base = h0 + (top - h0) * float(rng.uniform(0.1, 0.4))
    cone = trimesh.creation.cone(radius=float(rng.uniform(2.0, 8.0)), height=top - crown_base, sections=10)
    cone.apply_translation((p[0], p[1], crown_base))
    return [_cylinder((*p, h0 - SUNK_M), (*p, crown_base + 1.0), float(rng.uniform(0.3, 1.0)), 6), cone]


def broadleaf(rng, p, h0, top, yaw) -> list[trimesh.Trimesh]:
    """A crown (a flattened sphere) on a trunk."""
    r = float(min(rng.uniform(3.0, 10.0), 0.45 * (top - h0 + SUNK_M)))
    crown = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    crown.apply_scale((r, r * float(rng.uniform(0.7, 1.0)), r * float(rng.uniform(0.6, 1.0))))
    crown.apply_transform(trimesh.transformations.rotation_matrix(yaw, (0, 0, 1)))
    crown.apply_translation((p[0], p[1], top - r))
    return [_cylinder((*p, h0 - SUNK_M), (*p, top - r), float(rng.uniform(0.3, 1.2)), 6), crown]


def beam(rng, p, h0, top, yaw) -> list[trimesh.Trimesh]:
    """A slanted beam leaning 15-60 deg from vertical towards ``yaw``, at most 100 m long: a crane
    jib, a strut."""
    lean = math.radians(float(rng.uniform(15.0, 60.0)))
    rise = min(top - h0 + SUNK_M, 100.0 * math.cos(lean))
    length = rise / math.cos(lean)
    reach = length * math.sin(lean)
    a = np.array([p[0], p[1], h0 - SUNK_M])
    b = a + np.array([reach * math.cos(yaw), reach * math.sin(yaw), rise])
    w = float(rng.uniform(0.8, 4.0))
    mesh = trimesh.creation.box(extents=(w, w, length))
    mesh.apply_transform(trimesh.geometry.align_vectors((0, 0, 1), (b - a) / length))
    mesh.apply_translation((a + b) / 2)
    return [mesh]


def lattice_mast(rng, p, h0, top, yaw) -> list[trimesh.Trimesh]:
    """Four legs tapering to the top, braced crosswise every few metres: a radio mast, a pylon."""
    base, tip = float(rng.uniform(3.0, 9.0)), float(rng.uniform(0.8, 2.0))
    leg_r, brace_r = float(rng.uniform(0.15, 0.35)), float(rng.uniform(0.08, 0.2))
    levels = np.linspace(h0 - SUNK_M, top, max(int((top - h0) / rng.uniform(6.0, 12.0)), 2) + 1)
    c, s = math.cos(yaw), math.sin(yaw)
    corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float) @ np.array([[c, s], [-s, c]])

    def ring(z: float) -> np.ndarray:
        half = 0.5 * (base + (tip - base) * (z - levels[0]) / (levels[-1] - levels[0]))
        return np.column_stack([p[0] + half * corners[:, 0], p[1] + half * corners[:, 1], np.full(4, z)])

    parts = [_cylinder(ring(levels[0])[i], ring(levels[-1])[i], leg_r, 6) for i in range(4)]
    for z0, z1 in zip(levels[:-1], levels[1:], strict=True):
        lo, hi = ring(z0), ring(z1)
        parts += [_cylinder(lo[i], hi[(i + 1) % 4], brace_r, 4) for i in range(4)]
    return parts


PARTS: dict[str, Callable] = {"pole": pole, "column": column, "block": block, "conifer": conifer,
                              "broadleaf": broadleaf, "beam": beam, "mast": lattice_mast}
"""Parts standing on one point; cables and walls span two and are placed by ``span``."""
SPANS = ("cable", "wall", "fence")


def span(rng: np.random.Generator, kind: str, a: np.ndarray, b: np.ndarray, ground: Ground,
         level_m: float) -> list[trimesh.Trimesh]:
    """A part between ``a`` and ``b``: a cable on two poles at a drawn height and sag, a wall
    with a gap, or a fence of posts and rails, the two of drawn height round ``level_m``."""
    d = b - a
    length = float(np.linalg.norm(d))
    heading = math.atan2(d[1], d[0])
    if kind == "cable":
        z = level_m + float(rng.uniform(-15.0, 15.0))
        parts = [_cylinder((*q, ground(*q) - SUNK_M), (*q, z + 3.0), float(rng.uniform(0.3, 1.0)), 8) for q in (a, b)]
        sag = float(rng.uniform(0.5, 0.08 * length))
        return parts + geo.tube(geo.catenary(np.array([*a, z]), np.array([*b, z]), sag), float(rng.uniform(0.1, 0.3)))
    top = level_m + float(rng.uniform(-10.0, 40.0))
    gap_w = float(rng.uniform(30.0, 90.0))
    gap = float(rng.uniform(0.15, 0.85)) * length if length > gap_w + 20.0 else None
    pieces = [(0.0, length)] if gap is None else [(0.0, gap - gap_w / 2), (gap + gap_w / 2, length)]
    parts: list[trimesh.Trimesh] = []
    for s0, s1 in pieces:
        if s1 - s0 < 3.0:
            continue
        if kind == "wall":
            c = a + d / length * (s0 + s1) / 2
            h0 = min(ground(*(a + d / length * s0)), ground(*c), ground(*(a + d / length * s1))) - SUNK_M
            parts.append(geo.box((c[0], c[1], (h0 + top) / 2), (s1 - s0, float(rng.uniform(0.3, 3.0)), top - h0),
                                 heading))
            continue
        posts = np.arange(s0, s1 + 1e-6, float(rng.uniform(4.0, 10.0)))
        for s in posts:
            q = a + d / length * s
            parts.append(_cylinder((*q, ground(*q) - SUNK_M), (*q, top), 0.12, 4))
        for frac in np.linspace(0.2, 1.0, int(rng.integers(2, 5))):
            q0, q1 = a + d / length * s0, a + d / length * s1
            z0 = ground(*q0) + frac * (top - ground(*q0))
            z1 = ground(*q1) + frac * (top - ground(*q1))
            parts.append(_cylinder((*q0, z0), (*q1, z1), 0.1, 4))
    return parts


ARRANGEMENTS = ("alone", "row", "stand")


def group_points(rng: np.random.Generator, arrangement: str, centre: np.ndarray) -> np.ndarray:
    """Where one group's parts stand: one point, a row of 3-12 at 10-60 m spacing, or a stand of
    5-40 round the centre (Gaussian, 15-80 m), points closer than 4 m merged away."""
    if arrangement == "alone":
        return centre[None, :]
    if arrangement == "row":
        n, step, yaw = int(rng.integers(3, 13)), float(rng.uniform(10.0, 60.0)), float(rng.uniform(0, math.pi))
        s = (np.arange(n) - (n - 1) / 2) * step
        return centre + np.column_stack([s * math.cos(yaw), s * math.sin(yaw)]) + rng.normal(0, 2.0, (n, 2))
    pts = centre + rng.normal(0.0, float(rng.uniform(15.0, 80.0)), (int(rng.integers(5, 41)), 2))
    keep = [0]
    for i in range(1, len(pts)):
        if np.min(np.linalg.norm(pts[keep] - pts[i], axis=1)) >= 4.0:
            keep.append(i)
    return pts[keep]
