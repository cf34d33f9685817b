"""fwcli: a bench for monocular obstacle avoidance of a fixed-wing UAV (Skywalker X8)."""

__version__ = "0.1.0"
