"""Episode cost against the sum of its raw parts, throughput, and the speed-up of 2 workers.

One run, three measurements:
1. Episodes of the planner on each shipped scene; for each we count the physics steps, depth
   frames, collision checks and clearance queries it made, then time the same number of raw
   ``fdm.run()`` calls, raw embreex casts of the same rays and raw python-fcl calls. The ratio
   is (episode wall time - the planner's own thinking) / (sum of the raw parts). Target: <= 1.3.
2. Throughput: episodes per minute per core with one worker.
3. Speed-up: the same episodes with 2 workers against 1 (spawn start-up included). Target >= 1.8.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import fcl
import numpy as np

from fwcli.evaluate.episode import run_episode
from fwcli.evaluate.runner import RunConfig, run_evaluation
from fwcli.flight import X8
from fwcli.methods.mpp import MotionPrimitivePlanner
from fwcli.simulation import Simulation, episode_spec
from fwcli.world.frames import body_to_scene
from fwcli.world.mission import load_mission

EPISODES = 6


class Counting(Simulation):
    """A Simulation that counts what it asks of JSBSim, Embree and FCL."""

    def reset(self, spec, render_depth=True):
        self.counts = {"steps": 0, "frames": 0, "checks": 0, "clearances": 0}
        obs = super().reset(spec, render_depth)
        self.counts["clearances"] += 1
        return obs

    def observe(self, render_depth=True):
        self.counts["frames"] += render_depth
        return super().observe(render_depth)

    def advance(self, duration_s, command):
        before = self.aircraft.steps
        n_rows = len(self._rows)
        out = super().advance(duration_s, command)
        steps = self.aircraft.steps - before
        self.counts["steps"] += steps
        self.counts["checks"] += steps
        self.counts["clearances"] += len(self._rows) - n_rows
        return out


def raw_parts(sim: Simulation, counts: dict, position, heading: float) -> float:
    """Seconds for the same number of raw JSBSim steps, Embree casts and FCL calls."""
    fdm = X8(position[0], position[1], position[2], heading, 30.0, sim.scene.geo)._fdm
    t0 = time.perf_counter()
    for _ in range(counts["steps"]):
        fdm.run()
    t_jsb = time.perf_counter() - t0
    cam = sim.camera
    rays = cam.rays(0.0, 0.0, heading)
    origins = np.tile(np.asarray(position, np.float32), (len(rays), 1))
    tfar = np.full(len(rays), cam.config.max_range_m, np.float32)
    t0 = time.perf_counter()
    for _ in range(counts["frames"]):
        cam._scene.run(origins, rays, dists=tfar.copy(), output=1)
    t_ray = time.perf_counter() - t0
    uav, scene_obj = sim.collision._uav, sim.collision._scene
    rotation = body_to_scene(0.0, 0.0, heading)
    req, dreq = fcl.CollisionRequest(), fcl.DistanceRequest()
    pos = np.asarray(position, dtype=np.float64)
    t0 = time.perf_counter()
    for _ in range(counts["checks"]):
        uav.setRotation(rotation)
        uav.setTranslation(pos)
        fcl.collide(uav, scene_obj, req, fcl.CollisionResult())
    for _ in range(counts["clearances"]):
        uav.setRotation(rotation)
        uav.setTranslation(pos)
        fcl.distance(uav, scene_obj, dreq, fcl.DistanceResult())
    t_fcl = time.perf_counter() - t0
    return t_jsb + t_ray + t_fcl


def main() -> None:
    print(f"{'scene':14s} {'episode s':>9s} {'planner s':>9s} {'runner s':>8s} {'raw parts s':>11s} {'ratio':>6s}")
    ratios = []
    for name in ("city", "line-cruising", "valley"):
        mission, scene = load_mission(name)
        sim = Counting(scene, mission)
        planner = MotionPrimitivePlanner()
        for i in range(EPISODES):
            spec = episode_spec(mission, i, 0)
            rec = run_episode(sim, planner, spec, 0)
            thinking = rec.decisions["time_latency_ms"].sum() / 1e3
            wall = rec.row["time_episode_s"]
            raw = raw_parts(sim, sim.counts, (*spec.start_xy, mission.altitude_m), spec.heading_rad)
            ratios.append((wall - thinking) / raw)
            print(f"{name:14s} {wall:9.2f} {thinking:9.2f} {wall - thinking:8.2f} {raw:11.2f} {ratios[-1]:6.2f}")
    print(f"episode cost / raw parts: median {statistics.median(ratios):.2f} "
          f"(min {min(ratios):.2f}, max {max(ratios):.2f}); target <= 1.3")

    with tempfile.TemporaryDirectory() as tmp:
        config = RunConfig(scene="city", mission=None, method="mpp", episodes=24, seed=5)
        t0 = time.perf_counter()
        run_evaluation(config, Path(tmp) / "w1", workers=1)
        one = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_evaluation(config, Path(tmp) / "w2", workers=2)
        two = time.perf_counter() - t0
    print(f"24 planner episodes on city: 1 worker {one:.1f} s ({24 / one * 60:.1f} episodes/min/core), "
          f"2 workers {two:.1f} s; speed-up {one / two:.2f} (target >= 1.8)")


if __name__ == "__main__":
    sys.exit(main())
