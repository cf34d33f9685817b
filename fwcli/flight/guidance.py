"""Waypoint guidance: turns a list of points into course commands for the autopilot."""

from __future__ import annotations

import math
from collections.abc import Sequence


def course_to(x_m: float, y_m: float, target_x_m: float, target_y_m: float) -> float:
    """Heading (CCW from +x) from a point towards a target: pure pursuit."""
    return math.atan2(target_y_m - y_m, target_x_m - x_m)


class WaypointFollower:
    """Flies legs between waypoints with a carrot a fixed distance ahead on the current leg.

    A waypoint counts as reached when the aircraft comes within ``capture_radius_m`` of it or
    passes the line through it perpendicular to the leg; the closest approach to each waypoint
    is kept in ``closest_m`` so a caller can check how well it was captured.
    """

    def __init__(
        self,
        start_xy: tuple[float, float],
        waypoints: Sequence[tuple[float, float]],
        lookahead_m: float = 100.0,
        capture_radius_m: float = 30.0,
    ):
        if not waypoints:
            raise ValueError("at least one waypoint is needed")
        if lookahead_m <= 0 or capture_radius_m <= 0:
            raise ValueError("lookahead_m and capture_radius_m must be positive")
        self.waypoints = [tuple(map(float, w)) for w in waypoints]
        self.lookahead_m = lookahead_m
        self.capture_radius_m = capture_radius_m
        self.index = 0
        self.closest_m = [math.inf] * len(self.waypoints)
        self._leg_start = (float(start_xy[0]), float(start_xy[1]))

    @property
    def done(self) -> bool:
        return self.index >= len(self.waypoints)

    def heading(self, x_m: float, y_m: float) -> float | None:
        """Course command for the current position; None once every waypoint is reached."""
        while not self.done:
            wx, wy = self.waypoints[self.index]
            dist = math.hypot(wx - x_m, wy - y_m)
            self.closest_m[self.index] = min(self.closest_m[self.index], dist)
            sx, sy = self._leg_start
            leg_len = math.hypot(wx - sx, wy - sy)
            ux, uy = ((wx - sx) / leg_len, (wy - sy) / leg_len) if leg_len > 1e-9 else (0.0, 0.0)
            along = (x_m - sx) * ux + (y_m - sy) * uy
            if dist <= self.capture_radius_m or (leg_len > 1e-9 and along >= leg_len):
                self._leg_start = (wx, wy)
                self.index += 1
                continue
            s = min(max(along, 0.0) + self.lookahead_m, leg_len)
            if dist <= self.lookahead_m or leg_len <= 1e-9:
                return course_to(x_m, y_m, wx, wy)
            return course_to(x_m, y_m, sx + s * ux, sy + s * uy)
        return None
