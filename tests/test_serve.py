"""The policy server and its client over loopback: the same episodes as in-process, bad
requests answered with errors while the server goes on, and a silent server ending an episode."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pandas as pd
import pytest

zmq = pytest.importorskip("zmq", reason='the deploy extra: pip install -e ".[deploy]"')
msgpack = pytest.importorskip("msgpack")

from fwcli.deploy.serve import MAX_MESSAGE_BYTES, VERSION, PolicyServer, server_for  # noqa: E402


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"


@pytest.fixture
def running():
    """Start a server in a thread on a free loopback port; stop it after the test."""
    stops = []

    def start(server: PolicyServer) -> str:
        endpoint, stop = free_endpoint(), threading.Event()
        threading.Thread(target=server.serve, args=(endpoint, stop), daemon=True).start()
        stops.append(stop)
        time.sleep(0.2)
        return endpoint

    yield start
    for stop in stops:
        stop.set()


def ask(endpoint: str, raw: bytes) -> dict:
    s = zmq.Context.instance().socket(zmq.REQ)
    s.setsockopt(zmq.LINGER, 0)
    s.connect(endpoint)
    s.send(raw)
    assert s.poll(5000), "the server did not answer"
    reply = msgpack.unpackb(s.recv(), raw=False)
    s.close()
    return reply


def test_episodes_through_the_server_are_the_in_process_ones(cli, tmp_path, running):
    endpoint = running(server_for("dagger"))
    r = cli("evaluate", "--scene", "valley", "--method", "dagger", "--episodes", "2", "--out", str(tmp_path / "local"))
    assert r.code == 0, r.err
    r = cli("evaluate", "--scene", "valley", "--policy-endpoint", endpoint, "--episodes", "2", "--out",
            str(tmp_path / "remote"))
    assert r.code == 0, r.err
    a, b = (pd.read_csv(tmp_path / d / "episodes.csv") for d in ("local", "remote"))
    keep = [c for c in a.columns if not c.startswith("time_")]
    pd.testing.assert_frame_equal(a[keep], b[keep])


def test_bad_requests_get_errors_and_the_server_goes_on(running):
    calls = []
    server = PolicyServer("toy", lambda d, f: calls.append(1) or np.arange(8, dtype=np.float32), 2)
    endpoint = running(server)
    frame = np.zeros((224, 224), "<f4").tobytes()
    good = {"v": VERSION, "depth": frame, "shape": [224, 224], "features": [0.5, 0.1]}
    bad = {
        "garbage": b"\x93not msgpack at all\xff",
        "truncated": msgpack.packb(good)[:1000],
        "oversized": b"\x00" * (MAX_MESSAGE_BYTES + 10),
        "a list": msgpack.packb([1, 2, 3]),
        "old version": msgpack.packb({**good, "v": 0}),
        "wrong shape": msgpack.packb({**good, "shape": [120, 160]}),
        "float64 depth": msgpack.packb({**good, "depth": np.zeros((224, 224)).tobytes()}),
        "short features": msgpack.packb({**good, "features": [0.5]}),
        "text features": msgpack.packb({**good, "features": ["a", "b"]}),
    }
    for what, raw in bad.items():
        reply = ask(endpoint, raw)
        assert "error" in reply and "action" not in reply, (what, reply)
    assert calls == []  # no bad request reached the policy
    reply = ask(endpoint, msgpack.packb(good))
    assert reply["action"] == 7 and reply["logits"] == list(range(8))
    assert ask(endpoint, msgpack.packb({"v": VERSION, "hello": True}))["features"] == 2


def test_a_server_that_stops_answering_ends_the_episode_and_the_run_goes_on(cli, tmp_path, running):
    slow = server_for("dagger")
    decide = slow.decide
    slow.decide = lambda d, f: (time.sleep(0.5), decide(d, f))[1] if slow.served >= 3 else decide(d, f)
    endpoint = running(slow)
    out = tmp_path / "run"
    r = cli("evaluate", "--scene", "valley", "--policy-endpoint", endpoint, "--policy-timeout-ms", "200",
            "--episodes", "2", "--out", str(out))
    assert r.code == 0, r.err
    assert list(pd.read_csv(out / "episodes.csv").outcome) == ["sim_error", "sim_error"]
    assert "no answer from the policy server" in (out / "errors.log").read_text()


def test_no_server_is_one_line_before_anything_flies(cli, tmp_path):
    r = cli("evaluate", "--scene", "valley", "--policy-endpoint", free_endpoint(), "--policy-timeout-ms", "200",
            "--out", str(tmp_path / "x"))
    assert r.code == 2 and "no answer from the policy server" in r.err and "fwcli serve" in r.err
    assert len(r.err.strip().splitlines()) == 1


def test_an_answer_says_how_long_the_server_took_to_decide(running):
    """A server that takes 50 ms to decide says so (within the round trip the client sees), so
    that the link's share of a round trip can be told apart."""
    def slow(depth, features):
        time.sleep(0.05)
        return np.arange(8, dtype=np.float32)[None]

    endpoint = running(PolicyServer("slow", slow, 2))
    request = msgpack.packb({"v": VERSION, "depth": np.zeros((224, 224), "<f4").tobytes(), "shape": [224, 224],
                             "features": [0.5, 0.0]})
    t0 = time.perf_counter()
    reply = ask(endpoint, request)
    round_trip_ms = 1e3 * (time.perf_counter() - t0)
    assert reply["action"] == 7
    assert 50.0 <= reply["decide_ms"] < round_trip_ms


def test_a_geometry_policy_flies_the_same_episodes_in_process_on_onnx_and_through_a_server(
        cli, tmp_path, running, monkeypatch):
    """A student with the memory and geometry options and the geofence in its frame (``fwcli
    train --method dagger --memory --geometry --geofence``): onnxruntime and the policy server's
    client build its 13 extra features and its frame as the torch policy does, so the same
    episodes come out (an untrained network: any mix-up of the features or the frame changes its
    actions; without the fence it flies other ones)."""
    import json

    import torch

    from fwcli.methods.ipo import ActorCritic
    from fwcli.models import find_policy
    from fwcli.perception.weights import save_weights

    monkeypatch.chdir(tmp_path)  # the graphs are exported into ./runs/onnx
    manifest = json.loads((find_policy("dagger").with_name("dagger.json")).read_text())
    config = {**manifest["config"], "state_dim": 256 + 2 + 9 + 4, "memory": True, "geometry": True, "geofence": True}
    torch.manual_seed(0)
    model = ActorCritic(config["state_dim"], 8, config["hidden"], bool(config.get("normalize", False)))
    save_weights(model, tmp_path / "geo", {**manifest, "config": config})
    server = server_for("dagger", weights=str(tmp_path / "geo"))
    assert server.n_features == 15 and server.state_options == {"memory": True, "geometry": True}
    assert server.views == ("geofence",)
    endpoint = running(server)
    flights = {"torch": ("--method", "dagger", "--weights", str(tmp_path / "geo")),
               "onnx": ("--method", "dagger", "--weights", str(tmp_path / "geo"), "--runtime", "onnx"),
               "remote": ("--policy-endpoint", endpoint)}
    for out, args in flights.items():
        r = cli("evaluate", "--scene", "valley", *args, "--episodes", "2", "--out", out)
        assert r.code == 0, r.err
    a, *others = (pd.read_csv(tmp_path / out / "episodes.csv") for out in flights)
    keep = [c for c in a.columns if not c.startswith("time_")]
    for b in others:
        pd.testing.assert_frame_equal(a[keep], b[keep])


def test_the_client_draws_the_views_the_server_names_into_the_frame_it_sends(running):
    """A server says which views its policy reads (here the geofence); the client, which has the
    observation, sends the frame with the walls drawn in: 120 m ahead, the east wall."""
    from types import SimpleNamespace

    from fwcli.flight.wind import Wind
    from fwcli.mdp import EpisodeSpec, Observation
    from fwcli.methods.remote import RemotePolicy

    frames = []

    def decide(depth, features):
        frames.append(depth)
        return np.zeros((1, 8), dtype=np.float32)

    client = RemotePolicy(running(PolicyServer("fenced", decide, 2, views=("geofence",))))
    calm = SimpleNamespace(waypoint_distance_m=60.0, wind=Wind())
    client.reset(calm, EpisodeSpec(0, "p", (0.0, 0.0), 0.0, (500.0, 0.0)))
    obs = Observation(depth=np.full((224, 224), 200.0, dtype=np.float32), t_s=0.0, position=(0.0, 0.0, 50.0),
                      course_rad=0.0, heading_rad=0.0, bank_rad=0.0, pitch_rad=0.0, airspeed_mps=30.0,
                      target_xy=(500.0, 0.0), goal_radius_m=30.0, bounds_xy=(-1000.0, -1000.0, 120.0, 1000.0))
    client.act(obs)
    assert np.allclose(frames[0], 120.0, atol=1e-3)


def test_a_wind_switch_is_served_as_its_two_policies_and_flies_its_episodes_through_the_server(
        cli, tmp_path, running):
    """The client runs the switch's rule where the wind estimate is; the server answers for the
    policy each request names. In a 10 m/s wind the wind student takes over: the same episode
    as in-process, handed over at the same decision."""
    r = cli("ensemble", "dagger-aim6", "dagger-wind-ens3", "--wind-switch", "3", "--out", str(tmp_path / "sw"))
    assert r.code == 0, r.err
    server = server_for("dagger", weights=str(tmp_path / "sw.pt"))
    assert set(server.members) == {"calm", "windy"} and server.members["windy"].state_options["wind"]
    assert ask(endpoint := running(server), msgpack.packb({"v": VERSION, "features": [0.0]}))["error"].startswith(
        "member None")
    wind = ("--set", "wind.speed_mps=10", "--set", "wind.from_deg=0")
    flights = {"local": ("--method", "dagger", "--weights", str(tmp_path / "sw.pt")),
               "remote": ("--policy-endpoint", endpoint)}
    for out, args in flights.items():
        r = cli("evaluate", "--scene", "city", *args, *wind, "--episodes", "1", "--workers", "1",
                "--out", str(tmp_path / out))
        assert r.code == 0, r.err
    local, remote = (pd.read_csv(tmp_path / out / "episodes.csv") for out in flights)
    assert local.switch_windy_share[0] > 0.5
    keep = [c for c in local.columns if not c.startswith("time_")]
    pd.testing.assert_frame_equal(local[keep], remote[keep])
