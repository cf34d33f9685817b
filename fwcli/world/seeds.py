"""The seed partition: which world seeds are shipped, validation or training ones, a training
stream's n-th seed, and the paper kinds' world of a seed. Below everything that draws worlds
(training, checkpoint choice, export's calibration), so that none reaches up for it.

- shipped: seed 0 (the scenes of Table II and the open-field suite);
- validation: seed 4 and seeds 900000-901999 (checkpoint choice, ``fwcli select``);
- training: every other seed >= 1 (the fixed worlds 1-3 and the stream).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fwcli.world.build import GEO, SHIPPED_SEED, generate, mission_from, scene_name
from fwcli.world.mission import Mission
from fwcli.world.scene import Scene

TRAIN_SEEDS = (1, 2, 3)
"""The fixed training worlds (``fwcli train --worlds fixed``)."""
VALIDATION_SEED = 4
"""Worlds a checkpoint is chosen on: training kinds, never trained on, not the shipped scenes."""
VALIDATION_RANGE = range(900_000, 901_000)
"""Validation worlds of the stream's first kinds (``STREAM_KINDS``)."""
WIDE_VALIDATION_RANGE = range(901_000, 902_000)
"""Validation worlds of the kinds added after them: the rough and the held-out ones."""
STREAM_SEED_LIMIT = 2**31


def partition(seed: int) -> str:
    """'shipped', 'validation' or 'training'."""
    if seed == SHIPPED_SEED:
        return "shipped"
    if seed == VALIDATION_SEED or seed in VALIDATION_RANGE or seed in WIDE_VALIDATION_RANGE:
        return "validation"
    if 0 < seed < STREAM_SEED_LIMIT:
        return "training"
    raise ValueError(f"world seeds are in 0..{STREAM_SEED_LIMIT - 1}, got {seed}")


def stream_seed(run_seed: int, stream: int, n: int) -> int:
    """The ``n``-th world seed of a training stream: a hash of (run seed, stream, n) into the
    training partition (a draw that lands elsewhere moves to the next training seed)."""
    seed = int(np.random.SeedSequence([run_seed, stream, n]).generate_state(1, np.uint64)[0] % STREAM_SEED_LIMIT)
    while partition(seed) != "training":
        seed = seed % (STREAM_SEED_LIMIT - 1) + 1
    return seed


def make_world(kind: str, seed: int) -> tuple[Scene, Mission]:
    """A world of the paper's kinds as ``fwcli scene build`` makes it (all three paths)."""
    gen = generate(kind, seed)
    name = scene_name(kind, seed)
    scene = Scene(name=name, mesh=gen.mesh, bounds_min=gen.bounds_min, bounds_max=gen.bounds_max, geo=GEO[kind],
                  mesh_path=Path(f"<generated {name}>"), meta={"generator": gen.generator, "seed": seed})
    return scene, mission_from(gen, name, name)
