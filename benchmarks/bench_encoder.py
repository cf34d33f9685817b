"""Encoder latency per frame (224 x 224, batch 1, CPU): ours against a StarNet-S1-sized one,
and ours shrinking its frame to 112 px first (``input_pool`` 2), in the same run. Target: ours
p50 <= 10 ms on this 2-core machine."""

from __future__ import annotations

import time

import numpy as np
import torch

from fwcli.perception.encoder import STARNET_S1, DepthEncoder, EncoderConfig, parameter_count

FRAMES = 100


def latency(encoder: DepthEncoder, threads: int) -> tuple[float, float]:
    torch.set_num_threads(threads)
    x = torch.rand(1, 1, 224, 224) * 200.0
    times = []
    with torch.no_grad():
        for _ in range(10):
            encoder(x)
        for _ in range(FRAMES):
            t0 = time.perf_counter()
            encoder(x)
            times.append(time.perf_counter() - t0)
    return float(np.percentile(times, 50) * 1e3), float(np.percentile(times, 95) * 1e3)


def main() -> None:
    print(f"{'encoder':18s} {'params':>9s} {'threads':>7s} {'p50 ms':>7s} {'p95 ms':>7s}")
    for name, config in (("fwcli (ours)", EncoderConfig()), ("ours, pool 2", EncoderConfig(input_pool=2)),
                         ("StarNet-S1 size", STARNET_S1)):
        enc = DepthEncoder(config).eval()
        for threads in (1, 2):
            p50, p95 = latency(enc, threads)
            print(f"{name:18s} {parameter_count(enc):9,d} {threads:7d} {p50:7.2f} {p95:7.2f}")


if __name__ == "__main__":
    main()
