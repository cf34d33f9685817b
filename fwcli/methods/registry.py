"""Method names for the CLI and the evaluator, and how each is built."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fwcli.config import read_toml
from fwcli.errors import UserError
from fwcli.world.camera import CameraConfig

METHODS = {
    "ipo": "the paper's inverse PPO policy (trained by fwcli train, shipped)",
    "ppo": "PPO, our code with sigma and the adaptive entropy weight off (shipped when trained)",
    "trpo": "TRPO, sb3-contrib (shipped when trained)",
    "a3c": "A2C over parallel envs: the synchronous variant of A3C (shipped when trained)",
    "dqn": "DQN, Stable-Baselines3 (shipped when trained)",
    "ddpg": "DDPG on a continuous yaw change mapped to the actions (shipped when trained)",
    "mpp": "the sampling-based motion-primitive planner (Paranjape et al. 2015)",
    "direct": "fly straight at the target, ignoring the camera (a floor to beat)",
}
LEARNED = ("ipo", "ppo", "trpo", "a3c", "dqn", "ddpg")
"""Trained methods; shipped variants (e.g. 'ipo-distonly', the reward ablation) are methods too."""


def known_methods() -> list[str]:
    from fwcli.methods.policy import shipped_policies

    return list(METHODS) + [p for p in shipped_policies() if p not in METHODS]


def default_method() -> str:
    """The trained IPO policy when it is shipped, else the planner."""
    from fwcli.methods.policy import shipped_policies

    return "ipo" if "ipo" in shipped_policies() else "mpp"


def method_options(path: Path | None) -> dict[str, Any]:
    """Parameters for a method from a TOML file (flat keys), or none."""
    return {} if path is None else dict(read_toml(path))


def make_method(name: str, camera: CameraConfig = CameraConfig(), options: dict[str, Any] | None = None):
    """Build a method by name; ``options`` override its config's defaults."""
    options = options or {}
    if name == "mpp":
        from fwcli.methods.mpp import MotionPrimitivePlanner, MPPConfig

        try:
            config = MPPConfig.from_dict(options)
        except (TypeError, ValueError) as exc:
            raise UserError(f"planner config: {exc}") from None
        return MotionPrimitivePlanner(config, camera)
    if name == "direct":
        from fwcli.methods.base import Direct

        if options:
            raise UserError("method 'direct' takes no parameters")
        return Direct()
    if name in LEARNED or name in known_methods():
        from fwcli.methods.policy import load_policy

        # One option: which weights fly (a training run's policy, e.g. another seed's).
        if set(options) - {"weights"}:
            raise UserError(f"method '{name}' takes one parameter, 'weights' (a policy file; default: the shipped one)")
        weights = None if options.get("weights") is None else Path(options["weights"])
        if weights is not None and weights.suffix in (".pt", ".json"):
            weights = weights.with_suffix("")
        return load_policy(name, weights)
    raise UserError(f"unknown method '{name}' (choose from {', '.join(known_methods())})")
