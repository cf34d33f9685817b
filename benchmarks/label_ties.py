"""How often the expert's labels say nothing: decisions where every action's cost ties.

    python benchmarks/label_ties.py [--scenes open,city,line-cruising,valley] [--episodes 24] [--aim 10]
        [--cap 3] [--ties 1]

The expert flies each scene's first ``--episodes`` episodes (the open field's 24 paths once
each). At every decision its per-action costs, and how far each action leaves the course off the
target (``Expert.first_facing``), give DAgger's soft targets at T = 1 m, without and with
``--label-aim`` (capped at ``--cap``: ``--label-aim-cap``; only at decisions tied within
``--ties``: ``--label-aim-ties``). Prints per scene: decisions, the
share where all 8 actions are within 0.1 m of the best (a uniform target: the student is taught
nothing there), the mean probability of the most probable action, and the share of decisions
where the aimed label is another action than the expert's own (and with ``--ties``, the share of
decisions the gate lets the aim act on).
"""

from __future__ import annotations

import argparse

import numpy as np

from fwcli.evaluate.episode import run_episode
from fwcli.learning.dagger import expert_labeller, tied
from fwcli.methods.expert import Expert
from fwcli.simulation import Simulation, episode_spec
from fwcli.world.mission import load_mission
from fwcli.world.scene import load_scene


class Recording(Expert):
    """The expert, keeping each decision's costs and facings."""

    def __init__(self) -> None:
        super().__init__()
        self.costs: list[np.ndarray] = []
        self.facing: list[np.ndarray] = []

    def action_costs(self, obs):
        costs = super().action_costs(obs)
        self.costs.append(costs.copy())
        self.facing.append(self.first_facing.copy())
        return costs


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", default="open,city,line-cruising,valley")
    parser.add_argument("--episodes", type=int, default=24)
    parser.add_argument("--aim", type=float, default=10.0, help="--label-aim, metres per radian")
    parser.add_argument("--cap", type=float, default=None, help="--label-aim-cap, metres (default: none)")
    parser.add_argument("--ties", type=float, default=None, help="--label-aim-ties, metres (default: none)")
    parser.add_argument("--temperature", type=float, default=1.0)
    args = parser.parse_args()
    aim = (f"aim {args.aim:g}" + (f" capped at {args.cap:g} m" if args.cap else "")
           + (f" at ties within {args.ties:g} m" if args.ties else ""))
    gated = " | aimed at" if args.ties else ""
    print(f"| scene | decisions | every action tied | mean top probability | top probability, {aim} "
          f"| aimed label is another action{gated} |")
    print("|---" * (7 if args.ties else 6) + "|")
    for name in args.scenes.split(","):
        scene = load_scene(name)
        mission, _ = load_mission(scene.name, scene)
        sim, expert = Simulation(scene, mission), Recording()
        for i in range(args.episodes):
            expert.see_scene(scene)
            run_episode(sim, expert, episode_spec(mission, i, mission.seed), mission.seed)
        costs, facing = np.array(expert.costs), np.array(expert.facing)
        own = np.argmin(costs, axis=1)
        info = {"expert_costs": costs, "expert_facing": facing, "expert_action": own}
        _, plain = expert_labeller(args.temperature)(costs, info)
        aimed_labels, aimed = expert_labeller(args.temperature, args.aim, args.cap, args.ties)(costs, info)
        share = f" | {100 * tied(costs, args.ties).mean():.1f} %" if args.ties else ""
        print(f"| {name} | {len(costs)} | {100 * tied(costs, 0.1).mean():.1f} % | {plain.max(axis=1).mean():.2f} | "
              f"{aimed.max(axis=1).mean():.2f} | {100 * (aimed_labels != own).mean():.1f} %{share} |")


if __name__ == "__main__":
    main()
