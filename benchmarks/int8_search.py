"""Which part of the encoder int8 can take: each variant's agreement with torch, in one run.

    python benchmarks/int8_search.py [--method dagger] [--weights POLICY.pt] [--frames 100] [--calibration 150]

Quantises the exported fp32 graph (``fwcli.deploy.export.quantize``, calibrated on
``--calibration`` frames of the validation worlds, the export's 150 by default) with different
sets of nodes left in fp32, and compares each
with torch on ``--frames`` frames of training worlds x 10 random state features
(``fwcli.deploy.export.parity``). Prints the largest logit difference and the share of actions
equal to torch's for every variant.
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
    args = parser.parse_args()
    from fwcli.deploy import export as ex
    from fwcli.deploy.runtime import export_dir
    weights = None if args.weights is None else Path(args.weights)
    options = ex.policy_parts(args.method, weights)[4]
    encoder = lambda n: n.startswith("/encoder/")  # noqa: E731
    stage3 = lambda n: "/encoder/stages/stages.3/" in n  # noqa: E731
    variants = {
        "everything": (lambda n: True, False),
        "everything but the star products (Mul)": (lambda n: not n.endswith("/Mul"), False),
        "everything but the stem": (lambda n: "/encoder/stem" not in n, False),
        "everything but the stem and stage 0": (lambda n: "/encoder/stem" not in n and "/stages.0/" not in n, False),
        "the encoder but the stem and stage 0, per-channel weights":
            (lambda n: encoder(n) and "/encoder/stem" not in n and "/stages.0/" not in n, True),
        "stages 2 and 3 only (shipped)": (ex.in_int8_stages, False),
        "stages 2 and 3, per-channel weights": (ex.in_int8_stages, True),
        "stage 3 only": (stage3, False),
        "stage 3 only, per-channel weights": (stage3, True),
    }
    frames = ex.check_frames(args.frames)
    source = export_dir(args.method, args.weights, int8=False)
    print(f"| quantised | int8 largest logit difference | actions equal to torch's ({args.frames * 10} states) |")
    print("|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        shutil.copy(source / "policy.onnx", folder / "policy.onnx")
        for label, (quantized, per_channel) in variants.items():
            ex.quantize(folder / "policy.onnx", folder / "policy-int8.onnx", options, quantized, per_channel,
                        args.calibration or ex.CALIBRATION_FRAMES)
            r = ex.parity(args.method, folder, frames, weights=weights)
            print(f"| {label} | {r['int8_max_abs_logit_diff']:.2f} | {100 * r['int8_action_agreement']:.1f} % |",
                  flush=True)


if __name__ == "__main__":
    main()
