"""The expert's cost: its per-world set-up (clearance map and heading-aware cost-to-go) and its
decision, against the env step it labels (one second of flight and the next depth frame).

Targets (issue 14): a decision <= 5 ms at the median, a set-up <= 10 s per world. Reported as
measured in one run, with the ratio decision / env step, because these machines are noisy.
"""

from __future__ import annotations

import statistics
import time

from fwcli.methods.expert import Expert
from fwcli.simulation import Simulation, episode_spec
from fwcli.world.mission import load_mission
from fwcli.world.stream import stream_world


def worlds():
    for name in ("city", "line-cruising", "valley", "open"):
        mission, scene = load_mission(name)
        yield name, scene, mission
    for kind in ("field", "open"):
        w = stream_world(kind, 12)
        yield w.scene.name, w.scene, w.mission


def main() -> None:
    print(f"{'world':<22} {'set-up s':>9} {'decision p50 ms':>16} {'p95 ms':>8} {'env step p50 ms':>16} {'ratio':>7}")
    for name, scene, mission in worlds():
        sim = Simulation(scene, mission)
        expert = Expert()
        expert.see_scene(scene)
        spec = episode_spec(mission, 0, 0)
        obs = sim.reset(spec)
        t0 = time.perf_counter()
        expert.reset(mission, spec)
        setup = time.perf_counter() - t0
        decide, step = [], []
        outcome = None
        while outcome is None and len(decide) < mission.max_decisions:
            t0 = time.perf_counter()
            command = expert.act(obs)
            t1 = time.perf_counter()
            outcome = sim.advance(mission.decision_period_s, command)
            if outcome is None:
                obs = sim.observe()
            t2 = time.perf_counter()
            decide.append(t1 - t0)
            step.append(t2 - t1)
        p50, p95 = statistics.median(decide) * 1e3, sorted(decide)[int(0.95 * (len(decide) - 1))] * 1e3
        env = statistics.median(step) * 1e3
        print(f"{name:<22} {setup:9.2f} {p50:16.2f} {p95:8.2f} {env:16.1f} {p50 / env:7.3f}   ({outcome})")


if __name__ == "__main__":
    main()
