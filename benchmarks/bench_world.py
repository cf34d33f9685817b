"""Depth frames and collision checks against the raw libraries, in one run.

- Depth: ``DepthCamera.render`` (224 x 224, attitude rotation included) against a raw embreex
  ``run`` of the same rays with the same initial tfar. Target: at most 1.2x.
- Collision: ``CollisionWorld.collides`` with a new pose each call against a raw python-fcl loop
  doing the same (set rotation and translation, collide). Target: at most 1.2x.
- A flight's checks: ``CollisionWorld.collides_along`` (which skips the checks a distance query
  proves clear) against ``collides`` at every pose, over the first 200 m of each path in 0.25 m
  steps (a physics step at 30 m/s); the answers are checked equal.
Scenes: the shipped ones, posed at each flight path's start.
"""

from __future__ import annotations

import math
import statistics
import time

import fcl
import numpy as np

from fwcli.world.camera import DepthCamera
from fwcli.world.collision import CollisionWorld
from fwcli.world.frames import body_to_scene
from fwcli.world.mission import load_mission

FRAMES = 40
CHECKS = 20_000


def bench_depth(scene, mission) -> tuple[float, float]:
    cam = DepthCamera(scene.mesh)
    p = mission.paths[0]
    pos = np.array([*p.start_xy, mission.altitude_m])
    heading = math.radians(p.heading_deg)
    rays = cam.rays(0.1, 0.05, heading)
    origins = np.tile(pos.astype(np.float32), (len(rays), 1))
    tfar = np.full(len(rays), cam.config.max_range_m, dtype=np.float32)
    raw_scene = cam._scene  # the same Embree scene: only our wrapping differs
    t0 = time.perf_counter()
    for _ in range(FRAMES):
        raw_scene.run(origins, rays, dists=tfar.copy(), output=1)
    raw = (time.perf_counter() - t0) / FRAMES
    t0 = time.perf_counter()
    for _ in range(FRAMES):
        cam.render(pos, 0.1, 0.05, heading)
    ours = (time.perf_counter() - t0) / FRAMES
    return raw, ours


def bench_collision(scene, mission) -> tuple[float, float]:
    world = CollisionWorld(scene.mesh)
    p = mission.paths[0]
    xs = np.linspace(0.0, 200.0, CHECKS)
    heading = math.radians(p.heading_deg)
    poses = [np.array([p.start_xy[0] + x * math.cos(heading), p.start_xy[1] + x * math.sin(heading),
                       mission.altitude_m]) for x in xs]
    rotation = body_to_scene(0.0, 0.0, heading)
    uav, scene_obj = world._uav, world._scene
    request = fcl.CollisionRequest()
    t0 = time.perf_counter()
    for pos in poses:
        uav.setRotation(rotation)
        uav.setTranslation(pos)
        fcl.collide(uav, scene_obj, request, fcl.CollisionResult())
    raw = (time.perf_counter() - t0) / CHECKS
    t0 = time.perf_counter()
    for pos in poses:
        world.collides(pos, rotation)
    ours = (time.perf_counter() - t0) / CHECKS
    return raw, ours


def bench_sweep(scene, mission, repeats: int = 25) -> tuple[float, float]:
    """Per pose: a plain check, and a flight's check, along the first 200 m of every path."""
    world = CollisionWorld(scene.mesh)
    flights = []
    for p in mission.paths:
        heading = math.atan2(p.target_xy[1] - p.start_xy[1], p.target_xy[0] - p.start_xy[0])
        z = mission.altitude_of(p)
        s = np.arange(0.0, 200.0, 0.25)
        flights.append(([(p.start_xy[0] + d * math.cos(heading), p.start_xy[1] + d * math.sin(heading), z)
                         for d in s], body_to_scene(0.0, 0.0, heading)))
    n = repeats * sum(len(poses) for poses, _ in flights)
    t0 = time.perf_counter()
    plain = [world.collides(pos, r) for _ in range(repeats) for poses, r in flights for pos in poses]
    t_plain = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    along = [world.collides_along(pos, r) for _ in range(repeats) for poses, r in flights for pos in poses]
    t_along = (time.perf_counter() - t0) / n
    assert plain == along, "a flight's checks must answer as plain checks do"
    return t_plain, t_along


def median_run(runs: list[tuple[float, float]]) -> tuple[float, float]:
    """The (raw, ours) pair whose ratio is the median of the repeats."""
    return sorted(runs, key=lambda r: r[1] / r[0])[len(runs) // 2]


def main() -> None:
    print(f"{'scene':14s} {'triangles':>9s} | {'raw cast ms':>11s} {'ours ms':>8s} {'ratio':>6s} | "
          f"{'raw fcl us':>10s} {'ours us':>8s} {'ratio':>6s} | {'plain us':>8s} {'flight us':>9s} {'ratio':>6s}")
    depth_ratios, coll_ratios, sweep_ratios = [], [], []
    for name in ("city", "line-cruising", "valley"):
        mission, scene = load_mission(name)
        d_raw, d_ours = median_run([bench_depth(scene, mission) for _ in range(3)])
        c_raw, c_ours = median_run([bench_collision(scene, mission) for _ in range(3)])
        s_plain, s_along = median_run([bench_sweep(scene, mission) for _ in range(3)])
        depth_ratios.append(d_ours / d_raw)
        coll_ratios.append(c_ours / c_raw)
        sweep_ratios.append(s_along / s_plain)
        print(f"{name:14s} {len(scene.mesh.faces):9d} | {d_raw * 1e3:11.2f} {d_ours * 1e3:8.2f} "
              f"{d_ours / d_raw:6.2f} | {c_raw * 1e6:10.2f} {c_ours * 1e6:8.2f} {c_ours / c_raw:6.2f} | "
              f"{s_plain * 1e6:8.2f} {s_along * 1e6:9.2f} {s_along / s_plain:6.2f}")
    print(f"depth frame ratio (median over scenes): {statistics.median(depth_ratios):.2f}; target <= 1.2")
    print(f"collision check ratio (median over scenes): {statistics.median(coll_ratios):.2f}; target <= 1.2")
    print(f"a flight's checks against plain ones (median over scenes): {statistics.median(sweep_ratios):.2f}")


if __name__ == "__main__":
    main()
