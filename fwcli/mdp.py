"""What a method sees and returns: the observation, the commands, the paper's actions and state.

A light module with no simulator in it, so a method (ours or a user's) can be written against it
alone. The policy input is built here and only here (``policy_state``), for training and for
flight alike, so the two cannot drift.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

OUTCOMES = ("success", "collision", "out_of_bounds", "timeout", "sim_error")
"""How an episode ends; the first is the only success."""

# Yaw changes of actions 0..6; action 7 keeps the previous waypoint (the paper's 8 actions).
YAW_CHANGES_RAD = (0.0, math.pi / 6, -math.pi / 6, math.pi / 4, -math.pi / 4, math.pi / 3, -math.pi / 3)
KEEP_WAYPOINT = 7
N_ACTIONS = 8

D_MAX_M = 1300.0
"""d_max: the target distance is fed to policies as d / d_max (the paper's normalisation)."""
MAX_DISTANCE_FEATURE = 4.0
"""d / d_max is capped here, so a target far beyond d_max does not leave the state's range."""


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything random about one episode, fixed before it starts."""

    index: int
    path: str
    start_xy: tuple[float, float]
    heading_rad: float
    target_xy: tuple[float, float]
    seed: int = 0


@dataclass(frozen=True)
class Waypoint:
    """Fly towards a point (pure pursuit on course)."""

    x_m: float
    y_m: float


@dataclass(frozen=True)
class Bank:
    """Fly a constant bank, positive right wing down."""

    bank_rad: float


Command = Waypoint | Bank


@dataclass(frozen=True)
class Observation:
    """What a method may see: the depth image, its own state and the goal. Never the scene."""

    depth: np.ndarray | None = field(repr=False)
    """(H, W) float32 z-depth, metres; NaN where a depth source has no estimate. None for a
    method that says it reads none (``reads_depth = False``)."""
    t_s: float
    position: tuple[float, float, float]
    course_rad: float
    heading_rad: float
    bank_rad: float
    pitch_rad: float
    airspeed_mps: float
    target_xy: tuple[float, float]
    goal_radius_m: float
    ground_speed_mps: float | None = None
    """Speed over the ground (GPS); None: an observation made without it, taken as the airspeed."""
    bounds_xy: tuple[float, float, float, float] | None = None
    """The mission's area (x_lo, y_lo, x_hi, y_hi), the autopilot's geofence: leaving it ends the
    episode; None: not known."""

    @property
    def distance_m(self) -> float:
        return math.dist(self.position[:2], self.target_xy)

    @property
    def bearing_rad(self) -> float:
        """Bearing of the target relative to the course, (-pi, pi], CCW positive."""
        x, y, _ = self.position
        b = math.atan2(self.target_xy[1] - y, self.target_xy[0] - x) - self.course_rad
        return math.atan2(math.sin(b), math.cos(b))


def action_to_waypoint(action: int, obs: Observation, previous: Waypoint | None, distance_m: float) -> Waypoint:
    """The waypoint an action asks for: ``distance_m`` ahead at the action's yaw change from the
    current course, or the previous waypoint (action 7; straight ahead when there is none)."""
    if action == KEEP_WAYPOINT and previous is not None:
        return previous
    yaw = YAW_CHANGES_RAD[action] if action != KEEP_WAYPOINT else 0.0
    h = obs.course_rad + yaw
    x, y, _ = obs.position
    return Waypoint(x + distance_m * math.cos(h), y + distance_m * math.sin(h))


def target_features(obs: Observation) -> np.ndarray:
    """(2,) float32: [d / d_max (capped), bearing / pi]."""
    return np.array([min(obs.distance_m / D_MAX_M, MAX_DISTANCE_FEATURE), obs.bearing_rad / math.pi],
                    dtype=np.float32)


def policy_state(latent: np.ndarray, obs: Observation, extra: np.ndarray | None = None) -> np.ndarray:
    """(K + 2,) float32: the paper's state [f, d, alpha], the encoder latent of the current depth
    map and the target features; what every learned method is trained on and flies with. With
    ``extra`` (``extra_features``: the memory and geometry options), (K + 2 + len(extra),)."""
    parts = [np.asarray(latent, dtype=np.float32), target_features(obs)]
    return np.concatenate(parts if extra is None else [*parts, extra])


MEMORY_DIM = 1 + N_ACTIONS
"""Length of ``memory_features``."""
BANK_SCALE_RAD = math.pi / 4
"""The bank is fed as bank / 45 deg (the autopilot's limit)."""


def memory_features(bank_rad: float, previous_action: int | None) -> np.ndarray:
    """(9,) float32: [bank / 45 deg, one-hot of the previous action (all zero at the start)].
    A fixed wing's next second depends on the bank it is in and the waypoint it is flying to,
    which one depth frame does not show; the student's memory option adds these to the state."""
    out = np.zeros(MEMORY_DIM, dtype=np.float32)
    out[0] = np.clip(bank_rad / BANK_SCALE_RAD, -2.0, 2.0)
    if previous_action is not None:
        out[1 + previous_action] = 1.0
    return out


GEOMETRY_DIM = 4
"""Length of ``geometry_features``."""
TURN_RADIUS_M = 30.0**2 / (9.80665 * math.tan(math.radians(40.0)))
"""R, the X8's turn radius at 30 m/s and a 40 deg bank (the bank it reaches in a second or two;
``ExpertConfig``'s model), 109 m: the unit of ``geometry_features``."""
GEOMETRY_CLIP = 8.0
"""The target's coordinates are fed in R up to 8 R (870 m); beyond, d / d_max tells the rest."""


def geometry_features(obs: Observation) -> np.ndarray:
    """(4,) float32: [x / R, y / R, e_left, e_right]: the target in the aircraft's course frame
    (x ahead, y to the left) in turn radii, and its distance from the centre of the left and
    of the right minimum-radius turn circle, minus R, in R (clipped to [-1, 4]).

    e < 0 says the target lies inside that turn circle: turning towards it now orbits it and
    never arrives, and the way in is to fly on first. The paper's d / d_max resolves 30 m near
    the goal as 0.02, and the students circled just outside the goal disc (docs/dagger.md);
    this is the same geometry in the units a turn is decided in."""
    d, b = obs.distance_m / TURN_RADIUS_M, obs.bearing_rad
    x, y = d * math.cos(b), d * math.sin(b)
    e_left, e_right = math.hypot(x, y - 1.0) - 1.0, math.hypot(x, y + 1.0) - 1.0
    c = GEOMETRY_CLIP
    return np.array([min(max(x, -c), c), min(max(y, -c), c), min(e_left, 4.0), min(e_right, 4.0)], dtype=np.float32)


WIND_DIM = 2
"""Length of ``wind_features``."""
WIND_SCALE_MPS = 10.0
WIND_CLIP = 2.0


def wind_features(obs: Observation) -> np.ndarray:
    """(2,) float32: the wind in the course frame, [along the course (a tailwind positive),
    from the right to the left], in units of 10 m/s (clipped to +-2): the ground velocity (GPS)
    less the air velocity (airspeed along the heading), the estimate an autopilot has without
    a wind vane. A crosswind turns the camera, which looks along the heading, off the course
    the actions turn from; one depth frame cannot say by how much or which way."""
    crab = obs.heading_rad - obs.course_rad
    ground = obs.airspeed_mps if obs.ground_speed_mps is None else obs.ground_speed_mps
    along = ground - obs.airspeed_mps * math.cos(crab)
    left = -obs.airspeed_mps * math.sin(crab)
    c = WIND_CLIP
    return np.array([min(max(along / WIND_SCALE_MPS, -c), c), min(max(left / WIND_SCALE_MPS, -c), c)],
                    dtype=np.float32)


def extra_features(obs: Observation, previous_action: int | None, memory: bool, geometry: bool,
                   wind: bool = False) -> np.ndarray | None:
    """What the state options add after the target features: ``memory_features``, then
    ``geometry_features``, then ``wind_features``; None with none of them."""
    parts = (([memory_features(obs.bank_rad, previous_action)] if memory else [])
             + ([geometry_features(obs)] if geometry else []) + ([wind_features(obs)] if wind else []))
    return np.concatenate(parts) if parts else None


def extra_dim(memory: bool, geometry: bool, wind: bool = False) -> int:
    return MEMORY_DIM * memory + GEOMETRY_DIM * geometry + WIND_DIM * wind


def state_features(obs: Observation, previous_action: int | None, memory: bool, geometry: bool,
                   wind: bool = False) -> np.ndarray:
    """Everything of ``policy_state`` but the latent: the target features and the options' ones
    (what an exported graph or a policy server takes beside the depth frame)."""
    extra = extra_features(obs, previous_action, memory, geometry, wind)
    return target_features(obs) if extra is None else np.concatenate([target_features(obs), extra])


def feature_names(memory: bool, geometry: bool, wind: bool = False) -> list[str]:
    """``state_features``' entries, in order, with their units (for export manifests)."""
    return (["d / 1300 m (capped at 4)", "bearing of the target / pi (CCW positive)"]
            + (["bank / 45 deg (clipped to +-2)", "one-hot of the previous action (8; all 0 at the start)"]
               if memory else [])
            + (["target ahead / R (R = 109 m; clipped to +-8)", "target to the left / R (clipped to +-8)",
                "distance from the left turn circle's centre / R - 1 (capped at 4)",
                "distance from the right turn circle's centre / R - 1 (capped at 4)"] if geometry else [])
            + (["wind along the course / 10 m/s (tailwind positive; clipped to +-2)",
                "wind to the left of the course / 10 m/s (clipped to +-2)"] if wind else []))


def state_bounds(latent_dim: int, memory: bool = False, geometry: bool = False,
                 wind: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of ``policy_state`` (unbounded latent, bounded target features),
    with ``memory_features`` after it when ``memory``, ``geometry_features`` when ``geometry``
    and ``wind_features`` when ``wind``."""
    c, w = GEOMETRY_CLIP, WIND_CLIP
    lo = ([np.full(latent_dim, -np.inf), [0.0, -1.0]] + ([[-2.0], np.zeros(N_ACTIONS)] if memory else [])
          + ([[-c, -c, -1.0, -1.0]] if geometry else []) + ([[-w, -w]] if wind else []))
    hi = ([np.full(latent_dim, np.inf), [MAX_DISTANCE_FEATURE, 1.0]] + ([[2.0], np.ones(N_ACTIONS)] if memory else [])
          + ([[c, c, 4.0, 4.0]] if geometry else []) + ([[w, w]] if wind else []))
    return np.concatenate(lo).astype(np.float32), np.concatenate(hi).astype(np.float32)
