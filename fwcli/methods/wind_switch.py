"""Two trained policies, one flying at a time, chosen by the autopilot's wind estimate.

A student trained in wind flies a 10 m/s crosswind far better than the calm-air default, and calm
air worse (docs/conditions.md): neither is the best policy everywhere. The estimate that tells
them apart is one every autopilot has (ground velocity from GNSS less air velocity from the pitot
and heading), so the switch needs nothing a real airframe lacks. The estimate is smoothed over a
few seconds, as an autopilot's estimator is, so turbulence alone does not flip it, and the switch
has hysteresis, so a wind near the threshold does not hand the aircraft back and forth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from fwcli.mdp import Command, EpisodeSpec, Observation

if TYPE_CHECKING:
    from fwcli.methods.base import LearnedMethod
    from fwcli.world.mission import Mission


@dataclass(frozen=True)
class SwitchConfig:
    above_mps: float = 3.0
    """The wind student takes over when the smoothed wind speed passes this (a tenth of the
    airspeed: a 6 deg crab) ..."""
    below_mps: float = 2.0
    """... and hands back when it falls below this."""
    smoothing_s: float = 2.0
    """Time constant of the estimate's exponential smoothing."""

    def __post_init__(self) -> None:
        if not 0 <= self.below_mps <= self.above_mps or self.smoothing_s < 0:
            raise ValueError("need 0 <= below_mps <= above_mps and smoothing_s >= 0")


def wind_estimate_en(obs: Observation) -> tuple[float, float]:
    """(east, north) wind, m/s: the ground velocity less the air velocity along the heading."""
    ground = obs.airspeed_mps if obs.ground_speed_mps is None else obs.ground_speed_mps
    return (ground * math.cos(obs.course_rad) - obs.airspeed_mps * math.cos(obs.heading_rad),
            ground * math.sin(obs.course_rad) - obs.airspeed_mps * math.sin(obs.heading_rad))


class WindSwitch:
    """Flies ``calm`` until the smoothed wind estimate passes ``above_mps``, then ``windy`` until it
    falls below ``below_mps``. The one taking over continues from the other's last action and
    waypoint, so a policy with memory features sees the action actually flown."""

    decision_period_s: float | None = None
    stat_names = ("switch_windy_share",)

    def __init__(self, name: str, calm: LearnedMethod, windy: LearnedMethod, config: SwitchConfig = SwitchConfig()):
        self.name = name
        self.calm, self.windy, self.config = calm, windy, config
        self.provenance: dict = {}

    @property
    def members(self) -> tuple[LearnedMethod, LearnedMethod]:
        """The two policies, which a view option (``course_view``, ``geofence``) sets alike."""
        return self.calm, self.windy

    def reset(self, mission: Mission, spec: EpisodeSpec) -> None:
        self.calm.reset(mission, spec)
        self.windy.reset(mission, spec)
        self._active = self.calm
        self._estimate: tuple[float, float] | None = None
        self._t: float | None = None
        self._decisions = self._windy_decisions = 0

    def act(self, obs: Observation) -> Command:
        we, wn = wind_estimate_en(obs)
        if self._estimate is None:
            self._estimate = (we, wn)  # the estimator has converged by the time the mission starts
        else:
            dt = max(obs.t_s - self._t, 0.0)
            a = 1.0 if self.config.smoothing_s == 0 else 1.0 - math.exp(-dt / self.config.smoothing_s)
            self._estimate = (self._estimate[0] + a * (we - self._estimate[0]),
                              self._estimate[1] + a * (wn - self._estimate[1]))
        self._t = obs.t_s
        speed = math.hypot(*self._estimate)
        before = self._active
        if before is self.calm and speed > self.config.above_mps:
            self._active = self.windy
        elif before is self.windy and speed < self.config.below_mps:
            self._active = self.calm
        if self._active is not before:
            self._active._previous, self._active._waypoint = before._previous, before._waypoint
        self._decisions += 1
        self._windy_decisions += self._active is self.windy
        return self._active.act(obs)

    def episode_stats(self) -> dict[str, float]:
        return {"switch_windy_share": self._windy_decisions / max(self._decisions, 1)}
