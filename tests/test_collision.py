"""Collision and clearance against known geometry, including a thin cable at 30 m/s."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from fwcli.world.collision import BodyBox, CollisionWorld
from fwcli.world.frames import body_to_scene


def wall() -> CollisionWorld:
    slab = trimesh.creation.box(extents=(10.0, 100.0, 100.0))
    slab.apply_translation((55.0, 0.0, 0.0))  # near face at x = 50
    return CollisionWorld(slab)


@pytest.fixture(scope="module")
def wall_world():
    return wall()


def test_touching_and_separated(wall_world):
    level = body_to_scene(0, 0, 0)
    half = BodyBox().length_m / 2
    assert not wall_world.collides((50.0 - half - 0.01, 0, 0), level)
    assert wall_world.collides((50.0 - half + 0.01, 0, 0), level)
    assert wall_world.clearance((30.0, 0, 0), level) == pytest.approx(50.0 - 30.0 - half, abs=1e-6)
    assert wall_world.clearance((50.0 - half + 0.01, 0, 0), level) == 0.0  # overlapping the face


def test_orientation_matters_for_the_wingspan(wall_world):
    # 1.0 m from the wall: the 2.1 m span reaches it when the wings point at it, the 0.8 m
    # length does not.
    assert wall_world.collides((49.0, 0, 0), body_to_scene(0, 0, math.pi / 2))
    assert not wall_world.collides((49.0, 0, 0), body_to_scene(0, 0, 0))


CABLE_RADIUS_M = 0.15
cable = trimesh.creation.cylinder(radius=CABLE_RADIUS_M, segment=[(0, -200, 40), (0, 200, 40)], sections=6)
cable_world = CollisionWorld(cable)


@settings(max_examples=60, deadline=None)
@given(phase=st.floats(0.0, 1.0), dz=st.floats(-0.1, 0.1), heading_deg=st.floats(-40.0, 40.0))
def test_thin_cable_crossed_at_30_mps_is_always_caught(phase, dz, heading_deg):
    speed, dt = 30.0, 1.0 / 120.0
    h = math.radians(heading_deg)
    rotation = body_to_scene(0.0, 0.0, h)
    hits = 0
    for k in range(-40, 40):
        s = (k + phase) * speed * dt
        hits += cable_world.collides((s * math.cos(h), s * math.sin(h), 40.0 + dz), rotation)
    assert hits >= 1


def test_flying_past_the_cable_is_clear():
    rotation = body_to_scene(0.0, 0.0, 0.0)
    for k in range(-40, 40):
        assert not cable_world.collides((k * 0.25, 0.0, 41.0), rotation)
    # The cable is a hexagonal prism: its top is a vertex (r) or a face (r cos 30 deg) away.
    d = cable_world.clearance((0.0, 0.0, 41.0), rotation)
    top = 1.0 - BodyBox().height_m / 2
    assert top - CABLE_RADIUS_M - 1e-6 <= d <= top - CABLE_RADIUS_M * math.cos(math.pi / 6) + 1e-6


def test_a_flight_towards_the_wall_is_stopped_where_its_nose_meets_it():
    """collides_along, the flight's check, skips checks far from the wall; it must still report
    the first contact at the step the closed form gives (the nose, half a length ahead of the
    centre, reaching x = 50) and at the step a plain check every step gives."""
    world = wall()
    level = body_to_scene(0, 0, 0)
    half = BodyBox().length_m / 2
    xs = np.arange(0.0, 60.0, 0.25) + 0.13  # no pose exactly touching: the closed form is unambiguous
    along = next(k for k, x in enumerate(xs) if world.collides_along((x, 0.0, 0.0), level))
    plain = next(k for k, x in enumerate(xs) if world.collides((x, 0.0, 0.0), level))
    assert along == plain == int(np.argmax(xs + half > 50.0))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_a_flights_checks_answer_as_plain_checks_do(seed):
    """A random flight (steps of up to 0.4 m, its attitude re-drawn every sixth step as the
    simulation's guidance period does) weaving round the cable and the wall's corner: at every
    pose the sweep answers what a plain check answers."""
    rng = np.random.default_rng(seed)
    for world, centre in ((cable_world, (0.0, 0.0, 40.0)), (wall_world_at_corner, (50.0, 50.0, 0.0))):
        p = np.array(centre) + rng.uniform(-15.0, 15.0, 3)
        for k in range(240):
            if k % 6 == 0:
                rotation = body_to_scene(*rng.uniform(-0.8, 0.8, 2), rng.uniform(-math.pi, math.pi))
            p = p + rng.uniform(-0.4, 0.4, 3) + 0.1 * (np.array(centre) - p) / 15.0
            assert world.collides_along(tuple(p), rotation) == world.collides(tuple(p), rotation), (seed, k)


wall_world_at_corner = wall()


def test_clearance_is_distance_to_nearest_surface_when_rotated():
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    world = CollisionWorld(box)
    # Wings level, heading 90 deg: the span lies along x, so the tip is 1.05 m from the centre.
    d = world.clearance((10.0, 0.0, 0.0), body_to_scene(0, 0, math.pi / 2))
    assert d == pytest.approx(10.0 - 1.0 - BodyBox().span_m / 2, abs=1e-6)
    assert np.isfinite(d)


def test_a_trajectorys_clearance_is_the_closed_form_and_measured_only_when_asked_for(tmp_path, monkeypatch):
    from fwcli.mdp import Bank, EpisodeSpec
    from fwcli.simulation import Simulation
    from fwcli.world.mission import load_mission
    from tests.worlds import write_world

    scene_toml, mission_toml = write_world(tmp_path, boxes=[])  # the ground alone, its top at z = 0
    mission, scene = load_mission(mission_toml)
    queries = []
    measure = CollisionWorld.clearance
    monkeypatch.setattr(CollisionWorld, "clearance", lambda self, *a: queries.append(a) or measure(self, *a))
    sim = Simulation(scene, mission)
    sim.reset(EpisodeSpec(index=0, path="a", start_xy=(40.0, 0.0), heading_rad=0.3, target_xy=(760.0, 0.0)))
    expected, rolls = {}, []
    for bank_deg in (0.0, 30.0, 30.0, -30.0):
        assert sim.advance(1.0, Bank(math.radians(bank_deg))) is None
        s = sim.state
        r = body_to_scene(s.roll_rad, s.pitch_rad, s.heading_rad)
        # The box's lowest corner lies sum(half extent * |R[2, i]|) below its centre.
        half = np.array([BodyBox().length_m, BodyBox().span_m, BodyBox().height_m]) / 2
        expected[s.t_s] = s.z_m - float(half @ np.abs(r[2]))
        rolls.append(abs(math.degrees(s.roll_rad)))
    assert queries == []  # a training env never asks for the trajectory: no clearance measured for it
    traj = sim.trajectory()
    assert len(queries) == len(traj)
    at = traj.set_index("t_s").clearance_m
    np.testing.assert_allclose([at[t] for t in expected], list(expected.values()), atol=1e-6)
    assert max(rolls) > 10.0  # a wing tip, not the belly, is then the lowest point
