"""Real places as scenes: a DEM GeoTIFF (and building footprints) to a scene mesh, its TOML and
a mission skeleton (``fwcli scene import``).

Libraries do the geometry: rasterio reads the raster and its georeferencing and resamples it
(``rasterio.warp.reproject``, bilinear) onto a grid in a local tangent plane, which pyproj
defines (an azimuthal equidistant projection centred on the window) and converts into; rasterio
fills small nodata holes (``rasterio.fill.fillnodata``); shapely holds and clips the footprints;
trimesh extrudes them (mapbox-earcut triangulates the caps) and writes the GLB; osmium reads
OSM XML or PBF.

The scene frame is fwcli's: x east, y north, z up, metres, the origin at the window's
south-west corner, z = 0 at the lowest ground of the window (``[geo] ground_elevation_m``).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from fwcli.errors import UserError, require

LEVEL_HEIGHT_M = 3.0
"""A building's height per storey when OSM gives ``building:levels`` and no ``height``."""
MAX_SIDE_M = 20_000.0
MIN_SIDE_M = 200.0
MAX_GRID_NODES = 4_000_000
FEET_UNITS = ("ft", "foot", "feet", "us-ft", "us survey foot")


@dataclass(frozen=True)
class Window:
    """What to cut from the raster: a centre and size in metres, a lon/lat box, or (all None)
    the whole raster."""

    center: tuple[float, float] | None = None
    """(lat, lon), degrees."""
    size_m: tuple[float, float] | None = None
    """(width east-west, height north-south)."""
    bbox: tuple[float, float, float, float] | None = None
    """(west, south, east, north), degrees."""


@dataclass
class Imported:
    scene_toml: Path
    mesh: Path
    mission_toml: Path
    report: list[str] = field(default_factory=list)
    """What the import did that a user should know (nodata filled, units, buildings)."""


def _libs():
    return require("terrain", "rasterio", "pyproj", "shapely")


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def import_scene(dem: Path, name: str, out: Path, window: Window = Window(), resolution_m: float | None = None,
                 buildings: Path | None = None, default_height_m: float = 10.0, agl_m: float = 60.0,
                 overwrite: bool = False) -> Imported:
    """Write NAME.glb, NAME.toml and NAME-mission.toml into ``out`` from ``dem`` (and the
    footprints in ``buildings``); files of that name there are refused unless ``overwrite``."""
    rasterio, pyproj, _ = _libs()
    from rasterio.transform import from_origin
    from rasterio.warp import Resampling, reproject, transform_bounds

    if not name.replace("-", "").replace("_", "").isalnum():
        raise UserError(f"--name '{name}': use letters, digits, '-' and '_'")
    there = [p.name for p in (out / f"{name}.glb", out / f"{name}.toml", out / f"{name}-mission.toml") if p.exists()]
    if there and not overwrite:
        raise UserError(f"{out}: {', '.join(there)} exist already (an import of that name); give --overwrite to "
                        "replace them, or another --name")
    report: list[str] = []
    try:
        src = rasterio.open(dem)
    except rasterio.errors.RasterioIOError:
        raise UserError(f"{dem}: not a raster rasterio can read (a DEM GeoTIFF is)") from None
    with src:
        if src.crs is None:
            raise UserError(f"{dem}: the raster has no coordinate reference system (CRS); georeference it first")
        try:
            raster_lonlat = transform_bounds(src.crs, "EPSG:4326", *src.bounds)
        except Exception as exc:  # pyproj cannot build the transformation: an unknown CRS
            raise UserError(f"{dem}: unknown CRS {src.crs} ({exc})") from None
        west, south, east, north = _window_lonlat(window, raster_lonlat, pyproj)
        lat0, lon0 = (south + north) / 2, (west + east) / 2
        local = pyproj.CRS.from_proj4(f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +datum=WGS84 +units=m +no_defs")
        to_local = pyproj.Transformer.from_crs("EPSG:4326", local, always_xy=True)
        corners = np.array([to_local.transform(lo, la) for lo, la in ((west, south), (east, south), (west, north),
                                                                      (east, north))])
        width, height = np.ptp(corners[:, 0]), np.ptp(corners[:, 1])
        if not (MIN_SIDE_M <= width <= MAX_SIDE_M and MIN_SIDE_M <= height <= MAX_SIDE_M):
            raise UserError(f"window of {width:.0f} x {height:.0f} m: each side must be "
                            f"{MIN_SIDE_M:g}..{MAX_SIDE_M:g} m")
        res = resolution_m or max(_native_resolution_m(src, lat0), 1.0)
        if not 0.5 <= res <= 100.0:
            raise UserError(f"--resolution {res:g} m: use 0.5..100 m")
        nx, ny = int(round(width / res)) + 1, int(round(height / res)) + 1
        if nx * ny > MAX_GRID_NODES:
            raise UserError(f"{nx} x {ny} grid nodes at {res:g} m: more than {MAX_GRID_NODES:,}; "
                            "give a coarser --resolution or a smaller window")
        x0, y0 = -width / 2, -height / 2
        grid = np.full((ny, nx), np.nan, dtype=np.float64)
        # Node centres on the grid: the raster's pixel (0, 0) is the window's north-west node.
        dst_transform = from_origin(x0 - res / 2, y0 + (ny - 1) * res + res / 2, res, res)
        reproject(rasterio.band(src, 1), grid, src_nodata=src.nodata, dst_transform=dst_transform, dst_crs=local,
                  dst_nodata=np.nan, resampling=Resampling.bilinear)
        unit = (src.units[0] or "").lower() if src.units else ""
        crs_text, dem_sha = src.crs.to_string(), sha256(dem)
    grid = np.flipud(grid)  # row 0 south, as y grows north
    missing = ~np.isfinite(grid)
    if missing.all():
        raise UserError(f"{dem}: every height in the window is nodata")
    if missing.any():
        from rasterio.fill import fillnodata

        filled = fillnodata(np.where(missing, 0.0, grid), mask=(~missing).astype(np.uint8), max_search_distance=1e6)
        grid = np.where(missing, filled, grid)
        report.append(f"filled {100 * missing.mean():.1f} % nodata heights from their neighbours")
    if unit in FEET_UNITS:
        grid = grid * 0.3048
        report.append(f"heights in {unit} converted to metres")
    elif unit not in ("", "m", "metre", "meter", "metres", "meters"):
        raise UserError(f"{dem}: vertical unit '{unit}' is neither metres nor feet")
    elif not unit:
        report.append("the raster states no vertical unit: heights read as metres")
    if grid.min() < -500 or grid.max() > 9000:
        raise UserError(f"{dem}: heights {grid.min():.0f}..{grid.max():.0f} are not metres above sea level "
                        "(check the vertical unit)")
    ground = float(np.floor(grid.min()))
    z = grid - ground
    xs, ys = np.arange(nx) * res, np.arange(ny) * res  # the scene frame: origin at the south-west node
    terrain = _height_mesh(xs, ys, z)
    parts = [terrain]
    n_buildings = 0
    if buildings is not None:
        footprints = read_footprints(buildings, default_height_m)
        boxes = []
        for poly, h in footprints:
            local_poly = _to_scene(poly, to_local, width / 2, height / 2)
            clipped = local_poly.intersection(_box(xs[-1], ys[-1]))
            if clipped.is_empty or clipped.area < 1.0:
                continue
            boxes += [_extrude(p, h, xs, ys, z) for p in getattr(clipped, "geoms", [clipped]) if p.area >= 1.0]
        if not boxes:
            raise UserError(f"{buildings}: no building footprint lies in the window")
        n_buildings = len(boxes)
        parts += boxes
        report.append(f"{n_buildings} buildings extruded (height, else building:levels x {LEVEL_HEIGHT_M:g} m, "
                      f"else {default_height_m:g} m)")
    mesh = trimesh.util.concatenate(parts)
    out.mkdir(parents=True, exist_ok=True)
    mesh_path, scene_path, mission_path = out / f"{name}.glb", out / f"{name}.toml", out / f"{name}-mission.toml"
    mesh.export(mesh_path)
    sw_lon, sw_lat = pyproj.Transformer.from_crs(local, "EPSG:4326", always_xy=True).transform(x0, y0)
    source = {"dem": str(dem), "dem_sha256": dem_sha, "crs": crs_text, "window_lonlat": [west, south, east, north],
              "resolution_m": res, "buildings": str(buildings) if buildings else None,
              "buildings_sha256": sha256(buildings) if buildings else None, "buildings_count": n_buildings}
    scene_path.write_text(_scene_toml(name, mesh, xs, ys, z, sw_lat, sw_lon, ground, source))
    mission_path.write_text(_mission_toml(name, xs, ys, z, agl_m))
    return Imported(scene_path, mesh_path, mission_path, report)


def _window_lonlat(window: Window, raster: tuple[float, float, float, float], pyproj) -> tuple[float, ...]:
    """The window as (west, south, east, north) degrees, refused when it leaves the raster."""
    w, s, e, n = raster
    if window.bbox is not None:
        box = window.bbox
        if not (box[0] < box[2] and box[1] < box[3]):
            raise UserError(f"--bbox {','.join(f'{v:g}' for v in box)}: give W,S,E,N with W < E and S < N")
    elif window.center is not None:
        if window.size_m is None:
            raise UserError("--center needs --size WxH_m")
        lat, lon = window.center
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            hint = " (swapped? give LAT,LON)" if -90.0 <= lon <= 90.0 and -180.0 <= lat <= 180.0 else ""
            raise UserError(f"--center {lat:g},{lon:g}: latitude must be in -90..90 and longitude in "
                            f"-180..180{hint}")
        geod = pyproj.Geod(ellps="WGS84")
        half_w, half_h = window.size_m[0] / 2, window.size_m[1] / 2
        east_lon = geod.fwd(lon, lat, 90.0, half_w)[0]
        west_lon = geod.fwd(lon, lat, 270.0, half_w)[0]
        north_lat = geod.fwd(lon, lat, 0.0, half_h)[1]
        south_lat = geod.fwd(lon, lat, 180.0, half_h)[1]
        box = (west_lon, south_lat, east_lon, north_lat)
    else:
        return raster
    inside = w - 1e-9 <= box[0] and box[2] <= e + 1e-9 and s - 1e-9 <= box[1] and box[3] <= n + 1e-9
    if not inside:
        # A centre given as LON,LAT that would lie inside the raster read the other way round.
        swapped = window.center is not None and w <= window.center[0] <= e and s <= window.center[1] <= n
        raise UserError(f"window {', '.join(f'{v:.5f}' for v in box)} (W,S,E,N) is outside the raster's extent "
                        f"{', '.join(f'{v:.5f}' for v in raster)}" + (" (swapped? give LAT,LON)" if swapped else ""))
    return box


def _native_resolution_m(src, lat_deg: float) -> float:
    """The raster's pixel size in metres (degrees converted at the window's latitude)."""
    px = abs(src.transform.a)
    if src.crs.is_geographic:
        return px * 111_320.0 * math.cos(math.radians(lat_deg))
    return px * (src.crs.linear_units_factor[1] if src.crs.linear_units_factor else 1.0)


def _height_mesh(xs: np.ndarray, ys: np.ndarray, z: np.ndarray) -> trimesh.Trimesh:
    """The height field as triangles, two per cell, normals up."""
    nx, ny = len(xs), len(ys)
    gx, gy = np.meshgrid(xs, ys)
    vertices = np.column_stack([gx.ravel(), gy.ravel(), z.ravel()])
    i = np.arange(ny - 1)[:, None] * nx + np.arange(nx - 1)[None, :]
    a, b, c, d = i.ravel(), i.ravel() + 1, i.ravel() + nx, i.ravel() + nx + 1
    faces = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return trimesh.Trimesh(vertices, faces, process=False)


def read_footprints(path: Path, default_height_m: float) -> list[tuple[object, float]]:
    """(lon/lat polygon, height in m) of every building in an OSM XML / PBF or GeoJSON file."""
    from shapely.geometry import Polygon, shape

    if path.suffix.lower() in (".geojson", ".json"):
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise UserError(f"{path}: not GeoJSON ({exc})") from None
        out = []
        for f in data.get("features", []):
            geom = shape(f["geometry"]) if f.get("geometry") else None
            if geom is None or geom.geom_type not in ("Polygon", "MultiPolygon"):
                continue
            props = f.get("properties") or {}
            for p in getattr(geom, "geoms", [geom]):
                out.append((p, building_height(props, default_height_m)))
        return out
    if path.suffix.lower() not in (".osm", ".pbf") and not path.name.endswith(".osm.pbf"):
        raise UserError(f"{path}: buildings come as .osm, .osm.pbf or .geojson")
    (osmium,) = require("terrain", "osmium")

    class Buildings(osmium.SimpleHandler):
        def __init__(self):
            super().__init__()
            self.found: list[tuple[object, float]] = []

        def way(self, w):
            if "building" not in w.tags or not w.is_closed() or len(w.nodes) < 4:
                return
            ring = [(n.lon, n.lat) for n in w.nodes if n.location.valid()]
            if len(ring) >= 4:
                self.found.append((Polygon(ring), building_height(dict(w.tags), default_height_m)))

    handler = Buildings()
    try:
        handler.apply_file(str(path), locations=True)
    except RuntimeError as exc:
        raise UserError(f"{path}: osmium cannot read it ({exc})") from None
    return handler.found


def building_height(tags: dict, default_height_m: float) -> float:
    """OSM's ``height`` (metres, '12 m' too), else ``building:levels`` x 3 m, else the default."""
    for key, scale in (("height", 1.0), ("building:levels", LEVEL_HEIGHT_M)):
        value = tags.get(key)
        if value is None:
            continue
        try:
            h = float(str(value).replace("m", "").strip()) * scale
        except ValueError:
            continue
        if h > 0:
            return h
    return default_height_m


def _to_scene(poly, to_local, half_w: float, half_h: float):
    import shapely

    def project(lonlat: np.ndarray) -> np.ndarray:
        x, y = to_local.transform(lonlat[:, 0], lonlat[:, 1])
        return np.column_stack([np.asarray(x) + half_w, np.asarray(y) + half_h])

    return shapely.transform(poly, project)


def _box(x1: float, y1: float):
    from shapely.geometry import box

    return box(0.0, 0.0, x1, y1)


def _extrude(poly, height_m: float, xs: np.ndarray, ys: np.ndarray, z: np.ndarray) -> trimesh.Trimesh:
    """The footprint raised ``height_m`` above the lowest ground under it (so no wall floats)."""
    from shapely.geometry import Point

    minx, miny, maxx, maxy = poly.bounds
    ix = (xs >= minx) & (xs <= maxx)
    iy = (ys >= miny) & (ys <= maxy)
    under = [z[j, i] for j in np.flatnonzero(iy) for i in np.flatnonzero(ix) if poly.contains(Point(xs[i], ys[j]))]
    if not under:  # a footprint smaller than a cell: the ground at its centroid's nearest node
        c = poly.centroid
        under = [z[int(np.argmin(np.abs(ys - c.y))), int(np.argmin(np.abs(xs - c.x)))]]
    base = float(min(under))
    body = trimesh.creation.extrude_polygon(poly.buffer(0), height_m + 0.5)  # sunk 0.5 m into the ground
    body.apply_translation((0.0, 0.0, base - 0.5))
    return body


def _scene_toml(name, mesh, xs, ys, z, lat, lon, ground, source: dict) -> str:
    from fwcli.flight import GeoReference
    from fwcli.world.scene import geometry_sha256, scene_toml

    top = float(mesh.bounds[1][2])
    text = scene_toml(name, f"{name}.glb", (0.0, 0.0, -10.0), (float(xs[-1]), float(ys[-1]), round(top + 300.0)),
                      GeoReference(round(lat, 7), round(lon, 7), ground),
                      {"generator": "import", "description": f"imported from {Path(source['dem']).name}",
                       "provenance": "fwcli scene import", "geometry_sha256": geometry_sha256(mesh)})
    lines = ["", "[source]  # where the scene came from (fwcli scene import)"]
    for k, v in source.items():
        if v is not None:
            lines.append(f"{k} = {json.dumps(v)}")
    return text + "\n".join(lines) + "\n"


def _mission_toml(name, xs, ys, z, agl_m: float) -> str:
    """A start on the west side and a target on the east, mid-way north-south, flown at
    ``agl_m`` above the start's ground: a skeleton to edit."""
    margin = min(200.0, xs[-1] / 5)
    j = len(ys) // 2
    i_start, i_end = int(np.argmin(np.abs(xs - margin))), int(np.argmin(np.abs(xs - (xs[-1] - margin))))
    start, target = (float(xs[i_start]), float(ys[j])), (float(xs[i_end]), float(ys[j]))
    altitude = round(float(z[j, i_start]) + agl_m, 1)
    return "\n".join([
        f'name = "{name}"',
        f'scene = "{name}.toml"  # a path relative to this file',
        f"altitude_m = {altitude:g}  # {agl_m:g} m above the start's ground (scene frame: z from the lowest ground)",
        "airspeed_mps = 30", "goal_radius_m = 30", "episodes = 100", "seed = 0",
        "", "[[paths]]  # edit the start and target; fwcli checks them clear of the terrain",
        'name = "west-east"',
        f"start = [{start[0]:.1f}, {start[1]:.1f}]",
        "heading_deg = 0",
        f"target = [{target[0]:.1f}, {target[1]:.1f}]",
        f"expected = [[{start[0]:.1f}, {start[1]:.1f}], [{target[0]:.1f}, {target[1]:.1f}]]", ""])
