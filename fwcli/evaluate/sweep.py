"""The flights behind ``fwcli sweep``: the same paired episodes for every method at every point
of a grid of flight conditions (``fwcli.evaluate.conditions``). Each point is a run of its own,
resumed rather than flown again, so a sweep can be stopped and rerun, or given another value."""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from fwcli.cluster import LOCAL, Backend
from fwcli.errors import UserError
from fwcli.evaluate import conditions as cond
from fwcli.evaluate.compare import fly, is_mission_file
from fwcli.evaluate.runner import RunConfig, load_world
from fwcli.methods.plugins import slug


@dataclass(frozen=True)
class Sweep:
    scene: str
    """A shipped scene, a scene TOML or mesh, or a mission TOML (over its own scene)."""
    methods: list[str]
    grid: dict[str, list]
    """Condition name -> its values, in the order given (the first is the plot's x axis)."""
    out: Path
    episodes: int = 100
    seed: int = 0
    workers: int = 1
    depth_source: str = "oracle"
    backend: Backend = LOCAL

    def points(self) -> list[dict]:
        """Every combination of the grid's values, the first parameter varying slowest."""
        names = list(self.grid)
        return [dict(zip(names, values, strict=True)) for values in itertools.product(*self.grid.values())]

    def config(self, method: str, point: dict) -> RunConfig:
        mission = self.scene if is_mission_file(self.scene) else None
        return RunConfig(scene=None if mission else self.scene, mission=mission, method=method,
                         episodes=self.episodes, seed=self.seed, depth_source=self.depth_source,
                         conditions=dict(point))

    def run_dir(self, method: str, point: dict) -> Path:
        return self.out / "runs" / slug(method) / cond.label(point)

    def spec(self) -> dict:
        """What makes a sweep's runs comparable; a rerun in the same folder must match it."""
        d = asdict(self)
        return {k: d[k] for k in ("scene", "episodes", "seed", "depth_source")}

    def check(self) -> None:
        """Every method, the scene and every point load: refused in one line before any flight."""
        from fwcli.methods.registry import make_method

        if not self.grid:
            raise UserError("give at least one --param NAME=VALUE[,VALUE...]")
        for m in self.methods:
            make_method(m)
        for point in self.points():
            cond.noise(point, self.depth_source)
            cond.look(point, self.depth_source)
            load_world(self.config("direct", point))
        spec_path = self.out / "sweep.json"
        if spec_path.is_file():
            old = json.loads(spec_path.read_text())
            if old != self.spec():
                changed = ", ".join(k for k in self.spec() if old.get(k) != self.spec()[k])
                raise UserError(f"{self.out} holds a sweep with other {changed}; use another --out")


def fly_sweep(s: Sweep, log: Callable[[str], None] = print) -> dict[tuple[str, str], Path]:
    """{(method, point label): run directory} for every method at every point."""
    s.out.mkdir(parents=True, exist_ok=True)
    (s.out / "sweep.json").write_text(json.dumps(s.spec(), indent=2) + "\n")
    runs = {}
    for point in s.points():
        for m in s.methods:
            key = (m, cond.label(point))
            runs[key] = s.run_dir(m, point)
            fly(s.config(m, point), runs[key], s.workers, log, f"{m} at {cond.label(point)}", s.backend)
    return runs
