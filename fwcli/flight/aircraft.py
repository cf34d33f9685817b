"""The Skywalker X8 in JSBSim, placed in the scene frame (x east, y north, z up, metres).

JSBSim works on a round earth in geodetic coordinates; a scene is small (a few km), so a
flat-earth tangent plane at the scene's geodetic reference maps between the two. The WGS-84
meridian and prime-vertical radii at the reference latitude keep that mapping within a few
centimetres per kilometre.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from importlib import resources

from fwcli.config import AIRSPEED_RANGE_MPS
from fwcli.errors import SimError
from fwcli.flight.autopilot import Autopilot, AutopilotGains, psi_to_heading
from fwcli.flight.wind import Wind, settle_in_wind, start_gust, start_turbulence

FT = 0.3048
_WGS84_A = 6378137.0
_WGS84_E2 = 6.69437999014e-3


def aircraft_root() -> str:
    """Absolute path of the packaged JSBSim tree (aircraft/, engine/, systems/)."""
    return str(resources.files("fwcli.flight") / "data")


@dataclass(frozen=True)
class GeoReference:
    """Geodetic anchor of a scene: its origin's latitude, longitude and ground elevation."""

    lat_deg: float = 47.0
    lon_deg: float = 8.0
    ground_elevation_m: float = 0.0

    def __post_init__(self) -> None:
        if not -80.0 <= self.lat_deg <= 80.0:
            raise ValueError(f"lat_deg must be within +-80 (flat-earth mapping), got {self.lat_deg}")
        if not -180.0 <= self.lon_deg <= 180.0:
            raise ValueError(f"lon_deg must be within +-180, got {self.lon_deg}")

    @property
    def metres_per_rad(self) -> tuple[float, float]:
        """(metres per radian of latitude, metres per radian of longitude) at the reference."""
        s = math.sin(math.radians(self.lat_deg))
        w = 1.0 - _WGS84_E2 * s * s
        meridian = _WGS84_A * (1.0 - _WGS84_E2) / w**1.5
        prime = _WGS84_A / math.sqrt(w)
        return meridian, prime * math.cos(math.radians(self.lat_deg))

    def to_geodetic(self, x_m: float, y_m: float, z_m: float) -> tuple[float, float, float]:
        """Scene point -> (lat_deg, lon_deg, height above sea level in m)."""
        m_lat, m_lon = self.metres_per_rad
        return (
            self.lat_deg + math.degrees(y_m / m_lat),
            self.lon_deg + math.degrees(x_m / m_lon),
            z_m + self.ground_elevation_m,
        )

    def to_scene(self, lat_deg: float, lon_deg: float, h_sl_m: float) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, height above sea level) -> scene point."""
        m_lat, m_lon = self.metres_per_rad
        return (
            math.radians(lon_deg - self.lon_deg) * m_lon,
            math.radians(lat_deg - self.lat_deg) * m_lat,
            h_sl_m - self.ground_elevation_m,
        )


@dataclass(frozen=True)
class Rates:
    """Loop rates. The guidance and decision periods must be whole numbers of physics steps."""

    physics_hz: int = 120
    guidance_hz: int = 20
    decision_period_s: float = 1.0

    def __post_init__(self) -> None:
        if self.physics_hz <= 0 or self.guidance_hz <= 0 or self.decision_period_s <= 0:
            raise ValueError("physics_hz, guidance_hz and decision_period_s must be positive")
        if self.physics_hz % self.guidance_hz:
            raise ValueError(f"guidance_hz {self.guidance_hz} must divide physics_hz {self.physics_hz}")
        steps = self.decision_period_s * self.physics_hz
        if abs(steps - round(steps)) > 1e-9 or round(steps) % self.steps_per_guidance:
            raise ValueError(
                f"decision_period_s {self.decision_period_s} must be a whole number of guidance "
                f"periods (1/{self.guidance_hz} s)"
            )

    @property
    def dt_s(self) -> float:
        return 1.0 / self.physics_hz

    @property
    def steps_per_guidance(self) -> int:
        return self.physics_hz // self.guidance_hz

    @property
    def steps_per_decision(self) -> int:
        return round(self.decision_period_s * self.physics_hz)


@dataclass(frozen=True)
class FlightState:
    """The X8's state in the scene frame. Angles in rad; heading and course CCW from +x."""

    t_s: float
    x_m: float
    y_m: float
    z_m: float
    v_east_mps: float
    v_north_mps: float
    v_up_mps: float
    roll_rad: float
    pitch_rad: float
    heading_rad: float
    p_rad_s: float
    q_rad_s: float
    r_rad_s: float
    airspeed_mps: float
    course_rad: float
    alpha_rad: float
    throttle: float

    @property
    def position(self) -> tuple[float, float, float]:
        return (self.x_m, self.y_m, self.z_m)


# Property names read into a FlightState, in field order after t_s and position.
_STATE_PROPS = (
    "velocities/v-east-fps",
    "velocities/v-north-fps",
    "velocities/v-down-fps",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "attitude/psi-rad",
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
    "velocities/vt-fps",
    "flight-path/psi-gt-rad",
    "aero/alpha-rad",
    "fcs/throttle-total-norm",
)

# Beyond these the airframe model is meaningless (linear aero, no stall): call it divergence.
_MAX_AIRSPEED_MPS = 60.0
_MIN_AIRSPEED_MPS = 8.0
_MAX_ALPHA_RAD = math.radians(30.0)


class X8:
    """One Skywalker X8, trimmed in level flight and flown by its autopilot.

    Parameters
    ----------
    x_m, y_m, z_m : start position in the scene frame (z above the scene's ground reference)
    heading_rad : initial heading, CCW from +x (east)
    airspeed_mps : trim airspeed; the autopilot then holds it
    wind : steady wind, turbulence and gust (``fwcli.flight.wind``); calm by default
    seed : the turbulence's random seed (a function of the episode, for determinism)
    """

    def __init__(
        self,
        x_m: float,
        y_m: float,
        z_m: float,
        heading_rad: float,
        airspeed_mps: float = 30.0,
        geo: GeoReference = GeoReference(),
        rates: Rates = Rates(),
        gains: AutopilotGains = AutopilotGains(),
        wind: Wind = Wind(),
        seed: int = 0,
    ):
        if not all(math.isfinite(v) for v in (x_m, y_m, z_m, heading_rad, airspeed_mps)):
            raise ValueError("start position, heading and airspeed must be finite")
        lo, hi = AIRSPEED_RANGE_MPS
        if not lo <= airspeed_mps <= hi:
            raise ValueError(f"airspeed_mps must be within {lo:g}..{hi:g} m/s for the X8, got {airspeed_mps}")
        self.geo = geo
        self.rates = rates
        # JSBSim prints a banner on stdout unless JSBSIM_DEBUG says otherwise; stdout is ours.
        os.environ.setdefault("JSBSIM_DEBUG", "0")
        import jsbsim  # here: scenes and missions read GeoReference without JSBSim (and numpy)

        self._fdm = fdm = jsbsim.FGFDMExec(root_dir=aircraft_root())
        fdm.set_debug_level(0)
        if not fdm.load_model("x8"):
            raise RuntimeError("JSBSim could not load the packaged X8 model")
        lat, lon, h = geo.to_geodetic(x_m, y_m, z_m)
        fdm["ic/lat-geod-deg"] = lat
        fdm["ic/long-gc-deg"] = lon
        fdm["ic/h-sl-ft"] = h / FT
        fdm["ic/vt-fps"] = airspeed_mps / FT
        fdm["ic/psi-true-deg"] = math.degrees(math.pi / 2.0 - heading_rad)
        fdm["ic/gamma-deg"] = 0.0
        fdm.set_dt(rates.dt_s)
        fdm["propulsion/set-running"] = -1
        fdm.run_ic()
        try:
            fdm.do_trim(1)
        except jsbsim.TrimFailureError as exc:
            raise SimError(f"X8 could not trim at {airspeed_mps} m/s") from exc
        self.trim = {
            "alpha_rad": fdm["aero/alpha-rad"],
            "throttle": fdm["fcs/throttle-cmd-norm"],
            "pitch_trim": fdm["fcs/pitch-trim-cmd-norm"],
            "elevator_rad": fdm["fcs/elevator-pos-rad"],
        }
        if wind.speed_mps > 0:
            settle_in_wind(fdm, wind)
        start_turbulence(fdm, wind, seed)
        self.wind = wind
        self._gust_step = round(wind.gust_at_s * rates.physics_hz) if wind.gust_mps > 0 else -1
        self.autopilot = Autopilot(fdm, gains, geo.ground_elevation_m)
        self.autopilot.engage(heading_rad, z_m, airspeed_mps)

        pm = fdm.get_property_manager()
        self._lat = pm.get_node("position/lat-geod-deg")
        self._lon = pm.get_node("position/long-gc-deg")
        self._h = pm.get_node("position/h-sl-meters")
        self._state_nodes = [pm.get_node(p) for p in _STATE_PROPS]
        m_lat, m_lon = geo.metres_per_rad
        self._k_lat = math.radians(1.0) * m_lat
        self._k_lon = math.radians(1.0) * m_lon
        self._run = fdm.run
        self.steps = 0

    def step(self) -> None:
        """Advance one physics step. NaN and divergence are caught by ``state()``."""
        if self.steps == self._gust_step:
            start_gust(self._fdm, self.wind)
        self._run()
        self.steps += 1

    def position(self) -> tuple[float, float, float]:
        """Scene position, metres (three property reads, no allocation of a full state)."""
        return (
            (self._lon.get_double_value() - self.geo.lon_deg) * self._k_lon,
            (self._lat.get_double_value() - self.geo.lat_deg) * self._k_lat,
            self._h.get_double_value() - self.geo.ground_elevation_m,
        )

    def state(self) -> FlightState:
        """The full state; raises SimError when the flight has diverged."""
        x, y, z = self.position()
        values = [n.get_double_value() for n in self._state_nodes]
        ve, vn, vd, phi, theta, psi, p, q, r, vt, psi_gt, alpha, thr = values
        airspeed = vt * FT
        # One finite sum stands for all: NaN and inf propagate through addition.
        if not math.isfinite(x + y + z + sum(values)):
            raise SimError(f"non-finite state after {self.steps} steps")
        if not _MIN_AIRSPEED_MPS <= airspeed <= _MAX_AIRSPEED_MPS or abs(alpha) > _MAX_ALPHA_RAD:
            raise SimError(
                f"flight diverged after {self.steps} steps: airspeed {airspeed:.1f} m/s, "
                f"alpha {math.degrees(alpha):.1f} deg"
            )
        return FlightState(
            t_s=self.steps * self.rates.dt_s,
            x_m=x,
            y_m=y,
            z_m=z,
            v_east_mps=ve * FT,
            v_north_mps=vn * FT,
            v_up_mps=-vd * FT,
            roll_rad=phi,
            pitch_rad=theta,
            heading_rad=psi_to_heading(psi),
            p_rad_s=p,
            q_rad_s=q,
            r_rad_s=r,
            airspeed_mps=airspeed,
            course_rad=psi_to_heading(psi_gt),
            alpha_rad=alpha,
            throttle=thr,
        )
