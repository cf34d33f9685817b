"""The default's decision, one network against the six-actor ensemble it was distilled from, on
the same observations and one thread, in one run (issue 50: <= 5 ms p50 in torch).

    python benchmarks/bench_default.py [--methods dagger-one,dagger-aim6] [--episodes 3]

Each method flies the City's first episodes as in ``fwcli evaluate`` (course view and all);
every observation they meet is kept, and then every method decides on each kept observation in
turn, one after another, so that drift in the machine's speed hits all alike. Prints each
method's p50 / p95 (depth frame to waypoint: the view, the encoder, the state, the actors) and
its p50 over the first method's; the first method's encoder as it flies (traced and frozen)
against the same module run eagerly, on the same frames in turn; and the flight step (one
decision period of JSBSim, collision checks and the next depth frame) the decisions sit in, as
the raw counterpart.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

WARM = 10
"""Decisions left out of the percentiles: the first calls warm caches."""


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--methods", default="dagger-one,dagger-aim6")
    parser.add_argument("--episodes", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    from fwcli.methods.registry import make_method
    from fwcli.simulation import Simulation, episode_spec
    from fwcli.world.mission import load_mission

    names = args.methods.split(",")
    mission, scene = load_mission("city")
    sim = Simulation(scene, mission)
    methods = {n: make_method(n, sim.camera.config) for n in names}
    kept, steps = [], []
    for i in range(args.episodes):  # the observations the first method meets
        spec = episode_spec(mission, 0, i)
        obs, outcome = sim.reset(spec), None
        first = methods[names[0]]
        first.reset(mission, spec)
        while outcome is None and len(kept) < 2000:
            kept.append((spec, obs))
            command = first.act(obs)
            t0 = time.perf_counter()
            outcome = sim.advance(mission.decision_period_s, command)
            if outcome is None:
                obs = sim.observe()
            steps.append(time.perf_counter() - t0)
    times: dict[str, list[float]] = {n: [] for n in names}
    last_spec = None
    for spec, obs in kept:
        for n, m in methods.items():
            if spec is not last_spec:
                m.reset(mission, spec)
            t0 = time.perf_counter()
            m.act(obs)
            times[n].append(time.perf_counter() - t0)
        last_spec = spec
    encoder = methods[names[0]].encoder
    for _, obs in kept:  # the encoder as it flies against its module run eagerly
        frame = torch.from_numpy(obs.depth.astype(np.float32))[None, None]
        t0 = time.perf_counter()
        encoder(obs.depth)
        t1 = time.perf_counter()
        with torch.no_grad():
            encoder.encoder(frame)
        times.setdefault("encoder frozen", []).append(t1 - t0)
        times.setdefault("encoder eager", []).append(time.perf_counter() - t1)
    base = np.median(times[names[0]][WARM:])
    print(f"one decision (depth frame -> waypoint), 1 thread, {len(kept)} City observations")
    for n, t in times.items():
        t = 1e3 * np.asarray(t[WARM:])
        print(f"  {n:<14} p50 {np.median(t):6.2f} ms  p95 {np.percentile(t, 95):6.2f} ms  "
              f"p50 / {names[0]} {np.median(t) / (1e3 * base):.2f}")
    s = 1e3 * np.asarray(steps)
    print(f"  flight step    p50 {np.median(s):6.2f} ms  (one decision period: JSBSim, collision checks, next frame)")


if __name__ == "__main__":
    main()
