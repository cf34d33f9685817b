"""The Method protocol and the simplest method that satisfies it."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from fwcli.mdp import Command, EpisodeSpec, Observation, Waypoint

if TYPE_CHECKING:  # only for annotations: a method needs no simulator to be imported
    from fwcli.world.mission import Mission


class Method(Protocol):
    """Anything that flies: sees observations, returns commands; never sees the simulator."""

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
    decision_period_s: float | None = None
    stat_names: tuple[str, ...] = ()

    def reset(self, mission: Mission, spec: EpisodeSpec) -> None:
        self._target = spec.target_xy

    def act(self, obs: Observation) -> Command:
        return Waypoint(*self._target)

    def episode_stats(self) -> dict[str, float]:
        return {}
