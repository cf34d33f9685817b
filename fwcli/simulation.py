"""One UAV in one scene: flight, camera and collision joined, for the env and the evaluator.

Every method flies through this class, so every method gets the same dynamics, the same
checks and the same records. Methods command either a waypoint (the paper's actions) or a bank
(constant-bank primitives of the planner); the autopilot holds altitude and airspeed.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import replace

import numpy as np
import pandas as pd

from fwcli.errors import SimError
from fwcli.flight import X8, AutopilotGains, FlightState, Rates
from fwcli.flight.guidance import course_to
from fwcli.mdp import TURN_RADIUS_M, Bank, Command, EpisodeSpec, Observation, Waypoint
from fwcli.perception.noise import NoisyDepth
from fwcli.perception.sources import make_depth_source
from fwcli.world import geometry as geo
from fwcli.world.camera import CameraConfig, DepthCamera
from fwcli.world.collision import CollisionWorld
from fwcli.world.frames import body_to_scene
from fwcli.world.mission import Mission
from fwcli.world.render import Appearance, RgbCamera, scene_kind
from fwcli.world.scene import Scene

TRAJECTORY_COLUMNS = ["t_s", "x_m", "y_m", "z_m", "airspeed_mps", "bank_deg", "course_deg", "clearance_m"]


def episode_spec(mission: Mission, index: int, seed: int) -> EpisodeSpec:
    """The randomisation of episode ``index``: a function of (scene, path, index, seed) only,
    so every method and every worker count flies the same episodes."""
    scene_key = zlib.crc32(mission.scene_ref.encode())
    paths = mission.paths
    if mission.randomisation.path == "cycle":
        k = index % len(paths)
    else:
        k = int(np.random.default_rng([seed, scene_key, index]).integers(len(paths)))
    path = paths[k]
    rng = np.random.default_rng([seed, scene_key, index, k + 1])
    r = mission.randomisation.start_offset_m * math.sqrt(rng.random())
    theta = 2.0 * math.pi * rng.random()
    jitter = math.radians(mission.randomisation.heading_jitter_deg) * rng.uniform(-1.0, 1.0)
    return EpisodeSpec(
        index=index,
        path=path.name,
        start_xy=(path.start_xy[0] + r * math.cos(theta), path.start_xy[1] + r * math.sin(theta)),
        heading_rad=math.radians(path.heading_deg) + jitter,
        target_xy=path.target_xy,
        seed=seed,
    )


NEAR_START_ARC_R = (0.5, 3.0)
"""A near start stands this many turn radii of arc (``fwcli.mdp.TURN_RADIUS_M``) before the target."""
NEAR_START_HEADING_DEG = 60.0
"""and heads up to this far off the path's direction there."""


def near_start_spec(mission: Mission, spec: EpisodeSpec, rng: np.random.Generator) -> EpisodeSpec:
    """``spec`` started late: on its expected path (which the expert flew clear), 0.5-3 R of arc
    before the target, heading up to 60 deg off the path. The last seconds of an approach, with the
    target often inside a turn circle (the way in is to fly on first), are a few of a long
    episode's decisions; a student that misses the goal disc by a little then orbits it
    (docs/dagger.md). Drawn from ``rng`` only."""
    path = mission.path(spec.path).expected_array
    s = geo.arc_length(path)
    at = max(s[-1] - TURN_RADIUS_M * rng.uniform(*NEAR_START_ARC_R), 0.0)
    x, y = float(np.interp(at, s, path[:, 0])), float(np.interp(at, s, path[:, 1]))
    k = min(int(np.searchsorted(s, at, side="right")), len(s) - 1)
    dx, dy = path[k] - path[k - 1]
    heading = math.atan2(dy, dx) + math.radians(NEAR_START_HEADING_DEG) * rng.uniform(-1.0, 1.0)
    return replace(spec, start_xy=(x, y), heading_rad=heading)


class Simulation:
    """Joins the X8, the depth camera and collision checks over one scene and mission."""

    def __init__(
        self,
        scene: Scene,
        mission: Mission,
        camera: CameraConfig = CameraConfig(),
        rates: Rates | None = None,
        gains: AutopilotGains = AutopilotGains(),
        depth_source: str = "oracle",
        noise=None,
        look: int | None = None,
    ):
        self.scene = scene
        self.mission = mission
        self.rates = rates or Rates(decision_period_s=mission.decision_period_s)
        self.gains = gains
        self.camera = DepthCamera(scene.mesh, camera)
        self.collision = CollisionWorld(scene.mesh)
        lo, hi = scene.bounds_min, scene.bounds_max
        self._bounds_xy = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
        self.depth_source = make_depth_source(depth_source) if noise is None else NoisyDepth(noise)
        """Turns the ray-cast depth into the estimate a method sees (None: the oracle); a
        ``NoiseConfig`` as ``noise`` makes it the error model with those parameters."""
        self.look = look
        """The seed of the look the RGB frame is drawn in (``Appearance.for_world``); None: shipped."""
        self._rgb_camera: RgbCamera | None = None
        self.cast_depth: np.ndarray | None = None
        """The last observation's ray-cast depth, before the depth source: what a teacher that
        reads the clean frame reads (``FixedWingAvoidEnv``'s ``clean_twin``)."""
        self._depth_rng = np.random.default_rng(0)
        self.aircraft: X8 | None = None
        self.spec: EpisodeSpec | None = None
        self._rows: list[list[float]] = []
        self._poses: list[tuple] = []
        """(position, rotation) of each row, for its clearance, measured only if asked for."""
        self._state: FlightState | None = None
        self._command: Command | None = None

    # -- episode ---------------------------------------------------------------------------

    def reset(self, spec: EpisodeSpec, render_depth: bool = True) -> Observation:
        self.spec = spec
        # A depth source's draws are a function of the episode, so the same for any worker count.
        self._depth_rng = np.random.default_rng([spec.seed, spec.index])
        if self._rgb_camera is not None:
            self._rgb_camera.reseed([spec.seed, spec.index])
        x, y = spec.start_xy
        altitude = self.mission.altitude_of(self.mission.path(spec.path))
        # The turbulence's draws too are a function of the episode alone.
        turbulence_seed = int(np.random.default_rng([spec.seed, spec.index, 0x717]).integers(2**31))
        self.aircraft = X8(x, y, altitude, spec.heading_rad, self.mission.airspeed_mps,
                           self.scene.geo, self.rates, self.gains, self.mission.wind, turbulence_seed)
        self._rows, self._poses = [], []
        self._command = None
        self._state = self.aircraft.state()
        self._record(self._state)
        return self.observe(render_depth)

    @property
    def t_s(self) -> float:
        return self._state.t_s

    @property
    def state(self) -> FlightState:
        return self._state

    def observe(self, render_depth: bool = True) -> Observation:
        """The observation now; ``render_depth=False`` leaves its depth None, for a method that
        reads none (the expert), whose frames cost a quarter of its episode."""
        s = self._state
        pose = (s.position, s.roll_rad, s.pitch_rad, s.heading_rad)
        depth = None
        if render_depth:
            depth = self.cast_depth = self.camera.render(*pose)
            if self.depth_source is not None:
                depth = self.depth_source(depth, pose, self._depth_rng, lambda: self._rgb(pose))
        return Observation(
            depth=depth, t_s=s.t_s, position=s.position, course_rad=s.course_rad,
            heading_rad=s.heading_rad, bank_rad=s.roll_rad,
            pitch_rad=s.pitch_rad, airspeed_mps=s.airspeed_mps, target_xy=self.spec.target_xy,
            goal_radius_m=self.mission.goal_radius_m, ground_speed_mps=math.hypot(s.v_east_mps, s.v_north_mps),
            bounds_xy=self._bounds_xy,
        )

    def _rgb(self, pose) -> np.ndarray:
        """The colour frame at ``pose``, over the depth camera's own rays and Embree scene."""
        if self._rgb_camera is None:
            kind = scene_kind(self.scene)
            look = None if self.look is None else Appearance.for_world(kind, self.look)
            self._rgb_camera = RgbCamera(self.scene.mesh, self.camera.config, kind=kind, depth_camera=self.camera,
                                         appearance=look)
            self._rgb_camera.reseed([self.spec.seed, self.spec.index])
        return self._rgb_camera.render(*pose)[0]

    def advance(self, duration_s: float, command: Command) -> str | None:
        """Fly ``command`` for ``duration_s`` (whole guidance periods). Returns the outcome if
        the episode ended on the way (success, collision, out_of_bounds, sim_error), else None."""
        aircraft = self.aircraft
        autopilot = aircraft.autopilot
        self._command = command
        if isinstance(command, Bank):
            autopilot.command_bank(command.bank_rad)
        n_guidance = max(1, round(duration_s * self.rates.guidance_hz))
        tx, ty = self.spec.target_xy
        r_goal = self.mission.goal_radius_m
        lo, hi = self.scene.bounds_min, self.scene.bounds_max
        s = self._state
        rotation = body_to_scene(s.roll_rad, s.pitch_rad, s.heading_rad)
        try:
            for _ in range(n_guidance):
                if isinstance(command, Waypoint):
                    autopilot.command(heading_rad=course_to(s.x_m, s.y_m, command.x_m, command.y_m))
                for _ in range(self.rates.steps_per_guidance):
                    aircraft.step()
                    x, y, z = aircraft.position()
                    if self.collision.collides_along((x, y, z), rotation):
                        self._finish()
                        return "collision"
                    if not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]):
                        self._finish()
                        return "out_of_bounds"
                    if (x - tx) ** 2 + (y - ty) ** 2 <= r_goal * r_goal:
                        self._finish()
                        return "success"
                s = self._state = aircraft.state()
                rotation = body_to_scene(s.roll_rad, s.pitch_rad, s.heading_rad)
                self._record(s, rotation)
        except SimError:
            return "sim_error"
        return None

    def _finish(self) -> None:
        """Record the final state where the episode ended (mid guidance period)."""
        try:
            self._state = self.aircraft.state()
        except SimError:
            return
        self._record(self._state)

    def _record(self, s: FlightState, rotation: np.ndarray | None = None) -> None:
        if rotation is None:
            rotation = body_to_scene(s.roll_rad, s.pitch_rad, s.heading_rad)
        self._rows.append([s.t_s, s.x_m, s.y_m, s.z_m, s.airspeed_mps, math.degrees(s.roll_rad),
                           math.degrees(s.course_rad)])
        self._poses.append((s.position, rotation))

    def trajectory(self) -> pd.DataFrame:
        # The clearance (an FCL distance query, eight collision checks' worth) is measured here,
        # not per guidance period in flight: a training env never asks for its trajectory.
        clearance = [self.collision.clearance(position, rotation) for position, rotation in self._poses]
        return pd.DataFrame([[*row, c] for row, c in zip(self._rows, clearance, strict=True)],
                            columns=TRAJECTORY_COLUMNS)
