"""Collision and clearance of the X8 against a scene mesh, with python-fcl.

The scene is one FCL BVH; the UAV is a box of the X8's size. Checks are discrete, one per
physics step (0.25 m of travel at 30 m/s and 120 Hz, less than the box's 0.8 m length, so no
surface thinner than the box can be stepped over); FCL's continuous collision on meshes is
avoided on purpose (known to crash or miss). A flight's checks go through ``collides_along``,
which answers the same but skips the checks a distance query proves clear.
"""

from __future__ import annotations

import math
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


SWEEP_MIN_CLEARANCE_M = 2.0
"""Below this clearance a distance query (about three collision checks' cost) buys fewer than
eight 0.25 m steps: ``collides_along`` checks plainly instead."""
SWEEP_PLAIN_CHECKS = 24
"""How many plain checks (a fifth of a second at 120 Hz) before it asks the distance again."""
SWEEP_TOLERANCE_M = 0.01
"""Kept off a measured clearance: FCL's distances are exact to far less than this."""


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
        self._reach_m = 0.5 * math.sqrt(body.length_m**2 + body.span_m**2 + body.height_m**2)
        self._anchor: tuple[tuple[float, float, float], np.ndarray, float] | None = None
        self._turned_for: np.ndarray | None = None
        self._turned_m = 0.0
        self._plain_checks = 0

    def _place(self, position, rotation: np.ndarray | None) -> None:
        if rotation is not None:
            self._uav.setRotation(rotation)
        self._uav.setTranslation(np.asarray(position, dtype=np.float64))

    def collides(self, position, rotation: np.ndarray | None = None) -> bool:
        """Whether the body at ``position`` (scene frame) with ``rotation`` (body to scene)
        touches the scene. ``rotation=None`` keeps the last orientation set."""
        self._place(position, rotation)
        return fcl.collide(self._uav, self._scene, self._collision_request, fcl.CollisionResult()) > 0

    def collides_along(self, position, rotation: np.ndarray) -> bool:
        """``collides`` for the poses of a flight, one after another: the same answers, with
        fewer FCL calls away from surfaces. A distance query at an anchor pose measures a clearance
        d; no point of the body then moves more than |p - p0| + r ||R - R0|| (r: the body's
        half-diagonal; ||R - R0|| = 2 sin(angle / 2) = sqrt(3 - trace(R0^T R))), so while that
        stays below d the body cannot touch anything and the check is skipped. Near a surface,
        where a distance query would buy a step or two, plain checks run instead for a while.
        A ``rotation`` is read once per array: pass a new one when the attitude changes, never
        the same one changed in place (the flight makes a new one every guidance period)."""
        # Plain floats, and the rotation's term once per rotation (a flight keeps one for a
        # guidance period): numpy on three numbers costs as much as the FCL call it saves.
        if self._anchor is not None:
            (x0, y0, z0), r0, slack = self._anchor
            if rotation is not self._turned_for:
                self._turned_for = rotation
                self._turned_m = self._reach_m * math.sqrt(max(3.0 - float(np.vdot(r0, rotation)), 0.0))
            x, y, z = position
            if math.sqrt((x - x0) ** 2 + (y - y0) ** 2 + (z - z0) ** 2) + self._turned_m < slack:
                return False
            self._anchor = None
        if self._plain_checks > 0:
            self._plain_checks -= 1
            return self.collides(position, rotation)
        d = self._distance(position, rotation)
        if d >= SWEEP_MIN_CLEARANCE_M:
            x, y, z = position
            self._anchor = ((float(x), float(y), float(z)), np.array(rotation, dtype=np.float64),
                            d - SWEEP_TOLERANCE_M)
            self._turned_for, self._turned_m = rotation, 0.0
            return False
        self._plain_checks = SWEEP_PLAIN_CHECKS
        return self.collides(position, rotation)

    def clearance(self, position, rotation: np.ndarray | None = None) -> float:
        """Distance from the body to the nearest scene surface, metres (0 when touching).

        The scene is a triangle soup to FCL: a body wholly inside a closed obstacle reads the
        distance to its walls. Flights never get there unnoticed: entering means crossing a face.
        """
        return self._distance(position, rotation)

    def _distance(self, position, rotation: np.ndarray | None) -> float:
        self._place(position, rotation)
        d = fcl.distance(self._uav, self._scene, self._distance_request, fcl.DistanceResult())
        return max(float(d), 0.0)
