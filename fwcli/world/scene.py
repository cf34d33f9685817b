"""Scenes: a mesh in the scene frame plus its bounds and geodetic reference, loaded and checked.

A scene is a TOML file beside its mesh (GLB preferred; anything trimesh reads), or a bare mesh
file, whose bounds are then taken from the mesh. Shipped scenes live in the repository's
``scenes/`` folder and are addressed by name.
"""

from __future__ import annotations

import hashlib
import json
import struct
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fwcli.config import Table, read_toml
from fwcli.errors import UserError
from fwcli.flight.aircraft import GeoReference
from fwcli.provenance import project_root

if TYPE_CHECKING:  # loaded by load_mesh: a scene's TOML is read without trimesh (fwcli scene list)
    import trimesh

MESH_SUFFIXES = (".glb", ".gltf", ".obj", ".stl", ".ply", ".off")
UNITS_TO_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "km": 1000.0, "ft": 0.3048}
# A scene for a 30 m/s UAV spans hundreds of metres to a few km; outside this the units are wrong.
MIN_EXTENT_M, MAX_EXTENT_M = 20.0, 50_000.0


def shipped_data_dir(name: str) -> Path:
    """``scenes`` or ``missions``: package data of an installed fwcli (fwcli/scenes, put there by
    setup.py), or the folder at the top of a checkout (an editable install)."""
    packaged = Path(str(resources.files("fwcli"))) / name
    return packaged if packaged.is_dir() else project_root() / name


def shipped_scene_dir() -> Path:
    return shipped_data_dir("scenes")


def shipped_mission_dir() -> Path:
    return shipped_data_dir("missions")


def shipped_scene_names() -> list[str]:
    return sorted(p.stem for p in shipped_scene_dir().glob("*.toml"))


@dataclass(frozen=True)
class Scene:
    name: str
    mesh: trimesh.Trimesh = field(repr=False)
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    geo: GeoReference
    mesh_path: Path
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def sha256(self) -> str:
        return geometry_sha256(self.mesh)

    def contains(self, x: float, y: float, z: float) -> bool:
        lo, hi = self.bounds_min, self.bounds_max
        return lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]


def geometry_sha256(mesh: trimesh.Trimesh) -> str:
    """Hash of the geometry as a GLB stores it (float32 vertices, int32 faces)."""
    import numpy as np  # here and in load_mesh: fwcli scene list reads a scene's TOML without numpy

    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float32).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int32).tobytes())
    return h.hexdigest()


def load_mesh(path: Path, units: str = "m") -> trimesh.Trimesh:
    """Read a mesh and check it is a usable scene; every problem is a one-line UserError."""
    if not path.is_file():
        raise UserError(f"{path}: no such mesh file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise UserError(f"{path}: unsupported mesh format '{path.suffix}' (use {', '.join(MESH_SUFFIXES)})")
    if units not in UNITS_TO_M:
        raise UserError(f"{path}: unknown units '{units}' (use one of {', '.join(UNITS_TO_M)})")
    import numpy as np
    import trimesh

    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for corrupt files; all mean "unreadable"
        raise UserError(f"{path}: cannot read mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise UserError(f"{path}: the mesh has no triangles")
    mesh = trimesh.Trimesh(np.asarray(loaded.vertices, dtype=np.float64) * UNITS_TO_M[units],
                           np.asarray(loaded.faces), process=False)
    if not np.isfinite(mesh.vertices).all():
        raise UserError(f"{path}: the mesh has non-finite vertex coordinates")
    areas = mesh.area_faces
    if not (areas > 1e-9).any():
        raise UserError(f"{path}: every triangle is degenerate (zero area)")
    extent = float(np.max(mesh.extents))
    if not MIN_EXTENT_M <= extent <= MAX_EXTENT_M:
        hint = ("millimetres or centimetres? set units = \"mm\"" if extent < MIN_EXTENT_M
                else "kilometres or a wrong scale?")
        raise UserError(
            f"{path}: the mesh spans {extent:.3g} m, outside {MIN_EXTENT_M:g}..{MAX_EXTENT_M:g} m "
            f"for a fixed-wing scene ({hint})"
        )
    # Degenerate triangles break nothing but waste ray casts and BVH nodes: drop them.
    keep = areas > 1e-9
    if not keep.all():
        mesh = trimesh.Trimesh(mesh.vertices, mesh.faces[keep], process=False)
    return mesh


def load_scene(ref: str | Path) -> Scene:
    """A shipped scene by name, a scene TOML, or a bare mesh file."""
    path = Path(ref)
    if path.suffix == "" and not path.exists():
        candidate = shipped_scene_dir() / f"{ref}.toml"
        if not candidate.is_file():
            names = ", ".join(shipped_scene_names()) or "none"
            raise UserError(f"unknown scene '{ref}' (shipped scenes: {names}; or give a .toml or mesh path)")
        path = candidate
    if path.suffix.lower() == ".toml":
        return _load_scene_toml(path)
    mesh = load_mesh(path)
    lo, hi = mesh.bounds
    return Scene(
        name=path.stem, mesh=mesh,
        bounds_min=(float(lo[0]), float(lo[1]), float(lo[2]) - 10.0),
        bounds_max=(float(hi[0]), float(hi[1]), float(hi[2]) + 100.0),
        geo=GeoReference(), mesh_path=path, meta={"provenance": f"user mesh {path.name}"},
    )


def _read_scene_toml(path: Path) -> tuple[dict[str, Any], str]:
    """A scene TOML's fields but the mesh, and the mesh's units."""
    t = Table(read_toml(path), str(path))
    name = t.string("name")
    mesh_name = t.string("mesh")
    units = t.string("units", "m")
    meta = {k: t.string(k, "") for k in ("generator", "description", "provenance", "geometry_sha256")}
    meta["seed"] = t.integer("seed", 0) if t.has("seed") else None
    meta["difficulty"] = t.number("difficulty", 0.0, low=0.0, high=1.0)
    b = t.table("bounds")
    lo, hi = b.point("min", dims=3), b.point("max", dims=3)
    b.finish()
    if not all(a < c for a, c in zip(lo, hi, strict=True)):
        raise UserError(f"{path} [bounds]: every 'min' coordinate must be below 'max'")
    if t.has("source"):  # where an imported scene came from: kept for manifests, not checked
        meta["source"] = t.table("source").raw()
    g = t.table("geo") if t.has("geo") else None
    if g is not None:
        geo = GeoReference(
            lat_deg=g.number("lat_deg", low=-80.0, high=80.0, unit="deg"),
            lon_deg=g.number("lon_deg", low=-180.0, high=180.0, unit="deg"),
            ground_elevation_m=g.number("ground_elevation_m", 0.0, low=-500.0, high=9000.0, unit="m"),
        )
        g.finish()
    else:
        geo = GeoReference()
    t.finish()
    mesh_path = (path.parent / mesh_name).resolve()
    return dict(name=name, bounds_min=lo, bounds_max=hi, geo=geo, mesh_path=mesh_path, meta=meta), units


def _load_scene_toml(path: Path) -> Scene:
    fields, units = _read_scene_toml(path)
    return Scene(mesh=load_mesh(fields["mesh_path"], units), **fields)


def shipped_scene_outline(name: str) -> tuple[tuple[float, ...], tuple[float, ...], int]:
    """A shipped scene's bounds (min, max) and triangle count, without building its mesh: a GLB
    says how many indices it holds in its JSON chunk."""
    fields, units = _read_scene_toml(shipped_scene_dir() / f"{name}.toml")
    triangles = glb_triangles(fields["mesh_path"])
    if triangles is None:
        triangles = len(load_mesh(fields["mesh_path"], units).faces)
    return fields["bounds_min"], fields["bounds_max"], triangles


def glb_triangles(path: Path) -> int | None:
    """Triangles of a binary glTF's indexed triangle primitives (its header and JSON chunk
    read), or None when the file is not one (any other format, or primitives without indices)."""
    with open(path, "rb") as f:
        head = f.read(20)
        if len(head) < 20 or head[:4] != b"glTF":
            return None
        length, kind = struct.unpack_from("<II", head, 12)
        if kind != 0x4E4F534A:  # 'JSON'
            return None
        doc = json.loads(f.read(length))
    total = 0
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            if prim.get("mode", 4) != 4 or "indices" not in prim:
                return None
            total += doc["accessors"][prim["indices"]]["count"] // 3
    return total




def scene_toml(scene_name: str, mesh_file: str, bounds_min, bounds_max, geo: GeoReference, meta: dict[str, Any]) -> str:
    """The TOML text that describes a scene file."""
    lines = [f'name = "{scene_name}"', f'mesh = "{mesh_file}"', 'units = "m"']
    for key in ("generator", "seed", "difficulty", "description", "provenance", "geometry_sha256"):
        value = meta.get(key)
        if value is None or (key == "difficulty" and value == 0):  # the shipped tier goes unsaid
            continue
        if isinstance(value, int | float):  # (an int as it is: a seed of 9 digits is no 1.98e+08)
            lines.append(f"{key} = {value}" if isinstance(value, int) else f"{key} = {value:g}")
        else:
            lines.append(f"{key} = {_quote(str(value))}")
    lines += [
        "",
        "[bounds]  # scene frame: x east, y north, z up, metres",
        f"min = [{', '.join(f'{v:g}' for v in bounds_min)}]",
        f"max = [{', '.join(f'{v:g}' for v in bounds_max)}]",
        "",
        "[geo]  # where the scene origin is on the earth (flat-earth tangent plane)",
        f"lat_deg = {geo.lat_deg:g}",
        f"lon_deg = {geo.lon_deg:g}",
        f"ground_elevation_m = {geo.ground_elevation_m:g}",
        "",
    ]
    return "\n".join(lines)


def _quote(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'

