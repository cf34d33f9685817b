"""Configuration: frozen dataclasses and the TOML loaders that validate them up front.

Every loader reports the first problem it finds as a ``UserError`` that names the file, the key
and what to change, so the CLI can print it as one line.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path
from typing import Any

from fwcli.errors import UserError


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file; a missing or malformed file is the user's to fix."""
    if not path.is_file():
        raise UserError(f"{path}: no such file")
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"{path}: not valid TOML ({exc})") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read ({exc})") from exc


class Table:
    """Typed, checked access to one TOML table; unknown keys are rejected by ``finish``."""

    def __init__(self, data: Mapping[str, Any], where: str):
        if not isinstance(data, Mapping):
            raise UserError(f"{where}: expected a table")
        self._data = data
        self._where = where
        self._used: set[str] = set()

    def _get(self, key: str, default: Any) -> Any:
        self._used.add(key)
        if key not in self._data:
            if default is _REQUIRED:
                raise UserError(f"{self._where}: missing key '{key}'")
            return default
        return self._data[key]

    def number(self, key: str, default: Any = None, *, low: float = -math.inf,
               high: float = math.inf, unit: str = "") -> float:
        value = self._get(key, _REQUIRED if default is None else default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UserError(f"{self._where}: '{key}' must be a number{_unit(unit)}, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise UserError(f"{self._where}: '{key}' must be finite, got {value}")
        if not low <= value <= high:
            raise UserError(f"{self._where}: '{key}' = {value:g} is outside {low:g}..{high:g}{_unit(unit)}")
        return value

    def integer(self, key: str, default: Any = None, *, low: int = 0, high: int = 2**31) -> int:
        value = self._get(key, _REQUIRED if default is None else default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise UserError(f"{self._where}: '{key}' must be a whole number, got {value!r}")
        if not low <= value <= high:
            raise UserError(f"{self._where}: '{key}' = {value} is outside {low}..{high}")
        return value

    def string(self, key: str, default: Any = None) -> str:
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, str):
            raise UserError(f"{self._where}: '{key}' must be a string, got {value!r}")
        return value

    def point(self, key: str, default: Any = None, *, dims: int = 2) -> tuple[float, ...]:
        value = self._get(key, _REQUIRED if default is None else default)
        return _point(value, f"{self._where}: '{key}'", dims)

    def points(self, key: str, default: Any = None, *, dims: int = 2, min_len: int = 1) -> list[tuple[float, ...]]:
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, list) or len(value) < min_len:
            raise UserError(f"{self._where}: '{key}' must be a list of at least {min_len} [x, y] points")
        return [_point(v, f"{self._where}: '{key}'[{i}]", dims) for i, v in enumerate(value)]

    def table(self, key: str) -> Table:
        value = self._get(key, _REQUIRED)
        return Table(value, f"{self._where} [{key}]")

    def tables(self, key: str) -> list[Table]:
        value = self._get(key, _REQUIRED)
        if not isinstance(value, list) or not value:
            raise UserError(f"{self._where}: '{key}' must be a non-empty array of tables ([[{key}]])")
        return [Table(v, f"{self._where} [[{key}]] #{i + 1}") for i, v in enumerate(value)]

    def has(self, key: str) -> bool:
        return key in self._data

    def raw(self) -> dict:
        """Every key as it is, unchecked (a record, such as an imported scene's [source])."""
        self._used.update(self._data)
        return dict(self._data)

    def finish(self) -> None:
        unknown = sorted(set(self._data) - self._used)
        if unknown:
            raise UserError(f"{self._where}: unknown key(s) {', '.join(unknown)}; check the spelling")


_REQUIRED = object()


def check_output_dir(path: Path, what: str = "output directory") -> None:
    """Refuse, before any work, a path that cannot become a directory: a broken symlink, an
    existing file, or a file where one of its parent folders should be."""
    if path.is_symlink() and not path.exists():
        raise UserError(f"{what} {path} is a broken symlink (to {path.readlink()})")
    for p in (path, *path.parents):
        if p.exists():
            if not p.is_dir():
                where = "exists and is not a directory" if p == path else f"cannot be made: {p} is a file"
                raise UserError(f"{what} {path} {where}")
            if not os.access(p, os.W_OK | os.X_OK):
                raise UserError(f"{what} {path} cannot be written: no write permission in {p}")
            return


_claimed: dict[Path, int] = {}  # directory -> the open descriptor this process holds it by


def claim_output_dir(path: Path, what: str = "output directory") -> None:
    """Make ``path`` this process's to write until it ends: ``check_output_dir``, then an OS lock
    on the directory itself (released by the OS however the process ends, so a killed writer
    never leaves it stale, and no file is left behind). A directory another process holds is
    refused in one line, before anything is written. Claiming it twice in one process is a no-op."""
    check_output_dir(path, what)
    key = path.resolve()
    if key in _claimed:
        return
    path.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # Windows: no flock; one writer is then the user's to keep
        return
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise UserError(f"{what} {path} is being written by another fwcli process; wait for it to end, "
                        "or pick another directory") from None
    _claimed[key] = fd


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def _point(value: Any, where: str, dims: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != dims:
        raise UserError(f"{where} must be a list of {dims} numbers, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise UserError(f"{where} must hold finite numbers, got {value!r}")
        out.append(float(v))
    return tuple(out)


# --- flight plans (fwcli fly) -------------------------------------------------------------

AIRSPEED_RANGE_MPS = (12.0, 32.0)
"""The X8's envelope in our model: it stalls below 12 m/s; above ~32 m/s Gryte's thrust law
cannot hold level flight. Flight plans, missions and the aircraft all check against this."""
TIME_LIMITS = ("still-air", "ground-speed")
"""How long an episode may fly (``Mission.time_limit``; ``--set time_limit=...``)."""

GUIDANCE_PERIOD_MS = 50.0
"""The autopilot's guidance period (20 Hz): a decision latency is flown in whole periods of it."""


@dataclass(frozen=True)
class FlightPlan:
    """A flight with no obstacles: start, waypoints and the holds the autopilot keeps."""

    waypoints: tuple[tuple[float, float], ...]
    start_xy: tuple[float, float] = (0.0, 0.0)
    heading_deg: float | None = None
    """Initial heading, CCW from +x (east); None: towards the first waypoint."""
    altitude_m: float = 100.0
    airspeed_mps: float = 30.0
    capture_radius_m: float = 30.0
    max_time_s: float | None = None
    """None: three times the route length at the airspeed, plus a minute."""

    def __post_init__(self) -> None:
        if not self.waypoints:
            raise UserError("a flight plan needs at least one waypoint")
        values = [*self.start_xy, self.altitude_m, self.airspeed_mps, self.capture_radius_m]
        values += [c for w in self.waypoints for c in w]
        if not all(math.isfinite(v) for v in values):
            raise UserError("waypoints, start, altitude and airspeed must be finite numbers")
        lo, hi = AIRSPEED_RANGE_MPS
        if not lo <= self.airspeed_mps <= hi:
            raise UserError(f"airspeed {self.airspeed_mps:g} m/s is outside the X8's {lo:g}..{hi:g} m/s")
        if not 5.0 <= self.altitude_m <= 5000.0:
            raise UserError(f"altitude {self.altitude_m:g} m is outside 5..5000 m")
        if self.capture_radius_m <= 0:
            raise UserError("capture radius must be positive")

    @property
    def route_length_m(self) -> float:
        pts = [self.start_xy, *self.waypoints]
        return sum(math.dist(a, b) for a, b in pairwise(pts))

    @property
    def initial_heading_rad(self) -> float:
        if self.heading_deg is not None:
            return math.radians(self.heading_deg)
        (sx, sy), (wx, wy) = self.start_xy, self.waypoints[0]
        return math.atan2(wy - sy, wx - sx)

    @property
    def time_limit_s(self) -> float:
        if self.max_time_s is not None:
            return self.max_time_s
        return 3.0 * self.route_length_m / self.airspeed_mps + 60.0


def parse_waypoints(text: str) -> tuple[tuple[float, float], ...]:
    """Parse ``"x,y;x,y;..."`` into points; anything else is a UserError naming the bad part."""
    points = []
    for i, part in enumerate(p for p in text.split(";") if p.strip()):
        fields = part.split(",")
        if len(fields) != 2:
            raise UserError(f"waypoint {i + 1} '{part.strip()}': expected 'x,y'")
        try:
            x, y = (float(f) for f in fields)
        except ValueError:
            raise UserError(f"waypoint {i + 1} '{part.strip()}': not numbers") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise UserError(f"waypoint {i + 1} '{part.strip()}': coordinates must be finite")
        points.append((x, y))
    if not points:
        raise UserError("no waypoints given: use --waypoints 'x,y;x,y' or --plan FILE")
    return tuple(points)


def load_flight_plan(path: Path) -> FlightPlan:
    """Read a flight plan TOML (see docs/flight.md for the keys)."""
    t = Table(read_toml(path), str(path))
    plan = FlightPlan(
        waypoints=tuple(t.points("waypoints")),
        start_xy=t.point("start", [0.0, 0.0]),
        heading_deg=t.number("heading_deg", low=-360.0, high=360.0, unit="deg") if t.has("heading_deg") else None,
        altitude_m=t.number("altitude_m", 100.0, low=5.0, high=5000.0, unit="m"),
        airspeed_mps=t.number("airspeed_mps", 30.0, low=AIRSPEED_RANGE_MPS[0],
                              high=AIRSPEED_RANGE_MPS[1], unit="m/s"),
        capture_radius_m=t.number("capture_radius_m", 30.0, low=1.0, high=1000.0, unit="m"),
        max_time_s=t.number("max_time_s", low=1.0, high=36000.0, unit="s") if t.has("max_time_s") else None,
    )
    t.finish()
    return plan
