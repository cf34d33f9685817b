"""One episode of one method: fly it, time its decisions, measure it."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import pandas as pd

from fwcli.evaluate.metrics import METRIC_COLUMNS, episode_metrics, percentile
from fwcli.mdp import Bank, Command, EpisodeSpec, Waypoint

if TYPE_CHECKING:  # for annotations: run dirs and reports read EpisodeRecord without the simulator
    from fwcli.methods.base import Method
    from fwcli.simulation import Simulation

TIMING_PREFIX = "time_"
BASE_COLUMNS = ("episode", "path", "seed", "outcome", "start_x_m", "start_y_m", "start_heading_deg", "decisions")
TIMING_COLUMNS = (f"{TIMING_PREFIX}decision_p50_ms", f"{TIMING_PREFIX}decision_p95_ms", f"{TIMING_PREFIX}episode_s")


def episode_columns(method: Method) -> list[str]:
    """The columns of episodes.csv for a method, in order."""
    return [*BASE_COLUMNS, *METRIC_COLUMNS, *method.stat_names, *TIMING_COLUMNS]


@dataclass(frozen=True)
class EpisodeRecord:
    row: dict
    """One row of episodes.csv."""
    trajectory: pd.DataFrame
    decisions: pd.DataFrame


def run_episode(sim: Simulation, method: Method, spec: EpisodeSpec, seed: int, latency_s: float = 0.0) -> EpisodeRecord:
    """Fly ``method`` through ``spec`` until success, failure or the mission's time limit.
    With ``latency_s``, each command is flown that much after the frame it was decided on; the
    UAV flies on meanwhile under the one before (at the first, on its initial course)."""
    mission = sim.mission
    t_start = time.perf_counter()
    render = getattr(method, "reads_depth", True)
    obs = sim.reset(spec, render)
    if getattr(method, "privileged", False):
        method.see_scene(sim.scene)  # a privileged method (the expert) sees the scene itself
    method.reset(mission, spec)
    period = method.decision_period_s or mission.decision_period_s
    limit_s = mission.time_limit_s(mission.path(spec.path))
    outcome = None
    decisions, latencies = [], []
    previous: Command = course_ahead(obs)
    while outcome is None:
        if sim.t_s >= limit_s - 1e-9:
            outcome = "timeout"
            break
        t0 = time.perf_counter()
        command = method.act(obs)
        latencies.append(time.perf_counter() - t0)
        decisions.append(_decision_row(obs, command, latencies[-1]))
        left = min(period, limit_s - sim.t_s)
        if latency_s > 0:
            late = min(latency_s, left)
            outcome = sim.advance(late, previous)
            left -= late
        if outcome is None and left > 1e-9:
            outcome = sim.advance(left, command)
        previous = command
        if outcome is None:
            obs = sim.observe(render)
    trajectory = sim.trajectory()
    expected = mission.path(spec.path).expected_array
    row = {
        "episode": spec.index,
        "path": spec.path,
        "seed": seed,
        "outcome": outcome,
        "start_x_m": spec.start_xy[0],
        "start_y_m": spec.start_xy[1],
        "start_heading_deg": math.degrees(spec.heading_rad),
        "decisions": len(decisions),
        **episode_metrics(trajectory, expected),
        **method.episode_stats(),
        f"{TIMING_PREFIX}decision_p50_ms": percentile(latencies, 50) * 1e3,
        f"{TIMING_PREFIX}decision_p95_ms": percentile(latencies, 95) * 1e3,
        f"{TIMING_PREFIX}episode_s": time.perf_counter() - t_start,
    }
    return EpisodeRecord({c: row[c] for c in episode_columns(method)}, trajectory, pd.DataFrame(decisions))


def course_ahead(obs) -> Waypoint:
    """A waypoint far along the current course: what 'fly on' means before any command."""
    x, y, _ = obs.position
    return Waypoint(x + 1e4 * math.cos(obs.course_rad), y + 1e4 * math.sin(obs.course_rad))


def _decision_row(obs, command, latency_s: float) -> dict:
    if isinstance(command, Waypoint):
        kind, a, b = "waypoint", command.x_m, command.y_m
    elif isinstance(command, Bank):
        kind, a, b = "bank", math.degrees(command.bank_rad), math.nan
    else:
        raise TypeError(f"a method returned {command!r}, not a Waypoint or Bank")
    return {"t_s": obs.t_s, "x_m": obs.position[0], "y_m": obs.position[1], "command": kind,
            "value_a": a, "value_b": b, f"{TIMING_PREFIX}latency_ms": latency_s * 1e3}
