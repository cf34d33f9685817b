"""The X8 autopilot's Python face.

The loops themselves are JSBSim flight-control components (``Systems/x8_autopilot.xml``), so
they run inside JSBSim's C++ step and keep their integrator state between steps for the whole
flight. This module owns their gains and commands and converts fwcli's conventions (heading
counter-clockwise from east, altitude above the scene's ground) to JSBSim's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # JSBSim (and numpy with it) loads with the aircraft, not with a mission's reading
    import jsbsim


@dataclass(frozen=True)
class AutopilotGains:
    """Gains and limits of the successive-loop autopilot (tuned on the Gryte X8 at 18-30 m/s)."""

    bank_limit_deg: float = 45.0
    """Largest bank the course loop commands."""
    pitch_limit_deg: float = 15.0
    """Largest pitch the altitude loop commands."""
    bank_rate_limit_deg_s: float = 60.0
    """Rate limit on the bank command: a stepped bank excites the X8's strong roll-yaw coupling."""
    course_kp: float = 1.5
    """Bank command (rad) per rad of course error."""
    roll_kp: float = 0.5
    """Aileron (normalised) per rad of bank error."""
    roll_kd: float = 0.25
    """Aileron per rad/s of roll rate (damping)."""
    pitch_kp: float = 1.5
    """Elevator per rad of pitch error."""
    pitch_kd: float = 0.2
    """Elevator per rad/s of pitch rate."""
    alt_kp: float = 0.06
    """Pitch command (rad) per metre of altitude error."""
    alt_ki: float = 0.006
    """Pitch command per metre-second of altitude error."""
    speed_kp: float = 0.1
    """Throttle per m/s of airspeed error."""
    speed_ki: float = 0.04
    """Throttle per m of integrated airspeed error."""

    def __post_init__(self) -> None:
        if not 0.0 < self.bank_limit_deg < 80.0:
            raise ValueError(f"bank_limit_deg must be in (0, 80), got {self.bank_limit_deg}")
        if not 0.0 < self.pitch_limit_deg < 45.0:
            raise ValueError(f"pitch_limit_deg must be in (0, 45), got {self.pitch_limit_deg}")
        for f in fields(self):
            if getattr(self, f.name) < 0:
                raise ValueError(f"{f.name} must be >= 0")
        if self.bank_rate_limit_deg_s <= 0:
            raise ValueError("bank_rate_limit_deg_s must be positive")


# Gain field -> JSBSim property, for the fields that map one to one.
_GAIN_PROPERTIES = {
    "course_kp": "ap/course-kp",
    "roll_kp": "ap/roll-kp",
    "roll_kd": "ap/roll-kd",
    "pitch_kp": "ap/pitch-kp",
    "pitch_kd": "ap/pitch-kd",
    "alt_kp": "ap/alt-kp",
    "alt_ki": "ap/alt-ki",
    "speed_kp": "ap/speed-kp",
    "speed_ki": "ap/speed-ki",
}


def heading_to_psi(heading_rad: float) -> float:
    """fwcli heading (CCW from east) -> JSBSim true heading / course (CW from north)."""
    return math.pi / 2.0 - heading_rad


def psi_to_heading(psi_rad: float) -> float:
    """JSBSim heading (CW from north) -> fwcli heading (CCW from east), wrapped to (-pi, pi]."""
    return wrap_pi(math.pi / 2.0 - psi_rad)


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle into (-pi, pi]."""
    return math.atan2(math.sin(angle_rad), math.cos(angle_rad))


class Autopilot:
    """Commands for the airspeed, altitude and course holds of one JSBSim X8."""

    def __init__(self, fdm: jsbsim.FGFDMExec, gains: AutopilotGains, ground_elevation_m: float):
        self._fdm = fdm
        self._ground_m = ground_elevation_m
        self.gains = gains
        pm = fdm.get_property_manager()
        self._course = pm.get_node("ap/course-cmd-rad")
        self._altitude = pm.get_node("ap/altitude-cmd-m")
        self._airspeed = pm.get_node("ap/airspeed-cmd-mps")
        self._bank_mode = pm.get_node("ap/bank-mode")
        self._bank_direct = pm.get_node("ap/bank-direct-rad")
        for name, prop in _GAIN_PROPERTIES.items():
            fdm[prop] = getattr(gains, name)
        fdm["ap/bank-limit-rad"] = math.radians(gains.bank_limit_deg)
        fdm["ap/pitch-limit-rad"] = math.radians(gains.pitch_limit_deg)
        fdm["ap/bank-rate-limit-rad_sec"] = math.radians(gains.bank_rate_limit_deg_s)

    def engage(self, heading_rad: float, altitude_m: float, airspeed_mps: float) -> None:
        """Start holding the given course, altitude and airspeed from the trimmed state."""
        self._fdm["ap/pitch-bias-rad"] = self._fdm["attitude/theta-rad"]
        self.command(heading_rad=heading_rad, altitude_m=altitude_m, airspeed_mps=airspeed_mps)
        self._fdm["ap/integrator-trigger"] = 0.0
        self._fdm["ap/engaged"] = 1.0

    def command(
        self,
        heading_rad: float | None = None,
        altitude_m: float | None = None,
        airspeed_mps: float | None = None,
    ) -> None:
        """Set any of the three hold targets; altitude is above the scene's ground reference."""
        if not all(math.isfinite(v) for v in (heading_rad, altitude_m, airspeed_mps) if v is not None):
            raise ValueError("autopilot commands must be finite")
        if heading_rad is not None:
            self._course.set_double_value(heading_to_psi(heading_rad))
            self._bank_mode.set_double_value(0.0)
        if altitude_m is not None:
            self._altitude.set_double_value(altitude_m + self._ground_m)
        if airspeed_mps is not None:
            self._airspeed.set_double_value(airspeed_mps)

    def command_bank(self, bank_rad: float | None) -> None:
        """Fly a given bank (positive right wing down) instead of holding a course; ``None``
        hands the bank back to the course loop. The bank limit still applies."""
        if bank_rad is None:
            self._bank_mode.set_double_value(0.0)
            return
        if not math.isfinite(bank_rad):
            raise ValueError("bank command must be finite")
        self._bank_direct.set_double_value(bank_rad)
        self._bank_mode.set_double_value(1.0)

    @property
    def integrators(self) -> dict[str, float]:
        """Integrator outputs of the altitude and airspeed loops (state kept across steps)."""
        # FGPID's output is kp*e + integral; the integral alone is output minus the P part.
        alt = self._fdm["ap/altitude-pid"] - self.gains.alt_kp * self._fdm["ap/altitude-error-m"]
        spd = self._fdm["ap/airspeed-pid"] - self.gains.speed_kp * self._fdm["ap/airspeed-error-mps"]
        return {"altitude": alt, "airspeed": spd}
