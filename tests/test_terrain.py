"""``fwcli scene import`` on data the tests make: a cone DEM (geographic and projected) against
closed forms, two OSM buildings against their tags and footprints, and bad input refused."""

from __future__ import annotations

import numpy as np
import pytest

rasterio = pytest.importorskip("rasterio", reason='the terrain extra: pip install -e ".[terrain]"')
pyproj = pytest.importorskip("pyproj")
from rasterio.transform import from_origin  # noqa: E402

from fwcli.world.raycast import RayCaster  # noqa: E402
from fwcli.world.scene import load_scene  # noqa: E402

BASE_M, CONE_M, CONE_RADIUS_M = 500.0, 100.0, 600.0
APEX = (8.015, 47.010)  # lon, lat
GEOD = pyproj.Geod(ellps="WGS84")


def cone_height(distance_m: np.ndarray) -> np.ndarray:
    return BASE_M + CONE_M * np.clip(1.0 - distance_m / CONE_RADIUS_M, 0.0, None)


def write_geographic(path, cone=True, nodata=None, crs="EPSG:4326"):
    """0.0002 deg pixels (15 x 22 m at 47 N), 150 x 100 of them: lon 8.000-8.030, lat 47.000-47.020."""
    lons = 8.0 + 0.0002 * (np.arange(150) + 0.5)
    lats = 47.02 - 0.0002 * (np.arange(100) + 0.5)
    glon, glat = np.meshgrid(lons, lats)
    d = GEOD.inv(np.full(glon.shape, APEX[0]), np.full(glon.shape, APEX[1]), glon, glat)[2]
    z = cone_height(d) if cone else np.full(glon.shape, BASE_M)
    if nodata is not None:
        z[:] = nodata
    with rasterio.open(path, "w", driver="GTiff", width=150, height=100, count=1, dtype="float32", crs=crs,
                       transform=from_origin(8.0, 47.02, 0.0002, 0.0002), nodata=nodata) as dst:
        dst.write(z.astype(np.float32), 1)
    return path


def write_projected(path):
    """UTM 32N, 10 m pixels, 200 x 200, the cone at the apex's UTM position."""
    utm = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32632", always_xy=True)
    ax, ay = utm.transform(*APEX)
    x0, y1 = round(ax) - 1000.0, round(ay) + 1000.0
    gx, gy = np.meshgrid(x0 + 10.0 * (np.arange(200) + 0.5), y1 - 10.0 * (np.arange(200) + 0.5))
    z = cone_height(np.hypot(gx - ax, gy - ay))  # UTM's scale error near 8 E is ~1e-4: negligible here
    with rasterio.open(path, "w", driver="GTiff", width=200, height=200, count=1, dtype="float32",
                       crs="EPSG:32632", transform=from_origin(x0, y1, 10.0, 10.0)) as dst:
        dst.write(z.astype(np.float32), 1)
    return path


def ground_at(scene, xy) -> np.ndarray:
    """Heights above sea level of the scene's surface under points, by casting down."""
    xy = np.atleast_2d(xy)
    origins = np.column_stack([xy, np.full(len(xy), 5000.0)])
    hits = RayCaster(scene.mesh).first_hit(origins, np.tile([0.0, 0.0, -1.0], (len(xy), 1)))[0]
    return 5000.0 - hits + scene.geo.ground_elevation_m


@pytest.mark.parametrize("kind", ["geographic", "projected"])
def test_a_cone_dem_keeps_its_heights_and_its_extent(cli, tmp_path, kind):
    dem = (write_geographic if kind == "geographic" else write_projected)(tmp_path / f"{kind}.tif")
    r = cli("scene", "import", "--dem", str(dem), "--name", "cone", "--center", f"{APEX[1]},{APEX[0]}",
            "--size", "1600x1400", "--resolution", "10", "--out", str(tmp_path / "out"))
    assert r.code == 0, r.err
    scene = load_scene(tmp_path / "out" / "cone.toml")
    # The window is the size asked for, in metres (within 0.5 %).
    assert scene.bounds_max[0] == pytest.approx(1600.0, rel=0.005)
    assert scene.bounds_max[1] == pytest.approx(1400.0, rel=0.005)
    # The apex is where the georeference puts it, and as high as it is; the flanks follow the cone.
    apex = np.array(scene.geo.to_scene(APEX[1], APEX[0], 0.0)[:2])
    assert apex == pytest.approx([800.0, 700.0], abs=2.0)
    assert ground_at(scene, apex)[0] == pytest.approx(BASE_M + CONE_M, abs=4.0)
    for bearing in (0.0, 90.0, 200.0):
        d = np.array([150.0, 300.0, 450.0])
        pts = apex + np.column_stack([np.sin(np.radians(bearing)) * d, np.cos(np.radians(bearing)) * d])
        np.testing.assert_allclose(ground_at(scene, pts), cone_height(d), atol=3.0)
    assert ground_at(scene, [[60.0, 60.0]])[0] == pytest.approx(BASE_M, abs=0.5)  # beyond the cone: its base
    src = scene.meta["source"]
    assert src["crs"] in ("EPSG:4326", "EPSG:32632") and len(src["dem_sha256"]) == 64


def test_the_whole_raster_is_the_default_window(cli, tmp_path):
    dem = write_geographic(tmp_path / "g.tif", cone=False)
    r = cli("scene", "import", "--dem", str(dem), "--name", "plain", "--out", str(tmp_path / "out"))
    assert r.code == 0, r.err
    scene = load_scene(tmp_path / "out" / "plain.toml")
    width = GEOD.inv(8.0, 47.01, 8.03, 47.01)[2]
    height = GEOD.inv(8.015, 47.0, 8.015, 47.02)[2]
    assert scene.bounds_max[0] == pytest.approx(width, rel=0.005)
    assert scene.bounds_max[1] == pytest.approx(height, rel=0.005)


def osm_buildings(path, center):
    """Two buildings around ``center`` (lon, lat): a 40 x 40 m one with height=25 and a
    30 x 20 m one with building:levels=4, written as OSM XML."""
    local = pyproj.CRS.from_proj4(f"+proj=aeqd +lat_0={center[1]} +lon_0={center[0]} +datum=WGS84 +units=m")
    back = pyproj.Transformer.from_crs(local, "EPSG:4326", always_xy=True)
    shapes = [((-300.0, 200.0), (40.0, 40.0), '<tag k="height" v="25"/>'),
              ((250.0, -250.0), (30.0, 20.0), '<tag k="building:levels" v="4"/>')]
    nodes, ways, nid = [], [], 1
    for wid, ((cx, cy), (w, h), tag) in enumerate(shapes, start=1):
        refs = []
        for dx, dy in ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)):
            lon, lat = back.transform(cx + dx, cy + dy)
            nodes.append(f'<node id="{nid}" lat="{lat:.9f}" lon="{lon:.9f}" version="1"/>')
            refs.append(nid)
            nid += 1
        nds = "".join(f'<nd ref="{r}"/>' for r in [*refs, refs[0]])
        ways.append(f'<way id="{wid}" version="1">{nds}<tag k="building" v="yes"/>{tag}</way>')
    path.write_text('<?xml version="1.0"?><osm version="0.6">' + "".join(nodes + ways) + "</osm>")
    return [(cx, cy, w * h, height) for ((cx, cy), (w, h), _), height in zip(shapes, (25.0, 12.0), strict=True)]


def test_osm_buildings_stand_on_the_terrain_at_their_tagged_heights(cli, tmp_path):
    dem = write_geographic(tmp_path / "flat.tif", cone=False)
    expected = osm_buildings(tmp_path / "two.osm", APEX)
    r = cli("scene", "import", "--dem", str(dem), "--buildings", str(tmp_path / "two.osm"), "--name", "town",
            "--center", f"{APEX[1]},{APEX[0]}", "--size", "1600x1400", "--resolution", "10",
            "--out", str(tmp_path / "out"))
    assert r.code == 0, r.err
    scene = load_scene(tmp_path / "out" / "town.toml")
    assert scene.meta["source"]["buildings_count"] == 2
    for cx, cy, area, height in expected:
        centre = np.array([[800.0 + cx, 700.0 + cy]])
        assert ground_at(scene, centre)[0] - BASE_M == pytest.approx(height, abs=0.05)
        # The roof: upward faces at the building's height over its footprint, as large as it is.
        m = scene.mesh
        roof_z = BASE_M + height - scene.geo.ground_elevation_m
        centres = m.triangles_center
        roof = ((m.face_normals[:, 2] > 0.99) & (np.abs(centres[:, 2] - roof_z) < 0.01)
                & (np.hypot(*(centres[:, :2] - centre).T) < 60.0))
        assert m.area_faces[roof].sum() == pytest.approx(area, rel=0.01)
    # The mission skeleton loads, is clear, and flies.
    out = tmp_path / "run"
    r = cli("evaluate", "--mission", str(tmp_path / "out" / "town-mission.toml"), "--method", "direct",
            "--episodes", "1", "--out", str(out))
    assert r.code == 0, r.err
    assert "success" in (out / "episodes.csv").read_text()


@pytest.mark.parametrize(("make", "args", "says"), [
    ("text", (), "not a raster rasterio can read"),
    ("geo", ("--center", "10.0,46.0", "--size", "1000x1000"), "outside the raster's extent"),
    ("nodata", (), "every height in the window is nodata"),
    ("nocrs", (), "no coordinate reference system"),
    ("geo", ("--center", f"{APEX[1]},{APEX[0]}", "--size", "50x50"), "each side must be"),
    ("geo", ("--size", "1000x1000"), "--size needs --center"),
    ("geo", ("--bbox", "8.02,47.0,8.01,47.01"), "W < E"),
    ("geo", ("--resolution", "0.01"), "--resolution"),
    ("geo", ("--center", "95,200", "--size", "1000x1000"), "latitude must be in -90..90"),
    ("geo", ("--center", "121.47,31.23", "--size", "1000x1000"), "swapped? give LAT,LON"),  # was "window nan"
    ("geo", ("--center", f"{APEX[0]},{APEX[1]}", "--size", "1000x1000"), "swapped? give LAT,LON"),
    ("osm-away", (), "no building footprint lies in the window"),
])
def test_bad_imports_are_one_line_and_exit_2(cli, tmp_path, make, args, says):
    dem = tmp_path / "dem.tif"
    extra = ()
    if make == "text":
        dem.write_text("not a raster")
    elif make == "nodata":
        write_geographic(dem, nodata=-9999.0)
    elif make == "nocrs":
        write_geographic(dem, crs=None)
    else:
        write_geographic(dem, cone=False)
    if make == "osm-away":
        osm_buildings(tmp_path / "far.osm", (9.5, 46.5))
        extra = ("--buildings", str(tmp_path / "far.osm"))
    r = cli("scene", "import", "--dem", str(dem), "--name", "x", *args, *extra, "--out", str(tmp_path / "out"))
    assert r.code == 2, r.err
    assert says in r.err and len(r.err.strip().splitlines()) == 1, r.err


def test_without_the_extra_import_says_how_to_install_it(cli, tmp_path, monkeypatch):
    import sys

    dem = write_geographic(tmp_path / "g.tif", cone=False)
    monkeypatch.setitem(sys.modules, "rasterio", None)  # as if the terrain extra were not installed
    r = cli("scene", "import", "--dem", str(dem), "--name", "x", "--out", str(tmp_path / "out"))
    assert r.code == 2 and 'pip install -e ".[terrain]"' in r.err and len(r.err.strip().splitlines()) == 1


def test_geojson_footprints_import_like_osm(cli, tmp_path):
    """The same two buildings as GeoJSON polygons (properties height / building:levels)."""
    import json
    import re

    osm = tmp_path / "two.osm"
    expected = osm_buildings(osm, APEX)
    nodes = {int(i): (float(lon), float(lat)) for i, lat, lon in
             re.findall(r'<node id="(\d+)" lat="([-\d.]+)" lon="([-\d.]+)"', osm.read_text())}
    features = []
    for way, props in zip(re.findall(r"<way .*?</way>", osm.read_text()), ({"height": 25}, {"building:levels": 4}),
                          strict=True):
        ring = [list(nodes[int(r)]) for r in re.findall(r'<nd ref="(\d+)"/>', way)]
        features.append({"type": "Feature", "properties": {"building": "yes", **props},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}})
    (tmp_path / "two.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    dem = write_geographic(tmp_path / "flat.tif", cone=False)
    r = cli("scene", "import", "--dem", str(dem), "--buildings", str(tmp_path / "two.geojson"), "--name", "town",
            "--center", f"{APEX[1]},{APEX[0]}", "--size", "1600x1400", "--resolution", "10",
            "--out", str(tmp_path / "out"))
    assert r.code == 0, r.err
    scene = load_scene(tmp_path / "out" / "town.toml")
    for cx, cy, _, height in expected:
        assert ground_at(scene, [[800.0 + cx, 700.0 + cy]])[0] - BASE_M == pytest.approx(height, abs=0.05)


def test_an_import_says_its_height_both_ways_and_never_overwrites_unasked(cli, tmp_path):
    dem = write_geographic(tmp_path / "g.tif", cone=False)
    args = ("scene", "import", "--dem", str(dem), "--name", "plain", "--agl", "60", "--out", str(tmp_path / "out"))
    r = cli(*args)
    assert r.code == 0, r.err
    import re

    from fwcli.world.mission import load_mission

    said = float(re.search(r"altitude_m = ([0-9.]+) in the scene frame", r.out.replace("\n", " ")).group(1))
    mission, scene = load_mission(tmp_path / "out" / "plain-mission.toml")
    start = mission.paths[0].start_xy
    ground_z = ground_at(scene, start)[0] - scene.geo.ground_elevation_m
    assert said == pytest.approx(mission.altitude_m) and said - ground_z == pytest.approx(60.0, abs=0.05)
    before = (tmp_path / "out" / "plain.toml").read_text()
    again = cli(*args)
    assert again.code == 2 and "exist already" in again.err and "--overwrite" in again.err
    assert (tmp_path / "out" / "plain.toml").read_text() == before
    assert cli(*args, "--overwrite").code == 0
