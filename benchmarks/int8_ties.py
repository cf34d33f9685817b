"""How near a tie a policy's choices are in flight, and what any lower precision does to them.

    python benchmarks/int8_ties.py --method dagger-ensemble --episodes 6
    python benchmarks/int8_ties.py --method dagger --weights runs/train/RUN/selected.pt
    python benchmarks/int8_ties.py --method dagger-int8 --episodes 17 --world-seeds 2,3 [--int8-stages 2,3]

Flies the policy (torch) on training worlds (generator seed 1, or those of ``--world-seeds``;
the paper's three kinds, ``--episodes`` each) and records every decision's depth frame and state
features. On those recorded states it compares torch's action with: the exported fp32 and int8
graphs (onnxruntime; int8 in the policy's own stages, ``fwcli.deploy.export.int8_stages``), and
torch's own actor in float16 and bfloat16 on torch's fp32 latent (the encoder untouched, so only
the small actor's arithmetic is coarser). Then the share of states whose two best logits are
within a margin, the agreement above each margin, and which action pairs the int8 graph swaps.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from fwcli.deploy import export as ex
from fwcli.deploy.runtime import export_dir
from fwcli.methods.registry import make_method

MARGINS = (0.001, 0.01, 0.05, 0.1)
ACTIONS = ("straight", "+30", "-30", "+45", "-45", "+60", "-60", "keep")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="dagger-ensemble")
    ap.add_argument("--weights", default=None, help="a policy file of the method's instead of the shipped one")
    ap.add_argument("--episodes", type=int, default=6, help="episodes per world")
    ap.add_argument("--world-seeds", default="1", help="training-world generator seeds to fly, e.g. 2,3")
    ap.add_argument("--int8-stages", default=None, help="the encoder stages of the int8 graph (default: the policy's)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    options = {} if args.weights is None else {"weights": args.weights}
    t0 = time.perf_counter()
    depth, features, outcomes = ex.recorded_states(make_method(args.method, options=options), episodes=args.episodes,
                                                 seeds=tuple(int(s) for s in args.world_seeds.split(",")))
    print(f"{args.method}: {len(depth)} recorded states from {sum(outcomes.values())} episodes "
          f"({dict(outcomes)}), {time.perf_counter() - t0:.0f} s\n")

    encoder, actor, _, _, _ = ex.policy_parts(args.method, None if args.weights is None else Path(args.weights))
    with torch.no_grad():
        latent = torch.cat([encoder.eval()(torch.from_numpy(np.nan_to_num(depth[i:i + 32], nan=0.0)))
                            for i in range(0, len(depth), 32)])
        state = torch.cat([latent, torch.from_numpy(features)], dim=1)
        reference = actor.eval()(state).numpy()
        coarse = {dtype: actor.to(dtype)(state.to(dtype)).float().numpy()
                  for dtype in (torch.float16, torch.bfloat16)}
        actor.float()
    with tempfile.TemporaryDirectory() as tmp:
        if args.int8_stages is None:
            folder = export_dir(args.method, args.weights, int8=True)
        else:  # other stages than the policy's own: an export of their own, not the cached one
            folder = Path(tmp)
            ex.export(args.method, folder, int8=True, weights=None if args.weights is None else Path(args.weights),
                      stages=tuple(int(s) for s in args.int8_stages.split(",")))
        int8 = ex.graph_logits(folder / "policy-int8.onnx", depth, features)
        fp32 = ex.graph_logits(folder / "policy.onnx", depth, features)
        stages = ", ".join(map(str, json.loads((folder / "export.json").read_text())["int8"]["stages"]))
    rows = {"onnxruntime fp32": fp32,
            f"onnxruntime int8 (encoder stages {stages})": int8,
            "torch actor in float16 (fp32 latent)": coarse[torch.float16],
            "torch actor in bfloat16 (fp32 latent)": coarse[torch.bfloat16]}
    action = reference.argmax(1)
    top2 = np.sort(reference, axis=1)[:, -2:]
    gap = top2[:, 1] - top2[:, 0]
    print(f"median gap of torch's two best logits {np.median(gap):.3f}; "
          + ", ".join(f"{100 * np.mean(gap < m):.1f} % of states under {m:g}" for m in MARGINS) + "\n")
    print("| against torch | actions equal | " + " | ".join(f"where the gap >= {m:g}" for m in MARGINS) + " |")
    print("|---|---|" + "---|" * len(MARGINS))
    for label, logits in rows.items():
        equal = logits.argmax(1) == action
        print(f"| {label} | {100 * equal.mean():.2f} % | "
              + " | ".join(f"{100 * equal[gap >= m].mean():.2f} %" for m in MARGINS) + " |")
    swapped = Counter(tuple(sorted((ACTIONS[a], ACTIONS[b]))) for a, b in zip(action, int8.argmax(1), strict=True)
                      if a != b)
    print("\nint8's swaps (unordered pairs):", ", ".join(f"{a}/{b} {n}" for (a, b), n in swapped.most_common()))


if __name__ == "__main__":
    main()
