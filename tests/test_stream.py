"""The training stream: seed partitions, drawn worlds within their stated ranges, the env."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwcli.learning.worlds import (
    SURVEY_STREAM,
    TRAIN_SEEDS,
    VALIDATION_RANGE,
    VALIDATION_SEED,
    WIDE_VALIDATION_RANGE,
    WorldStream,
    partition,
    stream_kinds,
    stream_seed,
)
from fwcli.world import geometry as geo
from fwcli.world.collision import CollisionWorld
from fwcli.world.drawn import DISTANCE_M, MAX_BEARING_DEG, START_SECTOR_DEG, START_SECTOR_M
from fwcli.world.generators import TURN_RADIUS_M
from fwcli.world.scene import geometry_sha256
from fwcli.world.stream import (
    ALTITUDE_AGL_M,
    BASE_KINDS,
    HARD_DIFFICULTY,
    HARD_KINDS,
    PAPER_ALTITUDES_M,
    STREAM_KINDS,
    stream_world,
)


def test_the_partitions_are_disjoint_and_the_stream_draws_only_training_seeds():
    assert partition(0) == "shipped"
    assert partition(VALIDATION_SEED) == "validation"
    assert all(partition(s) == "validation" for s in (VALIDATION_RANGE[0], VALIDATION_RANGE[-1]))
    assert all(partition(s) == "training" for s in TRAIN_SEEDS)
    assert partition(WIDE_VALIDATION_RANGE[0]) == partition(WIDE_VALIDATION_RANGE[-1]) == "validation"
    assert partition(VALIDATION_RANGE[0] - 1) == partition(WIDE_VALIDATION_RANGE[-1] + 1) == "training"
    drawn = {stream_seed(run, stream, n) for run in range(3) for stream in (0, 1, SURVEY_STREAM) for n in range(3000)}
    assert {partition(s) for s in drawn} == {"training"}
    assert len(drawn) == 3 * 3 * 3000  # no two draws share a world
    assert stream_seed(5, 1, 17) == stream_seed(5, 1, 17)
    with pytest.raises(ValueError):
        partition(-1)


@pytest.mark.parametrize("kind", ["open", "field"])
def test_drawn_missions_keep_to_their_ranges(kind):
    for seed in range(1, 21):
        w = stream_world(kind, seed)
        m, s = w.mission, w.scene
        (path,) = m.paths
        start, target = np.array(path.start_xy), np.array(path.target_xy)
        assert DISTANCE_M[0] <= np.linalg.norm(target - start) <= DISTANCE_M[1]
        to_target = math.degrees(math.atan2(*(target - start)[::-1]))
        off = (to_target - path.heading_deg + 180) % 360 - 180
        assert abs(off) <= MAX_BEARING_DEG + 1e-6
        assert ALTITUDE_AGL_M[0] <= w.params["altitude_agl_m"] <= ALTITUDE_AGL_M[1]
        for p in (start, target):  # bounds at least 2 R beyond start and target
            assert np.all(p - np.array(s.bounds_min[:2]) >= 2 * TURN_RADIUS_M)
            assert np.all(np.array(s.bounds_max[:2]) - p >= 2 * TURN_RADIUS_M)
        if kind == "field":
            clearance = CollisionWorld(s.mesh).clearance((*start, m.altitude_m), np.eye(3))
            assert clearance >= 10.0, (seed, clearance)


@pytest.mark.parametrize("kind", ["open", "field"])
def test_log_heights_map_the_same_draw_through_the_log(kind):
    # rng.uniform(a, b) is a + (b - a) U: either law reads the same U, so a world's log height is
    # lo (hi / lo) ** ((h_uniform - lo) / (hi - lo)) and the rest of its draws are unchanged.
    lo, hi = ALTITUDE_AGL_M
    for seed in range(1, 13 if kind == "open" else 4):
        flat, logged = stream_world(kind, seed), stream_world(kind, seed, "log")
        u = (flat.params["altitude_agl_m"] - lo) / (hi - lo)
        assert logged.params["altitude_agl_m"] == pytest.approx(lo * (hi / lo) ** u, abs=0.12)
        assert {k: v for k, v in logged.params.items() if k != "altitude_agl_m"} == \
            {k: v for k, v in flat.params.items() if k != "altitude_agl_m"}
        assert logged.scene.name == flat.scene.name + "-log"
    if kind == "open":  # the heights alone (a field world takes a while to build)
        low = [stream_world(kind, seed, "log").params["altitude_agl_m"] < 30.0 for seed in range(1, 201)]
        assert 0.14 <= np.mean(low) <= 0.32  # ln 1.5 / ln 6 = 0.226 (uniform: 0.10); 3 sigma of 200 draws
    city = stream_world("city", 3)
    assert stream_world("city", 3, "log").params == city.params  # the paper kinds fly their lanes' levels
    with pytest.raises(ValueError, match="altitudes"):
        stream_world(kind, 1, "normal")


def test_a_field_world_leaves_room_to_turn_ahead_of_its_start():
    # Level rays from the start at flight level, across the sector ahead: the first surface each
    # meets stands beyond the sector (hills and rolling ground included: they are the mesh too).
    for seed in range(1, 16):
        w = stream_world("field", seed)
        (path,) = w.mission.paths
        psi = math.radians(path.heading_deg) + np.radians(np.linspace(-START_SECTOR_DEG, START_SECTOR_DEG, 61))
        dirs = np.column_stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)])
        origins = np.tile([*path.start_xy, w.mission.altitude_m], (len(psi), 1))
        locs, ray, _ = w.scene.mesh.ray.intersects_location(origins, dirs, multiple_hits=False)
        first = np.full(len(psi), np.inf)
        np.minimum.at(first, ray, np.linalg.norm(locs - origins[ray], axis=1))
        assert first.min() > START_SECTOR_M, (seed, first.min())


def test_a_world_without_a_route_is_rejected_before_the_expert_flies():
    import dataclasses

    import trimesh

    from fwcli.learning.worlds import check_flyable

    w = stream_world("open", 5)
    (path,) = w.mission.paths
    assert check_flyable(w).accepted
    # A ring wall round the target, above flight level: no arc reaches the goal disc.
    ring = trimesh.creation.annulus(r_min=60.0, r_max=64.0, height=400.0)
    ring.apply_translation([*path.target_xy, 0.0])
    mesh = trimesh.util.concatenate([w.scene.mesh, ring])
    walled = dataclasses.replace(w, scene=dataclasses.replace(w.scene, mesh=mesh))
    verdict = check_flyable(walled)
    assert (verdict.accepted, verdict.reason, verdict.fly_s) == (False, "no route", 0.0)


@pytest.mark.parametrize("kind", HARD_KINDS)
def test_drawn_hard_worlds_keep_to_their_ranges_and_stay_flyable_by_construction(kind):
    for seed in range(1, 5):
        w = stream_world(kind, seed)
        (path,) = w.mission.paths
        assert HARD_DIFFICULTY[0] <= w.params["difficulty"] <= HARD_DIFFICULTY[1]
        assert PAPER_ALTITUDES_M[kind][0] <= w.mission.altitude_m <= PAPER_ALTITUDES_M[kind][1]
        assert geo.min_turn_radius_m(path.expected_array) >= 1.1 * TURN_RADIUS_M, w.params
        x, y = path.target_xy
        assert w.scene.bounds_min[0] <= x - 2 * TURN_RADIUS_M and x + 2 * TURN_RADIUS_M <= w.scene.bounds_max[0]
        assert w.scene.bounds_min[1] <= y - 2 * TURN_RADIUS_M and y + 2 * TURN_RADIUS_M <= w.scene.bounds_max[1]
        if kind == "city-hard":
            # The block stands where drawn: see_m ahead of the jog, across the avenue it leaves.
            jog_x, avenue_y = ((w.params["early_m"], 300.0) if path.name == "b-a-b"
                               else (w.params["late_m"], 100.0 if path.name == "a-to-b" else 500.0))
            origin = [[jog_x, avenue_y, w.mission.altitude_m]]
            hit, _, _ = w.scene.mesh.ray.intersects_location(origin, [[1.0, 0.0, 0.0]], multiple_hits=False)
            assert hit[0][0] - jog_x == pytest.approx(w.params["see_m"], abs=0.01), w.params


def test_a_hard_city_refuses_jogs_that_do_not_fit():
    from fwcli.world.generators import hard_city

    with pytest.raises(ValueError, match="do not fit"):
        hard_city(1, 0.5, early_m=200.0, late_m=300.0)


def test_a_stream_world_is_a_function_of_its_kind_and_seed():
    a, b, c = stream_world("field", 11), stream_world("field", 11), stream_world("field", 12)
    assert geometry_sha256(a.scene.mesh) == geometry_sha256(b.scene.mesh) != geometry_sha256(c.scene.mesh)
    assert a.mission == b.mission


def test_drawn_canyons_stay_flyable_by_construction():
    for seed in range(1, 9):
        w = stream_world("valley", seed)
        (path,) = w.mission.paths
        assert geo.min_turn_radius_m(path.expected_array) >= 1.1 * TURN_RADIUS_M, w.params


def test_the_stream_env_moves_to_a_new_world_every_k_episodes():
    from fwcli.learning.stream_env import StreamEnv

    env = StreamEnv(run_seed=3, stream=0, episodes_per_world=2, kinds=("open",))
    names = []
    for i in range(5):
        obs, info = env.reset(seed=i if i == 0 else None)
        names.append(info["world"])
        assert env.observation_space.contains(obs)
        obs, reward, terminated, truncated, info = env.step(0)
        assert np.isfinite(reward)
    assert names[0] == names[1] != names[2] == names[3] != names[4]
    assert env.worlds.accepted["open"] == 3 and env.worlds.rejected["open"] == 0


def test_the_world_stream_counts_what_it_rejects(monkeypatch):
    import fwcli.learning.worlds as W

    verdicts = iter([False, True, False, False, True])
    monkeypatch.setattr(W, "check_flyable",
                        lambda world, sim=None, expert=None: W.Verdict(next(verdicts), "collision", 0.0, 0.0))
    stream = WorldStream(0, kinds=("open",), make_sim=lambda s, m: None)
    next(stream), next(stream)
    assert stream.accepted["open"] == 2 and stream.rejected["open"] == 3
    assert stream.rejection_rate() == {"open": pytest.approx(0.6)}


def test_scene_build_writes_a_field_world_that_loads(cli, tmp_path):
    from fwcli.world.mission import load_mission

    r = cli("scene", "build", "field", "--seed", "3", "--out", str(tmp_path))
    assert r.code == 0, r.err
    mission, scene = load_mission(tmp_path / "missions" / "stream-field-s3.toml")
    assert scene.sha256 == geometry_sha256(stream_world("field", 3).scene.mesh)
    bad = cli("scene", "build", "forest", "--stream", "--out", str(tmp_path))
    assert bad.code == 2 and "unknown stream kind" in bad.err
    r = cli("scene", "build", "open", "--seed", "3", "--stream", "--altitudes", "log", "--out", str(tmp_path))
    assert r.code == 0, r.err
    mission, scene = load_mission(tmp_path / "missions" / "stream-open-s3-log.toml")
    assert mission.altitude_m == stream_world("open", 3, "log").mission.altitude_m
    bad = cli("scene", "build", "city", "--altitudes", "log", "--out", str(tmp_path))
    assert bad.code == 2 and "--stream" in bad.err


def test_the_survey_writes_its_table(cli, tmp_path):
    r = cli("scene", "survey", "--kinds", "open", "--worlds", "1", "--out", str(tmp_path / "s"))
    assert r.code == 0, r.err
    text = (tmp_path / "s" / "survey.md").read_text()
    assert "| open | 1 |" in text
    bad = cli("scene", "survey", "--kinds", "forest", "--out", str(tmp_path / "t"))
    assert bad.code == 2


def test_training_runs_on_the_stream_and_says_so(tmp_path):
    import json

    from fwcli.learning.request import TrainRequest
    from fwcli.learning.train import train_method
    from fwcli.perception.models import ENCODER_STEM, encoder_record

    final = train_method(TrainRequest(method="ppo", episodes=2, out=tmp_path / "run", envs=1, worlds="stream-hard",
                                      episodes_per_world=1))
    manifest = json.loads(final.with_suffix(".json").read_text())
    assert manifest["worlds"] == "stream-hard" and manifest["episodes_per_world"] == 1
    assert manifest["kinds"] == list(STREAM_KINDS) and stream_kinds("stream") == BASE_KINDS
    assert manifest["episodes"] >= 2
    assert manifest["encoder"] == encoder_record(ENCODER_STEM)  # the one its envs read, by name and hash
    with pytest.raises(ValueError, match="--worlds must be one of"):
        train_method(TrainRequest(method="ppo", episodes=1, out=tmp_path / "other", worlds="everywhere"))


def test_a_windy_stream_draws_each_worlds_wind_from_its_seed():
    from fwcli.learning.worlds import WorldStream
    from fwcli.world.stream import CALM, DrawnAir, windy

    calm = stream_world("open", 77)
    assert windy(calm, CALM) is calm and calm.mission.wind.speed_mps == 0.0
    air = DrawnAir(8.0, "moderate")
    a, b = windy(calm, air), windy(stream_world("open", 77), air)
    assert a.mission.wind == b.mission.wind  # a function of the world
    assert a.params["wind_mps"] == a.mission.wind.speed_mps and a.scene is calm.scene
    stream = WorldStream(3, kinds=("open", "field"), check=False, make_sim=lambda s, m: None, air=air)
    winds = [next(stream)[0].mission.wind for _ in range(30)]
    assert all(0.0 <= w.speed_mps <= 8.0 and 0.0 <= w.from_deg < 360.0 for w in winds)
    assert len({(w.speed_mps, w.from_deg) for w in winds}) == 30 and max(w.speed_mps for w in winds) > 4.0
    assert {w.turbulence for w in winds} == {"none", "light", "moderate"}  # never above the most asked
    logged = WorldStream(3, kinds=("open", "field"), check=False, make_sim=lambda s, m: None, altitudes="log")
    flat = WorldStream(3, kinds=("open", "field"), check=False, make_sim=lambda s, m: None)
    for _ in range(4):  # the same worlds, their heights drawn through the log
        (a, _), (b, _) = next(logged), next(flat)
        assert a.scene.name == b.scene.name + "-log" and a.params["heading_deg"] == b.params["heading_deg"]


def test_gusts_and_latency_are_drawn_after_the_steady_wind_which_stays_as_it_was():
    from fwcli.world.stream import DrawnAir, windy

    worlds = [stream_world("open", seed) for seed in range(40)]
    steady = [windy(w, DrawnAir(8.0, "light")) for w in worlds]
    gusty = [windy(w, DrawnAir(8.0, "light", gust_mps=5.0, latency_ms=200.0)) for w in worlds]
    for a, b in zip(steady, gusty, strict=True):
        assert (a.mission.wind.speed_mps, a.mission.wind.from_deg, a.mission.wind.turbulence) == (
            b.mission.wind.speed_mps, b.mission.wind.from_deg, b.mission.wind.turbulence)
        assert a.mission.wind.gust_mps == 0.0 and 0.0 <= b.mission.wind.gust_mps <= 5.0
        assert b.params["latency_ms"] in (0.0, 50.0, 100.0, 150.0, 200.0)
    gusts = [w.params for w in gusty if "gust_mps" in w.params]
    assert 10 <= len(gusts) <= 30  # about half the worlds
    assert all(2.0 <= g["gust_at_s"] <= 20.0 and 0.0 <= g["gust_from_deg"] < 360.0 for g in gusts)
    assert len({w.params["latency_ms"] for w in gusty}) == 5
    assert windy(worlds[3], DrawnAir(latency_ms=100.0)).params == windy(stream_world("open", 3),
                                                                        DrawnAir(latency_ms=100.0)).params
    assert DrawnAir(latency_ms=100.0).record() == {"wind_mps_max": 0.0, "turbulence_max": "none",
                                                   "latency_ms_max": 100.0}


def test_a_wind_drawn_over_the_disc_of_vectors_is_strong_as_often_as_its_area_says():
    """Uniform over the disc of radius W, P(speed > s) = 1 - (s / W)^2: above 2W/3 in 5/9 of the
    worlds (uniform in speed: 1/3); the direction and every later draw stay as they were."""
    from fwcli.world.stream import DrawnAir, windy

    worlds = [stream_world("open", seed) for seed in range(300)]
    speed = [windy(w, DrawnAir(12.0, "light")) for w in worlds]
    vector = [windy(w, DrawnAir(12.0, "light", wind_draw="vector")) for w in worlds]
    strong = np.mean([w.mission.wind.speed_mps > 8.0 for w in vector])
    assert abs(strong - 5 / 9) < 0.08 and abs(np.mean([w.mission.wind.speed_mps > 8.0 for w in speed]) - 1 / 3) < 0.08
    for a, b in ((x.mission.wind, y.mission.wind) for x, y in zip(speed, vector, strict=True)):
        assert (a.from_deg, a.turbulence) == (b.from_deg, b.turbulence)
        # The same uniform u: speed W u against W sqrt(u) (both kept to 2 decimals).
        if a.speed_mps > 0.5:
            assert b.speed_mps == pytest.approx(12.0 * math.sqrt(a.speed_mps / 12.0), abs=0.02)
    with pytest.raises(ValueError, match="wind_draw"):
        DrawnAir(12.0, wind_draw="gaussian")


def test_wind_for_fixed_worlds_is_refused_in_one_line(cli, tmp_path):
    for args in (("--worlds", "fixed", "--wind-mps", "5"), ("--wind-mps", "20"), ("--turbulence", "gale"),
                 ("--worlds", "fixed", "--turbulence", "light"), ("--encoder-runtime", "tensorrt"),
                 ("--altitudes", "normal"), ("--worlds", "shipped", "--altitudes", "log"),
                 ("--near-kinds", "open"), ("--near-starts", "0.3", "--near-kinds", "open,mars"),
                 ("--near-starts", "0.3", "--near-kinds", "city-hard"),
                 ("--worlds", "fixed", "--without-kinds", "city"),
                 ("--without-kinds", "city-hard"), ("--without-kinds", "city,mars"), ("--without-kinds", ","),
                 ("--without-kinds", "city,line-cruising,valley,open,field"),
                 ("--without-kinds", "open", "--near-starts", "0.3", "--near-kinds", "open")):
        r = cli("train", "--method", "dagger", "--episodes", "1", *args, "--out", str(tmp_path / "run"))
        assert r.code == 2 and len(r.err.strip().splitlines()) == 1, r.err
    assert not (tmp_path / "run").exists()


def test_kinds_held_out_of_training_are_never_flown_and_the_manifest_says_so(tmp_path):
    """--without-kinds: a leave-kinds-out run (fly the held-out kinds' worlds as kinds it never
    saw). Everything but the open field held out: every episode flies an open world."""
    import json

    import pandas as pd

    from fwcli.learning.request import TrainRequest
    from fwcli.learning.train import train_method
    from fwcli.learning.trainer import make_env
    from fwcli.learning.worlds import stream_kinds
    from fwcli.world.stream import STREAM_KINDS

    held_out = tuple(k for k in STREAM_KINDS if k != "open")
    assert stream_kinds("stream-hard", held_out) == ("open",)
    assert stream_kinds("stream", ("city", "valley")) == ("line-cruising", "open", "field")
    with pytest.raises(ValueError, match="no kind"):
        train_method(TrainRequest(method="ppo", episodes=1, out=tmp_path / "none", envs=1, worlds="stream",
                                  without_kinds="city,line-cruising,valley,open,field"))
    final = train_method(TrainRequest(method="ppo", episodes=2, out=tmp_path / "run", envs=1, worlds="stream-hard",
                                      without_kinds=",".join(held_out), episodes_per_world=1))
    manifest = json.loads(final.with_suffix(".json").read_text())
    assert manifest["kinds"] == ["open"] and manifest["without_kinds"] == list(held_out)
    log = pd.read_csv(tmp_path / "run" / "log.csv")
    assert log.episodes.iloc[-1] >= 2
    env = make_env("stream-hard", 1, 0, without_kinds=held_out)()  # a training env process's stream
    assert env.worlds.kinds == ("open",) and env.world.kind == "open"
    env.close()


def test_a_stream_goes_on_from_its_position():
    """A resumed run's envs are new processes: told the position a checkpoint kept, a new
    stream env flies the world the old one would have flown next, not its first world again."""
    from fwcli.learning.stream_env import StreamEnv

    a = StreamEnv(run_seed=3, stream=0, episodes_per_world=1, kinds=("open",))
    first = a.reset(seed=0)[1]["world"]
    for _ in range(2):
        a.reset()
    b = StreamEnv(run_seed=3, stream=0, episodes_per_world=1, kinds=("open",))
    b.worlds_drawn = a.worlds_drawn
    assert a.reset()[1]["world"] == b.reset(seed=0)[1]["world"] != first
    assert a.worlds_drawn == b.worlds_drawn >= 4


def test_a_run_resumes_only_with_the_options_it_started_with(cli, tmp_path):
    """A run's recipe.json keeps what decides its episodes; resuming it with another share of
    near starts (or stream, or seed) would mix two runs, so it is refused in one line and the run
    is left as it was. A run from before the file gets one from the command that resumes it."""
    import json

    from fwcli.errors import UserError
    from fwcli.learning.runs import check_recipe

    run = tmp_path / "run"
    recipe = {"method": "dagger", "seed": 0, "near_starts": 0.0, "worlds": "stream-hard", "entropy": None}
    check_recipe(run, recipe)
    check_recipe(run, dict(recipe))  # the same: resumed
    with pytest.raises(UserError, match="--near-starts 0.0; this command asks for --near-starts 0.3"):
        check_recipe(run, {**recipe, "near_starts": 0.3})
    assert json.loads((run / "recipe.json").read_text()) == recipe
    r = cli("train", "--method", "dagger", "--episodes", "1", "--worlds", "stream-hard", "--out", str(run))
    assert r.code == 2 and len(r.err.strip().splitlines()) == 1, r.err
    assert "started with --altitudes (default)" in r.err and "asks for --altitudes uniform" in r.err
    assert "--no-memory" in r.err.split("asks for")[1]
    assert sorted(p.name for p in run.iterdir()) == ["recipe.json"]
    older = tmp_path / "older"
    older.mkdir()
    (older / "checkpoint.pt").write_bytes(b"")
    check_recipe(older, recipe)
    assert json.loads((older / "recipe.json").read_text()) == recipe


def test_training_on_the_shipped_scenes_is_the_papers_protocol_and_is_labelled_so(tmp_path):
    import json

    from fwcli.learning.request import TrainRequest
    from fwcli.learning.train import train_method
    from fwcli.learning.worlds import shipped_worlds
    from fwcli.methods.policy import load_policy
    from fwcli.report.tables import run_label

    worlds = shipped_worlds()
    assert [s.name for s, _ in worlds] == ["city", "line-cruising", "valley"]
    assert all(s.mesh_path.name == f"{s.name}.glb" and m.name == s.name for s, m in worlds)  # the files, as flown
    final = train_method(TrainRequest(method="ppo", episodes=2, out=tmp_path / "run", envs=1, worlds="shipped"))
    manifest = json.loads(final.with_suffix(".json").read_text())
    assert manifest["worlds"] == "shipped" and manifest["seen_scenes"] is True
    flown = load_policy("ppo", final.with_suffix(""))
    label = run_label({"config": {"method": "ppo"}, "method": {"weights": flown.provenance}})
    assert label == "ppo (trained on the shipped scenes)"
    assert run_label({"config": {"method": "ppo"}, "method": {"weights": {"worlds": "stream"}}}) == "ppo"


def test_a_snapshot_keeps_its_runs_encoder_and_worlds(tmp_path):
    """`fwcli select` flies snapshots: each must read the encoder its run trained on."""
    import json

    import torch

    from fwcli.learning.runs import TrainingRun
    from fwcli.perception.models import ENCODER_STEM, encoder_record

    manifest = {"encoder": encoder_record(ENCODER_STEM), "worlds": "shipped", "seed": 3, "reward": "full"}
    run = TrainingRun(tmp_path, ["episodes"], "checkpoint.pt", manifest)
    run.snapshot(torch.nn.Linear(2, 2), 480, 512, {"state_dim": 2}, 9000)
    saved = json.loads((tmp_path / "snapshots" / "policy-ep500.json").read_text())
    assert saved["encoder"] == manifest["encoder"] and saved["worlds"] == "shipped" and saved["seed"] == 3
    assert "reward" not in saved and saved["episodes"] == 512 and saved["config"] == {"state_dim": 2}


def test_a_near_start_stands_on_the_path_within_its_arc_of_the_target():
    from fwcli.mdp import TURN_RADIUS_M as R
    from fwcli.mdp import EpisodeSpec
    from fwcli.simulation import NEAR_START_ARC_R, NEAR_START_HEADING_DEG, near_start_spec
    from fwcli.world.mission import Mission, MissionPath

    # An L: 1000 m east, then 500 m north to the target. Every near start falls on the second leg
    # (heading north, 90 deg), 500 - y metres of arc before the target.
    path = MissionPath("l", (0.0, 0.0), 0.0, (1000.0, 500.0), ((0.0, 0.0), (1000.0, 0.0), (1000.0, 500.0)))
    mission = Mission("m", "s", 40.0, 30.0, 30.0, 1, 0, (path,))
    spec = EpisodeSpec(7, "l", (0.0, 0.0), 0.0, (1000.0, 500.0), seed=3)
    rng = np.random.default_rng(0)
    arcs, offsets = [], []
    for _ in range(300):
        s = near_start_spec(mission, spec, rng)
        assert s.start_xy[0] == pytest.approx(1000.0) and (s.index, s.path, s.target_xy) == (7, "l", spec.target_xy)
        arcs.append((500.0 - s.start_xy[1]) / R)
        offsets.append(math.degrees(s.heading_rad) - 90.0)
    lo, hi = NEAR_START_ARC_R
    assert lo <= min(arcs) < lo + 0.1 and hi - 0.1 < max(arcs) <= hi
    assert max(abs(o) for o in offsets) <= NEAR_START_HEADING_DEG and max(offsets) > 50 and min(offsets) < -50
    # A function of the generator alone; on a path shorter than the arc, the path's start.
    a, b = (near_start_spec(mission, spec, np.random.default_rng(5)) for _ in range(2))
    assert a == b
    short = MissionPath("l", (0.0, 0.0), 0.0, (40.0, 0.0), ((0.0, 0.0), (40.0, 0.0)))
    s = near_start_spec(Mission("m", "s", 40.0, 30.0, 30.0, 1, 0, (short,)), spec, rng)
    assert s.start_xy == (0.0, 0.0) and abs(math.degrees(s.heading_rad)) <= NEAR_START_HEADING_DEG


def test_the_stream_env_starts_near_the_target_when_asked():
    from fwcli.learning.stream_env import StreamEnv
    from fwcli.mdp import TURN_RADIUS_M as R

    with pytest.raises(ValueError, match="share"):
        StreamEnv(run_seed=3, kinds=("open",), near_starts=1.5)
    env = StreamEnv(run_seed=3, stream=0, episodes_per_world=2, kinds=("open",), near_starts=1.0)
    for i in range(2):
        obs, info = env.reset(seed=i if i == 0 else None)
        spec = info["spec"]
        # Every start is within 3 R of arc, so within 3 R in a straight line, of the target.
        assert math.dist(spec.start_xy, spec.target_xy) <= 3 * R + 1e-6
        assert env.observation_space.contains(obs)


def test_near_starts_can_be_kept_to_some_kinds_of_world():
    from fwcli.learning.stream_env import StreamEnv
    from fwcli.mdp import TURN_RADIUS_M as R
    from fwcli.simulation import episode_spec

    with pytest.raises(ValueError, match="kinds"):
        StreamEnv(run_seed=3, kinds=("open",), near_starts=1.0, near_kinds=("field",))
    env = StreamEnv(run_seed=3, stream=0, episodes_per_world=1, kinds=("open", "field"), near_starts=1.0,
                    near_kinds=("open",))
    seen = set()
    for i in range(6):
        _, info = env.reset(seed=0 if i == 0 else None, options={"episode": i})
        seen.add(info["kind"])
        if info["kind"] == "open":  # every episode there starts within 3 R of arc of the target
            assert math.dist(info["spec"].start_xy, info["spec"].target_xy) <= 3 * R + 1e-6
        else:  # a field world flies its episode from the path's start, as without near starts
            assert info["spec"] == episode_spec(env.mission, i, env.mission.seed)
            assert math.dist(info["spec"].start_xy, info["spec"].target_xy) > 3 * R
    assert seen == {"open", "field"}
