"""The motion-primitive planner: closed-form arcs, depth checks on synthetic images, real flights."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwcli.evaluate.episode import run_episode
from fwcli.flight.wind import ground_course
from fwcli.methods.mpp import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    DepthFrame,
    MotionPrimitivePlanner,
    MPPConfig,
    drift,
    heading_rate,
    rollout,
)
from fwcli.simulation import Simulation, episode_spec
from fwcli.world.camera import CameraConfig
from fwcli.world.mission import load_mission
from tests.worlds import write_world

G = 9.81
CAM = CameraConfig()


def test_arc_end_states_match_the_closed_form():
    v, bank = 30.0, math.radians(45.0)
    radius = v * v / (G * math.tan(bank))
    quarter = (math.pi / 2) / abs(heading_rate(bank, v))
    end = rollout(0.0, 0.0, 0.0, v, np.array([[bank]]), (quarter,), 0.05)[0, -1]
    # A right (clockwise) quarter turn from heading east ends at (R, -R) heading south.
    assert end[:3] == pytest.approx([radius, -radius, -math.pi / 2], abs=1e-6)
    # Delay straight for 1 s, then a left half turn: (30 + 0, 2R), heading west.
    half = math.pi / abs(heading_rate(bank, v))
    end = rollout(0.0, 0.0, 0.0, v, np.array([[0.0], [-bank]]), (1.0, half), 0.05)[0, -1]
    assert end[:3] == pytest.approx([30.0, 2 * radius, math.pi], abs=1e-6)
    assert end[3] == pytest.approx(1.0 + half)


def frame(depth_value: float) -> DepthFrame:
    depth = np.full((CAM.height_px, CAM.width_px), depth_value, dtype=np.float32)
    return DepthFrame(depth, (0.0, 0.0, 40.0), 0.0, 0.0, 0.0, CAM)


def test_a_wall_at_100_m_rejects_samples_beyond_100_minus_r():
    f = frame(100.0)
    x = np.arange(15.0, 160.0, 1.0)  # nearer, the safety window would overflow the image
    points = np.column_stack([x, np.zeros_like(x), np.full_like(x, 40.0)])
    r_safe, k = 10.0, 0.05
    radius = r_safe + k * x
    status, _ = f.check(points, radius)
    limit = (100.0 - r_safe) / (1.0 + k)  # x + r = 100
    assert np.all(status[x < limit - 1e-6] == FREE)
    assert np.all(status[(x > limit + 1e-6) & (x + radius <= 200.0)] == OCCUPIED)


def test_points_outside_the_field_of_view_are_unknown():
    f = frame(200.0)
    points = np.array([[50.0, 60.0, 40.0], [50.0, -60.0, 40.0], [-20.0, 0.0, 40.0], [50.0, 0.0, 40.0]])
    status, _ = f.check(points, np.full(4, 10.0))
    assert list(status) == [UNKNOWN, UNKNOWN, UNKNOWN, FREE]


def test_empty_sky_accepts_every_primitive_inside_the_field_of_view():
    planner = MotionPrimitivePlanner(MPPConfig(), CAM)
    from fwcli.mdp import EpisodeSpec, Observation

    spec = EpisodeSpec(0, "a", (0.0, 0.0), 0.0, (2000.0, 0.0))
    planner.reset(None, spec)
    depth = np.full((CAM.height_px, CAM.width_px), CAM.max_range_m, dtype=np.float32)
    obs = Observation(depth, 0.0, (0.0, 0.0, 40.0), 0.0, 0.0, 0.0, 0.0, 30.0, spec.target_xy, 30.0)
    planner._frames = [DepthFrame(depth, obs.position, 0.0, 0.0, 0.0, CAM)]
    banks, points = planner._candidates(obs, 5.0 / 30.0)
    c = planner.config
    n_checked = 0
    for pts in points:
        dist = np.hypot(pts[:, 0], pts[:, 1])
        r = c.r_safe_m + c.k_range * dist
        # In view by hand: in front, the window inside the 45 deg half-FOV, and within range.
        half_angle = np.degrees(np.arctan2(np.abs(pts[:, 1]) + r, pts[:, 0]))
        in_view = (pts[:, 0] > 0) & (half_angle < 45.0) & (dist + r <= 200.0)
        commit = dist < 30.0 * (c.t_delay_s + 1.0 / c.plan_hz)
        if np.all(in_view | commit):
            n_checked += 1
            status, _ = planner._status(pts, obs)
            assert np.all(status == FREE)
    assert n_checked >= 10


def fly(folder, boxes, target, episodes=3, altitude=40.0, name="test"):
    scene_toml, mission_toml = write_world(folder, boxes, target=target, bounds=((0, -400, -5), (1600, 400, 300)),
                                           episodes=episodes, altitude=altitude, name=name)
    mission, scene = load_mission(mission_toml)
    sim = Simulation(scene, mission)
    planner = MotionPrimitivePlanner()
    return [run_episode(sim, planner, episode_spec(mission, i, 0), 0) for i in range(episodes)]


def test_flies_a_straight_corridor(tmp_path):
    walls = [((800.0, 60.0, 50.0), (1500.0, 4.0, 100.0)), ((800.0, -60.0, 50.0), (1500.0, 4.0, 100.0))]
    records = fly(tmp_path, walls, target=(1400.0, 0.0), episodes=1)
    for rec in records:
        assert rec.row["outcome"] == "success"
        assert rec.row["min_clearance_m"] > 20.0


def test_avoids_a_single_wall_across_the_path(tmp_path):
    wall = [((500.0, 0.0, 50.0), (6.0, 80.0, 100.0))]
    records = fly(tmp_path, wall, target=(1000.0, 0.0), episodes=2)
    for rec in records:
        assert rec.row["outcome"] == "success", rec.row
        assert rec.row["max_bank_deg"] <= 45.0 + 1e-9
    # The direct path would have hit the wall: the planner really went round it.
    assert all(rec.trajectory[(rec.trajectory.x_m - 500).abs() < 5].y_m.abs().min() > 40.0 for rec in records)


@pytest.mark.parametrize("altitude", [pytest.param(15.0, marks=pytest.mark.slow), 20.0,
                                      pytest.param(30.0, marks=pytest.mark.slow)])
def test_low_flight_over_an_empty_plane_is_not_blocked_by_the_ground(tmp_path, altitude):
    """The ground below flight level is no obstacle to level primitives: 1100 m east over a flat
    plane at 15-30 m, every episode reaches the target with no emergency turn."""
    records = fly(tmp_path, [], target=(1140.0, 0.0), episodes=1, altitude=altitude)
    assert [r.row["outcome"] for r in records] == ["success"]
    assert all(r.row["mpp_emergency_turns"] == 0 for r in records)


@pytest.mark.slow
def test_at_low_altitude_a_wall_across_the_path_is_still_avoided(tmp_path):
    wall = [((500.0, 0.0, 30.0), (6.0, 80.0, 60.0))]
    records = fly(tmp_path, wall, target=(1000.0, 0.0), episodes=2, altitude=20.0)
    assert all(rec.row["outcome"] == "success" for rec in records), [r.row["outcome"] for r in records]
    assert all(rec.trajectory[(rec.trajectory.x_m - 500).abs() < 5].y_m.abs().min() > 40.0 for rec in records)


def test_a_full_turn_in_wind_ends_downwind_by_the_wind_times_its_time():
    """A constant bank is a constant turn rate through the air: after one full turn the air
    track closes, so over the ground the primitive ends exactly wind x time downwind."""
    omega = abs(heading_rate(math.radians(30.0), 30.0))
    period = 2 * math.pi / omega
    points = rollout(0.0, 0.0, 0.3, 30.0, np.array([[math.radians(30.0)]]), (period,), 0.05)
    drifted = drift(points, 30.0, (4.0, -7.0))
    np.testing.assert_allclose(points[0, -1, :2], [0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(drifted[0, -1, :2], [4.0 * period, -7.0 * period], atol=1e-6)
    assert ground_course(0.0, 30.0, 0.0, 10.0) == pytest.approx(math.atan2(10.0, 30.0))


def test_in_wind_the_planners_primitives_move_as_the_x8_flown_in_jsbsim_moves(tmp_path):
    """A 30 deg bank primitive flown in JSBSim in calm air and in a 10 m/s wind from the north:
    the wind moves the flown point 4 s on by what the wind-aware prediction moves (within 1 m; the
    roll-in lag both share cancels), and not by what the still-air arcs from the ground course
    move (off by metres)."""
    import dataclasses

    from fwcli.mdp import Bank

    scene_toml, mission_toml = write_world(tmp_path, [], target=(1400.0, 0.0),
                                           bounds=((0, -800, -5), (1600, 800, 300)), episodes=1)
    calm, scene = load_mission(mission_toml)
    windy = dataclasses.replace(calm, wind=dataclasses.replace(calm.wind, speed_mps=10.0, from_deg=0.0))
    bank, t_end = -math.radians(30.0), 4.0
    flown, predicted = {}, {}
    for name, mission in (("calm", calm), ("windy", windy)):
        spec = episode_spec(mission, 0, 0)
        for knows in (True, False):
            sim = Simulation(scene, mission)
            obs = sim.reset(spec)
            planner = MotionPrimitivePlanner(MPPConfig(knows_wind=knows), CameraConfig())
            planner.reset(mission, spec)
            banks, points = planner._candidates(obs, 0.05)
            k = int(np.flatnonzero(np.isclose(banks, bank))[0])  # the first: the bank held to the end
            at = int(np.flatnonzero(np.isclose(points[k, :, 3], t_end))[0])  # a time every horizon reaches
            predicted[name, knows] = points[k, at, :2]
        t_delay = planner.config.t_delay_s
        sim.reset(spec)
        sim.advance(t_delay, Bank(0.0))
        sim.advance(t_end - t_delay, Bank(bank))
        flown[name] = np.array(sim.state.position[:2])
    shift = flown["windy"] - flown["calm"]
    assert np.linalg.norm(shift - (0.0, -10.0 * t_end)) < 2.0  # the wind's own drift, south
    aware = np.linalg.norm(predicted["windy", True] - predicted["calm", True] - shift)
    still = np.linalg.norm(predicted["windy", False] - predicted["calm", False] - shift)
    assert aware < 1.0 and still > 2.0 and still > 10 * aware, (aware, still)  # measured: 0.09 and 2.9 m
