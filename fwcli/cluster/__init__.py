"""Past one machine: episodes and training rollouts on a Ray cluster (the ``ray`` extra).

``Backend`` says where the work of a run goes: ``local`` (this process, or a pool of processes
on this machine) or ``ray`` (actors on a Ray cluster: a local instance, or the one at
``address``). The backend never decides what is flown; the same seed gives the same episodes.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from types import ModuleType

from fwcli.errors import UserError, require
from fwcli.processes import reap_with_parent

BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class Backend:
    name: str = "local"
    address: str | None = None
    """A running cluster ('auto', 'HOST:PORT', 'ray://HOST:PORT'); None: start one on this machine."""

    def __post_init__(self) -> None:
        if self.name not in BACKENDS:
            raise UserError(f"--backend must be one of {', '.join(BACKENDS)}, got '{self.name}'")
        if self.address is not None and self.name != "ray":
            raise UserError("--address is the Ray cluster's; it needs --backend ray")
        if self.name == "ray":
            require("ray", "ray")  # a missing extra is refused before anything flies

    @property
    def is_ray(self) -> bool:
        return self.name == "ray"

    def describe(self) -> dict:
        return {"name": self.name, "address": self.address}


LOCAL = Backend()


def connect(backend: Backend) -> ModuleType:
    """The ``ray`` module, connected to the backend's cluster (once per process). Without an
    address, a local instance with this machine's cores; a cluster that cannot be reached is one
    line, not a traceback."""
    (ray,) = require("ray", "ray")
    if ray.is_initialized():
        return ray
    try:
        if backend.address is None:
            # Ray runs its workers at niceness 15, under anything else on the machine; the local
            # pool's workers run at the user's. Episodes are the work here: the same priority.
            os.environ.setdefault("RAY_worker_niceness", "0")
            ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
            # The instance is this process's: its raylet and GCS (and so its actors) end with it,
            # however it ends, not orphaned at a SIGKILL.
            node = ray._private.worker._global_node
            reap_with_parent([info.process.pid for infos in node.all_processes.values() for info in infos])
        else:
            ray.init(address=backend.address, log_to_driver=False, configure_logging=False)
    except (ConnectionError, RuntimeError, ValueError) as e:
        raise UserError(f"cannot connect to the Ray cluster at {backend.address}: {str(e).splitlines()[0]}") from None
    return ray


def check_cpus(ray: ModuleType, actors: int, what: str) -> None:
    """Every actor takes a CPU of its own: more than the cluster has would wait for ever."""
    cpus = int(ray.cluster_resources().get("CPU", 0))
    if actors > cpus:
        raise UserError(f"{what} {actors}: the Ray cluster has {cpus} CPUs, one per actor; ask for at most {cpus}")
