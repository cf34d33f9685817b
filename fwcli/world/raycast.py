"""Ray queries on a scene mesh beyond the camera: top-down height maps and inside-solid tests."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import trimesh
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

if TYPE_CHECKING:
    from fwcli.world.scene import Scene

UP = np.array([0.0, 0.0, 1.0], dtype=np.float32)


class RayCaster:
    """The Embree scene of one mesh (the one place it is set up: the cameras cast through it
    too) for batched first-hit queries."""

    def __init__(self, mesh: trimesh.Trimesh):
        self.scene = rtcore_scene.EmbreeScene()
        # Embree keeps pointers into these arrays: they live as long as the caster.
        self._vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float32)
        self._faces = np.ascontiguousarray(mesh.faces, dtype=np.int32)
        TriangleMesh(self.scene, self._vertices, self._faces)
        self._mesh = mesh

    def first_hit(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(distance along the ray, face index or -1) of the first hit of each ray."""
        hits = self.scene.run(np.ascontiguousarray(origins, dtype=np.float32),
                              np.ascontiguousarray(directions, dtype=np.float32), output=1)
        return hits["tfar"], hits["primID"]

    def inside(self, points: np.ndarray) -> np.ndarray:
        """Whether each point lies inside a solid: a ray cast straight up meets the back of a
        face first (under a roof or under the terrain). Meshes are triangle soups to FCL, so
        this is how a start inside a building is told from one beside it."""
        points = np.atleast_2d(np.asarray(points, dtype=np.float64))
        _, face = self.first_hit(points, np.tile(UP, (len(points), 1)))
        hit = face >= 0
        out = np.zeros(len(points), dtype=bool)
        out[hit] = np.asarray(self._mesh.face_normals)[face[hit], 2] > 0.0
        return out


def heightmap(scene: Scene, cell_m: float = 2.0) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """Highest surface under each cell, by casting rays straight down.

    Returns
    -------
    z : (ny, nx) float32, metres; NaN where nothing is below
    extent : (x0, x1, y0, y1) of the grid, for ``imshow(..., extent=extent, origin="lower")``
    """
    (x0, y0, _), (x1, y1, z1) = scene.bounds_min, scene.bounds_max
    xs = np.arange(x0 + cell_m / 2, x1, cell_m)
    ys = np.arange(y0 + cell_m / 2, y1, cell_m)
    gx, gy = np.meshgrid(xs, ys)
    top = max(float(scene.mesh.bounds[1][2]), z1) + 10.0
    origins = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, top)])
    t, face = RayCaster(scene.mesh).first_hit(origins, np.tile(-UP, (gx.size, 1)))
    z = np.where(face >= 0, top - t, np.nan).astype(np.float32)
    return z.reshape(gx.shape), (x0, x1, y0, y1)
