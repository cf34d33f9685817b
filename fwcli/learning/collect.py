"""The frames methods see while flying: a recorder that flies a method and keeps its frames, and
the collectors built on it (perception's training frames from the training stream, the encoder
probe's frames from validation worlds).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fwcli.evaluate.episode import run_episode
from fwcli.learning.worlds import VALIDATION_RANGE, WorldStream
from fwcli.mdp import Observation
from fwcli.simulation import Simulation, episode_spec
from fwcli.world.stream import stream_world


class Recorder:
    """A method that flies another and keeps every depth frame it is shown, and the pose
    (x, y, z, roll, pitch, heading) it was seen from."""

    def __init__(self, method):
        self.method, self.frames, self.poses = method, [], []
        self.name, self.privileged = method.name, getattr(method, "privileged", False)
        self.decision_period_s, self.stat_names = method.decision_period_s, method.stat_names

    def see_scene(self, scene) -> None:
        self.method.see_scene(scene)

    def reset(self, mission, spec) -> None:
        self.method.reset(mission, spec)

    def act(self, obs: Observation):
        self.frames.append(obs.depth.astype(np.float16))
        self.poses.append((*obs.position, obs.bank_rad, obs.pitch_rad, obs.heading_rad))
        return self.method.act(obs)

    def episode_stats(self) -> dict[str, float]:
        return self.method.episode_stats()


def validation_frames(kinds: tuple[str, ...], worlds_per_kind: int,
                      on_world: Callable[[], None] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Depth frames the expert sees flying one episode in each of the first ``worlds_per_kind``
    validation worlds of every kind; returns (frames (N, H, W), world index of each frame)."""
    from fwcli.methods.expert import Expert

    frames, world_ids = [], []
    for k, kind in enumerate(kinds):
        for n in range(worlds_per_kind):
            world = stream_world(kind, VALIDATION_RANGE[k * 100 + n])
            rec = Recorder(Expert())
            run_episode(Simulation(world.scene, world.mission), rec, episode_spec(world.mission, 0, 0), 0)
            frames.extend(rec.frames)
            world_ids.extend([k * worlds_per_kind + n] * len(rec.frames))
            if on_world:
                on_world()
    return np.stack(frames), np.array(world_ids)


@dataclass(frozen=True)
class FlownConfig:
    kinds: tuple[str, ...]
    worlds: int = 40
    """Worlds drawn from the training stream, the kinds in turn."""
    methods: tuple[str, ...] = ("expert",)
    """Each flies one episode in every world (method names as ``fwcli evaluate`` takes them)."""
    every: int = 1
    """Keep every ``every``-th decision's frame (neighbours are near copies)."""
    run_seed: int = 0
    """The stream's seed: worlds of the training partition, never validation or shipped ones."""


def collect_flown(config: FlownConfig, on_world: Callable[[int], None] | None = None) -> dict[str, np.ndarray]:
    """Fly ``config.methods`` through worlds of the training stream (unchecked: a world with no
    route still makes frames) and keep their frames; returns depth (N, H, W) float16, the world
    index and the pose (x, y, z, roll, pitch, heading) of each frame, and the worlds' names."""
    from fwcli.methods.registry import make_method

    methods = [make_method(m) for m in config.methods]
    depth, world_ids, poses, names = [], [], [], []
    stream = WorldStream(config.run_seed, stream=0, kinds=config.kinds, check=False)
    for n in range(config.worlds):
        world, sim = next(stream)
        names.append(world.scene.name)
        for k, method in enumerate(methods):
            rec = Recorder(method)
            run_episode(sim, rec, episode_spec(world.mission, k, world.mission.seed), world.mission.seed)
            keep = slice(0, None, config.every)
            depth.extend(rec.frames[keep])
            poses.extend(rec.poses[keep])
            world_ids.extend([n] * len(rec.frames[keep]))
        if on_world is not None:
            on_world(1)
    return {"depth": np.stack(depth), "scene": np.array(world_ids, np.int32), "pose": np.array(poses, np.float32),
            "scene_names": np.array(names)}
