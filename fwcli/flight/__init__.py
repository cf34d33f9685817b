"""Flight: the X8 in JSBSim, its autopilot and waypoint guidance. Knows nothing of scenes.

The names below load on first use: ``fwcli.flight.wind`` (read by the CLI's help) must not pull
in JSBSim.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fwcli.flight.aircraft import X8, FlightState, GeoReference, Rates
    from fwcli.flight.autopilot import AutopilotGains
    from fwcli.flight.guidance import WaypointFollower

_HOMES = {"X8": "aircraft", "FlightState": "aircraft", "GeoReference": "aircraft", "Rates": "aircraft",
          "AutopilotGains": "autopilot", "WaypointFollower": "guidance"}
__all__ = ["X8", "FlightState", "GeoReference", "Rates", "AutopilotGains", "WaypointFollower"]


def __getattr__(name: str):
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
