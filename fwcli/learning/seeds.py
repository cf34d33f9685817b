"""Every trained seed of a compared method, flown on the same episodes as ``fwcli compare``'s
runs (the spread over seeds beside the shipped policy)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from fwcli.evaluate.compare import Comparison, fly
from fwcli.learning.runs import finished_runs, method_of, run_method
from fwcli.methods.registry import policy_manifest
from fwcli.perception.weights import read_manifest


def fly_seeds(c: Comparison, training: Path, runs: dict, log: Callable[[str], None] = print) -> dict:
    """{(recipe, scene): [(training seed, run dir)]}: every finished run of a compared method (by
    its manifest) on the same episodes, under the name its tag ships as (``method_of``: the runs
    ``ipo-stream-sS`` of method ipo are the recipe 'ipo-stream'), as on the validation worlds. A
    seed whose weights are the shipped ones of its recipe reuses that method's run if compared."""
    found: dict = {}
    for tag, train_seed, run_dir in finished_runs(training):
        method, recipe = run_method(run_dir), method_of(tag)
        if method not in c.methods:
            continue
        # A seed's policy: the checkpoint chosen on validation worlds if there is one (fwcli select).
        stem = (run_dir / ("selected" if (run_dir / "selected.json").is_file() else "policy")).resolve()
        shipped = policy_manifest(recipe)
        same = shipped is not None and shipped["weights_sha256"] == read_manifest(stem)["weights_sha256"]
        for scene in c.scenes:
            target = runs.get((recipe, scene)) if same else None
            if target is None:
                target = c.out / "seeds" / f"{Path(scene).stem}-{tag}-s{train_seed}"
                fly(c.config(scene, method, stem), target, c.workers, log, f"{tag} seed {train_seed} on {scene}",
                    c.backend)
            found.setdefault((recipe, scene), []).append((train_seed, target))
    return found
