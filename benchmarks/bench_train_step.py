"""Where a training step's time goes: one env process on the training worlds, random actions.

An env step is one decision: one second of flight (JSBSim at 120 Hz, the autopilot, a collision
check per physics step), then a depth frame and the encoder; the trajectory's clearance, which
only an evaluation asks for, is timed apart. Prints each part's share of the
step (they should add up to nearly all of it) and env steps per second on one core; the
trainers' own wall time per 1000 episodes is in each run's log.csv (wall_s).

    python benchmarks/bench_train_step.py [--steps 400] [--stream | --labels] [--encoder NAME] [--encoder-runtime onnx]

With --stream the env is the stream's (IPO's and PPO's on ``--worlds stream-hard``): a fresh,
expert-checked world every 4 episodes; the world turnover is then timed by its parts (making the
world, its simulation, the expert's clearance map and cost-to-go, the acceptance flight). With
--labels it is DAgger's: the stream, and the expert labelling every state (its share is printed
as a part of the step too). --encoder: another encoder than the shipped
one (a shipped name or a weights path), e.g. one that shrinks its frame first.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np
import torch


def timed(obj, name: str, totals: dict, key: str | None = None):
    fn = getattr(obj, name)

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            totals[key or name] += time.perf_counter() - t0
    setattr(obj, name, wrapper)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--stream", action="store_true", help="the stream's env (IPO's and PPO's on stream-hard)")
    parser.add_argument("--labels", action="store_true", help="DAgger's env: the stream, the expert labelling")
    parser.add_argument("--encoder", default=None, help="an encoder's name or weights path (default: the shipped one)")
    parser.add_argument("--encoder-runtime", choices=("torch", "onnx"), default="torch")
    args = parser.parse_args()
    torch.set_num_threads(1)
    from fwcli.env import MultiWorldEnv
    from fwcli.learning.stream_env import StreamEnv
    from fwcli.learning.worlds import training_worlds
    from fwcli.perception.models import encoder_stem
    from fwcli.perception.models import load_encoder as load_stem

    def load_encoder():
        latent = load_stem(encoder_stem(args.encoder))
        if args.encoder_runtime == "torch":
            return latent
        import tempfile
        from pathlib import Path

        from fwcli.deploy.runtime import OnnxLatentEncoder
        from fwcli.learning.train import training_graph

        return OnnxLatentEncoder(training_graph(latent.stem, Path(tempfile.mkdtemp())), latent)

    totals: dict[str, float] = defaultdict(float)
    turnover: dict[str, float] = defaultdict(float)
    if args.labels or args.stream:
        from fwcli.learning.worlds import stream_kinds

        _time_turnover(turnover)
        env = StreamEnv(0, 0, kinds=stream_kinds("stream-hard"), encoder=load_encoder(), labels=args.labels)
        env.worlds.make_sim = _timed_sims(env.worlds.make_sim, totals, turnover)
        sims = [env.sim]
        if args.labels:
            timed(env._expert, "label", totals)
    else:
        env = MultiWorldEnv(training_worlds(), encoder=load_encoder())
        sims = env._sims
    for sim in sims:
        timed(sim, "advance", totals)   # physics, autopilot, collision checks
        timed(sim, "observe", totals)   # the depth frame (and own state)
    timed(env, "encoder", totals)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(20):  # warm-up
        _, _, term, trunc, _ = env.step(int(rng.integers(8)))
        if term or trunc:
            env.reset()
    totals.clear()
    turnover.clear()
    t0 = time.perf_counter()
    steps = 0
    while steps < args.steps:
        _, _, term, trunc, _ = env.step(int(rng.integers(8)))
        steps += 1
        if term or trunc:
            before, t_reset = dict(totals), time.perf_counter()
            env.reset()  # its own first frame and encoding are part of the reset, not of a step
            totals.update(before, reset=before.get("reset", 0.0) + time.perf_counter() - t_reset)
    wall = time.perf_counter() - t0
    per_step = (wall - totals["reset"]) / steps
    print(f"encoder {encoder_stem(args.encoder).name} on {args.encoder_runtime}: {steps} env steps on one core: "
          f"{steps / wall:.1f} steps/s, {per_step * 1e3:.2f} ms a step (resets aside), "
          f"resets {totals['reset'] / wall:.0%} of the time")
    if turnover:
        worlds = int(turnover.pop("worlds"))
        print(f"  world turnover: {worlds} worlds drawn, {turnover['next world'] / max(worlds, 1):.3f} s a world")
        for name, t in turnover.items():
            if name != "next world":
                print(f"    {name:<38} {t / max(worlds, 1):7.3f} s  {t / turnover['next world']:6.1%}")
    parts = {"flight (JSBSim + autopilot + collision)": totals["advance"],
             "depth frame (observe)": totals["observe"], "encoder": totals["encoder"]}
    if args.labels:
        parts["expert label"] = totals["label"]
    for name, t in parts.items():
        print(f"  {name:<40} {t / steps * 1e3:7.2f} ms  {t / (wall - totals['reset']):6.1%}")
    rest = wall - totals["reset"] - sum(parts.values())
    share = rest / (wall - totals["reset"])
    print(f"  {'rest (reward, env bookkeeping)':<40} {rest / steps * 1e3:7.2f} ms  {share:6.1%}")
    # An evaluation also asks for the trajectory, whose clearance column (a distance query per
    # guidance period) a training env never pays: measured on the episodes in flight now.
    t0, rows = time.perf_counter(), sum(len(sim.trajectory()) for sim in sims if sim.spec is not None)
    per_row = (time.perf_counter() - t0) / max(rows, 1)
    per_second = sims[0].rates.guidance_hz
    print(f"  not in a training step: an evaluation's trajectory clearance, {per_row * per_second * 1e3:.2f} ms "
          f"a step ({per_second} distance queries, {rows} rows timed)")


def _time_turnover(turnover: dict) -> None:
    """Time the parts of the stream's world turnover where the stream looks them up."""
    import fwcli.evaluate.episode as episode
    import fwcli.learning.worlds as worlds
    import fwcli.methods.expert as expert
    import fwcli.world.mission as mission

    def count(fn):
        def wrapper(*args, **kwargs):
            turnover["worlds"] += 1
            return fn(*args, **kwargs)
        return wrapper

    timed(worlds.WorldStream, "__next__", turnover, "next world")
    timed(worlds, "stream_world", turnover, "make the world (meshes, mission)")
    worlds.stream_world = count(worlds.stream_world)
    timed(mission, "check_geometry", turnover, "geometry check")
    timed(expert.ClearanceMap, "build", turnover, "expert: clearance map")
    timed(expert, "heading_cost_to_go", turnover, "expert: cost-to-go field")
    timed(episode, "run_episode", turnover, "acceptance flight")


def _timed_sims(make_sim, totals: dict, turnover: dict):
    """The stream's simulation factory, its simulations' parts timed (a new world, a new sim)."""
    def make(scene, mission):
        t0 = time.perf_counter()
        sim = make_sim(scene, mission)
        turnover["simulation set-up (camera, collision)"] += time.perf_counter() - t0
        timed(sim, "advance", totals)
        timed(sim, "observe", totals)
        return sim
    return make


if __name__ == "__main__":
    main()
