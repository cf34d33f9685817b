"""Fly a waypoint route with no obstacles (the ``fwcli fly`` job)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import pandas as pd

from fwcli.config import FlightPlan
from fwcli.flight.aircraft import X8, FlightState, GeoReference, Rates
from fwcli.flight.autopilot import AutopilotGains
from fwcli.flight.guidance import WaypointFollower

TRAJECTORY_COLUMNS = [
    "t_s", "x_m", "y_m", "z_m", "airspeed_mps", "bank_deg", "course_deg",
    "heading_deg", "pitch_deg", "alpha_deg", "throttle", "waypoint",
]


@dataclass(frozen=True)
class RouteResult:
    trajectory: pd.DataFrame
    """One row per guidance step; angles in degrees, course and heading CCW from +x."""
    closest_m: tuple[float, ...]
    """Closest approach to each waypoint (inf where never reached)."""
    completed: bool


def state_row(state: FlightState, waypoint: int) -> list[float]:
    """A trajectory row in TRAJECTORY_COLUMNS order."""
    return [
        state.t_s, state.x_m, state.y_m, state.z_m, state.airspeed_mps,
        math.degrees(state.roll_rad), math.degrees(state.course_rad),
        math.degrees(state.heading_rad), math.degrees(state.pitch_rad),
        math.degrees(state.alpha_rad), state.throttle, waypoint,
    ]


def fly_route(
    plan: FlightPlan,
    rates: Rates = Rates(),
    gains: AutopilotGains = AutopilotGains(),
    geo: GeoReference = GeoReference(),
    on_progress: Callable[[float], None] | None = None,
) -> RouteResult:
    """Fly ``plan`` until every waypoint is reached or its time limit runs out.

    ``on_progress`` is called once a simulated second with the elapsed time in seconds.
    """
    x0, y0 = plan.start_xy
    aircraft = X8(x0, y0, plan.altitude_m, plan.initial_heading_rad, plan.airspeed_mps, geo, rates, gains)
    follower = WaypointFollower(plan.start_xy, plan.waypoints, capture_radius_m=plan.capture_radius_m)
    rows = [state_row(aircraft.state(), 0)]
    n_guidance = math.ceil(plan.time_limit_s * rates.guidance_hz)
    for k in range(1, n_guidance + 1):
        for _ in range(rates.steps_per_guidance):
            aircraft.step()
        state = aircraft.state()
        heading = follower.heading(state.x_m, state.y_m)
        rows.append(state_row(state, follower.index))
        if heading is None:
            break
        aircraft.autopilot.command(heading_rad=heading)
        if on_progress is not None and k % rates.guidance_hz == 0:
            on_progress(state.t_s)
    trajectory = pd.DataFrame(rows, columns=TRAJECTORY_COLUMNS)
    trajectory["waypoint"] = trajectory["waypoint"].astype(int)
    return RouteResult(trajectory, tuple(follower.closest_m), follower.done)
