"""Depth sources for the env and the evaluator: oracle, noisy, mono."""

from __future__ import annotations

from fwcli.errors import UserError

DEPTH_SOURCES = {
    "oracle": "the ray-cast depth itself",
    "noisy": "ray-cast depth through the monocular error model (scale error, blur, dropout)",
    "mono": "our network's estimate from the rendered RGB frame",
}


def make_depth_source(name: str, scene_kind: str = "generic"):
    """A callable (depth, sim) -> depth, or None for the oracle."""
    if name == "oracle":
        return None
    if name == "noisy":
        from fwcli.perception.noise import NoisyDepth

        return NoisyDepth()
    if name == "mono":
        import torch

        from fwcli.perception.models import load_mono
        from fwcli.perception.mono import MonoDepth

        torch.set_num_threads(1)  # one worker per core (see fwcli.methods.policy.load_policy)

        return MonoDepth(load_mono(), scene_kind)
    raise UserError(f"unknown depth source '{name}' (choose from {', '.join(DEPTH_SOURCES)})")


def scene_kind(scene) -> str:
    """The palette a scene is rendered with: its generator's kind, else generic."""
    generator = str(scene.meta.get("generator") or "")
    return generator.replace("_", "-") if generator else "generic"
