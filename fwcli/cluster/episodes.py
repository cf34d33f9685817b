"""A run's episodes as Ray actors: each actor builds the run's simulation and method once (the
scene's BVH, the camera, the policy's weights) and flies the episodes it is handed. Rows come
back to the driver as they finish and go into the run directory like the local pool's, so
resume and reports do not know which backend flew them.

Faults: an actor that dies mid-episode (its process killed, its node lost) is replaced, and the
episode is flown once more by another actor; if that one dies too, the episode is sim_error. An
exception raised by the episode is logged and marked at once, as in the local pool."""

from __future__ import annotations

from collections.abc import Callable

from fwcli.cluster import Backend, check_cpus, connect
from fwcli.errors import UserError
from fwcli.evaluate.episode import EpisodeRecord

ATTEMPTS = 2
"""Flights of an episode whose actor dies: the first, and one retry on another actor."""


class EpisodeWorker:
    """One actor's simulation and method (Ray wraps the class in ``run_episodes``)."""

    def __init__(self, config, build: Callable, fly: Callable) -> None:
        self.sim, self.method, self.scene_sha256 = build(config)
        self.config, self._fly = config, fly

    def ready(self) -> tuple[str, int, str]:
        """The scene this actor loaded (its geometry hash), the actor's process id and its node."""
        import os

        import ray

        return self.scene_sha256, os.getpid(), ray.get_runtime_context().get_node_id()

    def episode(self, index: int) -> EpisodeRecord:
        return self._fly(self.sim, self.method, self.config, index)


def run_episodes(config, scene_sha256: str, pending: list[int], workers: int, backend: Backend,
                 build: Callable, fly: Callable, record: Callable[[EpisodeRecord], None],
                 fail: Callable[[int, str, str], None]) -> dict:
    """Fly ``pending`` on ``workers`` actors, each set up by ``build(config)`` (its simulation,
    method and scene hash) and flying with ``fly``; ``record`` gets each finished episode's record,
    ``fail(index, log text, reason)`` each episode that could not be flown. Returns where they
    flew: the actors started (replacements included) and the nodes they ran on."""
    ray = connect(backend)
    from ray.exceptions import RayActorError, RayTaskError

    actor_class = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(EpisodeWorker)

    def start():
        return actor_class.remote(config, build, fly)

    check_cpus(ray, workers, "--workers")
    actors = [start() for _ in range(min(workers, len(pending)))]
    nodes = _check_actors(ray, actors, scene_sha256)
    started = len(actors)
    idle = list(actors)
    queue = list(pending)
    deaths: dict[int, int] = {}
    in_flight: dict = {}
    try:
        while queue or in_flight:
            while queue and idle:
                actor, index = idle.pop(0), queue.pop(0)
                in_flight[actor.episode.remote(index)] = (index, actor)
            done, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in done:
                index, actor = in_flight.pop(ref)
                try:
                    rec = ray.get(ref)
                except RayTaskError as e:  # the episode raised: its actor is fine and flies on
                    idle.append(actor)
                    fail(index, str(e), "exception (see errors.log)")
                    continue
                except RayActorError as e:  # the actor's process is gone: replace it, retry once
                    ray.kill(actor)
                    idle.append(start())
                    started += 1
                    deaths[index] = deaths.get(index, 0) + 1
                    if deaths[index] < ATTEMPTS:
                        queue.insert(0, index)
                    else:
                        fail(index, f"the Ray actor died running this episode, {ATTEMPTS} times: "
                                    f"{str(e).splitlines()[0]}", "worker crashed")
                    continue
                idle.append(actor)
                record(rec)
    finally:
        for actor in idle + [a for _, a in in_flight.values()]:
            ray.kill(actor)
    return {"actors_started": started, "nodes": sorted(nodes)}


def _check_actors(ray, actors, scene_sha256: str) -> set[str]:
    """Every actor started and loaded the driver's scene: a node without the scene file, or with
    another file at its path, is refused before anything flies. Returns the actors' nodes."""
    from ray.exceptions import RayActorError

    try:
        loaded = ray.get([a.ready.remote() for a in actors])
    except RayActorError as e:
        for a in actors:
            ray.kill(a)
        raise UserError(f"a Ray worker could not set up the run: {_first_line(e)}") from None
    for sha, pid, _ in loaded:
        if sha != scene_sha256:
            for a in actors:
                ray.kill(a)
            raise UserError(f"a Ray worker (pid {pid}) loaded another scene than this machine's: "
                            "scene and mission files must be the same on every node")
    return {node for *_, node in loaded}


def _first_line(e: Exception) -> str:
    lines = [ln for ln in str(e).splitlines() if ln.strip()]
    return lines[-1] if lines else type(e).__name__
