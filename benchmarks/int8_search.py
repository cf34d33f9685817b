"""Which part of the encoder int8 can take: each variant's agreement with torch, in one run.

    python benchmarks/int8_search.py [--method dagger] [--weights POLICY.pt] [--frames 100] [--calibration 150]
    python benchmarks/int8_search.py --method dagger-int8 --frames 200 --flight-episodes 17 [--world-seeds 2,3]

Quantises the exported fp32 graph (``fwcli.deploy.export.quantize``, calibrated on
``--calibration`` frames of the validation worlds, the export's 150 by default) with different
sets of nodes left in fp32, and compares each with torch on ``--frames`` frames of training
worlds (generator seeds ``--world-seeds``, 1 by default: the export check's) x 10 random state
features (``fwcli.deploy.export.parity``); with ``--flight-episodes N`` also on the states the
policy meets in flight there (``fwcli.deploy.export.recorded_states``, N episodes a world).
Prints the largest logit difference and the share of actions equal to torch's for every variant.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--method", default="dagger")
    parser.add_argument("--weights", default=None, help="a policy file of the method's instead of the shipped one")
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--calibration", type=int, default=None, help="calibration frames (default: the export's)")
    parser.add_argument("--flight-episodes", type=int, default=0, help="also on flight states, N episodes a world")
    parser.add_argument("--world-seeds", default="1", help="training-world generator seeds of the states, e.g. 2,3")
    args = parser.parse_args()
    import numpy as np
    import torch

    from fwcli.deploy import export as ex
    from fwcli.deploy.runtime import export_dir
    from fwcli.methods.registry import make_method
    torch.set_num_threads(1)
    weights = None if args.weights is None else Path(args.weights)
    seeds = tuple(int(s) for s in args.world_seeds.split(","))
    encoder, actor, _, _, options = ex.policy_parts(args.method, weights)
    stage = lambda *s: lambda n: ex.in_int8_stages(n, s)  # noqa: E731
    variants = {
        "everything": (lambda n: True, False),
        "everything but the star products (Mul)": (lambda n: not n.endswith("/Mul"), False),
        "everything but the stem": (lambda n: "/encoder/stem" not in n, False),
        "everything but the stem and stage 0": (lambda n: "/encoder/stem" not in n and "/stages.0/" not in n, False),
        "the encoder but the stem and stage 0, per-channel weights":
            (lambda n: n.startswith("/encoder/") and "/encoder/stem" not in n and "/stages.0/" not in n, True),
        "stages 2 and 3 (the default)": (stage(2, 3), False),
        "stages 2 and 3, per-channel weights": (stage(2, 3), True),
        "stage 2 only": (stage(2), False),
        "stage 2 only, per-channel weights": (stage(2), True),
        "stage 3 only": (stage(3), False),
        "stage 3 only, per-channel weights": (stage(3), True),
    }
    # Seed 1 alone gives the export check's frames (``check_frames``).
    frames = np.concatenate([ex.world_frames(args.frames // len(seeds), s, sample_seed=2) for s in seeds])
    head = f"| quantised | int8 largest logit difference | actions equal to torch's ({len(frames) * 10} states) |"
    if args.flight_episodes:
        policy = make_method(args.method, options={} if weights is None else {"weights": args.weights})
        depth, features, _ = ex.recorded_states(policy, episodes=args.flight_episodes, seeds=seeds)
        reference = ex.torch_logits(encoder, actor, depth, features).argmax(1)
        head += f" actions equal on {len(depth)} flight states |"
    print(head)
    print("|---|---|---|" + ("---|" if args.flight_episodes else ""))
    source = export_dir(args.method, args.weights, int8=False)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        shutil.copy(source / "policy.onnx", folder / "policy.onnx")
        for label, (quantized, per_channel) in variants.items():
            ex.quantize(folder / "policy.onnx", folder / "policy-int8.onnx", options, quantized, per_channel,
                        args.calibration or ex.CALIBRATION_FRAMES)
            r = ex.parity(args.method, folder, frames, weights=weights)
            row = f"| {label} | {r['int8_max_abs_logit_diff']:.2f} | {100 * r['int8_action_agreement']:.2f} % |"
            if args.flight_episodes:
                int8 = ex.graph_logits(folder / "policy-int8.onnx", depth, features).argmax(1)
                row += f" {100 * np.mean(int8 == reference):.2f} % |"
            print(row, flush=True)


if __name__ == "__main__":
    main()
