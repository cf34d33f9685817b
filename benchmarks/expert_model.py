"""How well the expert's kinematic model predicts the X8 in JSBSim (the fit behind its defaults).

Flies random 3-action sequences over the open field in the real simulator and compares where the
aircraft is after 3 s with where the expert's model said it would be. Options override the
model's parameters, e.g. ``python benchmarks/expert_model.py roll_tau_s=0.6 bank_limit_deg=45``;
``wind_mps=10 wind_from_deg=30`` flies in a steady wind (``knows_wind=0``: the still-air model).
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace

import numpy as np

from fwcli.flight.wind import Wind
from fwcli.mdp import action_to_waypoint
from fwcli.methods.expert import Expert, ExpertConfig
from fwcli.simulation import Simulation, episode_spec
from fwcli.world.mission import load_mission


def main(overrides: dict[str, float]) -> None:
    mission, scene = load_mission("open")
    wind = Wind(speed_mps=overrides.pop("wind_mps", 0.0), from_deg=overrides.pop("wind_from_deg", 0.0))
    mission = replace(mission, wind=wind)
    sim = Simulation(scene, mission)
    if "knows_wind" in overrides:
        overrides["knows_wind"] = bool(overrides["knows_wind"])
    expert = Expert(ExpertConfig(**overrides))
    expert.see_scene(scene)
    rng = np.random.default_rng(1)
    errors = []
    for episode in range(6):
        spec = episode_spec(mission, episode, 0)
        obs = sim.reset(spec)
        expert.reset(mission, spec)
        waypoint = None
        for _ in range(25):
            seq = rng.integers(0, 8, expert.config.depth)
            expert._waypoint = waypoint
            predicted = expert.predicted_ends(obs)[int(np.flatnonzero((expert._sequences == seq).all(axis=1))[0])]
            o, w, outcome = obs, waypoint, None
            for a in seq:
                w = action_to_waypoint(int(a), o, w, mission.waypoint_distance_m)
                outcome = sim.advance(mission.decision_period_s, w)
                if outcome:
                    break
                o = sim.observe()
            if outcome:
                break
            errors.append(math.dist(o.position[:2], predicted))
            obs, waypoint = o, w
    e = np.array(errors)
    print(f"wind {wind.speed_mps:g} m/s from {wind.from_deg:g} deg, knows_wind {expert.config.knows_wind}: "
          f"{len(e)} sequences of {expert.config.depth} s: position error median {np.median(e):.2f} m, "
          f"p90 {np.percentile(e, 90):.2f} m, max {e.max():.2f} m")


if __name__ == "__main__":
    main({k: float(v) for k, v in (a.split("=", 1) for a in sys.argv[1:])})
