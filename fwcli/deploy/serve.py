"""The policy on the other side of a socket: the edge computer's half of hardware-in-the-loop
(``fwcli serve``) and the simulator's half (``fwcli evaluate --policy-endpoint``).

ZeroMQ request-reply: one request, one answer, in order, which is what a decision is; ZeroMQ
reconnects by itself and frames messages, so neither side parses a byte stream. The message
is msgpack: a small map with a version, the depth frame as raw little-endian float32 bytes with
its shape (no per-pixel encoding, 200 KB a frame), and the state features as a list. msgpack is
typed, self-describing and has a library in every language an edge board runs, which a raw
numpy buffer with a home-made header would not. A bad request gets an error answer, and the
server goes on; the client gives up after a deadline and the episode ends as ``sim_error``.

    request  {"v": 1, "depth": <bytes>, "shape": [224, 224], "features": [d, bearing, ...]}
    answer   {"v": 1, "action": 3, "logits": [...], "decide_ms": 2.9}   or   {"v": 1, "error": "why"}
    hello    {"v": 1, "hello": true}  ->  {"v": 1, "name": "dagger", "features": 11}

A wind switch is served as its two policies: its hello says the rule ("switch") and each policy's
features and views ("members"), the client runs the rule where the wind estimate is, and each
request names the policy it chose ("member": "calm" or "windy").
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from fwcli.errors import UserError
from fwcli.methods.remote import FRAME_SHAPE, MAX_MESSAGE_BYTES, VERSION, _libs


class PolicyServer:
    """Answers decisions for one policy: ``decide(depth (1,1,H,W), features (1,E)) -> logits``."""

    def __init__(self, name: str, decide: Callable[[np.ndarray, np.ndarray], np.ndarray], n_features: int,
                 state_options: dict | None = None, views: tuple[str, ...] = (),
                 view_settings: dict[str, bool | str] | None = None):
        self.name, self.decide, self.n_features = name, decide, n_features
        self.state_options = state_options or {"memory": n_features > 2, "geometry": False}
        """Which features the policy's state has beyond the target's (the client builds them)."""
        self.views = views
        """What the client does to the frame first (``course_view``, ``geofence``: the policy's
        ``LearnedMethod.view``), as the policy was trained."""
        self.view_settings = {k: v for k, v in (view_settings or {}).items() if v is not True}
        """A view set otherwise than plainly on (a course view onto the wind's course: 'wind')."""
        self.served = 0

    def answer(self, raw: bytes) -> dict:
        """The reply to one raw request; never raises."""
        _, msgpack = _libs()
        if len(raw) > MAX_MESSAGE_BYTES:
            return {"v": VERSION, "error": f"message of {len(raw)} bytes is over the {MAX_MESSAGE_BYTES}-byte limit"}
        try:
            msg = msgpack.unpackb(raw, raw=False)
        except Exception as exc:  # garbage or truncated: say so and go on
            return {"v": VERSION, "error": f"not a msgpack message ({type(exc).__name__})"}
        if not isinstance(msg, dict):
            return {"v": VERSION, "error": "the message must be a map"}
        if msg.get("v") != VERSION:
            return {"v": VERSION, "error": f"protocol version {msg.get('v')!r}; this server speaks {VERSION}"}
        return self.respond(msg)

    def hello(self) -> dict:
        return {"v": VERSION, "name": self.name, "features": self.n_features, "shape": list(FRAME_SHAPE),
                "state_options": self.state_options, "views": list(self.views),
                **({"view_settings": self.view_settings} if self.view_settings else {})}

    def respond(self, msg: dict) -> dict:
        """The answer to one decoded request of this protocol version."""
        if msg.get("hello"):
            return self.hello()
        try:
            depth, features = self._parse(msg)
        except ValueError as exc:
            return {"v": VERSION, "error": str(exc)}
        t0 = time.perf_counter()
        logits = np.asarray(self.decide(depth, features), dtype=np.float32).reshape(-1)
        decide_ms = 1e3 * (time.perf_counter() - t0)
        self.served += 1
        # The server's own compute time, so that a client can tell the link's share of a round trip.
        return {"v": VERSION, "action": int(np.argmax(logits)), "logits": logits.tolist(), "decide_ms": decide_ms}

    def _parse(self, msg: dict) -> tuple[np.ndarray, np.ndarray]:
        shape, data, features = msg.get("shape"), msg.get("depth"), msg.get("features")
        if list(shape or []) != list(FRAME_SHAPE):
            raise ValueError(f"depth shape {shape!r}; expected {list(FRAME_SHAPE)}")
        if not isinstance(data, bytes) or len(data) != 4 * FRAME_SHAPE[0] * FRAME_SHAPE[1]:
            raise ValueError(f"depth must be {4 * FRAME_SHAPE[0] * FRAME_SHAPE[1]} bytes of little-endian float32")
        if not isinstance(features, list) or len(features) != self.n_features:
            raise ValueError(f"features must be a list of {self.n_features} numbers")
        try:
            f = np.asarray(features, dtype=np.float32)[None]
        except (TypeError, ValueError):
            raise ValueError(f"features must be a list of {self.n_features} numbers") from None
        return np.frombuffer(data, dtype="<f4").reshape(1, 1, *FRAME_SHAPE), f

    def serve(self, bind: str, stop: threading.Event | None = None, on_request=None) -> None:
        """Serve on ``bind`` until ``stop`` is set (polled every 100 ms)."""
        zmq, msgpack = _libs()
        context = zmq.Context.instance()
        socket = context.socket(zmq.REP)
        socket.setsockopt(zmq.LINGER, 0)
        socket.setsockopt(zmq.MAXMSGSIZE, MAX_MESSAGE_BYTES + 1024)
        try:
            socket.bind(bind)
        except zmq.ZMQError as exc:
            raise UserError(f"--bind {bind}: {exc}") from None
        try:
            while stop is None or not stop.is_set():
                if not socket.poll(100):
                    continue
                reply = self.answer(socket.recv())
                socket.send(msgpack.packb(reply))
                if on_request is not None:
                    on_request(reply)
        finally:
            socket.close()


class SwitchServer(PolicyServer):
    """Answers for a wind switch's two policies (``members``), each request to the one it names."""

    def __init__(self, name: str, members: dict[str, PolicyServer], rule: dict):
        self.name, self.members, self.rule = name, members, rule
        self.n_features = max(m.n_features for m in members.values())
        self.served = 0

    def hello(self) -> dict:
        return {"v": VERSION, "name": self.name, "switch": self.rule, "shape": list(FRAME_SHAPE),
                "features": self.n_features,
                "members": {role: {k: v for k, v in m.hello().items() if k not in ("v", "name", "shape")}
                            for role, m in self.members.items()}}

    def respond(self, msg: dict) -> dict:
        if msg.get("hello"):
            return self.hello()
        member = self.members.get(msg.get("member"))
        if member is None:
            return {"v": VERSION, "error": f"member {msg.get('member')!r}: this wind switch serves "
                                           f"{' and '.join(self.members)}"}
        reply = member.respond(msg)
        self.served = sum(m.served for m in self.members.values())
        return reply


def server_for(name: str, runtime: str = "torch", weights: str | None = None) -> PolicyServer:
    """A server of the shipped policy ``name`` (or of the method's policy file ``weights``), on
    torch or its exported ONNX graphs; a wind switch's serves its two policies."""
    from fwcli.deploy.export import SWITCH_ROLES, exportable, is_switch

    method = exportable(name, None if weights is None else Path(weights))
    graph = None
    if runtime != "torch":
        from fwcli.deploy.runtime import export_dir

        folder = export_dir(name, weights, runtime == "onnx-int8")
        graph = Path("policy-int8.onnx" if runtime == "onnx-int8" else "policy.onnx")
    if not is_switch(method):
        return _server(name, method, None if graph is None else folder / graph)
    members = {role: _server(f"{name}:{role}", getattr(method, role), None if graph is None else folder / role / graph)
               for role in SWITCH_ROLES}
    return SwitchServer(name, members, dataclasses.asdict(method.config))


def _server(name: str, method, graph: Path | None) -> PolicyServer:
    """One ``PolicyMethod``'s server: on torch, or on its exported ``graph`` with onnxruntime."""
    from fwcli.deploy.export import PolicyGraph, method_parts
    from fwcli.mdp import extra_dim
    from fwcli.methods.base import VIEWS, view_setting

    encoder, actor, _, _, options = method_parts(method)
    views = tuple(k for k in VIEWS if getattr(method, k) is not None)
    settings = {k: view_setting(getattr(method, k)) for k in views}
    n_features = 2 + extra_dim(**options)
    if graph is None:
        import torch

        torch.set_num_threads(1)
        module = PolicyGraph(encoder.eval(), actor.eval())

        def decide(depth, features):
            with torch.no_grad():
                return module(torch.from_numpy(depth.copy()), torch.from_numpy(features)).numpy()
    else:
        from fwcli.deploy.onnxrt import session

        s = session(graph)

        def decide(depth, features):
            return s.run(None, {"depth": depth, "features": features})[0]
    return PolicyServer(name, decide, n_features, options, views, settings)
