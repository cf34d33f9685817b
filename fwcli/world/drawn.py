"""A drawn mission: the start, heading, target and height of a stream world whose scene is made
round its mission (the open, field and terrain kinds and the held-out ones), the scene's bounds,
and the zones round its ends that obstacles keep out of.

Any start heading, the target 600-1500 m away at up to +-120 deg off it, the bounds 2.5 R beyond
start and target; the height above the start's ground is drawn by the caller's range and law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fwcli.world.generators import TURN_RADIUS_M, turn_then_straight

DISTANCE_M = (600.0, 1500.0)
MAX_BEARING_DEG = 120.0
BOUNDS_MARGIN_M = 2.5 * TURN_RADIUS_M
"""Room beyond start and target for a wide pass to come back (at least 2 R)."""
CLEAR_RADIUS_M = 80.0
"""No obstacle stands within this of a drawn world's start or target."""
START_SECTOR_M = 1.5 * TURN_RADIUS_M
START_SECTOR_DEG = 60.0
"""Nor within this of the start and this far either side of its heading: room to roll into a
turn (the X8 needs a second or so to bank) before the first obstacle."""
ALTITUDE_DRAWS = ("uniform", "log")
"""How a drawn world's height above the ground is drawn within its range: uniform, or
log-uniform (each doubling of height as often). The ground's depth image scales with the height
(a pixel's depth is h / sin of its angle below the horizon), so log-uniform draws every look of
the ground as often."""


@dataclass(frozen=True)
class DrawnMission:
    start: np.ndarray
    heading: float
    target: np.ndarray
    agl_m: float
    bearing: float
    distance_m: float
    lo: np.ndarray
    hi: np.ndarray
    """The scene's horizontal bounds."""

    @classmethod
    def draw(cls, rng: np.random.Generator, agl_range: tuple[float, float], law: str) -> DrawnMission:
        if law not in ALTITUDE_DRAWS:
            raise ValueError(f"altitudes must be one of {', '.join(ALTITUDE_DRAWS)}, got '{law}'")
        heading = float(rng.uniform(-math.pi, math.pi))
        bearing = float(rng.uniform(-1, 1) * math.radians(MAX_BEARING_DEG))
        distance = float(rng.uniform(*DISTANCE_M))
        lo_agl, hi_agl = agl_range
        # One draw either way: the rest of the world is the same at either law.
        agl = float(rng.uniform(lo_agl, hi_agl) if law == "uniform"
                    else math.exp(rng.uniform(math.log(lo_agl), math.log(hi_agl))))
        start = np.zeros(2)
        target = distance * np.array([math.cos(heading + bearing), math.sin(heading + bearing)])
        return cls(start, heading, target, agl, bearing, distance, np.minimum(start, target) - BOUNDS_MARGIN_M,
                   np.maximum(start, target) + BOUNDS_MARGIN_M)

    def record(self) -> dict:
        return {"heading_deg": round(math.degrees(self.heading), 2),
                "bearing_deg": round(math.degrees(self.bearing), 2),
                "distance_m": round(self.distance_m, 1), "altitude_agl_m": round(self.agl_m, 1)}

    def grid(self, step_m: float, pad_m: float = 40.0) -> tuple[np.ndarray, np.ndarray]:
        """The ground mesh's grid axes: the bounds and ``pad_m`` beyond."""
        return (np.arange(self.lo[0] - pad_m, self.hi[0] + pad_m + 1.0, step_m),
                np.arange(self.lo[1] - pad_m, self.hi[1] + pad_m + 1.0, step_m))

    def expected(self) -> np.ndarray:
        """Turn (radius 1.2 R) until the target is ahead, then straight: in the frame where the
        start heads east with the target to the left, then back."""
        c, s = math.cos(self.heading), math.sin(self.heading)
        rel = np.array([[c, s], [-s, c]]) @ (self.target - self.start)
        mirror = rel[1] < 0
        if mirror:
            rel[1] = -rel[1]
        local = turn_then_straight(np.zeros(2), rel, 1.2 * TURN_RADIUS_M) if rel[1] > 1.0 else np.vstack([[0, 0], rel])
        if mirror:
            local[:, 1] = -local[:, 1]
        return self.start + local @ np.array([[c, s], [-s, c]])

    def clear_of_ends(self, p: np.ndarray, r: float) -> bool:
        """The disc (p, r) misses the discs round start and target and the sector ahead of the start."""
        d = float(np.linalg.norm(p - self.start))
        if min(d, float(np.linalg.norm(p - self.target))) <= CLEAR_RADIUS_M + r:
            return False
        off = abs(math.remainder(math.atan2(p[1] - self.start[1], p[0] - self.start[0]) - self.heading, 2 * math.pi))
        return d > START_SECTOR_M + r or off > math.radians(START_SECTOR_DEG) + math.asin(min(1.0, r / d))

    def spot(self, rng: np.random.Generator, near_line: float = 0.5, spread_m: float = 80.0) -> np.ndarray:
        """A point: with probability ``near_line`` near the straight line from start to target
        (across it ~ N(0, ``spread_m``)), else anywhere in the bounds."""
        line = self.target - self.start
        length = float(np.linalg.norm(line))
        along, across = line / length, np.array([-line[1], line[0]]) / length
        if rng.random() < near_line:
            return self.start + along * rng.uniform(0.1, 0.9) * length + across * rng.normal(0, spread_m)
        return self.lo + rng.random(2) * (self.hi - self.lo)

    def across(self) -> np.ndarray:
        line = self.target - self.start
        return np.array([-line[1], line[0]]) / float(np.linalg.norm(line))
