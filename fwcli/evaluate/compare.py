"""The flights behind ``fwcli compare``: every method on every scene on the same episodes, and
every trained seed of a compared method on those episodes too. Finished runs are resumed, not
flown again, so a compare can be stopped and rerun, or extended by a method. Every trained seed
of a method (``fwcli.learning.seeds``) flies through the same ``fly``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from fwcli.cluster import LOCAL, Backend
from fwcli.evaluate.runner import RunConfig, load_world, run_evaluation
from fwcli.methods.plugins import slug


@dataclass(frozen=True)
class Comparison:
    """What every run of a compare shares: the episodes (count and seed) and the depth source."""

    scenes: list[str]
    methods: list[str]
    out: Path
    episodes: int = 100
    seed: int = 0
    workers: int = 1
    depth_source: str = "oracle"
    backend: Backend = LOCAL
    """Where the episodes fly; never what they are."""

    def config(self, scene: str, method: str, weights: Path | None = None) -> RunConfig:
        """``scene``: a shipped scene, a scene TOML or mesh, or a mission TOML (over its own scene)."""
        options = {} if weights is None else {"weights": str(weights)}
        mission = scene if is_mission_file(scene) else None
        return RunConfig(scene=None if mission else scene, mission=mission, method=method, episodes=self.episodes,
                         seed=self.seed, method_options=options, depth_source=self.depth_source)

    def check(self) -> None:
        """Every scene, mission and method loads: refused in one line before anything flies."""
        from fwcli.methods.registry import make_method
        from fwcli.perception.sources import check_depth_source

        check_depth_source(self.depth_source)
        for m in self.methods:
            make_method(m)  # an unknown method, or one without shipped weights
        for s in self.scenes:
            load_world(self.config(s, "direct"))


def is_mission_file(ref: str) -> bool:
    """A TOML with flight paths is a mission (a scene TOML names a mesh instead)."""
    from fwcli.config import read_toml

    path = Path(ref)
    return path.suffix == ".toml" and path.is_file() and "paths" in read_toml(path)


def fly(config: RunConfig, run_dir: Path, workers: int, log: Callable[[str], None], what: str,
        backend: Backend = LOCAL) -> None:
    done = (run_dir / "manifest.json").is_file()
    log(f"{'resuming' if done else 'running'} {what}")
    run_evaluation(config, run_dir, workers=workers, resume=done, backend=backend)


def fly_methods(c: Comparison, log: Callable[[str], None] = print) -> dict[tuple[str, str], Path]:
    """{(method, scene): run directory} of every method's shipped policy on every scene."""
    runs = {}
    for scene in c.scenes:
        for m in c.methods:
            runs[(m, scene)] = c.out / f"{Path(scene).stem}-{slug(m)}"
            fly(c.config(scene, m), runs[(m, scene)], c.workers, log, f"{m} on {scene}", c.backend)
    return runs
