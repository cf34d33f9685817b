"""Mesh building blocks and path geometry shared by the scene generators."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import trimesh

G_MPS2 = 9.81


def turn_radius_m(airspeed_mps: float, bank_deg: float) -> float:
    """Radius of a level coordinated turn: R = V^2 / (g tan(phi))."""
    return airspeed_mps**2 / (G_MPS2 * math.tan(math.radians(bank_deg)))


def heightfield(xs: np.ndarray, ys: np.ndarray, z: np.ndarray) -> trimesh.Trimesh:
    """A terrain mesh from heights ``z[j, i]`` at (xs[i], ys[j]), two triangles per cell, faces up."""
    nx, ny = len(xs), len(ys)
    gx, gy = np.meshgrid(xs, ys)
    vertices = np.column_stack([gx.ravel(), gy.ravel(), z.ravel()])
    idx = np.arange(nx * ny).reshape(ny, nx)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return trimesh.Trimesh(vertices, faces, process=False)


def box(centre: tuple[float, float, float], size: tuple[float, float, float], yaw_rad: float = 0.0) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=size)
    if yaw_rad:
        mesh.apply_transform(trimesh.transformations.rotation_matrix(yaw_rad, (0, 0, 1)))
    mesh.apply_translation(centre)
    return mesh


def tube(points: np.ndarray, radius_m: float, sections: int = 6) -> list[trimesh.Trimesh]:
    """A thin tube (a cable) along a polyline, one cylinder per segment."""
    return [
        trimesh.creation.cylinder(radius=radius_m, segment=[p, q], sections=sections)
        for p, q in pairwise(points)
    ]


def rock(rng: np.random.Generator, centre_xy: tuple[float, float], radius_m: float, height_m: float) -> trimesh.Trimesh:
    """An irregular rock pillar: a 10-sided prism with seeded radial jitter, slightly tapered."""
    mesh = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=10)
    v = mesh.vertices.copy()
    angle = np.arctan2(v[:, 1], v[:, 0])
    jitter = 1.0 + 0.15 * np.sin(3 * angle + rng.uniform(0, 2 * np.pi)) + rng.uniform(-0.05, 0.05)
    top = v[:, 2] > 0
    scale = radius_m * jitter * np.where(top, 0.8, 1.0)
    v[:, 0] *= scale
    v[:, 1] *= scale
    v[:, 2] = np.where(top, height_m, -5.0)  # sunk into the ground so no gap shows
    v[:, :2] += centre_xy
    return trimesh.Trimesh(v, mesh.faces, process=False)


def catenary(p: np.ndarray, q: np.ndarray, sag_m: float, n: int = 24) -> np.ndarray:
    """Points of a cable hanging between attachment points p and q with mid-span sag ``sag_m``.

    The catenary parameter a solves a (cosh(L / 2a) - 1) = sag for span L (bisection); the
    chord's height difference is added linearly, which is exact enough for level spans.
    """
    span = float(np.linalg.norm((q - p)[:2]))
    lo, hi = 1e-3, 1e7
    for _ in range(200):
        a = math.sqrt(lo * hi)
        if a * (math.cosh(span / (2 * a)) - 1) > sag_m:
            lo = a
        else:
            hi = a
    t = np.linspace(0.0, 1.0, n)
    s = (t - 0.5) * span
    drop = a * (math.cosh(span / (2 * a)) - np.cosh(s / a))  # 0 at the ends, sag at mid-span
    pts = p[None, :] + t[:, None] * (q - p)[None, :]
    pts[:, 2] -= drop
    return pts


def resample(polyline: np.ndarray, step_m: float) -> np.ndarray:
    """Points along a polyline at equal arc-length spacing (last point kept)."""
    seg = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(math.ceil(s[-1] / step_m)), 1)
    targets = np.linspace(0.0, s[-1], n + 1)
    return np.column_stack([np.interp(targets, s, polyline[:, k]) for k in range(polyline.shape[1])])


def arc_length(polyline: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(polyline, axis=0), axis=1))])


def left_normals(polyline: np.ndarray) -> np.ndarray:
    """Unit normals to the left of the direction of travel, one per point."""
    tangent = np.gradient(polyline, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    return np.column_stack([-tangent[:, 1], tangent[:, 0]])


def min_turn_radius_m(polyline: np.ndarray, window_m: float = 20.0) -> float:
    """Smallest radius of the circle through points ``window_m`` apart along the path."""
    pts = resample(polyline, 2.0)
    k = max(int(round(window_m / 2.0)), 1)
    a, b, c = pts[:-2 * k], pts[k:-k], pts[2 * k:]
    ab = np.linalg.norm(b - a, axis=1)
    bc = np.linalg.norm(c - b, axis=1)
    ca = np.linalg.norm(a - c, axis=1)
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore"):
        radius = ab * bc * ca / (2.0 * cross)
    return float(np.min(radius)) if len(radius) else math.inf


def bump(u: np.ndarray) -> np.ndarray:
    """Raised cosine on [-1, 1], 1 at 0, zero outside, with zero slope at both ends."""
    return np.where(np.abs(u) < 1.0, 0.5 * (1.0 + np.cos(np.pi * u)), 0.0)


def sidestep_half_width_m(offset_m: float, turn_radius: float, margin: float = 1.25) -> float:
    """Half-width w of a raised-cosine sidestep of ``offset_m`` whose curvature stays below
    1 / (margin R): the bump's peak curvature is offset pi^2 / (2 w^2)."""
    return math.pi * math.sqrt(abs(offset_m) * margin * turn_radius / 2.0)


def smoothstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)
