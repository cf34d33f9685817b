"""Wind, turbulence and gusts, from JSBSim's own atmosphere (``FGWinds``).

A steady wind is a velocity of the air over the ground; JSBSim flies the X8 through the air,
so the ground track drifts from the heading and the ground speed changes. Turbulence is
JSBSim's MIL-F-8785C / MIL-HDBK-1797 Dryden model (``turb-type`` 3, "Milspec"): below 1000 ft,
where the X8 flies, its intensities follow the wind speed at 20 ft AGL, which the standard
sets at 15 / 30 / 45 kt for light / moderate / severe; above 2000 ft they follow a probability
of exceedance, set here to the standard's 1e-2 / 1e-3 / 1e-5 for the same words. A gust is
JSBSim's 1 - cos gust (ramp up, hold, ramp down) in the local frame, from a compass direction.

Directions are meteorological: ``from_deg`` is the compass bearing the wind blows *from*
(0 north, 90 east, clockwise), as weather reports give it; the scene's own headings are CCW
from east.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

FT = 0.3048
KT = 0.514444

MILSPEC = 3
"""JSBSim's ``atmosphere/turb-type`` for the Dryden model of MIL-F-8785C."""
TURBULENCE = {
    # name: (wind speed at 20 ft AGL in kt, JSBSim's probability-of-exceedance index)
    "none": (0.0, 0),
    "light": (15.0, 3),
    "moderate": (30.0, 4),
    "severe": (45.0, 6),
}


@dataclass(frozen=True)
class Wind:
    speed_mps: float = 0.0
    """Steady wind speed."""
    from_deg: float = 0.0
    """Compass bearing the steady wind blows from."""
    turbulence: str = "none"
    """'none', 'light', 'moderate' or 'severe' (``TURBULENCE``)."""
    gust_mps: float = 0.0
    """Peak of one 1 - cos gust; 0: none."""
    gust_from_deg: float = 0.0
    gust_at_s: float = 5.0
    """Flight time at which the gust begins."""
    gust_ramp_s: float = 1.0
    """Time to build up (and to die away)."""
    gust_hold_s: float = 2.0

    def __post_init__(self) -> None:
        if self.turbulence not in TURBULENCE:
            raise ValueError(f"turbulence must be one of {', '.join(TURBULENCE)}, got '{self.turbulence}'")
        if min(self.speed_mps, self.gust_mps, self.gust_at_s, self.gust_hold_s) < 0 or self.gust_ramp_s <= 0:
            raise ValueError("wind and gust speeds and times must be >= 0, the gust ramp > 0")

    @property
    def calm(self) -> bool:
        return self.speed_mps == 0 and self.turbulence == "none" and self.gust_mps == 0

    def velocity_en(self) -> tuple[float, float]:
        """(east, north) velocity of the air over the ground, m/s."""
        return toward_en(self.speed_mps, self.from_deg)


def ground_course(heading, airspeed_mps: float, we: float, wn: float):
    """The ground course of air heading ``heading`` (rad, scalar or array) at ``airspeed_mps`` in
    the wind (``we``, ``wn``): the direction of the air velocity plus the wind."""
    import numpy as np  # here, not at the top: the CLI's help reads this module's TURBULENCE

    return np.arctan2(airspeed_mps * np.sin(heading) + wn, airspeed_mps * np.cos(heading) + we)


def toward_en(speed_mps: float, from_deg: float) -> tuple[float, float]:
    """(east, north) components of air moving at ``speed_mps`` from compass bearing ``from_deg``."""
    b = math.radians(from_deg)
    return -speed_mps * math.sin(b), -speed_mps * math.cos(b)


def settle_in_wind(fdm, wind: Wind) -> None:
    """Start the trimmed X8 again in the steady wind: the same state relative to the air (a
    uniform steady wind changes no force on it), its ground velocity the air's plus the wind.
    JSBSim's own trim in wind fails for some directions (a tailwind, say) and a wind set on
    the atmosphere is undone by the next ``run_ic``, so the wind goes into the initial
    conditions, the properties in this order."""
    vt, alpha, theta, psi = (fdm[k] for k in ("velocities/vt-fps", "aero/alpha-rad", "attitude/theta-rad",
                                              "attitude/psi-rad"))
    gamma = theta - alpha  # the flight path angle through the air (wings level, no sideslip)
    east, north = wind.velocity_en()
    fdm["ic/alpha-rad"] = alpha
    fdm["ic/vw-mag-fps"] = wind.speed_mps / FT
    fdm["ic/vw-dir-deg"] = (wind.from_deg + 180.0) % 360.0  # JSBSim's: where the air goes
    fdm["ic/vn-fps"] = vt * math.cos(gamma) * math.cos(psi) + north / FT
    fdm["ic/ve-fps"] = vt * math.cos(gamma) * math.sin(psi) + east / FT
    fdm["ic/vd-fps"] = -vt * math.sin(gamma)
    fdm["ic/theta-rad"] = theta
    fdm["ic/psi-true-rad"] = psi
    fdm["ic/phi-rad"] = 0.0
    fdm.run_ic()


def start_turbulence(fdm, wind: Wind, seed: int) -> None:
    """After trim (a trim in gusting air does not converge). ``seed`` makes the draws a
    function of the episode, whatever the worker."""
    if wind.turbulence == "none":
        return
    w20_kt, severity = TURBULENCE[wind.turbulence]
    fdm["simulation/randomseed"] = seed
    fdm["atmosphere/turb-type"] = MILSPEC
    fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = w20_kt * KT / FT
    fdm["atmosphere/turbulence/milspec/severity"] = severity


def start_gust(fdm, wind: Wind) -> None:
    """Fire the 1 - cos gust now (the aircraft calls this at ``gust_at_s``)."""
    east, north = toward_en(1.0, wind.gust_from_deg)
    fdm["atmosphere/cosine-gust/startup-duration-sec"] = wind.gust_ramp_s
    fdm["atmosphere/cosine-gust/steady-duration-sec"] = wind.gust_hold_s
    fdm["atmosphere/cosine-gust/end-duration-sec"] = wind.gust_ramp_s
    fdm["atmosphere/cosine-gust/magnitude-ft_sec"] = wind.gust_mps / FT
    fdm["atmosphere/cosine-gust/frame"] = 3  # local north-east-down
    fdm["atmosphere/cosine-gust/X-velocity-ft_sec"] = north
    fdm["atmosphere/cosine-gust/Y-velocity-ft_sec"] = east
    fdm["atmosphere/cosine-gust/Z-velocity-ft_sec"] = 0.0
    fdm["atmosphere/cosine-gust/start"] = 1
