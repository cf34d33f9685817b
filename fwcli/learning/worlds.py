"""Training worlds: the three kinds of scene made with seeds other than the shipped one (0)."""

from __future__ import annotations

from pathlib import Path

from fwcli.world.build import GEO, generate, mission_from, scene_name
from fwcli.world.generators import SCENE_KINDS
from fwcli.world.mission import Mission
from fwcli.world.scene import Scene

TRAIN_SEEDS = (1, 2, 3)
"""Worlds the policies train on."""
VALIDATION_SEED = 4
"""Worlds a checkpoint is chosen on: training kinds, never trained on, not the shipped scenes."""


def make_world(kind: str, seed: int) -> tuple[Scene, Mission]:
    gen = generate(kind, seed)
    name = scene_name(kind, seed)
    scene = Scene(name=name, mesh=gen.mesh, bounds_min=gen.bounds_min, bounds_max=gen.bounds_max, geo=GEO[kind],
                  mesh_path=Path(f"<generated {name}>"), meta={"generator": gen.generator, "seed": seed})
    return scene, mission_from(gen, name, name)


def training_worlds(seeds: tuple[int, ...] = TRAIN_SEEDS,
                    kinds: tuple[str, ...] = SCENE_KINDS) -> list[tuple[Scene, Mission]]:
    return [make_world(kind, seed) for kind in kinds for seed in seeds]
