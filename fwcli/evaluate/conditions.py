"""Flight conditions a run sets over its mission and the bench's defaults: wind, airspeed, the
camera's field of view, the depth error, and decision latency.

``fwcli sweep`` varies them and ``fwcli evaluate --set`` fixes them. They are part of a run's
config, so its manifest records them and a resume keeps them. Every value is checked here
once, with the same one-line errors as a mission key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

from fwcli.config import AIRSPEED_RANGE_MPS, GUIDANCE_PERIOD_MS, TIME_LIMITS
from fwcli.errors import UserError
from fwcli.flight.wind import TURBULENCE

if TYPE_CHECKING:  # the CLI's help reads PARAMETERS: the camera's and the mission's imports (trimesh) wait
    from fwcli.perception.noise import NoiseConfig
    from fwcli.world.camera import CameraConfig
    from fwcli.world.mission import Mission


@dataclass(frozen=True)
class Parameter:
    help: str
    low: float = 0.0
    high: float = 0.0
    unit: str = ""
    choices: tuple[str, ...] = ()
    """A parameter of words (turbulence), not numbers."""


PARAMETERS: dict[str, Parameter] = {
    "wind.speed_mps": Parameter("steady wind speed", 0.0, 20.0, "m/s"),
    "wind.from_deg": Parameter("compass bearing the steady wind blows from", 0.0, 360.0, "deg"),
    "wind.turbulence": Parameter("MIL-F-8785C turbulence", choices=tuple(TURBULENCE)),
    "wind.gust_mps": Parameter("peak of one 1 - cos gust (its timing and direction as a mission's wind table "
                               "sets them)", 0.0, 20.0, "m/s"),
    "airspeed_mps": Parameter("the airspeed the autopilot holds", *AIRSPEED_RANGE_MPS, "m/s"),
    "camera.fov_deg": Parameter("horizontal field of view of the depth camera", 30.0, 150.0, "deg"),
    "depth.scale_sigma": Parameter("per-frame log scale error of the depth (others 0 unless set)", 0.0, 1.0),
    "depth.blur_px": Parameter("Gaussian blur of the depth, pixels", 0.0, 10.0, "px"),
    "depth.dropout": Parameter("fraction of depth pixels lost, in blobs", 0.0, 0.9),
    "time_limit": Parameter("how long an episode may fly: still-air (the mission's decision limit) or "
                            "ground-speed (stretched by the steady wind's slowing along each path: time for a "
                            "headwind mission's distance)", choices=TIME_LIMITS),
    "look": Parameter("with --depth-source mono or mono-drawn: the RGB frame in the look drawn from this seed "
                      "(palette, texture, sun, haze, exposure, sensor noise, blur; fwcli perception show --look); "
                      "unset: the scene's shipped look", 0.0, 1e9),
    "latency_ms": Parameter("delay from a frame to its action being flown (the UAV flies on meanwhile), "
                            "whole 50 ms periods, less than the decision period", 0.0, 9950.0, "ms"),
}


def parse_value(name: str, text: str) -> float | str:
    """One value of parameter ``name`` from its text (e.g. a sweep's '10' or 'light')."""
    p = _parameter(name)
    if p.choices:
        if text not in p.choices:
            raise UserError(f"{name} must be one of {', '.join(p.choices)}, got '{text}'")
        return text
    try:
        value = float(text)
    except ValueError:
        raise UserError(f"{name} must be a number ({p.unit or 'no unit'}), got '{text}'") from None
    if not p.low <= value <= p.high:
        raise UserError(f"{name} = {value:g} is outside {p.low:g}..{p.high:g}{f' {p.unit}' if p.unit else ''}")
    if name == "look" and value != int(value):
        raise UserError(f"look must be a whole number (a seed), got {value:g}")
    if name == "latency_ms" and abs(value / GUIDANCE_PERIOD_MS - round(value / GUIDANCE_PERIOD_MS)) > 1e-9:
        raise UserError(f"latency_ms must be a whole number of {GUIDANCE_PERIOD_MS:g} ms guidance periods, "
                        f"got {value:g}")
    return value


def parse_assignment(text: str) -> tuple[str, list[float | str]]:
    """'wind.speed_mps=0,5,10' -> ('wind.speed_mps', [0.0, 5.0, 10.0])."""
    name, sep, values = text.partition("=")
    name = name.strip()
    if not sep or not values.strip():
        raise UserError(f"'{text}': give NAME=VALUE[,VALUE...], e.g. wind.speed_mps=0,5,10")
    parsed = [parse_value(name, v.strip()) for v in values.split(",")]
    if len(set(parsed)) != len(parsed):
        raise UserError(f"'{text}': a value is given twice")
    return name, parsed


def parse_settings(texts: list[str] | None) -> dict[str, float | str]:
    """``--set`` options ('wind.speed_mps=10', ...) as conditions: one value each, each once."""
    conditions: dict[str, float | str] = {}
    for text in texts or []:
        name, values = parse_assignment(text)
        if len(values) != 1 or name in conditions:
            raise UserError(f"--set {text}: one value per condition, each condition once (a sweep takes several)")
        conditions[name] = values[0]
    return conditions


def check(conditions: dict, mission: Mission) -> None:
    """Refuse what only the mission can tell is wrong: a latency not under its decision period."""
    for name, value in conditions.items():
        parse_value(name, str(value))
    latency = conditions.get("latency_ms", 0.0)
    if latency >= 1e3 * mission.decision_period_s:
        raise UserError(f"latency_ms {latency:g} must be less than the decision period "
                        f"({1e3 * mission.decision_period_s:g} ms)")


def apply_to_mission(mission: Mission, conditions: dict) -> Mission:
    wind = {k.removeprefix("wind."): v for k, v in conditions.items() if k.startswith("wind.")}
    if wind:
        mission = dataclasses.replace(mission, wind=dataclasses.replace(mission.wind, **wind))
    if "airspeed_mps" in conditions:
        mission = dataclasses.replace(mission, airspeed_mps=float(conditions["airspeed_mps"]))
    if "time_limit" in conditions:
        mission = dataclasses.replace(mission, time_limit=str(conditions["time_limit"]))
    return mission


def camera(conditions: dict) -> CameraConfig:
    from fwcli.world.camera import CameraConfig

    if "camera.fov_deg" in conditions:
        return CameraConfig(fov_deg=float(conditions["camera.fov_deg"]))
    return CameraConfig()


def noise(conditions: dict, depth_source: str) -> NoiseConfig | None:
    """The depth error model a run's conditions ask for, or None (the depth source as it is).
    Over the oracle, the parameters not set are 0, so a sweep of one varies only it; over the
    noisy source, they keep that model's values."""
    depth = {k.removeprefix("depth."): float(v) for k, v in conditions.items() if k.startswith("depth.")}
    if not depth:
        return None
    if depth_source not in ("oracle", "noisy"):
        raise UserError(f"depth.* conditions apply over the oracle or noisy depth, not '{depth_source}'")
    from fwcli.perception.noise import NoiseConfig

    base = NoiseConfig() if depth_source == "noisy" else NoiseConfig(scale_sigma=0.0, blur_px=0.0, dropout=0.0)
    return dataclasses.replace(base, **depth)


def look(conditions: dict, depth_source: str) -> int | None:
    """The seed of the look the RGB frame is drawn in, or None (the scene's shipped look); only
    the mono sources render RGB, so over any other the condition would change nothing."""
    if "look" not in conditions:
        return None
    from fwcli.perception.sources import RGB_SOURCES

    if depth_source not in RGB_SOURCES:
        raise UserError(f"look sets how the RGB frame looks, which only --depth-source {' or '.join(RGB_SOURCES)} "
                        f"reads, not '{depth_source}'")
    return int(conditions["look"])


def latency_s(conditions: dict) -> float:
    return float(conditions.get("latency_ms", 0.0)) / 1e3


def label(conditions: dict) -> str:
    """'wind.speed_mps=5,wind.turbulence=light' (a folder name and a table key)."""
    return ",".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in conditions.items()) or "none"


def _parameter(name: str) -> Parameter:
    if name not in PARAMETERS:
        raise UserError(f"unknown condition '{name}' (choose from {', '.join(PARAMETERS)})")
    return PARAMETERS[name]
