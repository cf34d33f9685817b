"""Exported policy graphs against each other: onnxruntime, one thread, the same depth frame and
features, the graphs in turn per call so drift in the machine's speed hits all alike.

    python benchmarks/bench_graphs.py runs/export/v2/policy.onnx runs/export/v3/policy.onnx [--calls 400]

Prints each graph's p50 / p95 in ms, its p50 over the first graph's, and the largest logit
difference from the first graph (0 for graphs that compute the same function).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fwcli.deploy.onnxrt import session


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("graphs", nargs="+", help="policy.onnx files (depth + features -> logits) of one policy")
    ap.add_argument("--calls", type=int, default=400)
    args = ap.parse_args()
    sessions = [session(g) for g in args.graphs]
    rng = np.random.default_rng(0)
    depth = rng.uniform(5.0, 200.0, (1, 1, 224, 224)).astype(np.float32)
    depth[..., :8, :8] = 0.0  # a hole, and a patch of no estimate: both paths of the shrink
    depth[..., 8:16, :8] = np.nan
    n_features = sessions[0].get_inputs()[1].shape[1]
    feed = {"depth": depth, "features": rng.standard_normal((1, n_features)).astype(np.float32)}
    reference = sessions[0].run(None, feed)[0]
    times: list[list[float]] = [[] for _ in sessions]
    for _ in range(args.calls):
        for s, t in zip(sessions, times, strict=True):
            t0 = time.perf_counter()
            s.run(None, feed)
            t.append(1e3 * (time.perf_counter() - t0))
    base = float(np.median(times[0]))
    for path, s, t in zip(args.graphs, sessions, times, strict=True):
        diff = float(np.abs(s.run(None, feed)[0] - reference).max())
        print(f"{path}: p50 {np.median(t):.2f} ms  p95 {np.percentile(t, 95):.2f} ms  "
              f"p50 / first {np.median(t) / base:.2f}  max |logit diff| {diff:.1e}")


if __name__ == "__main__":
    main()
