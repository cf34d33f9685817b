"""Shipped scenes and missions: reproducible, clear at start and target, flyable; bad input refused."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest
import trimesh

from fwcli.errors import UserError
from fwcli.world import geometry
from fwcli.world.build import generate, regenerate
from fwcli.world.collision import CollisionWorld
from fwcli.world.frames import body_to_scene
from fwcli.world.mission import MIN_CLEARANCE_M, load_mission
from fwcli.world.raycast import RayCaster
from fwcli.world.scene import geometry_sha256, glb_triangles, load_scene, shipped_scene_names, shipped_scene_outline

SCENES = ["city", "city-hard", "line-cruising", "line-cruising-hard", "open", "valley", "valley-hard"]
HARD = ["city-hard", "line-cruising-hard", "valley-hard"]
OBSTACLE_SCENES = ["city", "line-cruising", "valley", *HARD]
R_45_DEG = 30.0**2 / (9.81 * math.tan(math.radians(45.0)))  # 91.7 m
# What the sweep demands beyond the body: room for the autopilot's tracking error.
SWEEP_CLEARANCE_M = 8.0


def test_shipped_scenes_are_the_paper_three_the_open_field_and_the_hard_tier():
    assert shipped_scene_names() == SCENES


@pytest.fixture(scope="module", params=SCENES)
def shipped(request):
    scene = load_scene(request.param)
    mission, _ = load_mission(request.param, scene)
    return scene, mission, CollisionWorld(scene.mesh)


def test_regenerating_with_the_seed_gives_the_same_mesh(shipped):
    scene, _, _ = shipped
    regenerated = regenerate(scene.meta)
    assert geometry_sha256(regenerated.mesh) == scene.meta["geometry_sha256"] == scene.sha256
    assert len(scene.mesh.faces) < 200_000  # a few MB at most


def test_starts_and_targets_are_clear_and_inside(shipped):
    scene, mission, world = shipped
    for p in mission.paths:
        z = mission.altitude_of(p)
        for x, y in (p.start_xy, p.target_xy):
            assert scene.contains(x, y, z)
            assert world.clearance((x, y, z), np.eye(3)) >= MIN_CLEARANCE_M


def test_every_flight_path_is_flyable(shipped):
    """Sweep the X8's body along each expected path at the mission altitude, heading along
    the path: it must keep clear of every surface, and no bend may be tighter than a 45 deg
    bank turn at 30 m/s allows."""
    _, mission, world = shipped
    for p in mission.paths:
        pts = geometry.resample(p.expected_array, 2.0)
        heading = np.arctan2(np.gradient(pts[:, 1]), np.gradient(pts[:, 0]))
        clearances = [
            world.clearance((x, y, mission.altitude_of(p)), body_to_scene(0.0, 0.0, h))
            for (x, y), h in zip(pts, heading, strict=True)
        ]
        assert min(clearances) >= SWEEP_CLEARANCE_M, (p.name, min(clearances))
        # The hard tier's bends are tighter by design, but keep a 10 % margin.
        margin = 1.1 if mission.name.endswith("-hard") else 1.0
        assert geometry.min_turn_radius_m(p.expected_array) >= margin * R_45_DEG, p.name
        assert math.dist(p.expected[0], p.start_xy) < 1.0 and math.dist(p.expected[-1], p.target_xy) < 1.0


@pytest.mark.parametrize("name", OBSTACLE_SCENES)  # the open field has no obstacle, by design
def test_a_straight_line_would_hit_something_in_each_scene(name):
    """The obstacles are on the way: flying straight from start to target is not enough."""
    mission, scene = load_mission(name)
    world = CollisionWorld(scene.mesh)
    blocked = 0
    for p in mission.paths:
        a, b = np.array(p.start_xy), np.array(p.target_xy)
        h = math.atan2(*(b - a)[::-1])
        for t in np.linspace(0, 1, 400):
            x, y = a + t * (b - a)
            if world.collides((x, y, mission.altitude_m), body_to_scene(0, 0, h)):
                blocked += 1
                break
    assert blocked >= 1


@pytest.mark.parametrize("name", [*OBSTACLE_SCENES, "open"])
def test_bounds_stand_two_turn_radii_beyond_every_target(name):
    """A wide pass at the target has room to turn back inside the scene."""
    scene = load_scene(name)
    mission, _ = load_mission(name, scene)
    for p in mission.paths:
        x, y = p.target_xy
        assert scene.bounds_min[0] <= x - 2 * R_45_DEG and x + 2 * R_45_DEG <= scene.bounds_max[0], p.name
        assert scene.bounds_min[1] <= y - 2 * R_45_DEG and y + 2 * R_45_DEG <= scene.bounds_max[1], p.name
        # ... over ground: the scene's mesh lies under every corner of that square.
        for dx in (-1, 1):
            for dy in (-1, 1):
                corner = np.array([[x + dx * 2 * R_45_DEG, y + dy * 2 * R_45_DEG, 500.0]])
                depth, face = RayCaster(scene.mesh).first_hit(corner, np.array([[0.0, 0.0, -1.0]]))
                assert face[0] >= 0, (p.name, dx, dy)


def test_a_scene_toml_keeps_large_seeds_and_the_difficulty_exactly(tmp_path):
    from fwcli.flight.aircraft import GeoReference
    from fwcli.world.scene import scene_toml

    text = scene_toml("w", "w.glb", (0, 0, 0), (100, 100, 100), GeoReference(),
                      {"generator": "valley", "seed": 198256322, "difficulty": 0.25})
    assert "seed = 198256322" in text and "difficulty = 0.25" in text
    assert "difficulty" not in scene_toml("w", "w.glb", (0, 0, 0), (1, 1, 1), GeoReference(), {"difficulty": 0.0})


def test_difficulty_zero_is_the_shipped_tier_and_out_of_range_is_refused():
    for kind in ("city", "line-cruising", "valley"):
        assert geometry_sha256(generate(kind, 0, 0.0).mesh) == load_scene(kind).sha256
    hard = generate("valley", 0, 1.0)
    assert geometry_sha256(hard.mesh) == load_scene("valley-hard").sha256
    with pytest.raises(UserError, match="difficulty must be in"):
        generate("valley", 0, 1.5)
    with pytest.raises(UserError, match="applies to"):
        generate("open", 0, 0.5)


def _visible(caster: RayCaster, eye: np.ndarray, point: np.ndarray, heading: float, half_fov_deg: float = 45.0) -> bool:
    """Whether ``point`` is inside a forward camera's horizontal view from ``eye`` and in line of sight."""
    d = point - eye
    off = math.degrees(math.atan2(d[1], d[0]) - heading)
    if abs((off + 180.0) % 360.0 - 180.0) > half_fov_deg:
        return False
    dist, face = caster.first_hit(eye[None], (d / np.linalg.norm(d))[None])
    return face[0] < 0 or dist[0] >= np.linalg.norm(d) - 1.0


def _exits_seen_at_turn_starts(name: str) -> tuple[int, int]:
    """From each inflection of the canyon's path (where a turn at the bend's radius must begin:
    the heading's extreme), how many of the path's points from the next inflection (the bend's
    exit) on to 300 m past it a 90 deg camera sees; and how many bends were checked."""
    scene = load_scene(name)
    mission, _ = load_mission(name, scene)
    caster = RayCaster(scene.mesh)
    path = geometry.resample(mission.path("west-east").expected_array, 2.0)
    s = geometry.arc_length(path)
    heading = np.unwrap(np.arctan2(np.gradient(path[:, 1]), np.gradient(path[:, 0])))
    # Smoothed over 60 m (the TOML rounds the path to 0.1 m); an extreme within 150 m either side.
    heading = np.convolve(np.pad(heading, 15, mode="edge"), np.ones(31) / 31, mode="valid")
    window = 75
    near = [heading[max(i - window, 0):i + window + 1] for i in range(len(path))]
    inflections = [i for i in range(len(path)) if heading[i] in (near[i].max(), near[i].min())]
    seen = bends = 0
    z = mission.altitude_m
    for a, b in pairwise(inflections):
        bends += 1
        eye = np.array([*path[a], z])
        for j in range(b, len(path)):
            if s[j] > s[b] + 300.0:
                break
            seen += _visible(caster, eye, np.array([*path[j], z]), heading[a])
    return seen, bends


def test_the_hard_canyon_hides_each_bends_exit_where_the_turn_must_begin():
    """The paper's claim to test: a planner that samples only what it sees cannot plan through
    the bend. In valley-hard no point of the canyon from a bend's exit on is in view when the
    turn has to begin; in the shipped Valley some are (so the check can tell them apart)."""
    seen, bends = _exits_seen_at_turn_starts("valley-hard")
    assert bends >= 2 and seen == 0
    seen_shipped, bends_shipped = _exits_seen_at_turn_starts("valley")
    assert bends_shipped >= 2 and seen_shipped > 0


def test_the_hard_city_blocks_each_avenue_within_view_of_its_cross_street():
    """Each avenue a city-hard path leaves is blocked by a building across it, 150-200 m on from
    where the path turns off (in the camera's 200 m range when the turn begins): flying on
    along the avenue hits its face."""
    scene = load_scene("city-hard")
    mission, _ = load_mission("city-hard", scene)
    caster = RayCaster(scene.mesh)
    world = CollisionWorld(scene.mesh)
    turns = 0
    for p in mission.paths:
        path = geometry.resample(p.expected_array, 2.0)
        off_avenue = np.min(np.abs(path[:, 1:2] - np.array([[100.0, 300.0, 500.0]])), axis=1) > 0.01
        leaving = np.flatnonzero(off_avenue[1:] & ~off_avenue[:-1]) + 1
        for i in leaving:
            turns += 1
            eye = np.array([*path[i - 1], mission.altitude_m])
            dist, face = caster.first_hit(eye[None], np.array([[1.0, 0.0, 0.0]]))
            assert face[0] >= 0 and 150.0 <= dist[0] <= 200.0, (p.name, path[i - 1], dist[0])
            assert world.collides(tuple(eye + np.array([dist[0], 0.0, 0.0])), np.eye(3))
    assert turns == 4  # a-to-b and c-to-b turn off once, b-a-b twice


def _hanging_heights(name: str) -> dict[str, np.ndarray]:
    """Per flight path: heights of every surface that stands more than 5 m clear of what is under
    it (wires, pylon tops) within 45 m of the path, cast straight down through up to four layers
    on a 0.25 m grid across it."""
    scene = load_scene(name)
    mission, _ = load_mission(name, scene)
    caster = RayCaster(scene.mesh)
    out = {}
    for p in mission.paths:
        path = geometry.resample(p.expected_array, 2.0)
        across = np.arange(-45.0, 45.01, 0.25)
        xy = (path[:, None, :] + across[None, :, None] * geometry.left_normals(path)[:, None, :]).reshape(-1, 2)
        down = np.tile([0.0, 0.0, -1.0], (len(xy), 1))
        z = np.full(len(xy), 300.0)
        found = []
        for _ in range(4):
            dist, face = caster.first_hit(np.column_stack([xy, z]), down)
            top = z - dist
            gap, under = caster.first_hit(np.column_stack([xy, top - 0.5]), down)
            found.append(top[(face >= 0) & (under >= 0) & (gap > 5.0)])
            z = np.where(face >= 0, top - 0.5, -1e3)
        out[p.name] = np.concatenate(found)
    return out


def test_the_hard_power_line_has_wires_at_flight_level_and_under_it():
    """Within 45 m of every lane of line-cruising-hard something hangs at flight level (within
    8 m: the spurs' cables) and something under it (8-30 m below: the low lines); beside the
    shipped scene's lanes nothing hangs that low."""
    altitude = load_mission("line-cruising-hard")[0].altitude_m
    for name, heights in _hanging_heights("line-cruising-hard").items():
        assert np.any(np.abs(heights - altitude) < 8.0), name
        assert np.any((heights < altitude - 8.0) & (heights > altitude - 30.0)), name
    for name, heights in _hanging_heights("line-cruising").items():
        assert not np.any((heights < altitude - 8.0) & (heights > altitude - 30.0)), name


def test_catenary_sags_by_the_given_amount():
    p, q = np.array([0.0, 0.0, 40.0]), np.array([200.0, 0.0, 40.0])
    pts = geometry.catenary(p, q, 8.0, n=101)
    assert pts[0, 2] == pytest.approx(40.0) and pts[-1, 2] == pytest.approx(40.0)
    assert pts[:, 2].min() == pytest.approx(32.0, abs=1e-3)
    assert pts[50, 2] == pytest.approx(32.0, abs=1e-3)


def test_min_turn_radius_of_a_circle():
    t = np.linspace(0, np.pi, 400)
    circle = np.column_stack([150.0 * np.cos(t), 150.0 * np.sin(t)])
    assert geometry.min_turn_radius_m(circle) == pytest.approx(150.0, rel=1e-3)


# --- a user's own mesh and mission -------------------------------------------------------------


def user_scene(tmp_path):
    ground = trimesh.creation.box(extents=(800.0, 400.0, 2.0))
    ground.apply_translation((400.0, 200.0, -1.0))
    tower = trimesh.creation.box(extents=(30.0, 30.0, 100.0))
    tower.apply_translation((400.0, 200.0, 50.0))
    mesh = trimesh.util.concatenate([ground, tower])
    mesh.export(tmp_path / "mine.stl")
    (tmp_path / "mine.toml").write_text(
        'name = "mine"\nmesh = "mine.stl"\n[bounds]\nmin = [0, 0, 0]\nmax = [800, 400, 300]\n')
    return tmp_path / "mine.toml"


MISSION = """name = "mine"
scene = "mine.toml"
altitude_m = 40
[[paths]]
name = "a"
start = [{sx}, 200]
heading_deg = 0
target = [760, 200]
expected = [[{sx}, 200], [760, 200]]
"""


def test_user_mesh_and_mission_load(tmp_path, cli):
    user_scene(tmp_path)
    (tmp_path / "mission.toml").write_text(MISSION.format(sx=40))
    r = cli("scene", "show", str(tmp_path / "mine.toml"), "--mission", str(tmp_path / "mission.toml"),
            "--out", str(tmp_path / "show"))
    assert r.code == 0, r.err
    assert (tmp_path / "show" / "mine_map.png").is_file()
    assert (tmp_path / "show" / "mine_a_depth.png").is_file()


def _write(path, content):
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif isinstance(content, str):
        path.write_text(content)
    elif content is not None:
        content.export(path)
    return path


@pytest.mark.parametrize(
    ("name", "content", "needle"),
    [
        ("missing.glb", None, "no such mesh file"),
        ("junk.glb", b"not a mesh at all" * 10, "cannot read mesh"),
        ("empty.obj", "# nothing\n", "no triangles"),
        ("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "degenerate"),
        ("tiny.stl", trimesh.creation.box(extents=(0.5, 0.3, 0.2)), "spans"),
        ("mesh.xyz", "1 2 3", "unsupported mesh format"),
    ],
)
def test_bad_meshes_give_one_line_and_exit_2(tmp_path, cli, name, content, needle):
    path = _write(tmp_path / name, content)
    r = cli("scene", "show", str(path), "--out", str(tmp_path / "out"))
    assert r.code == 2
    lines = r.err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.err


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (MISSION.format(sx=40) + "colour = 'red'\n", "unknown key"),
        (MISSION.format(sx=40).replace("altitude_m = 40", "altitude_m = 'high'"), "must be a number"),
        (MISSION.format(sx=40).replace("altitude_m = 40", "altitude_m = -40"), "outside"),
        (MISSION.format(sx=400), "inside an obstacle"),
        (MISSION.format(sx=-50), "outside the scene bounds"),
        (MISSION.format(sx=40).replace("[[paths]]", "[randomisation]\npath = 'sometimes'\n[[paths]]"),
         "'path' must be one of"),
        (MISSION.format(sx=40).replace('expected = [[40, 200], [760, 200]]', 'expected = [[40, 200]]'), "at least 2"),
        (MISSION.format(sx=40).replace("[[paths]]", "[wind]\nturbulence = 'gale'\n[[paths]]"),
         "'turbulence' must be one of none, light, moderate, severe"),
    ],
)
def test_bad_missions_give_one_line_and_exit_2(tmp_path, cli, text, needle):
    user_scene(tmp_path)
    (tmp_path / "mission.toml").write_text(text)
    r = cli("scene", "show", str(tmp_path / "mine.toml"), "--mission", str(tmp_path / "mission.toml"),
            "--out", str(tmp_path / "out"))
    assert r.code == 2
    lines = r.err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.err


def test_scene_list_and_build(cli, tmp_path):
    r = cli("scene", "list")
    assert r.code == 0 and all(name in r.out for name in SCENES)
    r = cli("scene", "build", "city", "--seed", "7", "--out", str(tmp_path))
    assert r.code == 0, r.err
    scene = load_scene(tmp_path / "scenes" / "city-s7.toml")
    mission, _ = load_mission(tmp_path / "missions" / "city-s7.toml")
    assert scene.sha256 == geometry_sha256(generate("city", 7).mesh)
    assert scene.sha256 != load_scene("city").sha256
    assert len(mission.paths) == 3
    r = cli("scene", "build", "forest")
    assert r.code == 2 and "unknown scene kind" in r.err
    r = cli("scene", "build", "valley", "--difficulty", "0.5", "--out", str(tmp_path))
    assert r.code == 0, r.err
    half = load_scene(tmp_path / "scenes" / "valley-d0.5.toml")
    assert half.meta["difficulty"] == 0.5 and half.sha256 == geometry_sha256(generate("valley", 0, 0.5).mesh)
    for bad in (["valley", "--difficulty", "2"], ["open", "--difficulty", "0.5"]):
        r = cli("scene", "build", *bad, "--out", str(tmp_path))
        assert r.code == 2 and len(r.err.strip().splitlines()) == 1, r.err


def test_the_list_counts_triangles_from_the_glb_header_as_the_loaded_mesh_has_them(tmp_path):
    for name in SCENES:
        scene = load_scene(name)
        lo, hi, triangles = shipped_scene_outline(name)
        assert (lo, hi, triangles) == (scene.bounds_min, scene.bounds_max, len(scene.mesh.faces))
    # Another format: no header to read; the list then loads the mesh.
    box = trimesh.creation.box((10, 10, 10))
    box.export(tmp_path / "box.obj")
    box.export(tmp_path / "box.glb")
    assert glb_triangles(tmp_path / "box.obj") is None and glb_triangles(tmp_path / "box.glb") == 12


def test_the_command_line_starts_without_the_simulation_stack():
    """``fwcli --help``, ``methods`` and ``scene list`` answer at once: none of them imports
    numpy, JSBSim, trimesh, FCL, torch, Gymnasium, matplotlib or pandas (benchmarks/bench_cli.py
    times them)."""
    import subprocess
    import sys

    heavy = ("numpy", "jsbsim", "trimesh", "fcl", "torch", "gymnasium", "matplotlib", "pandas")
    for args in (["--help"], ["methods"], ["scene", "list"]):
        code = (f"import sys; from fwcli.cli import run; rc = run({args!r}); "
                f"print([m for m in {heavy!r} if m in sys.modules])")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        assert out.strip().splitlines()[-1] == "[]", (args, out[-300:])


def test_the_open_field_is_ground_alone_at_the_suite_altitudes_and_bearings():
    """24 paths: flat and rolling ground x bearings 0/45/90/135 deg x 20/40/80 m above the start's
    ground; the flat half is flat, the rolling half within 5 m, and each target 1100 m from its
    start at its bearing off the east heading."""
    scene = load_scene("open")
    mission, _ = load_mission("open", scene)
    assert len(mission.paths) == 24 and mission.randomisation.path == "cycle" and mission.episodes == 96
    z = scene.mesh.vertices[:, 2]
    flat = scene.mesh.vertices[:, 1] < 0.0
    assert np.abs(z[flat]).max() < 1e-3 and np.abs(z).max() <= 5.0 + 1e-6
    world = CollisionWorld(scene.mesh)
    for p in mission.paths:
        ground, bearing, altitude = p.name.split("-")
        dx, dy = np.subtract(p.target_xy, p.start_xy)
        assert math.hypot(dx, dy) == pytest.approx(1100.0, abs=0.2)
        assert math.degrees(math.atan2(dy, dx)) == pytest.approx(float(bearing[1:]), abs=0.01)
        assert p.heading_deg == 0.0
        # Clearance straight below the start is its height above the ground, less the body's half height.
        above = world.clearance((*p.start_xy, mission.altitude_of(p)), np.eye(3)) + 0.15
        assert above == pytest.approx(float(altitude[:-1]), abs=0.5), p.name
