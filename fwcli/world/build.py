"""Generate a scene and write its mesh, scene TOML and mission TOML (``fwcli scene build``)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fwcli import __version__
from fwcli.errors import UserError
from fwcli.flight.aircraft import GeoReference
from fwcli.world import geometry as geo
from fwcli.world.generators import GENERATORS, SCENE_KINDS, GeneratedScene, generate_with_difficulty
from fwcli.world.mission import Mission, MissionPath, Randomisation, mission_toml
from fwcli.world.scene import geometry_sha256, scene_toml, shipped_scene_dir

# Where on earth each kind of scene is anchored (only JSBSim's atmosphere and gravity see it).
GEO = {
    "city": GeoReference(lat_deg=31.23, lon_deg=121.47, ground_elevation_m=5.0),
    "line-cruising": GeoReference(lat_deg=46.60, lon_deg=8.05, ground_elevation_m=700.0),
    "valley": GeoReference(lat_deg=36.10, lon_deg=-112.10, ground_elevation_m=800.0),
    "open": GeoReference(lat_deg=52.0, lon_deg=5.0, ground_elevation_m=0.0),
    "field": GeoReference(lat_deg=48.0, lon_deg=11.0, ground_elevation_m=500.0),
    "terrain": GeoReference(lat_deg=46.5, lon_deg=10.0, ground_elevation_m=1500.0),
    "clutter": GeoReference(lat_deg=51.0, lon_deg=0.0, ground_elevation_m=50.0),
    "canyons": GeoReference(lat_deg=37.0, lon_deg=-110.0, ground_elevation_m=1600.0),
    "arches": GeoReference(lat_deg=40.7, lon_deg=-74.0, ground_elevation_m=10.0),
    "aerostats": GeoReference(lat_deg=35.7, lon_deg=139.7, ground_elevation_m=40.0),
}
SHIPPED_SEED = 0


@dataclass(frozen=True)
class BuiltScene:
    name: str
    scene_toml: Path
    mesh: Path
    mission_toml: Path
    sha256: str


def scene_name(kind: str, seed: int) -> str:
    """Shipped scenes keep the bare name; other seeds (training worlds) carry theirs."""
    return kind if seed == SHIPPED_SEED else f"{kind}-s{seed}"


def base_kind(kind: str) -> str:
    """The paper kind a tier's scene is made of ('valley-hard' -> 'valley')."""
    return kind.removesuffix("-hard")


def generate(kind: str, seed: int, difficulty: float | None = None) -> GeneratedScene:
    """The scene ``kind`` makes from ``seed``; ``difficulty`` (0-1, paper kinds only) overrides
    the kind's own tier."""
    if kind not in GENERATORS:
        raise UserError(f"unknown scene kind '{kind}' (choose from {', '.join(GENERATORS)})")
    if seed < 0:
        raise UserError(f"seed must be >= 0, got {seed}")
    if difficulty is None:
        return GENERATORS[kind](seed)
    if base_kind(kind) not in SCENE_KINDS:
        raise UserError(f"--difficulty applies to {', '.join(SCENE_KINDS)}, not '{kind}'")
    if not 0.0 <= difficulty <= 1.0:
        raise UserError(f"difficulty must be in [0, 1], got {difficulty:g}")
    return generate_with_difficulty(base_kind(kind), seed, difficulty)


def mission_from(gen: GeneratedScene, name: str, scene_ref: str) -> Mission:
    paths = tuple(
        MissionPath(
            name=p.name,
            start_xy=p.start_xy,
            heading_deg=p.heading_deg,
            target_xy=p.target_xy,
            expected=tuple((float(x), float(y)) for x, y in np.round(p.expected, 1)),
            altitude_m=p.altitude_m,
        )
        for p in gen.paths
    )
    mission = Mission(name=name, scene_ref=scene_ref, altitude_m=gen.altitude_m, airspeed_mps=30.0,
                      goal_radius_m=30.0, episodes=gen.episodes, seed=0, paths=paths,
                      randomisation=Randomisation(path=gen.path_choice))
    if gen.difficulty > 0.0:  # the hard tier's paths are longer: time for 1.5 times the longest
        longest = max(float(geo.arc_length(p.expected)[-1]) for p in gen.paths)
        mission = replace(mission, max_decisions=max(mission.max_decisions, math.ceil(1.5 * longest / 30.0)))
    return mission


def build(kind: str, seed: int, scene_dir: Path, mission_dir: Path, difficulty: float | None = None) -> BuiltScene:
    gen = generate(kind, seed, difficulty)
    name = scene_name(gen.name, seed)
    how = f"fwcli scene build {kind} --seed {seed}" + ("" if difficulty is None else f" --difficulty {difficulty:g}")
    meta = {"generator": gen.generator, "seed": seed, "difficulty": gen.difficulty, "description": gen.description}
    return write_world(name, gen.mesh, gen.bounds_min, gen.bounds_max, GEO[base_kind(kind)], meta, how,
                       lambda ref: mission_from(gen, name, ref), scene_dir, mission_dir)


def regenerate(meta: dict) -> GeneratedScene:
    """The generated scene a scene TOML's ``generator``, ``seed`` and ``difficulty`` describe."""
    kind = meta["generator"].replace("_", "-")
    difficulty = float(meta.get("difficulty") or 0.0)
    return generate(kind, int(meta["seed"]), difficulty if difficulty else None)


def write_world(name: str, mesh, bounds_min, bounds_max, geo: GeoReference, meta: dict, how: str,
                mission_for, scene_dir: Path, mission_dir: Path) -> BuiltScene:
    """Write a mesh, its scene TOML and its mission TOML; ``mission_for(ref)`` makes the mission
    given how it refers to its scene."""
    scene_dir.mkdir(parents=True, exist_ok=True)
    mission_dir.mkdir(parents=True, exist_ok=True)
    mesh_path = scene_dir / f"{name}.glb"
    mesh.export(mesh_path)
    sha = geometry_sha256(mesh)
    meta = {**meta, "provenance": f"fwcli {__version__}: {how}", "geometry_sha256": sha}
    toml_path = scene_dir / f"{name}.toml"
    toml_path.write_text(scene_toml(name, mesh_path.name, bounds_min, bounds_max, geo, meta))
    mission_path = mission_dir / f"{name}.toml"
    # Shipped scenes are found by name; any other is referred to by its path from the mission.
    shipped = scene_dir.resolve() == shipped_scene_dir().resolve()
    ref = name if shipped else os.path.relpath(toml_path.resolve(), mission_dir.resolve())
    mission_path.write_text(mission_toml(mission_for(ref)))
    return BuiltScene(name, toml_path, mesh_path, mission_path, sha)
