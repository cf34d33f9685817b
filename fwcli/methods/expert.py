"""The privileged expert: it sees the whole scene, and flies the policies' own 8 actions.

A teacher and a ceiling, not a competitor: its actions are labels a student can copy (the same
action table, one decision a second, the same simulator), and its success says how much of a
scene is flyable with those actions at all. Per world and flight altitude it builds a clearance
map of the scene (``fwcli.world.clearance``) and, per target, a cost-to-go field over it; at each
decision it searches every sequence of ``depth`` actions through a kinematic model of the X8 under
the autopilot, and picks the first action of the sequence that stays clear and ends cheapest. The
cost-to-go is over position and heading (arcs no tighter than the X8 turns), so a sequence that
ends facing a wall it can no longer turn away from costs what that costs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product

import numpy as np

from fwcli.flight.wind import ground_course
from fwcli.mdp import (
    KEEP_WAYPOINT,
    N_ACTIONS,
    YAW_CHANGES_RAD,
    EpisodeSpec,
    Observation,
    Waypoint,
    action_to_waypoint,
)
from fwcli.world.clearance import ClearanceMap, HeadingField, heading_cost_to_go
from fwcli.world.raycast import RayCaster

G = 9.81


@dataclass(frozen=True)
class ExpertConfig:
    cell_m: float = 4.0
    """Clearance map resolution (coarser over large worlds: at most ``max_cells`` cells)."""
    max_cells: int = 150_000
    slab_below_m: float = 12.0
    slab_above_m: float = 8.0
    """Surfaces within this far below / above flight level count (the altitude loop holds
    the level to a few metres)."""
    slab_below_share: float = 0.6
    """Flown low, the slab reaches down at most this share of the height above the start's
    ground (12 m from 20 m up, 7.2 m at 12 m), so that level ground is not an obstacle."""
    depth: int = 3
    """Decisions searched ahead (8^depth sequences)."""
    min_clearance_m: float = 7.0
    """A predicted path closer than this to a surface (or 3 m to the scene's edge) is refused."""
    field_clearance_m: float = 12.0
    """The cost-to-go routes only through cells this clear: no gap between buildings that the
    look-ahead could fly only at its limit."""
    desired_clearance_m: float = 50.0
    clearance_weight: float = 6.0
    """The cost-to-go's metres weigh 1 + w (c_des - c) / c_des below c_des of clearance: it
    keeps to the middle of a street or a canyon, where the turns are widest."""
    n_headings: int = 24
    step_s: float = 0.2
    """Integration step of the kinematic model."""
    course_kp: float = 1.5
    bank_limit_deg: float = 40.0
    bank_rate_deg_s: float = 60.0
    roll_tau_s: float = 0.9
    """The autopilot's course loop and the X8's roll lag as the kinematic model sees them: fitted
    to JSBSim flights of random action sequences (the bank the X8 reaches in a second or two is
    below the autopilot's 45 deg limit). 3 s ahead the model is 2.2 m off at the median, 7.2 m
    at the 90th percentile (benchmarks/expert_model.py; 7.8 m and 14.2 m with a 0.6 s lag and
    the autopilot's 45 deg)."""

    knows_wind: bool = True
    """Fly the model in the mission's steady wind (privileged, like the scene): the autopilot
    holds the ground course, so in wind the X8 crabs and its ground speed changes with the
    course. Turbulence and gusts are not modelled. False: the still-air model."""
    field_in_wind: bool = True
    """With ``knows_wind``, the cost-to-go too is solved in the steady wind (arcs through the
    air mass, drifting with it: ``heading_cost_to_go``'s ``wind_en``), so a sequence that ends
    upwind of a wall it must turn away from costs the wider downwind turn. False: the still-air
    field under the wind-aware look-ahead (the expert until 2026-12-23)."""

    @property
    def turn_radius_m(self) -> float:
        """The kinematic model's turn radius at 30 m/s and its bank limit (the lattice's arcs)."""
        return 30.0**2 / (G * math.tan(math.radians(self.bank_limit_deg)))


EDGE_CLEARANCE_M = 3.0
"""How near the scene's edge a path may pass (leaving the scene ends the episode)."""


class Expert:
    """Chooses among the 8 actions by look-ahead over a privileged cost-to-go field."""

    name = "expert"
    privileged = True
    reads_depth = False  # it sees the scene, not the camera
    decision_period_s: float | None = None
    stat_names = ("expert_blocked",)

    def __init__(self, config: ExpertConfig = ExpertConfig()):
        self.config = config
        self._scene = None
        self._caster = None
        self._maps: dict[tuple[float, float], ClearanceMap] = {}
        self._fields: dict[tuple, HeadingField] = {}
        self._sequences = np.array(list(product(range(N_ACTIONS), repeat=config.depth)), dtype=int)

    def see_scene(self, scene) -> None:
        """The privilege: the scene itself (the runner calls it before each episode)."""
        if self._scene is not scene:
            self._scene = scene
            self._maps, self._fields, self._caster = {}, {}, None

    def _height_above_ground(self, xy: tuple[float, float], altitude: float) -> float:
        """How far below ``altitude`` at ``xy`` the scene's first surface is (inf: none)."""
        if self._caster is None:
            self._caster = RayCaster(self._scene.mesh)
        distance, _ = self._caster.first_hit(np.array([[xy[0], xy[1], altitude]]), np.array([[0.0, 0.0, -1.0]]))
        return float(distance[0])

    def reset(self, mission, spec: EpisodeSpec) -> None:
        if self._scene is None:
            raise RuntimeError("the expert flies only where it has seen the scene (see_scene)")
        c = self.config
        altitude = round(mission.altitude_of(mission.path(spec.path)), 1)
        below = round(min(c.slab_below_m, c.slab_below_share * self._height_above_ground(spec.start_xy, altitude)), 1)
        if (altitude, below) not in self._maps:
            s = self._scene
            area = (s.bounds_max[0] - s.bounds_min[0]) * (s.bounds_max[1] - s.bounds_min[1])
            cell = max(c.cell_m, math.sqrt(area / c.max_cells))
            self._maps[altitude, below] = ClearanceMap.build(s.mesh, s.bounds_min, s.bounds_max, altitude,
                                                             below, c.slab_above_m, cell)
        self._map = self._maps[altitude, below]
        # Aim inside the goal disc: the kinematic model is a few metres off.
        self._aim_radius = 0.6 * mission.goal_radius_m
        self._wind = mission.wind.velocity_en() if c.knows_wind else (0.0, 0.0)
        self._field_wind = self._wind if c.field_in_wind else (0.0, 0.0)
        key = (altitude, spec.target_xy, mission.goal_radius_m, self._field_wind)
        if key not in self._fields:
            self._fields[key] = heading_cost_to_go(
                self._map, spec.target_xy, mission.goal_radius_m, c.field_clearance_m, c.desired_clearance_m,
                c.clearance_weight, c.turn_radius_m, c.n_headings, EDGE_CLEARANCE_M,
                self._field_wind, mission.airspeed_mps)
        self._field = self._fields[key]
        finite = self._field.cost[np.isfinite(self._field.cost)]
        self._unreachable = 10.0 * float(finite.max(initial=1000.0))
        self._goal = np.asarray(spec.target_xy, dtype=np.float64)
        self._distance = mission.waypoint_distance_m
        self._period = mission.decision_period_s
        self._waypoint: Waypoint | None = None
        self.blocked = 0

    def route_m(self, xy: tuple[float, float], heading_rad: float) -> float:
        """The cost-to-go from a state of the episode it was reset for: inf when the lattice has
        no way from there to the target (no arcs of its radius stay clear of every surface)."""
        return float(self._field.at(self._map, np.array([xy], dtype=np.float64), np.array([heading_rad]))[0])

    def episode_stats(self) -> dict[str, float]:
        return {"expert_blocked": float(self.blocked)}

    def label(self, obs: Observation, waypoint: Waypoint | None) -> int:
        """The action for ``obs`` when the aircraft flies to ``waypoint`` (whoever chose it):
        the label of a state another policy visited (DAgger)."""
        return int(np.argmin(self.label_costs(obs, waypoint)))

    def label_costs(self, obs: Observation, waypoint: Waypoint | None) -> np.ndarray:
        """``action_costs`` of a state another policy visited, flying to ``waypoint``."""
        self._waypoint = waypoint
        return self.action_costs(obs)

    def act(self, obs: Observation) -> Waypoint:
        self._waypoint = action_to_waypoint(self.action(obs), obs, self._waypoint, self._distance)
        return self._waypoint

    # -- the search ------------------------------------------------------------------------------

    def action(self, obs: Observation) -> int:
        """The first action of the best ``depth``-long sequence (the label a student copies)."""
        return int(np.argmin(self.action_costs(obs)))

    def action_costs(self, obs: Observation) -> np.ndarray:
        """(8,): per first action, the cost (metres to go) of its best sequence that stays clear;
        inf where none does. When no sequence stays clear, only the action of the one that
        stays clear longest, then passes widest, is finite (its cost 0)."""
        cost, margin, survived = self._score(obs)
        clear = margin >= self.config.min_clearance_m
        per_action = np.full(N_ACTIONS, np.inf)
        if not clear.any():
            self.blocked += 1
            best = np.argmax(survived + 1e-3 * np.minimum(margin, 100.0))
            per_action[self._sequences[best, 0]] = 0.0
            return per_action
        # Ties go to the lowest action, as an argmin over the sequences in order would.
        np.minimum.at(per_action, self._sequences[:, 0], np.where(clear, cost, np.inf))
        return per_action

    @property
    def first_facing(self) -> np.ndarray:
        """(8,), radians: per first action, how far the ground course is off the direction to the
        goal when that action's decision period ends, by the model, for the state last scored."""
        return self._first_facing

    def predicted_ends(self, obs: Observation) -> np.ndarray:
        """(8^depth, 2): where the kinematic model puts the aircraft after each sequence."""
        self._score(obs)
        return self._ends

    def _score(self, obs: Observation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Terminal cost, closest pass and time clear of every sequence, by the kinematic model."""
        c = self.config
        # The search tree level by level: sequences that share their first d actions share
        # their first d seconds, flown once (8 + 64 + 512 states, not 3 x 512).
        x, y = np.array([obs.position[0]]), np.array([obs.position[1]])
        speed = max(obs.airspeed_mps, 1.0)
        we, wn = self._wind
        calm = we == 0.0 and wn == 0.0
        # psi: the heading through the air; in wind, the one that flies the observed ground course
        # (the wind triangle: the air velocity cancels the crosswind).
        chi = obs.course_rad
        cross = -we * math.sin(chi) + wn * math.cos(chi)
        psi = np.array([chi if calm else chi - math.asin(max(-1.0, min(1.0, cross / speed)))])
        bank = np.array([obs.bank_rad])  # right wing down positive
        bank_cmd = bank.copy()
        w = self._waypoint
        wx, wy = np.array([np.nan if w is None else w.x_m]), np.array([np.nan if w is None else w.y_m])
        limit = math.radians(c.bank_limit_deg)
        rate = math.radians(c.bank_rate_deg_s) * c.step_s
        margin = np.array([np.inf])
        survived, arrival = np.zeros(1), np.zeros(1)
        reached = np.zeros(1, dtype=bool)
        yaw = np.array([*YAW_CHANGES_RAD, 0.0])
        t = 0.0
        for level in range(c.depth):
            # Each state branches into the 8 actions (the order of ``self._sequences``).
            state = (x, y, psi, bank, bank_cmd, wx, wy, margin, survived, arrival, reached)
            x, y, psi, bank, bank_cmd, wx, wy, margin, survived, arrival, reached = (
                np.repeat(v, N_ACTIONS) for v in state)
            a = np.tile(np.arange(N_ACTIONS), len(x) // N_ACTIONS)
            keep = (a == KEEP_WAYPOINT) & np.isfinite(wx)
            h = (psi if calm else ground_course(psi, speed, we, wn)) + yaw[a]  # actions turn the course
            wx = np.where(keep, wx, x + self._distance * np.cos(h))
            wy = np.where(keep, wy, y + self._distance * np.sin(h))
            for _ in range(int(round(self._period / c.step_s))):
                chi = psi if calm else ground_course(psi, speed, we, wn)
                err = np.arctan2(wy - y, wx - x) - chi
                err = np.arctan2(np.sin(err), np.cos(err))
                bank_cmd += np.clip(np.clip(-c.course_kp * err, -limit, limit) - bank_cmd, -rate, rate)
                bank += (bank_cmd - bank) * (c.step_s / c.roll_tau_s)
                psi = psi - G * np.tan(bank) / speed * c.step_s
                x = x + (speed * np.cos(psi) + we) * c.step_s
                y = y + (speed * np.sin(psi) + wn) * c.step_s
                t += c.step_s
                xy = np.column_stack([x, y])
                # The edge counts as clear from EDGE_CLEARANCE_M on, surfaces from min_clearance_m.
                edge = self._map.edge_at(xy) + c.min_clearance_m - EDGE_CLEARANCE_M
                here = np.minimum(self._map.obstacle_at(xy), edge)
                margin = np.where(reached, margin, np.minimum(margin, here))
                survived = np.where(margin >= c.min_clearance_m, t, survived)
                arrival = np.where(reached, arrival, t)
                reached |= (x - self._goal[0]) ** 2 + (y - self._goal[1]) ** 2 <= self._aim_radius**2
            if level == 0:
                chi = psi if calm else ground_course(psi, speed, we, wn)
                off = np.arctan2(self._goal[1] - y, self._goal[0] - x) - chi
                self._first_facing = np.abs(np.arctan2(np.sin(off), np.cos(off)))
        # The field's heading is through the air when it was solved in the wind; from here on
        # psi is the ground course (the straight run-in below is over the ground).
        field_heading = psi
        ground = speed
        if not calm:
            ve, vn = speed * np.cos(psi) + we, speed * np.sin(psi) + wn
            psi, ground = np.arctan2(vn, ve), np.hypot(ve, vn)
        # Flown on straight, does the sequence's end pass through the goal within a waypoint's
        # distance? Then it reaches it (the lattice is too coarse to say so near the goal).
        ux, uy = np.cos(psi), np.sin(psi)
        gx, gy = self._goal[0] - x, self._goal[1] - y
        along = gx * ux + gy * uy
        across = np.abs(gx * uy - gy * ux)
        ahead = ~reached & (along >= 0) & (along <= self._distance) & (across <= self._aim_radius)
        arrival = np.where(ahead, t + along / ground, arrival)
        reached |= ahead
        self._ends = np.column_stack([x, y])
        windy_field = self._field_wind != (0.0, 0.0)
        togo = self._field.at(self._map, self._ends, field_heading if windy_field else psi)
        # Where the lattice has no way on (too near the goal or a wall for its arcs), still prefer
        # the end nearer the goal and facing it: distance plus the turn to face it, in metres.
        facing = np.abs(np.arctan2(np.sin(np.arctan2(gy, gx) - psi), np.cos(np.arctan2(gy, gx) - psi)))
        fallback = self._unreachable + np.hypot(gx, gy) + c.turn_radius_m * facing
        cost = np.where(np.isfinite(togo), togo, fallback)
        # A sequence that reaches the goal beats any that does not; the sooner the better.
        return np.where(reached, -1e6 + speed * arrival, cost), margin, survived
