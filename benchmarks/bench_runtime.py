"""Decision latency, depth to action, on one thread: torch eager against the exported graphs on
onnxruntime (fp32 and int8), in one run (the ratios are what to read on a noisy machine).

    python benchmarks/bench_runtime.py [--method dagger] [--weights POLICY] [--frames 300]

Times one decision (depth frame and state features in, action out) for each runtime over the
same frames of the Valley, in turn per frame so drift in the machine's speed hits all alike;
prints p50 / p95 in ms and each runtime's p50 over torch's. The graphs come from
``fwcli.deploy.runtime.export_dir`` (exported once into runs/onnx/). The last two rows are a
decision through ``fwcli serve``'s protocol over loopback, on onnxruntime fp32: a server thread
in this process (the two share one interpreter's lock), and ``fwcli serve`` as a process of its
own, as the edge board is. Both share this machine's cores, as a simulator and a board beside
it would not. "of which link" is each process round trip less the server's own time to decide
(the answer's ``decide_ms``): what ZeroMQ, msgpack and loopback add. "bare ZeroMQ echo" sends the
same bytes to a process that only answers two bytes: the floor of any protocol over this
loopback, between decisions as far apart (on a virtual machine, mostly waking an idle process).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import torch

WARM = 10
"""Decisions left out of the percentiles: the first calls warm caches."""


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--method", default="dagger")
    parser.add_argument("--weights", default=None, help="a policy file of the method's instead of the shipped one")
    parser.add_argument("--frames", type=int, default=300)
    args = parser.parse_args()
    if args.frames <= WARM:
        parser.error(f"--frames must be above {WARM}: the first {WARM} decisions warm caches and are not timed")
    torch.set_num_threads(1)
    from pathlib import Path

    from fwcli.deploy.export import PolicyGraph, policy_parts, random_features
    from fwcli.deploy.onnxrt import session
    from fwcli.deploy.runtime import export_dir
    from fwcli.mdp import extra_dim
    from fwcli.world.camera import DepthCamera
    from fwcli.world.scene import load_scene

    encoder, actor, _, _, options = policy_parts(args.method, None if args.weights is None else Path(args.weights))
    graph = PolicyGraph(encoder.eval(), actor.eval())
    folder = export_dir(args.method, args.weights, int8=True)
    runs = {"onnx fp32": session(folder / "policy.onnx"), "onnx int8": session(folder / "policy-int8.onnx")}
    scene = load_scene("valley")
    camera = DepthCamera(scene.mesh)
    rng = np.random.default_rng(0)
    frames = [camera.render((rng.uniform(100, 1100), rng.uniform(200, 500), 50.0), 0.0, 0.0,
                            rng.uniform(-math.pi, math.pi))[None, None].astype(np.float32) for _ in range(args.frames)]
    features = random_features(args.frames, options, rng)
    remote = _remote(runs["onnx fp32"], 2 + extra_dim(**options))
    server, remote_process = _server_process(args.method, args.weights)
    echo, echo_process = _echo_process()
    times: dict[str, list[float]] = {"torch eager": [], **{k: [] for k in runs}, "loopback, thread": [],
                                     "loopback, process": [], "  of which link": [], "bare ZeroMQ echo": []}
    for i, depth in enumerate(frames):
        f = features[i:i + 1]
        t0 = time.perf_counter()
        with torch.no_grad():
            int(graph(torch.from_numpy(depth), torch.from_numpy(f)).argmax())
        times["torch eager"].append(time.perf_counter() - t0)
        for name, s in runs.items():
            t0 = time.perf_counter()
            int(s.run(None, {"depth": depth, "features": f})[0].argmax())
            times[name].append(time.perf_counter() - t0)
        for name, ask in (("loopback, thread", remote), ("loopback, process", remote_process)):
            t0 = time.perf_counter()
            reply = ask(depth[0, 0], f[0])
            times[name].append(time.perf_counter() - t0)
        # What the link and the protocol add: the round trip less the server's own decision.
        times["  of which link"].append(times["loopback, process"][-1] - 1e-3 * reply["decide_ms"])
        t0 = time.perf_counter()
        echo(depth[0, 0], f[0])
        times["bare ZeroMQ echo"].append(time.perf_counter() - t0)
    server.terminate()
    echo_process.terminate()
    base = np.median(times["torch eager"])
    print(f"{args.method}: one decision (depth -> action), 1 thread, {args.frames} Valley frames")
    for name, t in times.items():
        t = 1e3 * np.asarray(t[WARM:])
        print(f"  {name:<18} p50 {np.median(t):6.2f} ms  p95 {np.percentile(t, 95):6.2f} ms  "
              f"p50 / torch {np.median(t) / (1e3 * base):.2f}")


def _free_endpoint() -> str:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{probe.getsockname()[1]}"


def _remote(s, n_features: int):
    """A server thread answering with ``s`` and a function asking it for one decision."""
    import threading

    from fwcli.deploy.serve import PolicyServer

    endpoint = _free_endpoint()
    server = PolicyServer("bench", lambda d, f: s.run(None, {"depth": d, "features": f})[0], n_features)
    threading.Thread(target=server.serve, args=(endpoint,), daemon=True).start()
    return _asker(endpoint)


def _server_process(method: str, weights: str | None):
    """``fwcli serve`` on onnxruntime fp32 in a process of its own, and a function asking it."""
    import subprocess
    import sys

    from fwcli.deploy.serve import RemotePolicy
    from fwcli.errors import UserError

    endpoint = _free_endpoint()
    server = subprocess.Popen([sys.executable, "-m", "fwcli", "serve", "--method", method, "--runtime", "onnx",
                               "--bind", endpoint, *(["--weights", weights] if weights else [])],
                              stdout=subprocess.DEVNULL)
    for _ in range(300):  # until it answers its hello (it loads the graph first)
        if server.poll() is not None:
            raise SystemExit(f"fwcli serve exited with code {server.returncode}")
        try:
            RemotePolicy(endpoint, timeout_ms=200)
            break
        except UserError:  # no answer yet
            time.sleep(0.1)
    else:
        raise SystemExit(f"fwcli serve did not answer on {endpoint} within 30 s")
    return server, _asker(endpoint)


ECHO = """
import sys, zmq
s = zmq.Context().socket(zmq.REP)
s.bind(sys.argv[1])
while True:
    s.recv()
    s.send(b"ok")
"""


def _echo_process():
    """A process that answers every message with two bytes, and a function sending it a decision's
    request (the bytes ``fwcli serve`` would get)."""
    import subprocess
    import sys

    import zmq

    endpoint = _free_endpoint()
    process = subprocess.Popen([sys.executable, "-c", ECHO, endpoint])
    client = zmq.Context.instance().socket(zmq.REQ)
    client.connect(endpoint)  # ZeroMQ queues the first request until the echo has bound

    def ask(depth, features):
        client.send(_request(depth, features))
        return client.recv()

    return ask, process


def _request(depth: np.ndarray, features: np.ndarray) -> bytes:
    """One decision's request as ``fwcli serve`` reads it."""
    import msgpack

    from fwcli.deploy.serve import VERSION

    return msgpack.packb({"v": VERSION, "depth": depth.astype("<f4").tobytes(), "shape": list(depth.shape),
                          "features": [float(v) for v in features]})


def _asker(endpoint: str):
    import msgpack
    import zmq

    client = zmq.Context.instance().socket(zmq.REQ)
    client.connect(endpoint)

    def ask(depth, features):
        client.send(_request(depth, features))
        return msgpack.unpackb(client.recv(), raw=False)

    return ask


if __name__ == "__main__":
    main()
