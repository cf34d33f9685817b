"""Every trained seed of a compared method, flown on the same episodes as ``fwcli compare``'s
runs (the spread over seeds beside the shipped policy)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from fwcli.evaluate.compare import Comparison, fly
from fwcli.learning.runs import finished_runs, method_of
from fwcli.models import POLICY_DIR
from fwcli.perception.weights import read_manifest


def fly_seeds(c: Comparison, training: Path, runs: dict, log: Callable[[str], None] = print) -> dict:
    """{(method, scene): [(training seed, run dir)]}: every trained seed of a compared method on
    the same episodes. The seed whose weights are the shipped ones reuses the main run."""
    found: dict = {}
    for tag, train_seed, run_dir in finished_runs(training):
        method = method_of(tag)
        if method not in c.methods:
            continue
        # A seed's policy: the checkpoint chosen on validation worlds if there is one (fwcli select).
        stem = (run_dir / ("selected" if (run_dir / "selected.json").is_file() else "policy")).resolve()
        same = read_manifest(stem)["weights_sha256"] == read_manifest(POLICY_DIR / method)["weights_sha256"]
        for scene in c.scenes:
            target = runs[(method, scene)] if same else c.out / "seeds" / f"{Path(scene).stem}-{tag}-s{train_seed}"
            if not same:
                fly(c.config(scene, method, stem), target, c.workers, log, f"{tag} seed {train_seed} on {scene}",
                    c.backend)
            found.setdefault((method, scene), []).append((train_seed, target))
    return found
