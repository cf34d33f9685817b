"""Seeded generators of the paper's three kinds of scene (city, line-cruising, valley), their hard
tier and the open field: one module per family, what they share in ``base``. Each returns a
``GeneratedScene``: the mesh, the bounds and its flight paths (``MissionPath``, the type a
mission's paths have too); ``GENERATORS`` names them as ``fwcli scene generate`` does.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

from fwcli.world.generators.base import TURN_RADIUS_M, GeneratedScene
from fwcli.world.generators.city import city, hard_city
from fwcli.world.generators.line_cruising import hard_line_cruising, line_cruising
from fwcli.world.generators.open_field import open_field, turn_then_straight
from fwcli.world.generators.valley import valley

__all__ = ["GENERATORS", "HARD_KINDS", "SCENE_KINDS", "TURN_RADIUS_M", "GeneratedScene", "city",
           "generate_with_difficulty", "hard_city", "hard_line_cruising", "line_cruising", "open_field",
           "turn_then_straight", "valley"]

GENERATORS: dict[str, Callable[[int], GeneratedScene]] = {
    "city": city,
    "line-cruising": line_cruising,
    "valley": valley,
    "open": open_field,
    "city-hard": hard_city,
    "line-cruising-hard": hard_line_cruising,
    "valley-hard": partial(valley, difficulty=1.0),
}
HARD_KINDS = ("city-hard", "line-cruising-hard", "valley-hard")
"""The hard tier: scenes built to tell methods apart (``difficulty`` 1 of each generator)."""


def generate_with_difficulty(kind: str, seed: int, difficulty: float) -> GeneratedScene:
    """A paper kind's scene at any difficulty: 0 is the shipped tier, 1 the hard one."""
    if difficulty == 0.0:
        return GENERATORS[kind](seed)
    if kind == "valley":
        return valley(seed, difficulty=difficulty)
    return {"city": hard_city, "line-cruising": hard_line_cruising}[kind](seed, difficulty=difficulty)


SCENE_KINDS = ("city", "line-cruising", "valley")
"""The paper's kinds of scene, which policies train and are validated on (the open field is a
sanity check, not a training world)."""
