"""Names of training runs: TAG-sSEED, where the tag names the method and its variant."""

from __future__ import annotations

from pathlib import Path

PPO_DEFAULT_ENTROPY = 0.01
SNAPSHOT_EVERY_EPISODES = 500
"""Policies are also saved every this many episodes (snapshots/policy-epN), so a checkpoint can
be chosen on validation worlds after training."""


def run_tag(method: str, entropy: float | None = None, distance_only: bool = False) -> str:
    """'ipo', 'ppo-ent0.001', 'ipo-distonly', ...: the run directory's name before '-sSEED'."""
    return method + (f"-ent{entropy:g}" if entropy is not None else "") + ("-distonly" if distance_only else "")


def method_of(tag: str) -> str:
    """The method name a run of this tag ships as: the method itself, or the variant's tag
    (PPO at its default entropy weight ships as 'ppo')."""
    return tag.replace(f"-ent{PPO_DEFAULT_ENTROPY:g}", "") if tag.startswith("ppo-") else tag


def training_runs(folder: Path) -> list[tuple[str, int, Path]]:
    """(tag, seed, run directory) of every run in ``folder`` with a log, sorted."""
    runs = []
    for log in sorted(folder.glob("*-s*/log.csv")):
        tag, _, seed = log.parent.name.rpartition("-s")
        if seed.isdigit():
            runs.append((tag, int(seed), log.parent))
    return runs


def snapshot_due(episodes_before: int, episodes_now: int) -> int | None:
    """The snapshot mark crossed by this update, if any."""
    k = episodes_now // SNAPSHOT_EVERY_EPISODES
    return k * SNAPSHOT_EVERY_EPISODES if k > episodes_before // SNAPSHOT_EVERY_EPISODES else None
