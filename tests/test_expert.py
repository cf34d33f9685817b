"""The clearance map, the heading-aware cost-to-go and the privileged expert, on analytic scenes."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import trimesh

from fwcli.evaluate.episode import run_episode
from fwcli.methods.expert import Expert, ExpertConfig
from fwcli.methods.registry import entry, make_method
from fwcli.simulation import Simulation, episode_spec
from fwcli.world import geometry as geo
from fwcli.world.clearance import ClearanceMap, heading_cost_to_go, slab_points
from fwcli.world.mission import load_mission
from tests.worlds import write_world

BOUNDS = ((0.0, -400.0, -5.0), (1600.0, 400.0, 300.0))


def box_scene(centre=(500.0, 0.0, 50.0), size=(20.0, 20.0, 100.0)) -> trimesh.Trimesh:
    b = trimesh.creation.box(extents=size)
    b.apply_translation(centre)
    return b


def test_clearance_to_a_box_is_the_distance_to_its_face_within_a_cell():
    cm = ClearanceMap.build(box_scene(), *BOUNDS, altitude_m=40.0, cell_m=4.0)
    # 50 m and 150 m east of the box's east face (x = 510), and 100 m north of its north face.
    for xy, true in (((560.0, 0.0), 50.0), ((660.0, 2.0), 150.0), ((500.0, 110.0), 100.0)):
        got = float(cm.obstacle_at(np.array([xy]))[0])
        # Conservative: never more than the truth, at most a cell and a half-diagonal less.
        assert true - 4.0 - 2.9 <= got <= true + 1e-9, (xy, got)
    # The edge distance is exact at a cell centre: 2 m and 398 m from the west and north edges.
    assert cm.edge_at(np.array([[2.0, 0.0]]))[0] == pytest.approx(2.0)


def test_surfaces_outside_the_slab_are_not_obstacles():
    low = box_scene(centre=(500.0, 0.0, 20.0), size=(20.0, 20.0, 40.0))  # roof 40 m; slab 48..68 m
    cm = ClearanceMap.build(low, *BOUNDS, altitude_m=60.0, cell_m=4.0)
    assert np.isinf(cm.obstacle_m).all()


def test_a_cable_sagging_between_the_cut_planes_is_marked_along_its_length():
    # A near-level cable 0.15 m thick, from 40.4 m to 40.1 m over 400 m: no horizontal plane
    # every 0.5 m meets more than a piece of it, yet every cell under it must be an obstacle.
    pts = np.column_stack([np.linspace(300, 700, 40), np.zeros(40), np.linspace(40.4, 40.1, 40)])
    cable = trimesh.util.concatenate(geo.tube(pts, 0.15))
    found = slab_points(cable, 32.0, 48.0, step_m=2.0)
    xs = np.sort(found[:, 0])
    assert xs.min() < 305 and xs.max() > 695 and np.diff(xs).max() < 12.0
    cm = ClearanceMap.build(cable, *BOUNDS, altitude_m=40.0, cell_m=4.0)
    assert cm.obstacle_at(np.array([[x, 0.0] for x in range(310, 700, 10)])).max() == 0.0


def test_the_heading_field_costs_what_flying_costs():
    """Empty scene: facing the goal costs about the straight distance (less the goal radius);
    facing away costs at least a half turn of radius R more."""
    empty = box_scene(centre=(0.0, 0.0, -50.0), size=(10.0, 10.0, 10.0))  # below every slab
    cm = ClearanceMap.build(empty, *BOUNDS, altitude_m=40.0, cell_m=4.0)
    radius = 110.0
    field = heading_cost_to_go(cm, (1400.0, 0.0), 30.0, 12.0, 50.0, 0.0, radius)
    start = np.array([[400.0, 0.0]])
    ahead = float(field.at(cm, start, np.array([0.0]))[0])
    assert 970.0 - 15 <= ahead <= 970.0 * 1.08
    behind = float(field.at(cm, start, np.array([math.pi]))[0])
    assert behind >= ahead + 0.8 * math.pi * radius


def test_the_heading_field_counts_lattice_moves_exactly():
    """Empty scene, every metre weighing 1: a move costs its length L = R * 2 pi / 24 and
    carries the X8 at most round(L / cell) = 7 cells east whatever its heading and turn, so
    from a cell 1000 m west of the goal, facing it, the nearest cell of the 30 m goal disc
    (28 m short of the goal) is ceil(972 / 28) = 35 moves away, and straight ahead is such a
    path: the cost is exactly 35 L. A cell the disc covers costs 0 on every heading."""
    empty = box_scene(centre=(0.0, 0.0, -50.0), size=(10.0, 10.0, 10.0))
    cm = ClearanceMap.build(empty, *BOUNDS, altitude_m=40.0, cell_m=4.0)
    radius = 110.0
    length = radius * 2 * math.pi / 24
    assert round(length / 4.0) == 7
    field = heading_cost_to_go(cm, (1402.0, 2.0), 30.0, 12.0, 50.0, 0.0, radius)
    i, j, _ = cm.cells(np.array([[402.0, 2.0], [1402.0, 2.0]]))
    assert field.cost[i[0], j[0], 0] == pytest.approx(35 * length, rel=1e-12)
    assert (field.cost[i[1], j[1]] == 0.0).all()


def test_in_a_steady_wind_the_field_costs_air_metres_and_turns_drift_downwind():
    """Empty scene, every metre weighing 1, a 10 m/s wind along x. Facing the goal 1000 m away,
    the cost is the air metres flown: the ground distance times V / (V + w) with the wind
    behind, V / (V - w) into it (30 / 40 and 30 / 20), within the lattice's rounding (a move's
    ground run is rounded to whole 4 m cells: 38.4 m to 40 behind, 19.2 m to 20 into it). Facing
    away, the turn drifts downwind: with the wind behind the goal, the half turn carries the X8
    towards it, so turning back costs less than the still-air half turn; into it, more."""
    empty = box_scene(centre=(0.0, 0.0, -50.0), size=(10.0, 10.0, 10.0))
    cm = ClearanceMap.build(empty, *BOUNDS, altitude_m=40.0, cell_m=4.0)
    radius, w, v = 110.0, 10.0, 30.0
    goal, start = (1400.0, 0.0), np.array([[400.0, 0.0]])
    fields = {wx: heading_cost_to_go(cm, goal, 30.0, 12.0, 50.0, 0.0, radius, wind_en=(wx, 0.0), airspeed_mps=v)
              for wx in (-w, 0.0, w)}
    ahead = {wx: float(f.at(cm, start, np.array([0.0]))[0]) for wx, f in fields.items()}
    behind = {wx: float(f.at(cm, start, np.array([math.pi]))[0]) for wx, f in fields.items()}
    assert ahead[w] == pytest.approx(ahead[0.0] * v / (v + w), rel=0.08)
    assert ahead[-w] == pytest.approx(ahead[0.0] * v / (v - w), rel=0.08)
    # The turn back: in still air about pi R on top of the run; with the wind behind the goal
    # it drifts the circle (pi R / V s of it) w pi R / V metres goalwards, so it costs less.
    turn = {wx: behind[wx] - ahead[wx] for wx in fields}
    assert turn[w] < turn[0.0] < turn[-w]
    assert behind[w] < behind[0.0] < behind[-w]


def test_the_expert_is_registered_as_privileged():
    e = entry("expert")
    assert e.kind == "privileged" and not e.trainable
    assert isinstance(make_method("expert", options={"depth": 2}), Expert)


def fly(tmp_path, boxes, target, episodes=3, start=(40.0, 0.0)):
    _, mission_toml = write_world(tmp_path, boxes, start=start, target=target, bounds=BOUNDS, episodes=episodes)
    mission, scene = load_mission(mission_toml)
    sim = Simulation(scene, mission)
    expert = Expert(ExpertConfig())
    return [run_episode(sim, expert, episode_spec(mission, i, 0), 0) for i in range(episodes)]


def test_the_expert_goes_round_a_wall_across_the_path(tmp_path):
    records = fly(tmp_path, [((500.0, 0.0, 50.0), (6.0, 160.0, 100.0))], target=(1000.0, 0.0))
    for rec in records:
        assert rec.row["outcome"] == "success", rec.row
        t = rec.trajectory
        assert t.clearance_m.min() > 5.0
        # The straight line would have met the wall: it passed beyond the wall's end (80 m).
        assert t[(t.x_m - 500).abs() < 5].y_m.abs().min() > 80.0


def test_the_expert_turns_back_for_a_target_behind_it(tmp_path):
    """A target 500 m behind the start (heading east): the field says turn round, and the
    look-ahead flies the turn inside the scene."""
    records = fly(tmp_path, [], start=(800.0, 0.0), target=(300.0, 0.0), episodes=2)
    assert [r.row["outcome"] for r in records] == ["success"] * 2


def test_the_expert_refuses_to_fly_blind():
    with pytest.raises(RuntimeError, match="see_scene"):
        Expert().reset(None, None)


def test_without_frames_the_expert_flies_the_same_episode(tmp_path):
    """The expert says it reads no depth, so the runner renders none; rendering them (as a
    method that reads them gets) must not change a single step of its flight."""
    class Seeing(Expert):
        reads_depth = True

        def act(self, obs):
            self.shapes.append(None if obs.depth is None else obs.depth.shape)
            return super().act(obs)

    _, mission_toml = write_world(tmp_path, [((500.0, 0.0, 50.0), (6.0, 160.0, 100.0))], start=(40.0, 0.0),
                                  target=(1000.0, 0.0), bounds=BOUNDS, episodes=1)
    mission, scene = load_mission(mission_toml)
    runs = {}
    for cls in (Seeing, type("Blind", (Seeing,), {"reads_depth": False})):
        expert = cls(ExpertConfig())
        expert.shapes = []
        runs[cls.reads_depth] = (run_episode(Simulation(scene, mission), expert, episode_spec(mission, 0, 0), 0),
                                 expert.shapes)
    (seeing, seen), (blind, unseen) = runs[True], runs[False]
    assert set(unseen) == {None} and None not in seen and len(seen) == len(unseen) > 10
    pd.testing.assert_frame_equal(seeing.trajectory, blind.trajectory)
    assert seeing.row["outcome"] == blind.row["outcome"] == "success"


def _observation_at(x: float, y: float, course: float, airspeed: float = 30.0):
    from fwcli.mdp import Observation

    return Observation(depth=None, t_s=0.0, position=(x, y, 40.0), course_rad=course, heading_rad=course,
                       bank_rad=0.0, pitch_rad=0.0, airspeed_mps=airspeed, target_xy=(1000.0, 0.0), goal_radius_m=30.0)


def test_first_facing_is_how_far_each_action_leaves_the_course_off_the_target(tmp_path):
    """An empty plane, course east at (700, -300), the target at (1000, 0), 45 deg to the left.
    Straight on, the model flies 30 m east in the first second with the wings level, so the
    target is then atan2(300, 270) off the course; each left turn leaves it less far off, each
    right turn further (30, 45 and 60 deg fly the same first second: the bank saturates)."""
    from fwcli.mdp import Observation

    _, mission_toml = write_world(tmp_path, [], start=(40.0, 0.0), target=(1000.0, 0.0), bounds=BOUNDS)
    mission, scene = load_mission(mission_toml)
    expert = Expert()
    expert.see_scene(scene)
    expert.reset(mission, episode_spec(mission, 0, 0))
    obs = Observation(depth=None, t_s=0.0, position=(700.0, -300.0, 40.0), course_rad=0.0, heading_rad=0.0,
                      bank_rad=0.0, pitch_rad=0.0, airspeed_mps=30.0, target_xy=(1000.0, 0.0), goal_radius_m=30.0)
    expert.action_costs(obs)
    f = expert.first_facing
    assert f[0] == pytest.approx(math.atan2(300.0, 270.0), abs=1e-9)
    assert f[7] == f[0]  # keep, with no waypoint yet: straight on
    assert f[1] == pytest.approx(f[3], abs=1e-9) and f[3] == pytest.approx(f[5], abs=1e-9)
    assert f[2] == pytest.approx(f[4], abs=1e-9) and f[4] == pytest.approx(f[6], abs=1e-9)
    assert f[1] < f[0] - 0.05 and f[2] > f[0] + 0.05


def test_in_a_crosswind_the_model_crabs_and_flies_the_course_at_the_reduced_ground_speed(tmp_path):
    """Wind from the north (blowing south at 10 m/s), course east, straight on for 3 s: the
    autopilot holds the course by crabbing into the wind, so the ground speed is
    sqrt(30^2 - 10^2) = 28.28 m/s and the end is 84.85 m east, on the line. The still-air model
    puts it at 90 m."""
    from dataclasses import replace

    from fwcli.flight.wind import Wind

    _, mission_toml = write_world(tmp_path, [], start=(40.0, 0.0), target=(1000.0, 0.0), bounds=BOUNDS)
    mission, scene = load_mission(mission_toml)
    windy = replace(mission, wind=Wind(speed_mps=10.0, from_deg=0.0))
    tail = replace(mission, wind=Wind(speed_mps=10.0, from_deg=270.0))  # from the west: 40 m/s over the ground
    expert = Expert()  # one instance: its clearance map and field are built once
    expert.see_scene(scene)
    straight = int(np.flatnonzero((expert._sequences == 0).all(axis=1))[0])  # yaw change 0, three times
    ends = {}
    for m, knows in ((windy, True), (windy, False), (tail, True)):
        expert.config = ExpertConfig(knows_wind=knows)
        expert.reset(m, episode_spec(m, 0, 0))
        ends[m.wind.from_deg, knows] = expert.predicted_ends(_observation_at(100.0, 0.0, 0.0))[straight]
    np.testing.assert_allclose(ends[0.0, True], [100.0 + 3 * math.sqrt(30.0**2 - 10.0**2), 0.0], atol=1e-6)
    np.testing.assert_allclose(ends[0.0, False], [190.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(ends[270.0, True], [220.0, 0.0], atol=1e-6)


def test_knowing_the_wind_brings_the_model_nearer_the_flown_aircraft(tmp_path):
    """Random 3-action sequences flown in JSBSim in a 10 m/s wind: where the X8 is 3 s later
    against where each model put it. The wind-aware model must be nearer at the median."""
    from dataclasses import replace

    from fwcli.flight.wind import Wind
    from fwcli.mdp import action_to_waypoint

    _, mission_toml = write_world(tmp_path, [], start=(40.0, 0.0), target=(1500.0, 0.0), bounds=BOUNDS, episodes=1)
    mission, scene = load_mission(mission_toml)
    mission = replace(mission, wind=Wind(speed_mps=10.0, from_deg=30.0))
    sim = Simulation(scene, mission)
    experts = {k: Expert(ExpertConfig(knows_wind=k)) for k in (True, False)}
    spec = episode_spec(mission, 0, 0)
    obs = sim.reset(spec, False)
    for e in experts.values():
        e.see_scene(scene)
        e.reset(mission, spec)
    rng = np.random.default_rng(3)
    errors = {True: [], False: []}
    waypoint = None
    for _ in range(6):
        seq = rng.integers(0, 7, 3)  # turns and straight on (not "keep": it would leave the scene)
        index = int(np.flatnonzero((experts[True]._sequences == seq).all(axis=1))[0])
        predicted = {}
        for k, e in experts.items():
            e._waypoint = waypoint
            predicted[k] = e.predicted_ends(obs)[index]
        o, w = obs, waypoint
        for a in seq:
            w = action_to_waypoint(int(a), o, w, mission.waypoint_distance_m)
            assert sim.advance(mission.decision_period_s, w) is None
            o = sim.observe(False)
        for k in errors:
            errors[k].append(math.dist(o.position[:2], predicted[k]))
        obs, waypoint = o, w
    aware, still = np.median(errors[True]), np.median(errors[False])
    assert aware < 0.5 * still and still > 15.0, (errors)  # 10 m/s for 3 s is 30 m of drift
