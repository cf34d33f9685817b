"""Collision and clearance of the X8 against a scene mesh, with python-fcl.

The scene is one FCL BVH; the UAV is a box of the X8's size. Checks are discrete, one per
physics step (0.25 m of travel at 30 m/s and 120 Hz, less than the box's 0.8 m length, so no
surface thinner than the box can be stepped over); FCL's continuous collision on meshes is
avoided on purpose (known to crash or miss).
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np
import trimesh


@dataclass(frozen=True)
class BodyBox:
    """The UAV as a box in its body frame (x forward, y left, z up), metres."""

    length_m: float = 0.8
    span_m: float = 2.1
    height_m: float = 0.3


class CollisionWorld:
    """FCL collision checks and clearance queries of one UAV body against one scene mesh."""

    def __init__(self, mesh: trimesh.Trimesh, body: BodyBox = BodyBox()):
        bvh = fcl.BVHModel()
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int32)
        bvh.beginModel(len(vertices), len(faces))
        bvh.addSubModel(vertices, faces)
        bvh.endModel()
        self.body = body
        self._scene = fcl.CollisionObject(bvh, fcl.Transform())
        self._uav = fcl.CollisionObject(fcl.Box(body.length_m, body.span_m, body.height_m), fcl.Transform())
        self._collision_request = fcl.CollisionRequest()
        self._distance_request = fcl.DistanceRequest()

    def _place(self, position, rotation: np.ndarray | None) -> None:
        if rotation is not None:
            self._uav.setRotation(rotation)
        self._uav.setTranslation(np.asarray(position, dtype=np.float64))

    def collides(self, position, rotation: np.ndarray | None = None) -> bool:
        """Whether the body at ``position`` (scene frame) with ``rotation`` (body to scene)
        touches the scene. ``rotation=None`` keeps the last orientation set."""
        self._place(position, rotation)
        return fcl.collide(self._uav, self._scene, self._collision_request, fcl.CollisionResult()) > 0

    def clearance(self, position, rotation: np.ndarray | None = None) -> float:
        """Distance from the body to the nearest scene surface, metres (0 when touching).

        The scene is a triangle soup to FCL: a body wholly inside a closed obstacle reads the
        distance to its walls. Flights never get there unnoticed: entering means crossing a face.
        """
        self._place(position, rotation)
        d = fcl.distance(self._uav, self._scene, self._distance_request, fcl.DistanceResult())
        return max(float(d), 0.0)
