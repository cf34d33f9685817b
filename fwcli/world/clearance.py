"""A scene's clearance at one flight altitude: a 2D map of the distance to the nearest surface
in a horizontal slab around that altitude, and a cost-to-go to a goal over position and heading.

This is privileged knowledge (the whole scene, not what a camera sees): the expert method and
the world checks use it; no policy does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra


def slab_points(mesh: trimesh.Trimesh, z_lo: float, z_hi: float, step_m: float,
                plane_step_m: float = 0.5) -> np.ndarray:
    """(N, 2) points of the mesh's surface inside the slab ``z_lo <= z <= z_hi``, at most
    ``step_m`` apart along every cut: the cuts of planes every ``plane_step_m`` through the
    slab, plus samples of every triangle lying wholly inside it (a cable that sags between two
    planes, a roof inside the slab)."""
    tri = np.asarray(mesh.triangles, dtype=np.float64)
    z = tri[:, :, 2]
    keep = (z.max(axis=1) >= z_lo) & (z.min(axis=1) <= z_hi)
    tri, z = tri[keep], z[keep]
    out = []
    for h in np.arange(z_lo, z_hi + 1e-9, plane_step_m):
        d = z - h
        d = np.where(d == 0.0, 1e-9, d)  # a vertex on the plane counts as just above it
        cross = (d.min(axis=1) < 0) & (d.max(axis=1) > 0)
        t, dd = tri[cross], d[cross]
        ends = []
        for a, b in ((0, 1), (1, 2), (2, 0)):
            da, db = dd[:, a], dd[:, b]
            hit = (da * db) < 0
            s = np.where(hit, da / np.where(hit, da - db, 1.0), 0.0)
            p = t[:, a, :2] + s[:, None] * (t[:, b, :2] - t[:, a, :2])
            ends.append((hit, p))
        # Exactly two edges of a crossing triangle are cut: pair them.
        hits = np.stack([e[0] for e in ends], axis=1)
        pts = np.stack([e[1] for e in ends], axis=1)
        order = np.argsort(~hits, axis=1, kind="stable")[:, :2]
        rows = np.arange(len(t))[:, None]
        p, q = pts[rows, order][:, 0], pts[rows, order][:, 1]
        out.append(_along(p, q, step_m))
    inside = (z.min(axis=1) >= z_lo) & (z.max(axis=1) <= z_hi)
    if inside.any():
        out.append(_triangle_samples(tri[inside][:, :, :2], step_m))
    return np.concatenate(out) if out else np.empty((0, 2))


def _along(p: np.ndarray, q: np.ndarray, step_m: float) -> np.ndarray:
    """Points every ``step_m`` (or closer) on each segment p-q, ends included."""
    n = np.maximum(np.ceil(np.linalg.norm(q - p, axis=1) / step_m).astype(int), 1) + 1
    seg = np.repeat(np.arange(len(p)), n)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    s = (k / (n[seg] - 1))[:, None]
    return p[seg] + s * (q[seg] - p[seg])


def _triangle_samples(tri: np.ndarray, step_m: float) -> np.ndarray:
    """Barycentric samples of 2D triangles (T, 3, 2), at most about ``step_m`` apart."""
    edge = max(float(np.max(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2))), step_m)
    m = int(math.ceil(edge / step_m))
    i, j = np.meshgrid(np.arange(m + 1), np.arange(m + 1))
    ok = i + j <= m
    w = np.column_stack([i[ok], j[ok]]) / m
    bary = np.column_stack([1.0 - w.sum(axis=1), w])  # (S, 3)
    return np.einsum("sk,tkd->tsd", bary, tri).reshape(-1, 2)


@dataclass(frozen=True)
class ClearanceMap:
    """Distance (m) from each cell centre to the nearest surface in the slab, and to the scene's
    edge, on a regular grid over the scene's bounds."""

    x0: float
    y0: float
    cell_m: float
    obstacle_m: np.ndarray
    """(ny, nx) clearance to surfaces, conservative by half a cell diagonal (>= 0)."""
    edge_m: np.ndarray
    """(ny, nx) distance to the scene's bounds."""

    @classmethod
    def build(cls, mesh: trimesh.Trimesh, bounds_min, bounds_max, altitude_m: float,
              below_m: float = 8.0, above_m: float = 8.0, cell_m: float = 4.0) -> ClearanceMap:
        x0, y0 = float(bounds_min[0]), float(bounds_min[1])
        nx = int(math.ceil((float(bounds_max[0]) - x0) / cell_m))
        ny = int(math.ceil((float(bounds_max[1]) - y0) / cell_m))
        occupied = np.zeros((ny, nx), dtype=bool)
        pts = slab_points(mesh, altitude_m - below_m, altitude_m + above_m, step_m=cell_m / 2)
        j = np.floor((pts[:, 0] - x0) / cell_m).astype(int)
        i = np.floor((pts[:, 1] - y0) / cell_m).astype(int)
        ok = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
        occupied[i[ok], j[ok]] = True
        # A surface may lie anywhere in its cell: half a diagonal off the centre-to-centre distance.
        if occupied.any():
            obstacle = ndimage.distance_transform_edt(~occupied) * cell_m - cell_m * math.sqrt(0.5)
        else:
            obstacle = np.full((ny, nx), np.inf)
        xs = x0 + (np.arange(nx) + 0.5) * cell_m
        ys = y0 + (np.arange(ny) + 0.5) * cell_m
        ex = np.minimum(xs - x0, float(bounds_max[0]) - xs)
        ey = np.minimum(ys - y0, float(bounds_max[1]) - ys)
        edge = np.minimum(ey[:, None], ex[None, :])
        return cls(x0, y0, cell_m, np.maximum(obstacle, 0.0), edge)

    @property
    def shape(self) -> tuple[int, int]:
        return self.obstacle_m.shape

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row, column and in-grid mask of points (..., 2)."""
        j = np.floor((xy[..., 0] - self.x0) / self.cell_m).astype(int)
        i = np.floor((xy[..., 1] - self.y0) / self.cell_m).astype(int)
        ny, nx = self.shape
        inside = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
        return np.clip(i, 0, ny - 1), np.clip(j, 0, nx - 1), inside

    def obstacle_at(self, xy: np.ndarray) -> np.ndarray:
        i, j, inside = self.cells(xy)
        return np.where(inside, self.obstacle_m[i, j], 0.0)

    def edge_at(self, xy: np.ndarray) -> np.ndarray:
        i, j, inside = self.cells(xy)
        return np.where(inside, self.edge_m[i, j], -1.0)


@dataclass(frozen=True)
class HeadingField:
    """Cost-to-go over position and heading: the length of the shortest path to the goal made
    of arcs that turn no tighter than ``radius_m`` (a Dubins-like lattice), so that facing the
    wrong way, or a wall too close to turn before, costs what it costs to fly. In a steady wind
    the heading is the one through the air and the cost is metres flown through the air (time
    times airspeed): the arcs are circles in the air mass, trochoids over the ground."""

    cost: np.ndarray
    """(ny, nx, n_headings), metres; inf where the goal cannot be reached."""
    n_headings: int

    def at(self, cm: ClearanceMap, xy: np.ndarray, heading_rad: np.ndarray) -> np.ndarray:
        """Cost at points and headings (CCW from +x), linear between the two nearest bins."""
        i, j, inside = cm.cells(xy)
        u = np.mod(heading_rad, 2 * math.pi) / (2 * math.pi / self.n_headings)
        h0 = np.floor(u).astype(int) % self.n_headings
        h1 = (h0 + 1) % self.n_headings
        w = u - np.floor(u)
        a, b = self.cost[i, j, h0], self.cost[i, j, h1]
        both = np.isfinite(a) & np.isfinite(b)
        mixed = np.where(both, (1 - w) * np.where(both, a, 0.0) + w * np.where(both, b, 0.0), np.minimum(a, b))
        return np.where(inside, mixed, np.inf)


def heading_cost_to_go(cm: ClearanceMap, goal_xy: tuple[float, float], goal_radius_m: float,
                       min_clearance_m: float, desired_clearance_m: float, clearance_weight: float,
                       radius_m: float, n_headings: int = 24, edge_clearance_m: float = 3.0,
                       wind_en: tuple[float, float] = (0.0, 0.0), airspeed_mps: float = 30.0) -> HeadingField:
    """Shortest paths to the goal disc over a lattice of (cell, heading bin): from each state,
    three moves, an arc turning one bin left, one right (each of radius ``radius_m``), or a
    straight segment of the same length; a move is allowed when every cell it sweeps is at
    least ``min_clearance_m`` clear of surfaces and ``edge_clearance_m`` inside the scene (a
    start may stand near its edge). Each metre weighs 1 + w (c_des - c) / c_des where the
    clearance c (to a surface or the edge, whichever is nearer) is below c_des.

    ``wind_en``: a steady wind (east, north, m/s). The moves are then flown through the air at
    ``airspeed_mps`` and drift with it: a move's ground track is its still-air shape plus the
    wind times the time along it, so the downwind side of a turn is wider. A steady uniform wind
    keeps the lattice the same from every cell, so it stays one shift per move."""
    ny, nx = cm.shape
    c = cm.obstacle_m
    free = (c >= min_clearance_m) & (cm.edge_m >= edge_clearance_m)
    # The scene's edge weighs like a surface: a route along it (round the end of a wall that
    # meets the edge) has no room for the few metres the flight drifts off the model.
    near = np.minimum(c, cm.edge_m)
    weight = 1.0 + clearance_weight * np.clip((desired_clearance_m - near) / desired_clearance_m, 0.0, 1.0)
    dpsi = 2 * math.pi / n_headings
    length = radius_m * dpsi
    cell = cm.cell_m
    plane = ny * nx
    node = np.arange(n_headings * plane).reshape(n_headings, ny, nx)  # heading-major: planes are contiguous
    # The graph reversed (distances from the goal over it are costs to go to it), built as CSR
    # directly: a state is entered from at most three others, one per turn, so each row has
    # three slots, filled a heading plane at a time by shifting. A move that is not allowed
    # keeps an infinite weight (Dijkstra never relaxes it) and points at the state itself.
    into = np.repeat(node[..., None], 3, axis=3)
    weight_in = np.full((n_headings, ny, nx, 3), np.inf)
    for h in range(n_headings):
        psi = h * dpsi
        for turn in (-1, 0, 1):
            # Points along the move, every half cell, relative to its start.
            n = max(int(math.ceil(length / (cell / 2))), 1)
            s = np.linspace(0.0, length, n + 1)
            if turn == 0:
                px, py = s * math.cos(psi), s * math.sin(psi)
            else:
                a = s / radius_m * turn
                px = radius_m * turn * (np.sin(psi + a) - math.sin(psi))
                py = -radius_m * turn * (np.cos(psi + a) - math.cos(psi))
            px, py = px + wind_en[0] * s / airspeed_mps, py + wind_en[1] * s / airspeed_mps
            di = np.round(py / cell).astype(int)
            dj = np.round(px / cell).astype(int)
            ok = free.copy()
            for oi, oj in set(zip(di.tolist(), dj.tolist(), strict=True)):
                ok &= _shifted(free, oi, oj)
            h2 = (h + turn) % n_headings
            ei, ej = int(di[-1]), int(dj[-1])
            # Seen from where the move ends: its start is (i - ei, j - ej) on heading plane h.
            enters = _shifted(ok, -ei, -ej)
            w = 0.5 * (_shifted_values(weight, -ei, -ej) + weight) * length
            into[h2, :, :, turn + 1][enters] = node[h2][enters] + (h - h2) * plane - ei * nx - ej
            weight_in[h2, :, :, turn + 1][enters] = w[enters]
    n_nodes = n_headings * plane
    graph = csr_matrix((weight_in.ravel(), into.ravel(), np.arange(0, 3 * n_nodes + 1, 3)),
                       shape=(n_nodes, n_nodes))
    xs = cm.x0 + (np.arange(nx) + 0.5) * cell
    ys = cm.y0 + (np.arange(ny) + 0.5) * cell
    near = ((xs[None, :] - goal_xy[0]) ** 2 + (ys[:, None] - goal_xy[1]) ** 2 <= goal_radius_m ** 2) & free
    goals = node[:, near].ravel()
    if len(goals) == 0:
        return HeadingField(np.full((ny, nx, n_headings), np.inf), n_headings)
    dist = dijkstra(graph, directed=True, indices=goals, min_only=True)
    return HeadingField(np.ascontiguousarray(dist.reshape(n_headings, ny, nx).transpose(1, 2, 0)), n_headings)


def _shifted(a: np.ndarray, di: int, dj: int) -> np.ndarray:
    """out[i, j] = a[i + di, j + dj], False outside."""
    return _shifted_values(a, di, dj, fill=False)


def _shifted_values(a: np.ndarray, di: int, dj: int, fill=0.0) -> np.ndarray:
    """out[i, j] = a[i + di, j + dj], ``fill`` outside."""
    out = np.full_like(a, fill)
    ny, nx = a.shape
    src = a[max(0, di):ny + min(0, di), max(0, dj):nx + min(0, dj)]
    out[max(0, -di):ny + min(0, -di), max(0, -dj):nx + min(0, -dj)] = src
    return out
