"""``fwcli train``'s work: a method's trainer on the training worlds, with its manifest."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from fwcli.learning.worlds import TRAIN_SEEDS


def train_method(method: str, episodes: int, seed: int, out: Path, entropy: float | None = None,
                 distance_only: bool = False, n_envs: int = 2,
                 on_update: Callable[[dict], None] | None = None) -> Path:
    """Train ``method`` (one of the method table's trainable ones) for ``episodes`` episodes on
    the training worlds into ``out`` (resuming a run there); returns the final policy's path."""
    from fwcli.env import RewardConfig
    from fwcli.learning.trainer import make_env, method_config
    from fwcli.provenance import provenance

    reward = RewardConfig(distance=1.0, track=0.0) if distance_only else RewardConfig()
    manifest = {**provenance(), "seed": seed, "reward": "distance-only" if distance_only else "full",
                "training_worlds_seeds": list(TRAIN_SEEDS)}
    env_fns = [make_env(TRAIN_SEEDS, i, reward) for i in range(n_envs)]
    if method in ("ipo", "ppo"):
        from fwcli.learning.trainer import train

        return train(method_config(method, episodes, seed, entropy), out, env_fns=env_fns, on_update=on_update,
                     manifest=manifest)
    from fwcli.learning.baselines import train_baseline

    return train_baseline(method, env_fns, episodes, seed, out, on_update=on_update, manifest=manifest)
