"""Randomised worlds for training: every kind of scene with its parameters drawn from a seed,
and one mission each.

Kinds: the paper's three (city, line-cruising, valley) with their generators' parameters drawn
within flyable limits and one of their lanes flown at a drawn altitude (and the hard tier's
three, ``city-hard`` etc., at a drawn difficulty); ``open`` (ground alone,
flat or rolling) and ``field`` (pillars, boxes, walls with a gap, hills, poles with a cable, at a
drawn density) with the whole mission drawn: altitude 20-120 m above the start's ground, any
start heading, the target 600-1500 m away at up to +-120 deg off it, and the scene's bounds
2.5 R beyond start and target. Whether a world is flyable is not decided here: the expert
flies it (``fwcli.learning.worlds``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from fwcli.config import GUIDANCE_PERIOD_MS
from fwcli.flight.wind import TURBULENCE
from fwcli.world import geometry as geo
from fwcli.world import held_out, rough
from fwcli.world.build import GEO, BuiltScene, base_kind, mission_from, write_world
from fwcli.world.drawn import ALTITUDE_DRAWS, DrawnMission
from fwcli.world.generators import (
    TURN_RADIUS_M,
    GeneratedScene,
    city,
    hard_city,
    hard_line_cruising,
    line_cruising,
    valley,
)
from fwcli.world.generators.base import finish_mesh, polyline
from fwcli.world.generators.city import jog_length_m
from fwcli.world.held_out import HELD_OUT_AGL_M
from fwcli.world.mission import Mission, MissionPath
from fwcli.world.rough import LOW_AGL_M
from fwcli.world.scene import Scene

BASE_KINDS = ("city", "line-cruising", "valley", "open", "field")
"""What ``--worlds stream`` trains on."""
HARD_KINDS = ("city-hard", "line-cruising-hard", "valley-hard")
"""The hard tier's generators at a drawn difficulty and layout: ``--worlds stream-hard`` adds them."""
STREAM_KINDS = BASE_KINDS + HARD_KINDS
ROUGH_KINDS = ("terrain", "clutter")
"""Procedural terrain flown low and clutter composed on it (``fwcli.world.rough``):
``--worlds stream-wide`` adds them to the stream's."""
HELD_OUT_KINDS = ("canyons", "arches", "aerostats")
"""Never trained on nor chosen on, by rule (``fwcli.learning.worlds`` enforces it): fresh worlds
of them measure a policy on kinds unlike any it learned from (``fwcli.world.held_out``)."""
ALL_KINDS = STREAM_KINDS + ROUGH_KINDS + HELD_OUT_KINDS
DRAWN_ONLY_KINDS = ("field", *ROUGH_KINDS, *HELD_OUT_KINDS)
"""Kinds with no fixed generator of their own: a world of them is always a drawn one."""
ALTITUDE_AGL_M = (20.0, 120.0)
"""The open and field worlds' height above the start's ground (drawn by ``ALTITUDE_DRAWS``)."""
# Flight levels the paper kinds' lanes are flyable at (below roofs and rims, above the ground).
PAPER_ALTITUDES_M = {"city": (25.0, 60.0), "line-cruising": (25.0, 60.0), "valley": (30.0, 80.0),
                     # above the low lines' cables, the sills and a hard city's low roofs
                     "city-hard": (30.0, 50.0), "line-cruising-hard": (35.0, 55.0), "valley-hard": (40.0, 70.0)}
HARD_DIFFICULTY = (0.3, 1.0)


@dataclass(frozen=True)
class StreamWorld:
    kind: str
    seed: int
    scene: Scene
    mission: Mission
    params: dict[str, Any]
    """What was drawn (for the log and for a user rebuilding the world)."""


def stream_world(kind: str, seed: int, altitudes: str = "uniform") -> StreamWorld:
    """The world of ``kind`` and ``seed`` (a pure function of the two, and of ``altitudes``, one of
    ``ALTITUDE_DRAWS``, for the open and field kinds: their world is named ``...-log`` so; the
    rough kinds draw their height log-uniform always, the held-out kinds uniform)."""
    if kind not in ALL_KINDS:
        raise ValueError(f"unknown stream kind '{kind}' (choose from {', '.join(ALL_KINDS)})")
    if altitudes not in ALTITUDE_DRAWS:
        raise ValueError(f"altitudes must be one of {', '.join(ALTITUDE_DRAWS)}, got '{altitudes}'")
    name = f"stream-{kind}-s{seed}"
    rng = np.random.default_rng([seed, ALL_KINDS.index(kind), 14])
    if kind in PAPER_ALTITUDES_M:
        gen, params = _paper_kind(kind, seed, rng)
        path = gen.paths[int(rng.integers(len(gen.paths)))]
        altitude = float(np.round(rng.uniform(*PAPER_ALTITUDES_M[kind]), 1))
        params = {**params, "path": path.name, "altitude_m": altitude}
        gen = replace(gen, paths=(replace(path, altitude_m=None),), altitude_m=altitude)
    elif kind in ROUGH_KINDS + HELD_OUT_KINDS:
        gen, params = _composed_world(kind, seed, rng)
    else:
        gen, params = _drawn_mission_world(kind, seed, rng, altitudes)
        name += "-log" if altitudes == "log" else ""
    scene = Scene(name=name, mesh=gen.mesh, bounds_min=gen.bounds_min, bounds_max=gen.bounds_max,
                  geo=GEO[base_kind(kind)], mesh_path=Path(f"<generated {name}>"),
                  meta={"generator": f"stream:{kind}", "seed": seed, **params})
    mission = mission_from(gen, name, name)
    # Time enough for twice the expected path (the default 60 s is sized for the paper's lanes).
    length = float(geo.arc_length(gen.paths[0].expected)[-1])
    mission = replace(mission, episodes=1, max_decisions=max(mission.max_decisions, math.ceil(2 * length / 30.0)))
    return StreamWorld(kind, seed, scene, mission, params)


WIND_DRAWS = ("speed", "vector")


@dataclass(frozen=True)
class DrawnAir:
    """The most a training world's air may do: a steady wind up to ``wind_mps`` from any
    direction, turbulence up to ``turbulence`` (each severity up to it equally likely), and in
    half the worlds one 1 - cos gust of up to ``gust_mps`` from any direction, 2-20 s in. With
    it, the decision latency the world's episodes fly with: a whole number of guidance periods
    up to ``latency_ms``, each equally likely (what a real airframe's camera-to-servo path adds).
    ``wind_draw``: the steady wind's speed uniform in [0, ``wind_mps``] ('speed'), or the wind
    vector uniform over the disc of that radius ('vector': the speed's density grows with it, so
    a wind above 2/3 of the most comes in 56 % of the worlds, not 33 %)."""

    wind_mps: float = 0.0
    turbulence: str = "none"
    gust_mps: float = 0.0
    latency_ms: float = 0.0
    wind_draw: str = "speed"

    def __post_init__(self) -> None:
        if self.wind_draw not in WIND_DRAWS:
            raise ValueError(f"wind_draw must be one of {', '.join(WIND_DRAWS)}, got {self.wind_draw!r}")

    @property
    def calm(self) -> bool:
        return self.wind_mps <= 0 and self.turbulence == "none" and self.gust_mps <= 0 and self.latency_ms <= 0

    def record(self) -> dict:
        """The manifest's ``air``."""
        return {"wind_mps_max": self.wind_mps, "turbulence_max": self.turbulence,
                **({"gust_mps_max": self.gust_mps} if self.gust_mps > 0 else {}),
                **({"latency_ms_max": self.latency_ms} if self.latency_ms > 0 else {}),
                **({"wind_draw": self.wind_draw} if self.wind_draw != "speed" else {})}


CALM = DrawnAir()


def windy(world: StreamWorld, air: DrawnAir) -> StreamWorld:
    """``world`` in air drawn within ``air`` (``DrawnAir``), a function of the world's kind and
    seed: a policy trained in calm air never saw its camera look off its track."""
    if air.calm:
        return world
    rng = np.random.default_rng([world.seed, ALL_KINDS.index(world.kind), 0x77])
    # One draw either way, so that the draws after it stay the same.
    speed = rng.uniform(0.0, air.wind_mps) if air.wind_draw == "speed" else air.wind_mps * math.sqrt(rng.uniform())
    speed, from_deg = float(np.round(speed, 2)), float(np.round(rng.uniform(0.0, 360.0), 1))
    severities = list(TURBULENCE)[:list(TURBULENCE).index(air.turbulence) + 1]
    turbulence = severities[int(rng.integers(len(severities)))]
    wind = replace(world.mission.wind, speed_mps=speed, from_deg=from_deg, turbulence=turbulence)
    params = {**world.params, "wind_mps": speed, "wind_from_deg": from_deg, "turbulence": turbulence}
    if air.gust_mps > 0 and rng.uniform() < 0.5:  # drawn after the rest: the air without gusts stays as it was
        gust = {"gust_mps": float(np.round(rng.uniform(0.0, air.gust_mps), 2)),
                "gust_from_deg": float(np.round(rng.uniform(0.0, 360.0), 1)),
                "gust_at_s": float(np.round(rng.uniform(2.0, 20.0), 1))}
        wind, params = replace(wind, **gust), {**params, **gust}
    if air.latency_ms > 0:
        params["latency_ms"] = GUIDANCE_PERIOD_MS * int(rng.integers(int(air.latency_ms // GUIDANCE_PERIOD_MS) + 1))
    return replace(world, mission=replace(world.mission, wind=wind), params=params)


def _paper_kind(kind: str, seed: int, rng: np.random.Generator) -> tuple[GeneratedScene, dict]:
    if kind in HARD_KINDS:
        return _hard_kind(kind, seed, rng)
    if kind == "city":
        p = {"towers": tuple(int(n) for n in rng.integers(0, 4, 3)), "tall_fraction": float(rng.uniform(0.5, 0.95)),
             "tower_height_m": (float(rng.uniform(45, 80)), float(rng.uniform(90, 150)))}
        return city(seed, **p), p
    if kind == "line-cruising":
        p = {"obstacles": tuple(int(n) for n in rng.integers(0, 4, 3)),
             "sag_m": (float(rng.uniform(3, 8)), float(rng.uniform(9, 16))),
             "pylon_gap_m": (float(rng.uniform(120, 180)), float(rng.uniform(200, 320))),
             "pole_height_m": float(rng.uniform(45, 90))}
        return line_cruising(seed, **p), p
    # A bend's radius is lambda^2 / (4 pi^2 A): keep it >= 1.15 R whatever the draw.
    wavelength = float(rng.uniform(600, 800))
    a_max = wavelength**2 / (4 * math.pi**2 * 1.15 * TURN_RADIUS_M)
    p = {"wavelength_m": wavelength, "amplitude_m": float(rng.uniform(0.5 * a_max, a_max)),
         "pillar_height_m": (float(rng.uniform(85, 100)), float(rng.uniform(100, 130)))}
    return valley(seed, **p), p


def _hard_kind(kind: str, seed: int, rng: np.random.Generator) -> tuple[GeneratedScene, dict]:
    """The hard tier's generators at a drawn difficulty; the city's jogs and blocks where drawn
    (the shipped hard city's stand where a policy could learn them by the target's distance)."""
    p: dict[str, Any] = {"difficulty": round(float(rng.uniform(*HARD_DIFFICULTY)), 3)}
    if kind == "city-hard":
        jog = jog_length_m(200.0)
        early = float(rng.uniform(60.0, 180.0))
        p.update(early_m=round(early, 1), late_m=round(float(rng.uniform(early + jog + 60.0, 980.0 - jog - 60.0)), 1),
                 see_m=round(float(rng.uniform(150.0, 200.0)), 1))
        return hard_city(seed, **p), p
    if kind == "line-cruising-hard":
        return hard_line_cruising(seed, **p), p
    return valley(seed, **p), p


# -- open and field: the mission first, then the world around it --------------------------------


def _ground_fn(rng: np.random.Generator, rolling: bool):
    """Flat, or rolling within +-4 m; hills are added by the field generator."""
    if not rolling:
        return lambda x, y: np.zeros(np.broadcast(x, y).shape)
    k = rng.uniform(1 / 200, 1 / 60, 2)
    ph = rng.uniform(0, 2 * math.pi, 2)
    return lambda x, y: 2.0 * (np.sin(k[0] * x + ph[0]) + np.cos(k[1] * y + ph[1]))


def _drawn_mission_world(kind: str, seed: int, rng: np.random.Generator,
                         altitudes: str) -> tuple[GeneratedScene, dict]:
    m = DrawnMission.draw(rng, ALTITUDE_AGL_M, altitudes)
    rolling = bool(rng.random() < 0.5)
    ground = _ground_fn(rng, rolling)
    params: dict[str, Any] = {**m.record(), "rolling": rolling}
    altitude = float(np.round(ground(0.0, 0.0) + m.agl_m, 1))
    parts: list[trimesh.Trimesh] = []
    if kind == "field":
        ground, parts, counts = _field_obstacles(rng, ground, m, altitude)
        params.update(counts)
    xs, ys = m.grid(10.0)
    gx, gy = np.meshgrid(xs, ys)
    parts.insert(0, geo.heightfield(xs, ys, ground(gx, gy)))
    return _drawn_scene(kind, seed, m, parts, altitude), params


def _composed_world(kind: str, seed: int, rng: np.random.Generator) -> tuple[GeneratedScene, dict]:
    """A rough or held-out kind's world: the mission drawn, then the scene made round it."""
    m = DrawnMission.draw(rng, LOW_AGL_M if kind in ROUGH_KINDS else HELD_OUT_AGL_M,
                          "log" if kind in ROUGH_KINDS else "uniform")
    expected = None
    if kind == "canyons":
        parts, altitude, params, expected = held_out.canyons_world(rng, m)
        params = {**m.record(), "altitude_agl_m": round(altitude, 1), **params}
    else:
        make = {"terrain": rough.terrain_world, "clutter": rough.clutter_world,
                "arches": held_out.arches_world, "aerostats": held_out.aerostats_world}[kind]
        parts, altitude, params = make(rng, m)
        params = {**m.record(), **params}
    return _drawn_scene(kind, seed, m, parts, float(np.round(altitude, 1)), expected), params


def _drawn_scene(kind: str, seed: int, m: DrawnMission, parts: list[trimesh.Trimesh], altitude: float,
                expected: np.ndarray | None = None) -> GeneratedScene:
    """The scene of a drawn mission: ``parts`` (the ground first), one path 'drawn' flown at
    ``altitude`` (its expected track the turn-then-straight one unless given)."""
    expected = geo.resample(m.expected() if expected is None else expected, 10.0)
    path = MissionPath("drawn", (0.0, 0.0), math.degrees(m.heading), (float(m.target[0]), float(m.target[1])),
                       polyline(expected))
    return GeneratedScene(
        name=kind, generator=f"stream:{kind}", seed=seed, mesh=finish_mesh(parts),
        bounds_min=(float(m.lo[0]), float(m.lo[1]), -20.0),
        bounds_max=(float(m.hi[0]), float(m.hi[1]), altitude + 250.0),
        altitude_m=altitude, paths=(path,), description=f"stream world of kind {kind}")


def _field_obstacles(rng: np.random.Generator, ground, m: DrawnMission, altitude: float):
    """Obstacles of mixed shapes, half of them near the straight line from start to target."""
    area_km2 = float(np.prod(m.hi - m.lo)) / 1e6
    n = int(rng.poisson(rng.uniform(15, 70) * area_km2))
    across, clear_of_ends = m.across(), m.clear_of_ends
    hills: list[tuple[float, float, float, float]] = []
    parts: list[trimesh.Trimesh] = []
    counts = dict.fromkeys(("pillars", "boxes", "walls", "hills", "cables"), 0)

    for _ in range(n):
        kind = rng.choice(["pillars", "boxes", "walls", "hills", "cables"], p=[0.3, 0.3, 0.12, 0.13, 0.15])
        p = m.spot(rng)
        yaw = float(rng.uniform(0, math.pi))
        if kind == "hills":
            sigma = float(rng.uniform(30, 90))
            if not clear_of_ends(p, 2.5 * sigma):
                continue
            hills.append((float(p[0]), float(p[1]), sigma, float(rng.uniform(0.6, 1.5) * altitude)))
        elif kind == "pillars":
            r = float(rng.uniform(3, 12))
            if not clear_of_ends(p, r):
                continue
            h0 = float(ground(*p))
            top = altitude + rng.uniform(10, 80)
            parts.append(trimesh.creation.cylinder(radius=r, segment=[(*p, h0 - 2), (*p, top)], sections=12))
        elif kind == "boxes":
            size = rng.uniform(10, 60, 2)
            if not clear_of_ends(p, float(np.hypot(*size)) / 2):
                continue
            h0 = float(ground(*p))
            top = altitude + float(rng.uniform(-15, 60))  # some below flight level: seen, flown over
            parts.append(geo.box((p[0], p[1], (h0 - 2 + top) / 2), (size[0], size[1], top - h0 + 2), yaw))
        elif kind == "walls":
            # Across the way to the target, with a gap to fly through or ends to fly round.
            wall_len, gap = float(rng.uniform(150, 400)), float(rng.uniform(50, 100))
            d = across if rng.random() < 0.7 else np.array([math.cos(yaw), math.sin(yaw)])
            if not clear_of_ends(p, wall_len / 2):
                continue
            g = float(rng.uniform(-0.3, 0.3) * wall_len)
            top = altitude + float(rng.uniform(20, 60))
            for a, b in ((-wall_len / 2, g - gap / 2), (g + gap / 2, wall_len / 2)):
                if b - a < 5:
                    continue
                c = p + d * (a + b) / 2
                h0 = float(ground(*c)) - 5
                parts.append(geo.box((c[0], c[1], (h0 + top) / 2), (b - a, 3.0, top - h0), math.atan2(d[1], d[0])))
        else:  # two poles and a cable between them near flight level
            span = float(rng.uniform(60, 160))
            d = across if rng.random() < 0.7 else np.array([math.cos(yaw), math.sin(yaw)])
            a, b = p - d * span / 2, p + d * span / 2
            # Along the whole span: a cable may cross the sector ahead of the start.
            if not all(clear_of_ends(a + (b - a) * t, 10) for t in np.linspace(0, 1, 17)):
                continue
            z = altitude + float(rng.uniform(-15, 15))
            for q in (a, b):
                parts.append(trimesh.creation.cylinder(radius=1.0, segment=[(*q, float(ground(*q)) - 2), (*q, z + 3)],
                                                       sections=8))
            pts = geo.catenary(np.array([*a, z]), np.array([*b, z]), float(rng.uniform(1, 6)))
            parts.extend(geo.tube(pts, 0.15))
        counts[kind] += 1
    base = ground

    def with_hills(x, y):
        z = base(x, y)
        for hx, hy, sigma, h in hills:
            z = z + h * np.exp(-((x - hx) ** 2 + (y - hy) ** 2) / (2 * sigma**2))
        return z

    return with_hills, parts, counts


def build_stream_world(kind: str, seed: int, scene_dir: Path, mission_dir: Path,
                       altitudes: str = "uniform") -> BuiltScene:
    """Write the stream's world of ``kind`` and ``seed`` like any generated scene."""
    w = stream_world(kind, seed, altitudes)
    s = w.scene
    meta = {"generator": f"stream:{kind}", "seed": seed, "description": f"a training-stream world of kind {kind}",
            **{k: (list(v) if isinstance(v, tuple) else v) for k, v in w.params.items()}}
    return write_world(s.name, s.mesh, s.bounds_min, s.bounds_max, s.geo, meta,
                       f"fwcli scene build {kind} --seed {seed} --stream"
                       + (f" --altitudes {altitudes}" if altitudes != "uniform" else ""),
                       lambda ref: replace(w.mission, scene_ref=ref), scene_dir, mission_dir)
