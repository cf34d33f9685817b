"""Training worlds: the fixed nine (the paper's kinds with seeds 1-3), and a stream of fresh,
randomised worlds of every kind, each checked flyable by the expert before a policy meets it.

Seeds are partitioned, so that nothing a policy trains on is what it is chosen or judged on:

- shipped: seed 0 (the scenes of Table II and the open-field suite);
- validation: seed 4 and seeds 900000-901999 (checkpoint choice, ``fwcli select``);
- training: every other seed >= 1 (the fixed worlds 1-3 and the stream).

Kinds are partitioned too: the held-out kinds (``HELD_OUT_KINDS``) are flown by no training run
and chosen on by no checkpoint choice, whatever the seed; ``WorldStream`` and the validation
worlds refuse them (``refuse_held_out``), so that fresh worlds of them stay a test of kinds a
policy never met.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass

from fwcli.processes import tie_to_parent
from fwcli.world.generators import SCENE_KINDS
from fwcli.world.mission import Mission
from fwcli.world.scene import Scene
from fwcli.world.seeds import (  # noqa: F401  (the partition lives in world/; importable here as before)
    STREAM_SEED_LIMIT,
    TRAIN_SEEDS,
    VALIDATION_RANGE,
    VALIDATION_SEED,
    WIDE_VALIDATION_RANGE,
    make_world,
    partition,
    stream_seed,
)
from fwcli.world.stream import (
    ALL_KINDS,
    ALTITUDE_DRAWS,
    BASE_KINDS,
    CALM,
    HELD_OUT_KINDS,
    ROUGH_KINDS,
    STREAM_KINDS,
    DrawnAir,
    StreamWorld,
    stream_world,
    windy,
)

WORLD_MODES = ("stream", "stream-hard", "stream-wide", "fixed", "shipped")
"""stream: the base kinds; stream-hard: and the hard tier's; stream-wide: and the rough kinds
(terrain flown low, clutter); fixed: the nine worlds of seeds 1-3; shipped: the three shipped
scenes themselves, the paper's protocol (what a policy trained so scores there is a seen-scene
figure)."""
TRAINABLE_KINDS = STREAM_KINDS + ROUGH_KINDS


def stream_kinds(worlds: str, without: tuple[str, ...] = (), weights: dict[str, int] | None = None
                 ) -> tuple[str, ...]:
    """The kinds a stream mode draws, but those ``without`` (left out of one run, to be flown as
    kinds the policy never saw: a leave-one-kind-out study), in the order the stream takes them
    in turn; with ``weights``, a kind of weight w comes w times a turn (the others once)."""
    kinds = {"stream-hard": STREAM_KINDS, "stream-wide": TRAINABLE_KINDS}.get(worlds, BASE_KINDS)
    return tuple(k for k in kinds if k not in without for _ in range((weights or {}).get(k, 1)))


def refuse_held_out(kinds, use: str) -> None:
    """The held-out rule: ValueError if any of ``kinds`` is held out (``use``: what asked)."""
    held = [k for k in kinds if k in HELD_OUT_KINDS]
    if held:
        raise ValueError(f"{', '.join(held)}: held out of training and checkpoint choice by rule; "
                         f"{use} may draw only {', '.join(TRAINABLE_KINDS)}")


def shipped_worlds() -> list[tuple[Scene, Mission]]:
    """The shipped City, Line-cruising and Valley with their missions, as ``fwcli evaluate``
    flies them (``--worlds shipped``: the paper trained in its City and tested there)."""
    from fwcli.world.mission import load_mission

    return [load_mission(kind)[::-1] for kind in SCENE_KINDS]


def training_worlds(seeds: tuple[int, ...] = TRAIN_SEEDS,
                    kinds: tuple[str, ...] = SCENE_KINDS) -> list[tuple[Scene, Mission]]:
    return [make_world(kind, seed) for kind in kinds for seed in seeds]


# -- flyability --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Verdict:
    accepted: bool
    reason: str
    """'flown' when accepted; else why not: 'geometry: ...', 'no route' or the expert's outcome."""
    setup_s: float
    fly_s: float


def check_flyable(world: StreamWorld, sim=None, expert=None) -> Verdict:
    """A world is kept when its mission passes the geometry checks, the expert's lattice has a
    route from the first episode's start to its target, and the expert flies that episode there.
    ``expert``: one to reuse (its maps of the world stay cached)."""
    from fwcli.errors import UserError
    from fwcli.evaluate.episode import run_episode
    from fwcli.methods.expert import Expert
    from fwcli.simulation import Simulation, episode_spec
    from fwcli.world.mission import check_geometry

    t0 = time.perf_counter()
    try:
        if sim is None:
            check_geometry(world.mission, world.scene)
        else:  # the simulation's own set-ups: building a scene's BVHs is a tenth of a second each
            check_geometry(world.mission, world.scene, sim.collision, sim.camera.caster)
    except UserError as exc:
        return Verdict(False, f"geometry: {exc}", time.perf_counter() - t0, 0.0)
    sim = sim or Simulation(world.scene, world.mission)
    expert = expert or Expert()
    spec = episode_spec(world.mission, 0, world.mission.seed)
    expert.see_scene(world.scene)
    expert.reset(world.mission, spec)  # its maps, cached for the episode below
    if not math.isfinite(expert.route_m(spec.start_xy, spec.heading_rad)):
        # The world's fault, not the expert's: no route of the X8's turns clears the obstacles.
        return Verdict(False, "no route", time.perf_counter() - t0, 0.0)
    t1 = time.perf_counter()
    rec = run_episode(sim, expert, spec, world.mission.seed)
    outcome = rec.row["outcome"]
    return Verdict(outcome == "success", "flown" if outcome == "success" else outcome, t1 - t0,
                   time.perf_counter() - t1)


class WorldStream:
    """Accepted worlds, one after another, from the training partition: kinds in turn, each
    world's seed ``stream_seed(run_seed, stream, n)``. Yields each with its simulation (built
    once: the check flies in it too); counts what it rejects, per kind. ``altitudes``: how the
    open and field worlds draw their height (``ALTITUDE_DRAWS``)."""

    def __init__(self, run_seed: int, stream: int = 0, kinds: tuple[str, ...] = BASE_KINDS, check: bool = True,
                 make_sim=None, air: DrawnAir = CALM, altitudes: str = "uniform"):
        refuse_held_out(kinds, "a training stream")
        unknown = sorted(set(kinds) - set(TRAINABLE_KINDS))
        if unknown or not kinds:
            raise ValueError(f"stream kinds must be among {', '.join(TRAINABLE_KINDS)}, got {kinds}")
        if altitudes not in ALTITUDE_DRAWS:
            raise ValueError(f"altitudes must be one of {', '.join(ALTITUDE_DRAWS)}, got '{altitudes}'")
        self.run_seed, self.stream, self.kinds, self.check = run_seed, stream, tuple(kinds), check
        self.air, self.altitudes = air, altitudes
        """Each world's wind and turbulence are drawn within ``air`` (``windy``)."""
        if make_sim is None:
            from fwcli.simulation import Simulation

            make_sim = Simulation
        self.make_sim = make_sim
        self.expert = None
        """The expert that checks worlds (None: a new one each): a labelling env shares its own."""
        self.drawn = 0
        self.rejected: Counter[str] = Counter()
        self.accepted: Counter[str] = Counter()

    def __iter__(self) -> Iterator[tuple[StreamWorld, object]]:
        return self

    def __next__(self) -> tuple[StreamWorld, object]:
        while True:
            n = self.drawn
            self.drawn += 1
            kind, seed = self.kinds[n % len(self.kinds)], stream_seed(self.run_seed, self.stream, n)
            world = windy(stream_world(kind, seed, self.altitudes), self.air)
            sim = self.make_sim(world.scene, world.mission)
            if not self.check or check_flyable(world, sim, self.expert).accepted:
                self.accepted[world.kind] += 1
                return world, sim
            self.rejected[world.kind] += 1

    def rejection_rate(self) -> dict[str, float]:
        return {k: self.rejected[k] / max(self.rejected[k] + self.accepted[k], 1) for k in self.kinds}



# -- the survey: how often the stream rejects, and how well the expert flies what it keeps ------

SURVEY_STREAM = 999
"""The stream index of ``fwcli scene survey`` (run seed 0): training-partition worlds that no
training run's env draws (those use streams 0..envs-1)."""


def survey_world(kind: str, n: int) -> dict:
    """The ``n``-th survey world of ``kind``: accepted or not (the expert's first episode), and
    the expert's outcome on a second, differently jittered episode of an accepted world."""
    from fwcli.evaluate.episode import run_episode
    from fwcli.methods.expert import Expert
    from fwcli.simulation import Simulation, episode_spec

    seed = stream_seed(0, SURVEY_STREAM, ALL_KINDS.index(kind) * 1_000_000 + n)
    world = stream_world(kind, seed)
    sim = Simulation(world.scene, world.mission)
    verdict = check_flyable(world, sim)
    row = {"kind": kind, "n": n, "seed": seed, "accepted": verdict.accepted, "reason": verdict.reason,
           "setup_s": round(verdict.setup_s, 3), "check_s": round(verdict.fly_s, 3), "outcome": "",
           "decision_p50_ms": float("nan"), **{f"param_{k}": str(v) for k, v in world.params.items()}}
    if verdict.accepted:
        rec = run_episode(sim, Expert(), episode_spec(world.mission, 1, world.mission.seed), world.mission.seed)
        row["outcome"] = rec.row["outcome"]
        row["decision_p50_ms"] = rec.row["time_decision_p50_ms"]
    return row


def _survey_task(args: tuple[str, int]) -> dict:
    return survey_world(*args)


def survey_stream(kinds: tuple[str, ...], count: int, workers: int = 1, on_world=None) -> list[dict]:
    """``survey_world`` over ``count`` worlds of each kind, in a process pool (rows in order,
    the same for any number of workers)."""
    import concurrent.futures as cf
    import multiprocessing as mp

    tasks = [(k, n) for k in kinds for n in range(count)]
    if workers <= 1:
        rows = []
        for t in tasks:
            rows.append(_survey_task(t))
            if on_world:
                on_world(rows[-1])
        return rows
    with cf.ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"), initializer=tie_to_parent) as pool:
        rows = []
        for row in pool.map(_survey_task, tasks, chunksize=1):
            rows.append(row)
            if on_world:
                on_world(row)
    return rows
