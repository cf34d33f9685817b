"""Rotations between the body frame (x forward, y left, z up) and the scene frame (ENU)."""

from __future__ import annotations

import math

import numpy as np


def body_to_scene(roll_rad: float, pitch_rad: float, heading_rad: float) -> np.ndarray:
    """Rotation matrix (3, 3) taking body-frame vectors into the scene frame.

    Roll is positive right wing down, pitch positive nose up, heading CCW from +x. In a
    forward-left-up body frame, right wing down is a positive rotation about x and nose up a
    negative rotation about y: R = Rz(heading) Ry(-pitch) Rx(roll).
    """
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    ch, sh = math.cos(heading_rad), math.sin(heading_rad)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])  # Ry(-pitch)
    rz = np.array([[ch, -sh, 0.0], [sh, ch, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx
