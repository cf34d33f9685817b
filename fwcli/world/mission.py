"""Missions: what to fly in a scene (altitude, airspeed, three flight paths, randomisation).

One loader checks everything up front, including geometry: a start or target inside an
obstacle, or outside the scene, is refused with a message that says what to move.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from fwcli.config import AIRSPEED_RANGE_MPS, Table, read_toml
from fwcli.errors import UserError
from fwcli.flight.wind import TURBULENCE, Wind
from fwcli.world.scene import Scene, load_scene, shipped_mission_dir, shipped_scene_dir

if TYPE_CHECKING:  # built only by the geometry check: a mission is read without loading FCL or Embree
    import numpy as np

    from fwcli.world.collision import CollisionWorld
    from fwcli.world.raycast import RayCaster

PATH_CHOICES = ("uniform", "cycle")
# A start or target closer than this to a surface cannot be flown out of or reached safely.
MIN_CLEARANCE_M = 10.0


@dataclass(frozen=True)
class MissionPath:
    name: str
    start_xy: tuple[float, float]
    heading_deg: float
    """CCW from +x (east)."""
    target_xy: tuple[float, float]
    expected: tuple[tuple[float, float], ...]
    """The expected path, a polyline from start to target."""
    altitude_m: float | None = None
    """This path's own flight altitude; None: the mission's."""

    @property
    def expected_array(self) -> np.ndarray:
        import numpy as np  # here: fwcli scene list reads missions without numpy

        return np.asarray(self.expected, dtype=np.float64)


@dataclass(frozen=True)
class Randomisation:
    start_offset_m: float = 10.0
    """The start is displaced uniformly within a disc of this radius."""
    heading_jitter_deg: float = 5.0
    """The initial heading is off by a uniform draw within +- this."""
    path: str = "uniform"
    """Which path an episode flies: 'uniform' (a seeded draw, as in the paper) or 'cycle'."""


@dataclass(frozen=True)
class Mission:
    name: str
    scene_ref: str
    altitude_m: float
    airspeed_mps: float
    goal_radius_m: float
    episodes: int
    seed: int
    paths: tuple[MissionPath, ...]
    randomisation: Randomisation = Randomisation()
    max_decisions: int = 60
    decision_period_s: float = 1.0
    waypoint_distance_m: float = 60.0
    """lambda: how far ahead an action's waypoint is placed."""
    wind: Wind = Wind()
    """Steady wind, turbulence and gust (``[wind]``); calm by default."""
    source: Path | None = None
    time_limit: str = "still-air"
    """How long an episode may fly (``fwcli.config.TIME_LIMITS``): 'still-air', ``max_decisions`` decision
    periods; 'ground-speed', that stretched by how much the steady wind slows the UAV along the
    path (``time_limit_s``), so that a mission flown into the wind keeps time for its distance."""

    def path(self, name: str) -> MissionPath:
        for p in self.paths:
            if p.name == name:
                return p
        raise KeyError(name)

    def altitude_of(self, path: MissionPath) -> float:
        """The altitude a path is flown at: its own, else the mission's."""
        return self.altitude_m if path.altitude_m is None else path.altitude_m

    def time_limit_s(self, path: MissionPath) -> float:
        """An episode's time limit on ``path``. With 'ground-speed', ``max_decisions`` periods times
        airspeed / ground speed along the line from start to target, where the steady wind's part
        across that line takes the crab (sqrt(V^2 - w_c^2)) and its part along it adds (a headwind
        takes away); never shorter than in still air, at most five times it. The same for every
        method; turbulence and gusts, unknown in advance, do not count."""
        limit = self.max_decisions * self.decision_period_s
        dx, dy = path.target_xy[0] - path.start_xy[0], path.target_xy[1] - path.start_xy[1]
        length = math.hypot(dx, dy)
        if self.time_limit == "still-air" or self.wind.speed_mps == 0 or length == 0:
            return limit
        we, wn = self.wind.velocity_en()
        along, across = (we * dx + wn * dy) / length, (we * dy - wn * dx) / length
        ground = math.sqrt(max(self.airspeed_mps ** 2 - across ** 2, 0.0)) + along
        return limit * min(max(self.airspeed_mps / max(ground, 1e-9), 1.0), 5.0)


def resolve_mission(ref: str | Path) -> Path:
    """A shipped mission by name (``city``) or a path to a mission TOML."""
    path = Path(ref)
    if path.suffix == "" and not path.exists():
        candidate = shipped_mission_dir() / f"{ref}.toml"
        if candidate.is_file():
            return candidate
        raise UserError(f"unknown mission '{ref}' (give a shipped scene name or a mission .toml)")
    if not path.is_file():
        raise UserError(f"{path}: no such mission file")
    return path


def own_mission(scene: Scene) -> Path:
    """The mission a scene flies when none is given: a shipped scene's own, else the
    ``NAME-mission.toml`` beside its file (what ``fwcli scene import`` writes); a scene of the
    user's without one is told, in one line, what to add."""
    shipped = shipped_mission_dir() / f"{scene.name}.toml"
    if scene.mesh_path.parent.resolve() == shipped_scene_dir().resolve() and shipped.is_file():
        return shipped
    beside = scene.mesh_path.parent / f"{scene.mesh_path.stem}-mission.toml"
    if beside.is_file():
        return beside
    raise UserError(f"scene '{scene.name}' ({scene.mesh_path}) has no mission: give --mission FILE, a mission TOML "
                    f"whose 'scene' key names it (docs/scenes.md), or put one beside it as {beside.name}")


def parse_mission(path: Path) -> Mission:
    """Parse and check a mission file's keys, types and units (no geometry yet)."""
    t = Table(read_toml(path), str(path))
    lo, hi = AIRSPEED_RANGE_MPS
    paths = []
    for pt in t.tables("paths"):
        expected = pt.points("expected", min_len=2)
        p = MissionPath(
            name=pt.string("name"),
            start_xy=pt.point("start"),
            heading_deg=pt.number("heading_deg", low=-360.0, high=360.0, unit="deg"),
            target_xy=pt.point("target"),
            expected=tuple(expected),
            altitude_m=pt.number("altitude_m", low=5.0, high=2000.0, unit="m") if pt.has("altitude_m") else None,
        )
        pt.finish()
        paths.append(p)
    names = [p.name for p in paths]
    if len(set(names)) != len(names):
        raise UserError(f"{path}: flight path names must be unique, got {names}")
    r = t.table("randomisation") if t.has("randomisation") else None
    if r is not None:
        rand = Randomisation(
            start_offset_m=r.number("start_offset_m", 10.0, low=0.0, high=200.0, unit="m"),
            heading_jitter_deg=r.number("heading_jitter_deg", 5.0, low=0.0, high=90.0, unit="deg"),
            path=r.string("path", "uniform"),
        )
        r.finish()
        if rand.path not in PATH_CHOICES:
            choices = ", ".join(PATH_CHOICES)
            raise UserError(f"{path} [randomisation]: 'path' must be one of {choices}, got '{rand.path}'")
    else:
        rand = Randomisation()
    mission = Mission(
        wind=parse_wind(t.table("wind"), str(path)) if t.has("wind") else Wind(),
        name=t.string("name", path.stem),
        scene_ref=t.string("scene"),
        altitude_m=t.number("altitude_m", low=5.0, high=2000.0, unit="m"),
        airspeed_mps=t.number("airspeed_mps", 30.0, low=lo, high=hi, unit="m/s"),
        goal_radius_m=t.number("goal_radius_m", 30.0, low=1.0, high=500.0, unit="m"),
        episodes=t.integer("episodes", 100, low=1, high=1_000_000),
        seed=t.integer("seed", 0, low=0),
        paths=tuple(paths),
        randomisation=rand,
        max_decisions=t.integer("max_decisions", 60, low=1, high=100_000),
        decision_period_s=t.number("decision_period_s", 1.0, low=0.05, high=10.0, unit="s"),
        waypoint_distance_m=t.number("waypoint_distance_m", 60.0, low=1.0, high=1000.0, unit="m"),
        source=path,
    )
    t.finish()
    return mission


def parse_wind(w: Table, where: str) -> Wind:
    """``[wind]``: speed_mps, from_deg (compass, where it blows from), turbulence, and a gust."""
    turbulence = w.string("turbulence", "none")
    if turbulence not in TURBULENCE:
        raise UserError(f"{where} [wind]: 'turbulence' must be one of {', '.join(TURBULENCE)}, got '{turbulence}'")
    wind = Wind(
        speed_mps=w.number("speed_mps", 0.0, low=0.0, high=20.0, unit="m/s"),
        from_deg=w.number("from_deg", 0.0, low=0.0, high=360.0, unit="deg"),
        turbulence=turbulence,
        gust_mps=w.number("gust_mps", 0.0, low=0.0, high=20.0, unit="m/s"),
        gust_from_deg=w.number("gust_from_deg", 0.0, low=0.0, high=360.0, unit="deg"),
        gust_at_s=w.number("gust_at_s", 5.0, low=0.0, high=3600.0, unit="s"),
        gust_ramp_s=w.number("gust_ramp_s", 1.0, low=0.1, high=60.0, unit="s"),
        gust_hold_s=w.number("gust_hold_s", 2.0, low=0.0, high=600.0, unit="s"),
    )
    w.finish()
    return wind


def scene_for(mission: Mission) -> Scene:
    """The scene a mission names: a shipped scene, or a path relative to the mission file."""
    ref = mission.scene_ref
    if mission.source is not None and (Path(ref).suffix or "/" in ref):
        candidate = (mission.source.parent / ref)
        if candidate.exists():
            return load_scene(candidate)
    return load_scene(ref)


def check_geometry(mission: Mission, scene: Scene, world: CollisionWorld | None = None,
                   caster: RayCaster | None = None) -> None:
    """Refuse starts and targets outside the scene or inside/against an obstacle. ``world``
    and ``caster``: the scene's collision and ray-cast set-ups, when they are built already."""
    import numpy as np

    from fwcli.world.collision import CollisionWorld
    from fwcli.world.raycast import RayCaster

    world = world or CollisionWorld(scene.mesh)
    caster = caster or RayCaster(scene.mesh)
    where = mission.source or mission.name
    for p in mission.paths:
        z = mission.altitude_of(p)
        for label, (x, y) in (("start", p.start_xy), ("target", p.target_xy)):
            if not scene.contains(x, y, z):
                raise UserError(
                    f"{where}: path '{p.name}' {label} ({x:g}, {y:g}) at {z:g} m is outside the scene "
                    f"bounds {scene.bounds_min}..{scene.bounds_max}; move it inside"
                )
            clearance = world.clearance((x, y, z), np.eye(3))
            inside = bool(caster.inside([(x, y, z)])[0])
            if inside or clearance < MIN_CLEARANCE_M:
                state = "inside an obstacle" if inside or clearance == 0.0 else f"only {clearance:.1f} m from a surface"
                raise UserError(
                    f"{where}: path '{p.name}' {label} ({x:g}, {y:g}) at {z:g} m is {state}; "
                    f"move it to where the clearance is at least {MIN_CLEARANCE_M:g} m"
                )


def load_mission(ref: str | Path, scene: Scene | None = None) -> tuple[Mission, Scene]:
    """Load, parse and geometrically check a mission; returns it with its scene."""
    mission = parse_mission(resolve_mission(ref))
    scene = scene or scene_for(mission)
    check_geometry(mission, scene)
    return mission, scene


def mission_toml(mission: Mission) -> str:
    """TOML text for a mission (what ``fwcli scene build`` writes)."""
    r = mission.randomisation
    out = [
        f'name = "{mission.name}"',
        f'scene = "{mission.scene_ref}"  # a shipped scene name, or a path relative to this file',
        f"altitude_m = {mission.altitude_m:g}",
        f"airspeed_mps = {mission.airspeed_mps:g}",
        f"goal_radius_m = {mission.goal_radius_m:g}",
        f"episodes = {mission.episodes}",
        f"seed = {mission.seed}",
        f"max_decisions = {mission.max_decisions}",
        f"decision_period_s = {mission.decision_period_s:g}",
        f"waypoint_distance_m = {mission.waypoint_distance_m:g}  # lambda: an action's waypoint distance",
        "",
        "[randomisation]",
        f"start_offset_m = {r.start_offset_m:g}  # start displaced uniformly within this radius",
        f"heading_jitter_deg = {r.heading_jitter_deg:g}  # initial heading off by up to +- this",
        f'path = "{r.path}"  # which path an episode flies: "uniform" (seeded draw) or "cycle"',
    ]
    w = mission.wind
    if not w.calm:
        out += [
            "",
            "[wind]  # JSBSim's atmosphere; directions are compass bearings the air comes from",
            f"speed_mps = {w.speed_mps:g}",
            f"from_deg = {w.from_deg:g}",
            f'turbulence = "{w.turbulence}"  # none, light, moderate or severe (MIL-F-8785C)',
            f"gust_mps = {w.gust_mps:g}  # one 1 - cos gust; 0: none",
            f"gust_from_deg = {w.gust_from_deg:g}",
            f"gust_at_s = {w.gust_at_s:g}",
            f"gust_ramp_s = {w.gust_ramp_s:g}",
            f"gust_hold_s = {w.gust_hold_s:g}",
        ]
    for p in mission.paths:
        pts = ", ".join(f"[{x:.1f}, {y:.1f}]" for x, y in p.expected)
        out += [
            "",
            "[[paths]]",
            f'name = "{p.name}"',
            f"start = [{p.start_xy[0]:.1f}, {p.start_xy[1]:.1f}]",
            f"heading_deg = {p.heading_deg:.2f}",
            f"target = [{p.target_xy[0]:.1f}, {p.target_xy[1]:.1f}]",
            f"expected = [{pts}]",
            *([] if p.altitude_m is None else [f"altitude_m = {p.altitude_m:g}  # this path's own altitude"]),
        ]
    return "\n".join(out) + "\n"

