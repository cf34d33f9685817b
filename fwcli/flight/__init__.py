"""Flight: the X8 in JSBSim, its autopilot and waypoint guidance. Knows nothing of scenes."""

from fwcli.flight.aircraft import X8, FlightState, GeoReference, Rates
from fwcli.flight.autopilot import AutopilotGains
from fwcli.flight.guidance import WaypointFollower

__all__ = ["X8", "FlightState", "GeoReference", "Rates", "AutopilotGains", "WaypointFollower"]
