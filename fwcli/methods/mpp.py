"""The sampling-based motion-primitive planner (MPP) after Paranjape et al. (IJRR 2015).

Candidates are constant-bank arcs entered after a delay on the bank already commanded, checked
against the current depth image only (the paper's baseline "samples only within the visible
area"). See shared/design/motion_primitive_planner.md; the memory of past frames and the
terminal escape check are options, off by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

import cv2
import numpy as np

from fwcli.flight.wind import ground_course
from fwcli.mdp import Bank, Command, EpisodeSpec, Observation
from fwcli.world.camera import CameraConfig
from fwcli.world.frames import body_to_scene
from fwcli.world.mission import Mission

G = 9.81
FREE, OCCUPIED, UNKNOWN = 0, 1, 2
_KERNELS: dict[int, np.ndarray] = {k: np.ones((k, k), np.uint8) for k in range(1, 128, 2)}


@dataclass(frozen=True)
class MPPConfig:
    """Planner parameters (defaults: the design note's suggested values at 30 m/s)."""

    t_delay_s: float = 1.0
    """t_d: the previous bank is held this long before a primitive's own bank. Measured on
    our X8 (benchmarks/roll_response.py): 0.8 s to half and 1.9 s to 90% of a 40 deg bank."""
    horizon_s: float = 4.5
    """T_h: duration of the arc after the delay; V (t_d + T_h) <= D_max - r_safe."""
    n_banks: int = 13
    """Number of banks on the even grid over [-bank_limit, bank_limit]."""
    bank_limit_deg: float = 45.0
    wings_level_variants: bool = True
    """Add 'arc for T_h / 2, then wings level' variants (doubles the set)."""
    r_safe_m: float = 10.0
    k_range: float = 0.05
    """The safety radius grows with depth: r = r_safe + k z, absorbing depth-scale error."""
    sample_step_m: float = 5.0
    """Spacing of the checked points along a primitive (<= r_safe / 2)."""
    plan_hz: float = 5.0
    """Replanning rate. 10 Hz (the design note's) until 2026-12-24; at 5 Hz the same successes on
    100 paired episodes per shipped scene (McNemar p >= 0.39) at half the episode time."""
    c_des_m: float = 50.0
    """Desired clearance: less is penalised."""
    w_goal: float = 1.0
    w_heading: float = 0.5
    w_clearance: float = 1.0
    w_bank: float = 0.1
    w_change: float = 0.2
    hysteresis: float = 0.05
    """Keep the current primitive unless the best beats it by this much."""
    memory_frames: int = 0
    """Past depth frames also consulted for points unknown in the newest (0: off)."""
    escape_check: bool = False
    """Require a max-bank turn-around from the committed segment's end to be known-free."""
    knows_wind: bool = True
    """Plan in the mission's steady wind, as an autopilot's estimator gives it: a constant bank
    is a constant turn rate through the air, so each primitive is its arc in the air mass
    drifting with the wind (a trochoid over the ground, wider on the downwind side). False: the
    still-air arcs from the ground course (the planner until 2026-12-23)."""
    wind_error_mps: float = 0.0
    """The estimate's error: a steady vector of this size added to the wind, its direction drawn
    per episode from the episode's index."""
    level_margin_m: float = 10.0
    """Surfaces more than this below flight level are not obstacles: every primitive is flown
    level at the current altitude. Without it the ground itself blocks low flight (at 20 m, a
    point 110 m ahead with its 15.5 m safety radius has ground pixels in its window nearer than
    its far side, so every primitive looked blocked)."""

    def __post_init__(self) -> None:
        if self.n_banks < 2 or self.plan_hz <= 0 or self.horizon_s <= 0 or self.t_delay_s < 0:
            raise ValueError("n_banks >= 2, plan_hz > 0, horizon_s > 0, t_delay_s >= 0")
        if not 0 < self.bank_limit_deg < 80:
            raise ValueError("bank_limit_deg must be in (0, 80)")
        if not 0 < self.sample_step_m <= self.r_safe_m / 2:
            raise ValueError("sample_step_m must be in (0, r_safe_m / 2]")
        if self.wind_error_mps < 0:
            raise ValueError("wind_error_mps must be >= 0")


# -- primitives: pure geometry ---------------------------------------------------------------


def heading_rate(bank_rad, speed_mps: float):
    """Coordinated turn: heading rate (CCW positive) for a bank (right wing down positive)."""
    return -G * np.tan(bank_rad) / speed_mps


def arc(x, y, heading, speed: float, omega, t):
    """Closed-form position and heading after time ``t`` at constant heading rate ``omega``.

    All of x, y, heading, omega, t broadcast (numpy), so many arcs are one call.
    """
    h = heading + omega * t
    straight = np.abs(omega) < 1e-9
    safe = np.where(straight, 1.0, omega)
    r = speed / safe
    xa = np.where(straight, x + speed * t * np.cos(heading), x + r * (np.sin(h) - np.sin(heading)))
    ya = np.where(straight, y + speed * t * np.sin(heading), y - r * (np.cos(h) - np.cos(heading)))
    return xa, ya, h


def rollout(x0: float, y0: float, heading0: float, speed: float, banks: np.ndarray,
            durations: tuple[float, ...], step_s: float) -> np.ndarray:
    """Sample K primitives of consecutive constant-bank segments.

    Parameters
    ----------
    banks : (S, K) bank of each of S segments for each of K primitives (rad)
    durations : (S,) duration of each segment, the same for every primitive (s)

    Returns
    -------
    (K, N, 4) float64: x, y, heading and time since the start, every ``step_s``.
    """
    banks = np.atleast_2d(np.asarray(banks, dtype=np.float64))
    total = float(sum(durations))
    n = max(int(math.ceil(total / step_s - 1e-9)), 1)
    t = np.minimum(step_s * np.arange(1, n + 1), total)[None, :]
    k = banks.shape[1]
    out = np.empty((k, n, 4))
    out[:, :, 3] = t
    xs, ys, hs = np.full((k, 1), x0), np.full((k, 1), y0), np.full((k, 1), heading0)
    start = 0.0
    for seg, duration in enumerate(durations):
        omega = heading_rate(banks[seg], speed)[:, None]
        tau = np.clip(t - start, 0.0, duration)
        xa, ya, ha = arc(xs, ys, hs, speed, omega, tau)
        inside = (t > start - 1e-12) & (t <= start + duration + 1e-12)
        mask = np.broadcast_to(inside, (k, n))
        out[:, :, 0] = np.where(mask, xa, out[:, :, 0])
        out[:, :, 1] = np.where(mask, ya, out[:, :, 1])
        out[:, :, 2] = np.where(mask, ha, out[:, :, 2])
        xs, ys, hs = arc(xs, ys, hs, speed, omega, duration)
        start += duration
    return out


def drift(points: np.ndarray, speed: float, wind_en: tuple[float, float]) -> np.ndarray:
    """``rollout``'s points flown through air moving at ``wind_en`` (east, north, m/s): each
    point moves downwind by the wind times its time; the heading column stays the heading
    through the air. Returns a new array."""
    out = points.copy()
    out[..., 0] += wind_en[0] * points[..., 3]
    out[..., 1] += wind_en[1] * points[..., 3]
    return out


# -- checking points against a depth image ------------------------------------------------------


class DepthFrame:
    """One depth image with its pose and min-filtered copies for window queries."""

    # Window half-sizes (pixels) of the min-filtered copies, at most 25% apart so the window
    # used (the next size up) is never much larger than the point's safety sphere.
    HALF_SIZES = (0, 1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 19, 24, 30, 38, 48, 60, 75, 94, 118, 148)

    def __init__(self, depth: np.ndarray, position, roll: float, pitch: float, heading: float,
                 camera: CameraConfig, level_margin_m: float | None = None, rays_body: np.ndarray | None = None):
        self.position = np.asarray(position, dtype=np.float64)
        self.rotation = body_to_scene(roll, pitch, heading)
        self.camera = camera
        d = np.nan_to_num(depth.astype(np.float32), nan=-1.0)  # NaN: unknown, reads as blocked
        if level_margin_m is not None:
            # Each pixel's hit height: z-depth times its ray's scene-frame rise per unit of forward
            # depth. Hits well below flight level read as free (max range).
            rays = camera.pixel_rays_body() if rays_body is None else rays_body
            rise = (rays @ self.rotation[2]).reshape(d.shape).astype(np.float32)
            below = d * rise < -level_margin_m
            d = np.where(below & (d >= 0), np.float32(camera.max_range_m), d)
        # Min filters compose (a box of half-size a then b is one of a + b), so each level is
        # the previous one eroded by the difference: far cheaper than each from scratch.
        self.levels = levels = np.empty((len(self.HALF_SIZES), *d.shape), dtype=np.float32)
        levels[0] = d
        for i, (prev, h) in enumerate(pairwise(self.HALF_SIZES), start=1):
            k = 2 * (h - prev) + 1
            cv2.erode(levels[i - 1], _KERNELS[k], dst=levels[i], borderType=cv2.BORDER_REPLICATE)

    def check(self, points: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Status (FREE / OCCUPIED / UNKNOWN) and clearance of scene points (M, 3)."""
        cam = self.camera
        rel = (points - self.position) @ self.rotation  # scene -> body (x fwd, y left, z up)
        xc, yc, zc = -rel[:, 1], -rel[:, 2], rel[:, 0]
        status = np.full(len(points), UNKNOWN, dtype=np.int8)
        clearance = np.full(len(points), np.nan)
        dist = np.linalg.norm(rel, axis=1)
        ok = (zc > 1e-3) & (dist + radius <= cam.max_range_m)
        f = cam.focal_px
        cx, cy = cam.centre_px
        zs = np.where(ok, zc, 1.0)
        u = f * xc / zs + cx
        v = f * yc / zs + cy
        half = f * radius / zs
        ok &= (u - half >= 0) & (u + half < cam.width_px) & (v - half >= 0) & (v + half < cam.height_px)
        level = np.searchsorted(np.array(self.HALF_SIZES), np.ceil(half))
        ok &= level < len(self.HALF_SIZES)
        idx = np.flatnonzero(ok)
        if len(idx):
            window_min = self.levels[level[idx], v[idx].astype(int), u[idx].astype(int)]
            clearance[idx] = window_min - zc[idx]
            free = window_min > zc[idx] + radius[idx]
            status[idx] = np.where(free, FREE, OCCUPIED)
            status[idx[window_min < 0]] = UNKNOWN  # NaN pixels in the window
        return status, clearance


class MotionPrimitivePlanner:
    """Plans a constant-bank primitive at ``plan_hz`` from the newest depth frame."""

    name = "mpp"
    stat_names = ("mpp_fallbacks", "mpp_emergency_turns")

    def __init__(self, config: MPPConfig = MPPConfig(), camera: CameraConfig = CameraConfig()):
        self.config = config
        self.camera = camera
        self.decision_period_s = 1.0 / config.plan_hz
        c = config
        limit = math.radians(c.bank_limit_deg)
        self.banks = np.linspace(-limit, limit, c.n_banks)
        self._rays_body = camera.pixel_rays_body()
        self._frames: list[DepthFrame] = []
        self._wind = (0.0, 0.0)  # what it knows of the steady wind (east, north), m/s

    # -- Method protocol --------------------------------------------------------------------

    def reset(self, mission: Mission, spec: EpisodeSpec) -> None:
        self._goal = np.asarray(spec.target_xy, dtype=np.float64)
        self._bank_prev = 0.0
        self._current: tuple[float, np.ndarray, float] | None = None  # (bank, absolute points, t0)
        self._frames = []
        self.fallbacks = 0
        self.emergencies = 0
        self.plans = 0
        self._emergency: float | None = None  # the latched emergency bank, while one lasts
        c = self.config
        we, wn = mission.wind.velocity_en() if c.knows_wind and mission is not None else (0.0, 0.0)
        if c.knows_wind and c.wind_error_mps > 0:
            off = np.random.default_rng([spec.index, 0x3D]).uniform(0.0, 2 * math.pi)
            we, wn = we + c.wind_error_mps * math.cos(off), wn + c.wind_error_mps * math.sin(off)
        self._wind = (float(we), float(wn))

    def episode_stats(self) -> dict[str, float]:
        return {"mpp_fallbacks": float(self.fallbacks), "mpp_emergency_turns": float(self.emergencies)}

    def act(self, obs: Observation) -> Command:
        c = self.config
        frame = DepthFrame(obs.depth, obs.position, obs.bank_rad, obs.pitch_rad, obs.heading_rad, self.camera,
                           c.level_margin_m, self._rays_body)
        self._frames = [frame] + self._frames[: c.memory_frames]
        self.plans += 1
        best = self._plan(obs)
        if best is not None:
            bank, points = best
            self._emergency = None
            self._current = (bank, points, obs.t_s)
            self._bank_prev = bank
            return Bank(bank)
        self.fallbacks += 1
        if self._current is not None:
            bank, points, t0 = self._current
            rest = points[points[:, 3] + t0 > obs.t_s]
            if len(rest) and self._all_free(rest, obs):
                return Bank(bank)
        self.emergencies += 1
        if self._emergency is None:
            # Chosen once and held until a candidate is free: flipping sides mid-turn, at a
            # roll rate of 60 deg/s, would leave the aircraft wings level in front of the wall.
            self._emergency = self._emergency_bank(obs)
        self._bank_prev = self._emergency
        return Bank(self._emergency)

    # -- planning -----------------------------------------------------------------------------

    @property
    def _windy(self) -> bool:
        return self._wind != (0.0, 0.0)

    def _rollout(self, x: float, y: float, heading: float, speed: float, banks: np.ndarray,
                 durations: tuple[float, ...], step_s: float) -> np.ndarray:
        """``rollout`` in the wind the planner knows (heading: through the air)."""
        points = rollout(x, y, heading, speed, banks, durations, step_s)
        return drift(points, speed, self._wind) if self._windy else points

    def _horizon_s(self, obs: Observation, speed: float) -> float:
        """T_h, shortened in a tailwind so that a primitive ends as far over the ground as in still
        air: past the depth camera's range every point would be unknown, every primitive blocked."""
        c = self.config
        if not self._windy:
            return c.horizon_s
        tail = self._wind[0] * math.cos(obs.course_rad) + self._wind[1] * math.sin(obs.course_rad)
        total = (c.t_delay_s + c.horizon_s) * speed / (speed + max(0.0, tail))
        return max(total - c.t_delay_s, 0.5)

    def _candidates(self, obs: Observation, step_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Banks (K,) and sampled points (K, N, 4) of every candidate primitive."""
        c = self.config
        x, y, _ = obs.position
        speed = max(obs.airspeed_mps, 1.0)
        # In still air the aircraft's heading is its course; in wind the arcs start from the
        # heading through the air and drift.
        heading = obs.heading_rad if self._windy else obs.course_rad
        k = len(self.banks)
        prev = np.full(k, self._bank_prev)
        half = self._horizon_s(obs, speed) / 2
        # Every candidate: the delay on the bank already commanded, then its own bank ...
        banks = [self.banks]
        points = [self._rollout(x, y, heading, speed, np.stack([prev, self.banks, self.banks]),
                                (c.t_delay_s, half, half), step_s)]
        if c.wings_level_variants:
            # ... or that bank for half the horizon, then wings level.
            turning = self.banks[self.banks != 0.0]
            banks.append(turning)
            points.append(self._rollout(x, y, heading, speed,
                                        np.stack([prev[: len(turning)], turning, np.zeros_like(turning)]),
                                        (c.t_delay_s, half, half), step_s))
        return np.concatenate(banks), np.concatenate(points)

    def _status(self, points: np.ndarray, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """Status and clearance of primitive points, newest frame first, then memory."""
        c = self.config
        xyz = np.column_stack([points[:, 0], points[:, 1], np.full(len(points), obs.position[2])])
        dist = np.linalg.norm(xyz - np.asarray(obs.position), axis=1)
        radius = c.r_safe_m + c.k_range * dist
        status, clearance = self._frames[0].check(xyz, radius)
        for frame in self._frames[1:]:
            unknown = status == UNKNOWN
            if not unknown.any():
                break
            s, cl = frame.check(xyz[unknown], radius[unknown])
            status[unknown], clearance[unknown] = s, cl
        # Points the last plans already checked (within the committed distance) are skipped.
        commit = obs.airspeed_mps * (c.t_delay_s + 1.0 / c.plan_hz)
        near = dist < commit
        status[near] = FREE
        return status, clearance

    def _all_free(self, points: np.ndarray, obs: Observation) -> bool:
        status, _ = self._status(points, obs)
        return bool(np.all(status == FREE))

    def _plan(self, obs: Observation) -> tuple[float, np.ndarray] | None:
        c = self.config
        x, y, _ = obs.position
        speed = max(obs.airspeed_mps, 1.0)
        step = c.sample_step_m / speed
        limit = math.radians(c.bank_limit_deg)
        d0 = float(np.linalg.norm(self._goal - (x, y)))
        banks, points = self._candidates(obs, step)
        k, n, _ = points.shape
        # One vectorised check of every candidate's points.
        all_status, all_clearance = self._status(points.reshape(k * n, 4), obs)
        all_status, all_clearance = all_status.reshape(k, n), all_clearance.reshape(k, n)
        scored = []
        for bank, pts, status, clearance in zip(banks, points, all_status, all_clearance, strict=True):
            if not np.all(status == FREE):
                continue
            if c.escape_check and not self._escape_free(pts, obs, speed, step):
                continue
            end = pts[-1]
            length = speed * pts[-1, 3]
            to_goal = self._goal - end[:2]
            psi_goal = math.atan2(to_goal[1], to_goal[0])
            course = float(ground_course(end[2], speed, *self._wind)) if self._windy else end[2]
            dpsi = abs(math.atan2(math.sin(psi_goal - course), math.cos(psi_goal - course)))
            c_min = np.nanmin(clearance) if np.isfinite(clearance).any() else c.c_des_m
            cost = (c.w_goal * (float(np.linalg.norm(to_goal)) - d0) / length
                    + c.w_heading * dpsi / math.pi
                    + c.w_clearance * max(0.0, c.c_des_m - c_min) / c.c_des_m
                    + c.w_bank * abs(bank) / limit
                    + c.w_change * abs(bank - self._bank_prev) / limit)
            scored.append((cost, bank, pts))
        if not scored:
            return None
        scored.sort(key=lambda s: s[0])
        best_cost, bank, pts = scored[0]
        # Hysteresis: stay on the current primitive's bank unless the best is clearly better.
        for cost, b, p in scored:
            if b == self._bank_prev and cost <= best_cost + c.hysteresis:
                return b, p
        return bank, pts

    def _escape_free(self, pts: np.ndarray, obs: Observation, speed: float, step: float) -> bool:
        """A max-bank 180 deg turn from the end of the committed segment, either way, is free."""
        c = self.config
        commit_t = c.t_delay_s + 1.0 / c.plan_hz
        i = min(int(np.searchsorted(pts[:, 3], commit_t)), len(pts) - 1)
        x, y, h = pts[i, 0], pts[i, 1], pts[i, 2]
        limit = math.radians(c.bank_limit_deg)
        turn_s = math.pi / abs(heading_rate(limit, speed))
        turns = self._rollout(x, y, h, speed, np.array([[limit, -limit]]), (turn_s,), step)
        return any(self._all_free(turn, obs) for turn in turns)

    def _emergency_bank(self, obs: Observation) -> float:
        """Maximum bank towards the image half with more free depth (the ATA's stand-in)."""
        depth = np.nan_to_num(obs.depth, nan=0.0)
        w = depth.shape[1] // 2
        limit = math.radians(self.config.bank_limit_deg)
        # Right half freer: bank right (positive).
        return limit if depth[:, w:].mean() > depth[:, :w].mean() else -limit
