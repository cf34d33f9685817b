"""The env over the world stream: the paper's MDP in a fresh, expert-checked world every few
episodes (``fwcli.learning.worlds.WorldStream``), for training."""

from __future__ import annotations

import gymnasium as gym

from fwcli.env import FixedWingAvoidEnv, RewardConfig
from fwcli.learning.worlds import WorldStream
from fwcli.perception.noise import NoisyDepth
from fwcli.simulation import Simulation, episode_spec, near_start_spec
from fwcli.world.camera import CameraConfig
from fwcli.world.stream import BASE_KINDS, CALM


class StreamEnv(FixedWingAvoidEnv):
    """The same MDP over a stream of fresh worlds (``fwcli.learning.worlds.WorldStream``): a new,
    expert-checked world every ``episodes_per_world`` episodes, so a run of N episodes meets
    about N / K worlds it has never seen, each in air drawn within ``air``, its height drawn by
    ``altitudes`` (``WorldStream``'s). A share ``near_starts`` of its episodes start late on their
    path (``fwcli.simulation.near_start_spec``), in the worlds of ``near_kinds`` only if given.
    ``looks``: with an RGB depth source, each world's colour frame in its kind's shipped look or
    in one drawn from the world's seed (``drawn``). ``info`` names the world an episode flies."""

    def __init__(self, run_seed: int, stream: int = 0, episodes_per_world: int = 4,
                 kinds: tuple[str, ...] | None = None, reward: RewardConfig = RewardConfig(),
                 camera: CameraConfig = CameraConfig(), encoder=None, depth_source: str = "oracle",
                 memory: bool = False, labels: bool = False, air=None, geometry: bool = False,
                 altitudes: str = "uniform", near_starts: float = 0.0,
                 near_kinds: tuple[str, ...] | None = None, wind: bool = False, course_view: bool = False,
                 depth_noise=None, geofence: bool = False, looks: str = "shipped", clean_twin: bool = False):
        if episodes_per_world < 1:
            raise ValueError("episodes_per_world must be >= 1")
        if not 0.0 <= near_starts <= 1.0:
            raise ValueError(f"near_starts is a share of episodes, in [0, 1], got {near_starts}")
        if near_kinds is not None and not set(near_kinds) <= set(kinds or BASE_KINDS):
            raise ValueError(f"near_kinds {near_kinds} are not all kinds of this stream ({kinds or BASE_KINDS})")
        self.worlds = WorldStream(run_seed, stream, kinds or BASE_KINDS,
                                  make_sim=lambda s, m: Simulation(s, m, camera, depth_source=depth_source,
                                                                   look=s.meta["seed"] if looks == "drawn" else None),
                                  air=air or CALM, altitudes=altitudes)
        self.world, sim = next(self.worlds)
        super().__init__(self.world.scene, self.world.mission, reward, camera, encoder, depth_source, memory, labels,
                         geometry, wind, course_view, geofence, clean_twin)
        self.sim = sim  # the stream's, already set up (the one super() built is dropped)
        self.worlds.expert = self._expert  # checks the next worlds with the labeller's cached maps
        self.episodes_per_world = episodes_per_world
        self.near_starts = near_starts
        self.near_kinds = near_kinds
        self.depth_noise = depth_noise
        """A ``DrawnNoise``: each episode's depth error drawn within it (None: the depth as cast)."""
        self._on_world = 0

    @property
    def worlds_drawn(self) -> int:
        """The stream's position: how many worlds it has drawn (kept or not). A trainer's
        checkpoint keeps it, so that a resumed run goes on to new worlds."""
        return self.worlds.drawn

    @worlds_drawn.setter
    def worlds_drawn(self, drawn: int) -> None:
        """Go on from a stream position: the next episode flies the first world kept from draw
        ``drawn`` on, not the stream's first worlds again."""
        self.worlds.drawn = int(drawn)
        self.world, self.sim = next(self.worlds)
        self.mission = self.world.mission
        self._on_world = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        gym.Env.reset(self, seed=seed)
        if self._on_world >= self.episodes_per_world:
            self.world, self.sim = next(self.worlds)
            self.mission = self.world.mission
            self._on_world = 0
        self._on_world += 1
        self.latency_s = float(self.world.params.get("latency_ms", 0.0)) / 1e3
        if self.depth_noise is not None:  # drawn only when asked, so a stream without it flies as before
            noise = self.depth_noise.draw(self.np_random)
            self.sim.depth_source = None if noise is None else NoisyDepth(noise)
        options = dict(options or {})
        options.setdefault("episode", int(self.np_random.integers(2**31)))
        # Drawn only when asked for, so a stream without near starts flies the episodes it flew before.
        near = self.near_kinds is None or self.world.kind in self.near_kinds
        if self.near_starts > 0 and near and "spec" not in options and self.np_random.random() < self.near_starts:
            spec = episode_spec(self.mission, options["episode"], self.mission.seed)
            options["spec"] = near_start_spec(self.mission, spec, self.np_random)
        obs, info = super().reset(seed=None, options=options)
        return obs, {**info, "world": self.world.scene.name, "kind": self.world.kind}
