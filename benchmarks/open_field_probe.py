"""What makes a student circle the open field's target: fly it on chosen episodes and, at every
decision within 250 m of the target, ask it again with one part of its state changed.

    python benchmarks/open_field_probe.py --method dagger-ensemble --episodes 0,72,54

Per episode: the share of those decisions the expert labels the same way, and the share whose
action changes when the previous-action one-hot is zeroed, when it says 'straight', and when the
latent is that of the frame from the same pose 40 m higher (the same ground, seen as the training
stream mostly saw it). The changed states are asked only; the flight is the policy's own.
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np
import torch

from fwcli.evaluate.episode import run_episode
from fwcli.mdp import N_ACTIONS, action_to_waypoint, extra_features, policy_state
from fwcli.methods.expert import Expert
from fwcli.methods.registry import make_method
from fwcli.simulation import Simulation, episode_spec
from fwcli.world.mission import load_mission

NEAR_M = 250.0
HIGHER_M = 40.0


class Probe:
    """Flies ``policy``; at each decision records (action, expert label, with no previous action,
    with 'straight' as the previous one, with the higher frame's latent, distance to target)."""

    reads_depth = True
    decision_period_s = None
    stat_names = ()

    def __init__(self, policy, expert: Expert, sim: Simulation):
        self.policy, self.expert, self.sim = policy, expert, sim

    def reset(self, mission, spec) -> None:
        self.policy.reset(mission, spec)
        self.expert.reset(mission, spec)
        self.rows: list[tuple] = []

    def act(self, obs):
        p = self.policy
        label = self.expert.label(obs, p._waypoint)
        latent = p.encoder(obs.depth)
        state = policy_state(latent, obs, extra_features(obs, p._previous, p.memory, p.geometry))
        k = len(latent) + 2  # where the memory features start: the bank, then the one-hot
        no_previous = state.copy()
        no_previous[k + 1:k + 1 + N_ACTIONS] = 0.0
        straight = no_previous.copy()
        straight[k + 1] = 1.0
        higher = state.copy()
        above = np.array(obs.position, dtype=float) + (0.0, 0.0, HIGHER_M)
        higher[:len(latent)] = p.encoder(self.sim.camera.render(above, obs.bank_rad, obs.pitch_rad, obs.heading_rad))
        action = p.action(state)
        self.rows.append((action, label, p.action(no_previous), p.action(straight), p.action(higher), obs.distance_m))
        p._previous = action
        p._waypoint = action_to_waypoint(action, obs, p._waypoint, p._distance)
        return p._waypoint

    def episode_stats(self) -> dict[str, float]:
        return {}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="dagger-ensemble", help="a shipped policy with the memory option")
    ap.add_argument("--weights", default=None, help="a policy file instead of the shipped weights")
    ap.add_argument("--episodes", default="0,72,54", help="episode indices of the open-field suite")
    args = ap.parse_args()
    torch.set_num_threads(1)
    mission, scene = load_mission("open")
    sim = Simulation(scene, mission)
    policy = make_method(args.method, options={} if args.weights is None else {"weights": args.weights})
    if not policy.memory:
        raise SystemExit("the probe changes the memory features: give a policy trained with --memory")
    expert = Expert()
    expert.see_scene(scene)
    probe = Probe(policy, expert, sim)
    print("| episode | path | outcome | decisions within 250 m | agrees with the expert | changed: no previous "
          "action | changed: previous 'straight' | changed: frame 40 m higher | its actions | the expert's |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for index in (int(e) for e in args.episodes.split(",")):
        spec = episode_spec(mission, index, mission.seed)
        outcome = run_episode(sim, probe, spec, mission.seed).row["outcome"]
        r = np.array(probe.rows)
        near = r[r[:, 5] < NEAR_M]
        share = [f"{np.mean(near[:, 0] != near[:, j]):.2f}" for j in (2, 3, 4)]
        counts = [dict(sorted(Counter(near[:, j].astype(int).tolist()).items())) for j in (0, 1)]
        print(f"| {index} | {spec.path} | {outcome} | {len(near)} | {np.mean(near[:, 0] == near[:, 1]):.2f} | "
              f"{' | '.join(share)} | {counts[0]} | {counts[1]} |")


if __name__ == "__main__":
    main()
