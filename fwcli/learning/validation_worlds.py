"""Methods flown on fresh worlds of the validation partition, pooled by kind (``fwcli compare
--worlds N``).

The shipped scenes are one world of each kind: a method can fit them by chance or by design. The
stream's generators draw endless worlds of every kind, and those of the validation partition are
never trained on (``fwcli.learning.worlds``). A world is kept as the training stream keeps its
own, when the expert flies its first episode (``check_flyable``); every method then flies its
second (another start jitter), so methods are paired world by world, as episodes are on a scene.

Rows are appended to ``worlds.csv`` as each world ends, so a stopped run carries on with the
worlds and methods it lacks; the rows are the same for any number of workers. What the rows
depend on besides (the episodes' seed, the depth source, how open and field worlds draw their
height) is kept beside them in ``worlds.json``, and a run asked with other settings is refused.
A row's ``method`` is what flew it: a method's name (its shipped weights), or a training run's
label, 'RECIPE sSEED' (``training_fliers``: every seed of a recipe, for the spread over seeds).
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing as mp
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from fwcli.learning.worlds import VALIDATION_RANGE, WIDE_VALIDATION_RANGE, refuse_held_out
from fwcli.methods.base import Method
from fwcli.processes import tie_to_parent
from fwcli.world.stream import ALL_KINDS, STREAM_KINDS

WORLDS_PER_KIND = 100
"""The validation seeds of kind k are ``VALIDATION_RANGE[k * 100 : k * 100 + 100]`` (as the
encoder probe's worlds are): at most 100 worlds of a kind."""
SELECTION_PER_KIND = 25
"""``fwcli select``'s worlds of the stream's kinds (pool 'select'): the last 200 validation
seeds, 25 of each kind, never one that the worlds compared on (pool 'compare') use."""
POOLS = ("compare", "select")
COLUMNS = ["kind", "world", "world_seed", "accepted", "reason", "method", "episode", "path", "outcome",
           "flight_time_s", "path_length_m", "min_clearance_m"]
"""Of ``worlds.csv``: each a function of the seeds (no timing)."""


@dataclass(frozen=True)
class Flier:
    """What flies one ``method`` label of worlds.csv: a method, with the shipped weights or a file's."""

    label: str
    method: str
    weights: str | None = None


def checked_fliers(training: Path, methods: list[str]) -> list[Flier]:
    """``training_fliers``, each policy loaded once here so that a broken run is refused (one
    line) before anything flies; none is refused too."""
    from fwcli.errors import UserError
    from fwcli.methods.registry import make_method

    fliers = training_fliers(training, methods)
    if not fliers:
        raise UserError(f"--training {training}: no finished run (TAG-sSEED with policy.json) of "
                        f"{', '.join(methods)} to fly on the worlds")
    for f in fliers:
        make_method(f.method, options={"weights": f.weights})
    return fliers


def training_fliers(training: Path, methods: list[str]) -> list[Flier]:
    """Every finished run in ``training`` (TAG-sSEED) of one of ``methods`` (by its manifest), as
    'RECIPE sSEED' flying the checkpoint ``fwcli select`` chose, else its final policy. RECIPE is
    the name the run's tag ships as (``method_of``); a run whose weights are the shipped ones of
    that name is left out, its rows being the method's own."""
    from fwcli.learning.runs import finished_runs, method_of, run_method
    from fwcli.methods.registry import policy_manifest
    from fwcli.perception.weights import read_manifest

    fliers = []
    for tag, seed, run_dir in finished_runs(training):
        method, recipe = run_method(run_dir), method_of(tag)
        if method not in methods:
            continue
        stem = (run_dir / ("selected" if (run_dir / "selected.json").is_file() else "policy")).resolve()
        shipped = policy_manifest(recipe)
        if shipped is not None and shipped["weights_sha256"] == read_manifest(stem)["weights_sha256"]:
            continue
        fliers.append(Flier(f"{recipe} s{seed}", method, str(stem)))
    return fliers


def world_seed(kind: str, n: int, pool: str = "compare") -> int:
    """The seed of validation world ``n`` of ``kind`` in ``pool`` (one of ``POOLS``). The first
    kinds' seeds are in ``VALIDATION_RANGE``, the later ones' in ``WIDE_VALIDATION_RANGE``, each
    laid out alike: the compare pool's worlds of every kind, then the select pool's. The
    held-out kinds have none to select on."""
    if pool not in POOLS:
        raise ValueError(f"pool {pool!r}: one of {', '.join(POOLS)}")
    if pool == "select":
        refuse_held_out([kind], "checkpoint choice")
    first_kinds = kind in STREAM_KINDS
    kinds = STREAM_KINDS if first_kinds else ALL_KINDS[len(STREAM_KINDS):]
    per_kind, first = ((WORLDS_PER_KIND, 0) if pool == "compare"
                       else (SELECTION_PER_KIND, len(kinds) * WORLDS_PER_KIND))
    if not 0 <= n < per_kind:
        raise ValueError(f"a kind has {per_kind} validation worlds to {pool} on, asked for number {n}")
    seeds = VALIDATION_RANGE if first_kinds else WIDE_VALIDATION_RANGE
    return seeds[first + kinds.index(kind) * per_kind + n]


_METHODS: dict[str, Method] = {}
"""A worker's methods by label, built once (a policy's weights and encoder load once per process)."""




def run_settings(seed: int, depth_source: str, altitudes: str, pool: str = "compare",
                 looks: str = "shipped") -> dict:
    """What a run's rows depend on besides the worlds and methods (kept in ``worlds.json``)."""
    return {"seed": seed, "depth_source": depth_source, "altitudes": altitudes, "pool": pool, "looks": looks}


def settings_file(out_csv: Path) -> Path:
    return out_csv.with_suffix(".json")


def settings_conflict(out_csv: Path, settings: dict) -> str | None:
    """What in ``settings`` differs from those the rows in ``out_csv`` were flown with, or None
    (also when there are no rows, or none recorded: a run from before the file)."""
    path = settings_file(out_csv)
    if not (out_csv.is_file() and path.is_file()):
        return None
    had = json.loads(path.read_text())
    differ = [f"{k} {had[k]} (asked: {v})" for k, v in settings.items() if k in had and had[k] != v]
    return ", ".join(differ) or None


def fly_world(kind: str, n: int, fliers: tuple[Flier, ...], seed: int, depth_source: str = "oracle",
              altitudes: str = "uniform", pool: str = "compare", looks: str = "shipped") -> list[dict]:
    """One row per flier: world ``n`` of ``kind`` in ``pool`` (its height drawn by ``altitudes``,
    for the open and field kinds; its RGB frame in the look ``looks`` says), kept or not, and each
    flier's outcome on its second episode (randomised by ``seed``) when kept."""
    from fwcli.evaluate import conditions as cond
    from fwcli.evaluate.episode import run_episode
    from fwcli.learning.worlds import check_flyable
    from fwcli.methods.registry import make_method
    from fwcli.simulation import Simulation, episode_spec
    from fwcli.world.stream import stream_world

    seed_of_world = world_seed(kind, n, pool)
    world = stream_world(kind, seed_of_world, altitudes)
    sim = Simulation(world.scene, world.mission, depth_source=depth_source, noise=cond.noise({}, depth_source),
                     look=seed_of_world if looks == "drawn" else None)
    verdict = check_flyable(world, sim)
    base = {"kind": kind, "world": n, "world_seed": seed_of_world, "accepted": verdict.accepted,
            "reason": verdict.reason}
    if not verdict.accepted:
        return [{**base, "method": f.label} for f in fliers]
    rows = []
    spec = episode_spec(world.mission, 1, seed)
    for f in fliers:
        if f.label not in _METHODS:
            _METHODS[f.label] = make_method(f.method, options=None if f.weights is None else {"weights": f.weights})
        rec = run_episode(sim, _METHODS[f.label], spec, seed).row
        rows.append({**base, "method": f.label, "episode": spec.index, "path": rec["path"], "outcome": rec["outcome"],
                     **{k: rec[k] for k in COLUMNS[-3:]}})
    return rows


def _task(args: tuple[str, int, tuple[Flier, ...], int, str, str, str, str]) -> list[dict]:
    return fly_world(*args)


def _fliers(methods: list[str | Flier]) -> list[Flier]:
    return [m if isinstance(m, Flier) else Flier(m, m) for m in methods]


def missing(kinds: list[str], count: int, methods: list[str | Flier],
            out_csv: Path) -> list[tuple[str, int, tuple[Flier, ...]]]:
    """(kind, world, the fliers it lacks) of every world of the run that ``out_csv`` lacks a row of;
    a method's name stands for the method with its shipped weights."""
    done = pd.read_csv(out_csv) if out_csv.is_file() else pd.DataFrame(columns=COLUMNS)
    have = set(zip(done.kind, done.world, done.method, strict=True))
    lacking = [(kind, n, tuple(f for f in _fliers(methods) if (kind, n, f.label) not in have))
               for kind in kinds for n in range(count)]
    return [t for t in lacking if t[2]]


def fly_worlds(kinds: list[str], count: int, methods: list[str | Flier], seed: int, out_csv: Path, workers: int = 1,
               depth_source: str = "oracle", on_world: Callable[[list[dict]], None] | None = None,
               altitudes: str = "uniform", pool: str = "compare", looks: str = "shipped") -> pd.DataFrame:
    """``count`` validation worlds of each of ``kinds`` from ``pool``, every method (a name, or a
    ``Flier``) in each; resumes from the rows already in ``out_csv`` (a world flies only the labels
    it lacks there; rows flown with other settings are refused). Returns every row asked for, in
    the order of kinds, worlds and methods."""
    settings = run_settings(seed, depth_source, altitudes, pool, looks)
    conflict = settings_conflict(out_csv, settings)
    if conflict:
        raise ValueError(f"{out_csv} was flown with {conflict}")
    settings_file(out_csv).write_text(json.dumps(settings, indent=2) + "\n")
    tasks = [(kind, n, lacking, seed, depth_source, altitudes, pool, looks)
             for kind, n, lacking in missing(kinds, count, methods, out_csv)]

    def record(rows: list[dict]) -> None:
        frame = pd.DataFrame(rows).reindex(columns=COLUMNS)
        frame.to_csv(out_csv, mode="a", header=not out_csv.is_file(), index=False)
        if on_world:
            on_world(rows)

    if workers <= 1 or len(tasks) <= 1:
        for t in tasks:
            record(_task(t))
    else:
        with cf.ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"), initializer=tie_to_parent) as pool:
            for rows in pool.map(_task, tasks, chunksize=1):
                record(rows)
    asked = pd.DataFrame([(k, n, f.label) for k in kinds for n in range(count) for f in _fliers(methods)],
                         columns=["kind", "world", "method"])
    return asked.merge(pd.read_csv(out_csv), on=["kind", "world", "method"], how="left")[COLUMNS]  # asked's order
