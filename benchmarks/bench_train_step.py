"""Where a training step's time goes: one env process on the training worlds, random actions.

An env step is one decision: one second of flight (JSBSim at 120 Hz, the autopilot, a collision
check per physics step), then a depth frame and the encoder; the trajectory's clearance, which
only an evaluation asks for, is timed apart. Prints each part's share of the
step (they should add up to nearly all of it) and env steps per second on one core; the
trainers' own wall time per 1000 episodes is in each run's log.csv (wall_s).

    python benchmarks/bench_train_step.py [--steps 400] [--labels] [--encoder NAME] [--encoder-runtime onnx]

With --labels the env is DAgger's: the stream of worlds, and the expert labelling every state
(its share is printed as a part of the step too). --encoder: another encoder than the shipped
one (a shipped name or a weights path), e.g. one that shrinks its frame first.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np
import torch


def timed(obj, name: str, totals: dict):
    fn = getattr(obj, name)

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            totals[name] += time.perf_counter() - t0
    setattr(obj, name, wrapper)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--labels", action="store_true", help="DAgger's env: the stream, the expert labelling")
    parser.add_argument("--encoder", default=None, help="an encoder's name or weights path (default: the shipped one)")
    parser.add_argument("--encoder-runtime", choices=("torch", "onnx"), default="torch")
    args = parser.parse_args()
    torch.set_num_threads(1)
    from fwcli.env import MultiWorldEnv, StreamEnv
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
    if args.labels:
        env = StreamEnv(0, 0, encoder=load_encoder(), labels=True)
        env.worlds.make_sim = _timed_sims(env.worlds.make_sim, totals)
        sims = [env.sim]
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
          f"{steps / wall:.1f} steps/s, {per_step * 1e3:.2f} ms a step (resets aside)")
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


def _timed_sims(make_sim, totals: dict):
    """The stream's simulation factory, its simulations' parts timed (a new world, a new sim)."""
    def make(scene, mission):
        sim = make_sim(scene, mission)
        timed(sim, "advance", totals)
        timed(sim, "observe", totals)
        return sim
    return make


if __name__ == "__main__":
    main()
