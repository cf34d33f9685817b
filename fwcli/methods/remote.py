"""A policy on the other side of a socket, flown as a method (``fwcli evaluate
--policy-endpoint``): the simulator's half of hardware-in-the-loop, whose server half is
``fwcli.deploy.serve``. The protocol (ZeroMQ request-reply, msgpack maps) is described there.
"""

from __future__ import annotations

import time

import numpy as np

from fwcli.errors import UserError, require
from fwcli.mdp import Command, Observation, action_to_waypoint, state_features
from fwcli.methods.base import VIEWS, LearnedMethod, frame_view

VERSION = 1
MAX_MESSAGE_BYTES = 4 * 224 * 224 * 4
"""Four frames' worth: anything larger is refused unread."""
FRAME_SHAPE = (224, 224)


def _libs():
    return require("deploy", "zmq", "msgpack")


class Link:
    """One request-reply socket to a policy server, and what the server said it serves
    (``hello``). A server that does not answer within ``timeout_ms`` raises; the socket is then
    opened afresh for the next request."""

    def __init__(self, endpoint: str, timeout_ms: int = 2000):
        zmq, _ = _libs()
        if not endpoint.startswith(("tcp://", "ipc://")):
            raise UserError(f"--policy-endpoint {endpoint}: give tcp://HOST:PORT (or ipc://PATH)")
        self.endpoint, self.timeout_ms = endpoint, timeout_ms
        self._context = zmq.Context.instance()
        self._socket = None
        try:
            self.hello = self.ask({"v": VERSION, "hello": True})
        except RuntimeError as exc:
            raise UserError(f"{exc}; start one with: fwcli serve --bind {endpoint}") from None

    def ask(self, msg: dict) -> dict:
        zmq, msgpack = _libs()
        if self._socket is None:
            self._socket = self._context.socket(zmq.REQ)
            self._socket.setsockopt(zmq.LINGER, 0)
            self._socket.connect(self.endpoint)
        self._socket.send(msgpack.packb(msg))
        if not self._socket.poll(self.timeout_ms):
            self._socket.close()  # a REQ socket that missed its answer cannot send again
            self._socket = None
            raise RuntimeError(f"no answer from the policy server at {self.endpoint} within {self.timeout_ms} ms")
        reply = msgpack.unpackb(self._socket.recv(), raw=False)
        if "error" in reply:
            raise RuntimeError(f"the policy server at {self.endpoint} refused the request: {reply['error']}")
        return reply


class RemotePolicy(LearnedMethod):
    """A policy flown through a server: the frame and the features go out, the action comes
    back. A server that does not answer ends the episode (``sim_error``, with the reason in
    errors.log); the next episode connects afresh. ``member``: one of a wind switch's two
    policies on the server, named in each request."""

    def __init__(self, endpoint: str | Link, timeout_ms: int = 2000, member: str | None = None):
        self.link = endpoint if isinstance(endpoint, Link) else Link(endpoint, timeout_ms)
        self.member = member
        served = self.link.hello
        if member is None and "switch" in served:
            raise UserError(f"{self.link.endpoint} serves a wind switch: fly it with remote_policy()")
        hello = served if member is None else served["members"][member]
        # A server from before the geometry option says only how many features it takes.
        options = hello.get("state_options", {"memory": hello["features"] > 2, "geometry": False})
        super().__init__(f"remote:{served['name']}" + (f":{member}" if member else ""), encoder=None, **options)
        self.n_features = int(hello["features"])
        # The frame as the policy reads it is made here, where the observation is (a server from
        # before the views says none).
        for key in set(hello.get("views", ())) & set(VIEWS):
            setattr(self, key, frame_view(key, setting=hello.get("view_settings", {}).get(key, True)))
        self.provenance = {"endpoint": self.link.endpoint, "server_policy": served["name"],
                           "timeout_ms": self.link.timeout_ms}
        self.round_trips_ms: list[float] = []

    def act(self, obs: Observation) -> Command:
        features = state_features(obs, self._previous, self.memory, self.geometry, self.wind)
        t0 = time.perf_counter()
        reply = self.link.ask({"v": VERSION, "depth": np.ascontiguousarray(self.view(obs), dtype="<f4").tobytes(),
                               "shape": list(obs.depth.shape), "features": [float(v) for v in features],
                               **({"member": self.member} if self.member else {})})
        self.round_trips_ms.append(1e3 * (time.perf_counter() - t0))
        action = int(reply["action"])
        self._previous = action
        self._waypoint = action_to_waypoint(action, obs, self._waypoint, self._distance)
        return self._waypoint


def remote_policy(endpoint: str, timeout_ms: int = 2000):
    """What the server at ``endpoint`` serves, flown from here: one policy, or a wind switch whose
    rule runs here, where the observation (and with it the wind estimate) is, over its two
    policies on the server."""
    link = Link(endpoint, timeout_ms)
    if "switch" not in link.hello:
        return RemotePolicy(link)
    from fwcli.methods.wind_switch import SwitchConfig, WindSwitch

    calm, windy = (RemotePolicy(link, member=role) for role in ("calm", "windy"))
    switch = WindSwitch(f"remote:{link.hello['name']}", calm, windy, SwitchConfig(**link.hello["switch"]))
    switch.provenance = calm.provenance
    return switch
