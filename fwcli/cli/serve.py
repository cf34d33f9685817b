"""``fwcli serve``: a policy server, the edge computer's half of hardware-in-the-loop."""

from __future__ import annotations

from typing import Annotated

import typer

from fwcli.cli.common import err_console, on_interrupt, out_console


def serve(
    method: Annotated[str | None, typer.Option(help="A shipped policy of ours: ipo, ppo, dagger or a variant (default: the default method, as evaluate flies it).")] = None,
    runtime: Annotated[str, typer.Option(help="torch, onnx or onnx-int8 (the exported graph on onnxruntime).")] = "torch",
    weights: Annotated[str | None, typer.Option(help="A policy file of the method's (a training run's policy.pt, its manifest beside it) instead of the shipped one.")] = None,
    bind: Annotated[str, typer.Option(help="Where to listen. Loopback by default; another address exposes the policy to that network (docs/deploy.md).")] = "tcp://127.0.0.1:5555",
) -> None:
    """Serve a policy's decisions over ZeroMQ: the edge side of hardware-in-the-loop.

    Request-reply with msgpack: a depth frame and the state features in, the action and its
    logits out. Bad requests get an error answer and the server goes on. Fly against it with:
    fwcli evaluate --policy-endpoint ADDRESS. Ctrl-C stops it."""
    from fwcli.deploy.runtime import check_runtime
    from fwcli.deploy.serve import server_for
    from fwcli.methods.registry import default_method

    check_runtime(runtime)
    method = method or default_method()
    server = server_for(method, runtime, weights)
    on_interrupt(lambda: f"served {server.served} decisions")
    out_console.print(f"serving {method} ({runtime}) on {bind}; {server.n_features} state features a request")
    with err_console.status(f"serving {method} on {bind}") as status:
        server.serve(bind, on_request=lambda _: status.update(f"serving {method} on {bind}: {server.served} decisions"))
