"""The decision from one RGB frame: a monocular depth network, then the default's decision on its
estimate, against the same decision on the oracle's depth, on the same observations and one
thread, in one run (issue 49: <= 10 ms p50 in torch, <= 3 ms with onnxruntime int8; the render
excluded, as the camera gives the frame).

    python benchmarks/bench_mono.py [--nets fwcli/models/mono_depth.pt,runs/perception/mono-drawn-p2.pt] [--episodes 2]

The default flies the City's first episodes on the oracle depth; at each observation the RGB
frame is rendered at the same pose (the scene's shipped look). Then each row decides on every
kept observation in turn: the oracle decision (depth frame to waypoint), and for each network its
forward pass (traced and frozen, as the depth source could run it) plus that decision on the
estimate; and each network alone in torch, and on onnxruntime in fp32 and static int8
(calibrated on RGB frames of the validation worlds, never the shipped scenes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

WARM = 10
"""Decisions left out of the percentiles: the first calls warm caches."""


def load_net(path: Path):
    from fwcli.perception.mono import MonoConfig, MonoDepthNet

    config = MonoConfig.from_dict(json.loads(path.with_suffix(".json").read_text())["config"])
    net = MonoDepthNet(config)
    net.load_state_dict(torch.load(path, map_location="cpu", weights_only=True))
    return net.eval()


def onnx_sessions(net, name: str, folder: Path, calibration: np.ndarray) -> dict:
    """The net on onnxruntime, fp32 and static int8 (QOperator, per tensor: the export's format)."""
    import onnxruntime as ort
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static

    from fwcli.deploy.export import write_graph

    fp32 = write_graph(net, (torch.zeros(1, 3, 224, 224),), ["rgb"], "depth", folder / f"{name}.onnx")
    int8 = folder / f"{name}-int8.onnx"

    class Reader(CalibrationDataReader):
        def __init__(self):
            self.items = iter({"rgb": calibration[i:i + 1]} for i in range(len(calibration)))

        def get_next(self):
            return next(self.items, None)

    ort.set_default_logger_severity(3)
    logging.disable(logging.WARNING)  # onnxruntime's advice to its developers, as in fwcli export
    quantize_static(str(fp32), str(int8), Reader(), quant_format=QuantFormat.QOperator,
                    activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8)
    options = ort.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    return {kind: ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
            for kind, path in (("onnx fp32", fp32), ("onnx int8", int8))}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--nets", default="fwcli/models/mono_depth.pt")
    parser.add_argument("--episodes", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    from fwcli.methods.registry import default_method, make_method
    from fwcli.perception.dataset import CollectConfig, collect
    from fwcli.simulation import Simulation, episode_spec
    from fwcli.world.mission import load_mission
    from fwcli.world.seeds import VALIDATION_SEED

    mission, scene = load_mission("city")
    sim = Simulation(scene, mission)
    method = make_method(default_method(), sim.camera.config)
    kept = []
    for i in range(args.episodes):
        spec = episode_spec(mission, 0, i)
        obs, outcome = sim.reset(spec), None
        method.reset(mission, spec)
        while outcome is None:
            s = sim.state
            rgb = sim._rgb((s.position, s.roll_rad, s.pitch_rad, s.heading_rad))
            kept.append((spec, obs, torch.from_numpy(rgb).permute(2, 0, 1)[None].float().contiguous()))
            outcome = sim.advance(mission.decision_period_s, method.act(obs))
            if outcome is None:
                obs = sim.observe()
    nets = {Path(p).stem: load_net(Path(p)) for p in args.nets.split(",")}
    frozen = {n: torch.jit.freeze(torch.jit.trace(net, kept[0][2])) for n, net in nets.items()}
    calibration = collect(CollectConfig(seeds=(VALIDATION_SEED,), frames_per_scene=8, sample_seed=1))["rgb"]
    calibration = np.ascontiguousarray(calibration.transpose(0, 3, 1, 2), dtype=np.float32)
    times: dict[str, list[float]] = {"oracle decision": []}
    with tempfile.TemporaryDirectory() as tmp:
        sessions = {n: onnx_sessions(net, n, Path(tmp), calibration) for n, net in nets.items()}
        last = None
        for spec, obs, rgb in kept:
            if spec is not last:
                method.reset(mission, spec)
                last = spec
            t0 = time.perf_counter()
            method.act(obs)
            times["oracle decision"].append(time.perf_counter() - t0)
            x = rgb.numpy()
            for n, net in frozen.items():
                t0 = time.perf_counter()
                with torch.no_grad():
                    estimate = net(rgb)[0, 0].numpy()
                t1 = time.perf_counter()
                method.act(dataclasses.replace(obs, depth=estimate))
                t2 = time.perf_counter()
                times.setdefault(f"{n}: the net, torch", []).append(t1 - t0)
                times.setdefault(f"{n}: RGB frame to waypoint, torch", []).append(t2 - t0)
                for kind, session in sessions[n].items():
                    t0 = time.perf_counter()
                    session.run(None, {"rgb": x})
                    times.setdefault(f"{n}: the net, {kind}", []).append(time.perf_counter() - t0)
    base = np.median(times["oracle decision"][WARM:])
    print(f"the decision from an RGB frame, 1 thread, {len(kept)} City observations (render excluded)")
    for n, t in times.items():
        t = 1e3 * np.asarray(t[WARM:])
        print(f"  {n:<44} p50 {np.median(t):6.2f} ms  p95 {np.percentile(t, 95):6.2f} ms  "
              f"p50 / oracle decision {np.median(t) / (1e3 * base):.2f}")


if __name__ == "__main__":
    main()
