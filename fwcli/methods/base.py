"""The Method protocol, the simplest method that satisfies it, and what learned methods share."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Protocol

import numpy as np

from fwcli.mdp import Command, EpisodeSpec, Observation, Waypoint, action_to_waypoint, extra_features, policy_state

if TYPE_CHECKING:  # only for annotations: a method needs no simulator to be imported
    from fwcli.world.mission import Mission


class Method(Protocol):
    """Anything that flies: sees observations, returns commands; never sees the simulator.

    A privileged method (the expert: a teacher and a ceiling) also has ``privileged = True`` and
    ``see_scene(scene)``, which the runner calls before each episode; no other method sees the
    scene. A method that never reads the depth image may say ``reads_depth = False``: the runner
    then renders none (its observations' ``depth`` is None)."""

    name: str
    decision_period_s: float | None
    """How often ``act`` is called; None: the mission's decision period."""
    stat_names: tuple[str, ...]
    """Keys of ``episode_stats``."""

    def reset(self, mission: Mission, spec: EpisodeSpec) -> None: ...

    def act(self, obs: Observation) -> Command: ...

    def episode_stats(self) -> dict[str, float]:
        """Per-episode numbers of the method's own (e.g. planner fallbacks), for episodes.csv."""
        ...


class Direct:
    """Fly straight at the target and ignore the camera: the floor any avoider must beat."""

    name = "direct"
    reads_depth = False
    decision_period_s: float | None = None
    stat_names: tuple[str, ...] = ()

    def reset(self, mission: Mission, spec: EpisodeSpec) -> None:
        self._target = spec.target_xy

    def act(self, obs: Observation) -> Command:
        return Waypoint(*self._target)

    def episode_stats(self) -> dict[str, float]:
        return {}


VIEWS = ("geofence", "course_view")
"""What a learned policy may do to the camera's frame before its encoder, in this order: draw
the mission's bounds in as walls, then re-project the frame onto the ground course."""


def frame_view(key: str, camera=None, setting: bool | str = True):
    """The view ``key`` (one of ``VIEWS``) for ``camera`` (default: the shipped camera), as a
    policy config sets it (``course_view``: True or 'wind', ``fwcli.perception.course_view``)."""
    from fwcli.world.camera import CameraConfig

    camera = camera or CameraConfig()
    if key == "course_view":
        from fwcli.perception.course_view import CourseView

        return CourseView(camera, setting)
    from fwcli.perception.geofence import Geofence

    return Geofence(camera)


def frame_as_read(obs: Observation, geofence=None, course_view=None,
                  wind_en: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """The depth frame a policy reads: as seen, with the geofence drawn in, re-projected onto the
    course (with ``wind_en``, the steady wind the policy is told), as it is set (None: not that view)."""
    if geofence is not None:
        obs = replace(obs, depth=geofence.of(obs))
    return obs.depth if course_view is None else course_view.of(obs, wind_en)


def view_setting(view) -> bool | str:
    """How a view is set, as a policy config says it (a course view: its course)."""
    return getattr(view, "course", True)


class LearnedMethod:
    """A policy over the paper's state and actions: depth -> encoder latent -> ``policy_state``
    -> one of the 8 actions -> waypoint. Subclasses say only how a state becomes an action."""

    decision_period_s: float | None = None
    stat_names: tuple[str, ...] = ()

    def __init__(self, name: str, encoder, memory: bool = False, geometry: bool = False, wind: bool = False):
        self.name = name
        self.encoder = encoder
        self.memory = memory
        """The state has ``memory_features`` (bank, previous action), as the policy was trained."""
        self.geometry = geometry
        """The state has ``geometry_features`` (the target in turn radii)."""
        self.wind = wind
        """The state ends with ``wind_features`` (the wind estimate in the course frame)."""
        self.course_view = None
        """A ``fwcli.perception.course_view.CourseView``: the frame re-projected onto the ground
        course before the encoder (what a calm-air policy saw, in a crosswind); None: as seen."""
        self.geofence = None
        """A ``fwcli.perception.geofence.Geofence``: the mission's bounds drawn into the frame as
        walls (before the course view); None: the frame as the camera gives it."""
        self.provenance: dict = {}
        """Which weights fly (path, hash, the command and seed that trained them), for manifests."""

    def reset(self, mission: Mission, spec: EpisodeSpec) -> None:
        self._waypoint = None
        self._previous: int | None = None
        self._distance = mission.waypoint_distance_m
        self._wind_en = mission.wind.velocity_en()
        """The mission's steady wind, which a course view onto the wind's course is told (as the
        planner is); turbulence and gusts stay unknown."""

    def act(self, obs: Observation) -> Command:
        extra = extra_features(obs, self._previous, self.memory, self.geometry, self.wind)
        action = self.action(policy_state(self.encoder(self.view(obs)), obs, extra))
        self._previous = action
        self._waypoint = action_to_waypoint(action, obs, self._waypoint, self._distance)
        return self._waypoint

    def view(self, obs: Observation) -> np.ndarray:
        """The depth frame the policy reads (``frame_as_read``, with its own views)."""
        return frame_as_read(obs, self.geofence, self.course_view, getattr(self, "_wind_en", (0.0, 0.0)))

    def action(self, state: np.ndarray) -> int:
        raise NotImplementedError

    def episode_stats(self) -> dict[str, float]:
        return {}
