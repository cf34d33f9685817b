"""The rough kinds (terrain flown low, clutter), the held-out kinds and the rule that keeps them
out of training and checkpoint choice, the expert flown low, and depth noise drawn per episode."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwcli.learning.validation_worlds import world_seed
from fwcli.learning.worlds import (
    TRAINABLE_KINDS,
    VALIDATION_RANGE,
    WIDE_VALIDATION_RANGE,
    WORLD_MODES,
    WorldStream,
    partition,
    stream_kinds,
)
from fwcli.world.drawn import START_SECTOR_DEG, START_SECTOR_M, DrawnMission
from fwcli.world.held_out import _distance_to_polyline
from fwcli.world.raycast import RayCaster
from fwcli.world.relief import CELL_M, fractal_surface, spectral_slope
from fwcli.world.rough import LOW_AGL_M
from fwcli.world.stream import ALL_KINDS, HELD_OUT_KINDS, ROUGH_KINDS, stream_world

NEW_KINDS = ROUGH_KINDS + HELD_OUT_KINDS


@pytest.mark.parametrize("beta", [3.0, 3.6])
def test_a_fractal_surface_has_the_power_law_it_was_drawn_with(beta):
    # Well below the corner wavenumber (1 / 5 km) the spectrum is k^-beta; the estimate from the
    # periodogram of one 256 x 256 draw is within a few tenths.
    z = fractal_surface(np.random.default_rng(3), (256, 256), CELL_M, beta, corner_m=5000.0)
    assert z.mean() == pytest.approx(0.0, abs=1e-9) and z.std() == pytest.approx(1.0)
    assert spectral_slope(z, CELL_M, (1 / 800.0, 1 / 40.0)) == pytest.approx(-beta, abs=0.3)


def test_the_rough_kinds_draw_their_height_log_uniform_in_12_to_150_m():
    rng = np.random.default_rng(0)
    agl = np.array([DrawnMission.draw(rng, LOW_AGL_M, "log").agl_m for _ in range(4000)])
    assert agl.min() >= 12.0 and agl.max() <= 150.0
    # P(h < 30 m) = log(30 / 12) / log(150 / 12) = 0.362 for a log-uniform height (n = 4000: sd 0.008)
    assert np.mean(agl < 30.0) == pytest.approx(math.log(2.5) / math.log(12.5), abs=0.03)


@pytest.mark.parametrize("kind", NEW_KINDS)
def test_a_new_kinds_world_is_its_seeds_and_leaves_room_to_turn_ahead_of_its_start(kind):
    # Ray casts from the start: straight down meets the ground the drawn height below; level
    # across the sector ahead, nothing within it.
    for seed in range(1, 7):
        w = stream_world(kind, seed)
        assert w.scene.name == f"stream-{kind}-s{seed}"
        again = stream_world(kind, seed)
        assert np.array_equal(w.scene.mesh.vertices, again.scene.mesh.vertices) and w.params == again.params
        (path,) = w.mission.paths
        caster = RayCaster(w.scene.mesh)
        # The start stands the drawn height above its ground (the plain round it is level).
        down, _ = caster.first_hit(np.array([[*path.start_xy, w.mission.altitude_m]]), np.array([[0.0, 0.0, -1.0]]))
        assert down[0] == pytest.approx(w.params["altitude_agl_m"], abs=2.5 if kind == "canyons" else 0.1)
        if kind == "canyons":
            continue  # its walls stand 70-130 m either side of the track, as a valley's
        # Level rays across the sector ahead meet nothing inside it.
        psi = math.radians(path.heading_deg) + np.radians(np.linspace(-START_SECTOR_DEG, START_SECTOR_DEG, 61))
        dirs = np.column_stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)])
        origins = np.tile([*path.start_xy, w.mission.altitude_m], (len(psi), 1))
        first, _ = caster.first_hit(origins, dirs)
        assert first.min() > START_SECTOR_M, (kind, seed, first.min())


def test_a_canyon_runs_below_the_flight_level_along_its_track_and_the_plateau_stands_above_it():
    for seed in range(1, 6):
        w = stream_world("canyons", seed)
        (path,) = w.mission.paths
        z_fly, p = w.mission.altitude_m, w.params
        caster = RayCaster(w.scene.mesh)
        track = np.asarray(path.expected)[::5]
        down, _ = caster.first_hit(np.column_stack([track, np.full(len(track), z_fly + 500.0)]),
                                   np.tile([0.0, 0.0, -1.0], (len(track), 1)))
        ground = z_fly + 500.0 - down
        # The floor: 0 at the start, 15-40 m below the flight level, with roughness of sd 2 m.
        assert np.all(ground < 9.0) and np.all(ground < z_fly - 5.0), seed
        # Far from the track (and from any branch, which is at most 400 m long), the plateau.
        lo, hi = np.array(w.scene.bounds_min[:2]), np.array(w.scene.bounds_max[:2])
        pts = lo + np.random.default_rng(seed).random((400, 2)) * (hi - lo)
        far = pts[_distance_to_polyline(pts[:, 0], pts[:, 1], np.asarray(path.expected)) > p["half_width_m"] + 420.0]
        down, _ = caster.first_hit(np.column_stack([far, np.full(len(far), z_fly + 500.0)]),
                                   np.tile([0.0, 0.0, -1.0], (len(far), 1)))
        assert np.all(z_fly + 500.0 - down > z_fly + p["plateau_m"] - 8.0), seed


def test_held_out_kinds_are_never_drawn_for_training_or_checkpoint_choice(cli, tmp_path):
    assert not set(HELD_OUT_KINDS) & set(TRAINABLE_KINDS)
    assert set(ALL_KINDS) == set(TRAINABLE_KINDS) | set(HELD_OUT_KINDS)
    for mode in WORLD_MODES:
        assert not set(stream_kinds(mode)) & set(HELD_OUT_KINDS), mode
    assert set(ROUGH_KINDS) <= set(stream_kinds("stream-wide"))
    for kind in HELD_OUT_KINDS:
        with pytest.raises(ValueError, match="held out"):
            WorldStream(0, kinds=("open", kind), check=False)
        with pytest.raises(ValueError, match="held out"):
            world_seed(kind, 0, "select")
        world_seed(kind, 99, "compare")  # flown to measure, never to train or choose
    res = cli("select", str(tmp_path), "--kinds", "city,arches")
    assert res.code == 2 and "held out of checkpoint choice" in res.err
    res = cli("train", "--method", "dagger", "--worlds", "stream-wide", "--without-kinds", "canyons",
              "--out", str(tmp_path / "run"))
    assert res.code == 2 and "not among the kinds" in res.err


def test_the_new_kinds_validation_worlds_are_their_own_and_in_the_validation_partition():
    seeds = {(k, pool, n): world_seed(k, n, pool) for k in ALL_KINDS for pool in ("compare", "select")
             for n in (0, 24) if not (pool == "select" and k in HELD_OUT_KINDS)}
    assert len(set(seeds.values())) == len(seeds)
    assert all(partition(s) == "validation" for s in seeds.values())
    assert all(world_seed(k, 0) in WIDE_VALIDATION_RANGE for k in NEW_KINDS)
    assert world_seed("city", 0) == VALIDATION_RANGE[0]  # the first kinds' seeds as they were


def test_the_expert_flown_low_does_not_take_level_ground_for_an_obstacle():
    from fwcli.methods.expert import Expert
    from fwcli.simulation import episode_spec

    for agl in (12.7, 40.0):
        w = next(stream_world("terrain", s) for s in range(1, 60)
                 if abs(stream_world("terrain", s).params["altitude_agl_m"] - agl) < 30)
        expert = Expert()
        expert.see_scene(w.scene)
        spec = episode_spec(w.mission, 0, w.mission.seed)
        expert.reset(w.mission, spec)
        ((altitude, below),) = expert._maps
        assert below == pytest.approx(min(12.0, 0.6 * w.params["altitude_agl_m"]), abs=0.15)
        # The plain round the start (147 m) lies below the slab: the nearest surface in the slab
        # is beyond it from every point within 100 m of the start.
        gx, gy = np.meshgrid(np.linspace(-100, 100, 21), np.linspace(-100, 100, 21))
        near = np.column_stack([gx.ravel(), gy.ravel()])
        near = near[np.hypot(near[:, 0], near[:, 1]) <= 100.0] + np.array(spec.start_xy)
        assert expert._map.obstacle_at(near).min() > 147.0 - 100.0 - 2 * expert._map.cell_m


def test_depth_noise_is_drawn_per_episode_within_its_bounds():
    from fwcli.learning.stream_env import StreamEnv
    from fwcli.perception.noise import DrawnNoise, NoisyDepth

    drawn = DrawnNoise()
    rng = np.random.default_rng(0)
    draws = [drawn.draw(rng) for _ in range(2000)]
    # a quarter clean (n = 2000: sd 0.0097)
    assert np.mean([d is None for d in draws]) == pytest.approx(0.25, abs=0.03)
    noisy = [d for d in draws if d is not None]
    assert max(d.scale_sigma for d in noisy) <= 0.15 and max(d.blur_px for d in noisy) <= 2.0
    assert max(d.dropout for d in noisy) <= 0.08
    env = StreamEnv(3, 0, 1, ("open",), depth_noise=drawn)
    sources = []
    for _ in range(8):
        env.reset(seed=None)
        sources.append(env.sim.depth_source)
    assert {type(s) for s in sources} <= {NoisyDepth, type(None)} and any(isinstance(s, NoisyDepth) for s in sources)
    env.close()


def test_the_survey_breaks_its_rates_down_by_a_drawn_parameter(cli, tmp_path):
    import pandas as pd

    from fwcli.report.survey import survey_by

    # Eight clutter worlds, densities 1-8: the low half all kept and flown; of the high half,
    # one has no route, one is rejected by the expert's failure, and one of the two kept fails.
    frame = pd.DataFrame({
        "kind": ["clutter"] * 8, "param_groups_per_km2": [1, 2, 3, 4, 5, 6, 7, 8],
        "accepted": [True] * 4 + [False, False, True, True],
        "reason": ["flown"] * 4 + ["no route", "collision", "flown", "flown"],
        "outcome": ["success"] * 4 + ["", "", "success", "collision"]})
    rows = [r for r in survey_by(frame, "groups_per_km2", bins=2).splitlines() if r.startswith("| clutter")]
    assert rows[0].split(" | ")[2:] == ["4", "0.0 [0.0, 49.0]", "100.0 [51.0, 100.0]", "100.0 [51.0, 100.0] |"]
    # high half: 2 of 4 rejected; first episode 2 of the 3 with a route; second 1 of the 2 kept
    assert rows[1].split(" | ")[2:5] == ["4", "50.0 [15.0, 85.0]", "66.7 [20.8, 93.9]"]
    assert rows[1].endswith("50.0 [9.5, 90.5] |")
    res = cli("scene", "survey", "--kinds", "open", "--worlds", "1", "--by", "groups_per_km2",
              "--out", str(tmp_path / "s"))
    assert res.code == 2 and "not drawn by open" in res.err and not (tmp_path / "s").exists()
