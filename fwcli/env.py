"""The paper's MDP as a Gymnasium environment, ``fwcli/FixedWingAvoid-v0``.

State: the depth map and the target features [d / d_max, bearing / pi], or with an encoder the
policy state of ``fwcli.mdp`` (the latent and those features in one vector).
Actions (8): a waypoint ``waypoint_distance_m`` ahead at a yaw change of 0, +-pi/6, +-pi/4 or
+-pi/3 from the current course, or keep flying to the previous waypoint. Reward (paper, with
the distance in metres; DESIGN.md explains why): r = r_target + r_collision + r_dis + r_track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from fwcli import ENV_ID  # noqa: F401  (registered on import of fwcli)
from fwcli.mdp import (
    D_MAX_M,
    KEEP_WAYPOINT,
    MAX_DISTANCE_FEATURE,
    N_ACTIONS,
    EpisodeSpec,
    Observation,
    Waypoint,
    action_to_waypoint,
    extra_features,
    policy_state,
    state_bounds,
    target_features,
)
from fwcli.methods.base import frame_as_read, frame_view
from fwcli.simulation import Simulation, episode_spec
from fwcli.world.camera import CameraConfig
from fwcli.world.mission import Mission, load_mission, own_mission
from fwcli.world.scene import Scene, load_scene


@dataclass(frozen=True)
class RewardConfig:
    """The paper's reward weights C1..C4 and how the distance in r_dis is measured."""

    target: float = 30.0
    """C1: paid once when the target is reached."""
    collision: float = -30.0
    """C2: paid once on collision (and on leaving the scene)."""
    distance: float = 0.5
    """C3: per metre (or per unit of d / d_max) of progress towards the target."""
    track: float = 1.0
    """C4: times the cosine between target and UAV bearings from the take-off point."""
    distance_units: str = "metres"
    """'metres' (default) or 'normalised' (d / d_max, the paper's other reading)."""

    def __post_init__(self) -> None:
        if self.distance_units not in ("metres", "normalised"):
            raise ValueError("distance_units must be 'metres' or 'normalised'")


# -- reward terms: pure functions ---------------------------------------------------------


def r_target(reached: bool, c1: float) -> float:
    return c1 if reached else 0.0


def r_collision(collided: bool, c2: float) -> float:
    return c2 if collided else 0.0


def r_dis(d_prev: float, d_now: float, c3: float) -> float:
    """Progress towards the target this step, weighted."""
    return c3 * (d_prev - d_now)


def r_track(target_rel: tuple[float, float], ego_rel: tuple[float, float], c4: float) -> float:
    """C4 cos(angle between the target and the UAV, both seen from the take-off point);
    1 while the UAV is still at the take-off point."""
    nt, ne = math.hypot(*target_rel), math.hypot(*ego_rel)
    if ne < 1e-6 or nt < 1e-6:
        return c4
    return c4 * (target_rel[0] * ego_rel[0] + target_rel[1] * ego_rel[1]) / (nt * ne)


class FixedWingAvoidEnv(gym.Env):
    """Obstacle avoidance for the X8 in one scene and mission.

    Parameters
    ----------
    scene : a shipped scene's name, a scene TOML or mesh path, or a loaded ``Scene``
    mission : a mission name or path, or a loaded ``Mission`` (default: the scene's own)
    encoder : optional callable (H, W) depth -> (K,) latent; the observation is then the
        learned methods' state, ``fwcli.mdp.policy_state`` (K + 2,), instead of the depth dict
    memory : with an encoder, append ``fwcli.mdp.memory_features`` (bank, previous action)
    geometry : with an encoder, append ``fwcli.mdp.geometry_features`` (the target in turn radii)
    wind : with an encoder, append ``fwcli.mdp.wind_features`` (the wind estimate, course frame)
    course_view : with an encoder, encode the depth frame re-projected onto the ground course
        (``fwcli.perception.course_view``), as a policy that flies so reads it
    geofence : with an encoder, draw the mission's bounds into the depth frame as walls first
        (``fwcli.perception.geofence``), as a policy that flies so reads it
    labels : put the privileged expert's action for every observation in ``info["expert_action"]``
        (DAgger's labels; -1 after the episode's end) and its per-action costs in
        ``info["expert_costs"]`` (``Expert.action_costs``; NaN after the end), with how far each
        action leaves the course off the target in ``info["expert_facing"]`` (``Expert.first_facing``)

    clean_twin : with an encoder, also encode the ray-cast frame before the depth source (the
        clean one, as the oracle gives it) into ``info["clean_latent"]``: what a teacher that reads
        the clean frame reads while the state is the estimate's (``fwcli train --depth-source``)

    An encoder with a ``twin`` (``fwcli.deploy.runtime.Int8TwinEncoder``) puts the int8 path's
    latent of each observation's frame in ``info["int8_latent"]``.
    """

    worlds_drawn: int | None = None
    """A stream's position (``StreamEnv``); None: the env flies fixed worlds."""

    latency_s: float = 0.0
    """How long after its frame each action is flown (``StreamEnv`` draws it per world)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        scene: str | Path | Scene = "city",
        mission: str | Path | Mission | None = None,
        reward: RewardConfig = RewardConfig(),
        camera: CameraConfig = CameraConfig(),
        encoder=None,
        depth_source: str = "oracle",
        memory: bool = False,
        labels: bool = False,
        geometry: bool = False,
        wind: bool = False,
        course_view: bool = False,
        geofence: bool = False,
        clean_twin: bool = False,
    ):
        super().__init__()
        if (memory or geometry or wind or course_view or geofence or clean_twin) and encoder is None:
            raise ValueError("memory, geometry, wind features, the course view, the geofence and the clean twin "
                             "are the encoder's state: pass an encoder")
        the_scene = scene if isinstance(scene, Scene) else load_scene(scene)
        if isinstance(mission, Mission):
            the_mission = mission
        else:
            the_mission, _ = load_mission(mission or own_mission(the_scene), the_scene)
        self.mission = the_mission
        self.reward_config = reward
        self.encoder = encoder
        self.sim = Simulation(the_scene, the_mission, camera, depth_source=depth_source)
        if encoder is None:
            target_space = spaces.Box(low=np.array([0.0, -1.0], dtype=np.float32),
                                      high=np.array([MAX_DISTANCE_FEATURE, 1.0], dtype=np.float32))
            image = spaces.Box(0.0, camera.max_range_m, (1, camera.height_px, camera.width_px), np.float32)
            self.observation_space = spaces.Dict({"depth": image, "target": target_space})
        else:
            # The learned methods' state, as one vector (fwcli.mdp.policy_state).
            bounds = state_bounds(encoder.latent_dim, memory, geometry, wind)
            self.observation_space = spaces.Box(*bounds, dtype=np.float32)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.memory = memory
        self.geometry = geometry
        self.wind = wind
        self._course_view = frame_view("course_view", camera) if course_view else None
        self._geofence = frame_view("geofence", camera) if geofence else None
        self.clean_twin = clean_twin
        self._clean_latent: np.ndarray | None = None
        self._previous: int | None = None
        self._expert = None
        if labels:
            from fwcli.methods.expert import Expert

            self._expert = Expert()
        self._obs: Observation | None = None
        self._waypoint: Waypoint | None = None
        self._decisions = 0
        self._origin = (0.0, 0.0)

    def _observation(self, obs: Observation) -> dict[str, np.ndarray] | np.ndarray:
        if self.encoder is None:
            # Pixels without an estimate (NaN, from the noisy source) read 0.
            return {"depth": np.nan_to_num(obs.depth, nan=0.0)[None, :, :], "target": target_features(obs)}
        extra = extra_features(obs, self._previous, self.memory, self.geometry, self.wind)
        if self.clean_twin:  # first: an int8 twin keeps the latent of the frame encoded last
            cast = self.sim.cast_depth
            clean = obs if cast is None else replace(obs, depth=cast)
            self._clean_latent = self.encoder(frame_as_read(clean, self._geofence, self._course_view))
        return policy_state(self.encoder(frame_as_read(obs, self._geofence, self._course_view)), obs, extra)

    def _distance(self, obs: Observation) -> float:
        d = obs.distance_m
        return d / D_MAX_M if self.reward_config.distance_units == "normalised" else d

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        spec = options.get("spec")
        if spec is None:
            # A training episode: the mission's randomisation, drawn from this env's generator.
            index = int(options.get("episode", self.np_random.integers(2**31)))
            spec = episode_spec(self.mission, index, int(options.get("mission_seed", self.mission.seed)))
        if not isinstance(spec, EpisodeSpec):
            raise TypeError("options['spec'] must be an EpisodeSpec")
        self._obs = self.sim.reset(spec)
        self._waypoint = None
        self._previous = None
        self._decisions = 0
        self._origin = spec.start_xy
        info = {"spec": spec, "outcome": None}
        if self._expert is not None:
            self._expert.see_scene(self.sim.scene)
            self._expert.reset(self.mission, spec)
            info.update(self._labels(self._obs, None))
        return self._with_twin(self._observation(self._obs), info)

    def step(self, action):
        action = int(action)
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in 0..{N_ACTIONS - 1}, got {action}")
        c = self.reward_config
        before = self._obs
        # With a latency, the UAV flies on under the last command (at first, on its course) meanwhile.
        flown = self._waypoint or action_to_waypoint(KEEP_WAYPOINT, before, None, 1e4)
        self._waypoint = action_to_waypoint(action, before, self._waypoint, self.mission.waypoint_distance_m)
        self._previous = action
        late = min(self.latency_s, self.mission.decision_period_s)
        outcome = self.sim.advance(late, flown) if late > 0 else None
        if outcome is None and self.mission.decision_period_s - late > 1e-9:
            outcome = self.sim.advance(self.mission.decision_period_s - late, self._waypoint)
        self._decisions += 1
        obs = self._obs = self.sim.observe() if outcome != "sim_error" else before
        ox, oy = self._origin
        tx, ty = before.target_xy
        x, y, _ = obs.position
        terms = {
            "target": r_target(outcome == "success", c.target),
            "collision": r_collision(outcome in ("collision", "out_of_bounds"), c.collision),
            "distance": r_dis(self._distance(before), self._distance(obs), c.distance),
            "track": r_track((tx - ox, ty - oy), (x - ox, y - oy), c.track),
        }
        terminated = outcome is not None
        truncated = not terminated and self._decisions >= self.mission.max_decisions
        if truncated:
            outcome = "timeout"
        info = {"outcome": outcome, "reward_terms": terms, "decisions": self._decisions}
        if self._expert is not None:
            ended = terminated or truncated
            info.update(self._labels(None if ended else obs, self._waypoint))
        state, info = self._with_twin(self._observation(obs), info)
        return state, float(sum(terms.values())), terminated, truncated, info

    def _with_twin(self, state, info: dict) -> tuple:
        twin = getattr(self.encoder, "twin", None)  # of the frame just encoded
        if twin is not None:
            info = {**info, "int8_latent": twin}
        return state, info if self._clean_latent is None else {**info, "clean_latent": self._clean_latent}

    def _labels(self, obs: Observation | None, waypoint: Waypoint | None) -> dict:
        """The expert's action and per-action costs for ``obs`` (-1 and NaN after the end)."""
        if obs is None:
            return {"expert_action": -1, "expert_costs": np.full(N_ACTIONS, np.nan),
                    "expert_facing": np.full(N_ACTIONS, np.nan)}
        costs = self._expert.label_costs(obs, waypoint)
        return {"expert_action": int(np.argmin(costs)), "expert_costs": costs,
                "expert_facing": self._expert.first_facing.copy()}


class MultiWorldEnv(FixedWingAvoidEnv):
    """The same MDP over several worlds: each episode flies a world drawn from ``np_random``.

    Used for training on worlds made with other seeds than the shipped scenes. Every world
    keeps its own simulation (camera, collision BVH), built once.
    """

    def __init__(self, worlds, reward: RewardConfig = RewardConfig(), camera: CameraConfig = CameraConfig(),
                 encoder=None, depth_source: str = "oracle", memory: bool = False, labels: bool = False,
                 geometry: bool = False, wind: bool = False, course_view: bool = False, geofence: bool = False,
                 clean_twin: bool = False):
        if not worlds:
            raise ValueError("MultiWorldEnv needs at least one (scene, mission)")
        scene, mission = worlds[0]
        super().__init__(scene, mission, reward, camera, encoder, depth_source, memory, labels, geometry, wind,
                         course_view, geofence, clean_twin)
        self._sims = [self.sim] + [Simulation(s, m, camera, depth_source=depth_source) for s, m in worlds[1:]]
        self._missions = [mission] + [m for _, m in worlds[1:]]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        gym.Env.reset(self, seed=seed)
        k = int(self.np_random.integers(len(self._sims)))
        self.sim, self.mission = self._sims[k], self._missions[k]
        options = dict(options or {})
        options.setdefault("episode", int(self.np_random.integers(2**31)))
        options.setdefault("mission_seed", int(self.np_random.integers(2**31)))
        return super().reset(seed=None, options=options)
