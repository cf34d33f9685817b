"""``fwcli compare``: the same paired episodes for every method and scene; the paper's Table II."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import err_console, out_console


def compare(
    scenes: Annotated[str, typer.Option(help="Comma-separated scenes.")] = "city,line-cruising,valley",
    methods: Annotated[str, typer.Option(help="Comma-separated methods (the first is compared with each other one).")] = "ipo,mpp",
    episodes: Annotated[int, typer.Option(min=1)] = 100,
    seed: Annotated[int, typer.Option(min=0)] = 0,
    workers: Annotated[int, typer.Option(min=1)] = 1,
    depth_source: Annotated[str, typer.Option(help="Depth every method sees: oracle (ray cast), noisy or mono.")] = "oracle",
    out: Annotated[Path, typer.Option(help="Root of the runs and tables; existing runs are resumed, not redone.")] = Path("runs/compare"),
    training: Annotated[Path | None, typer.Option(help="Folder of training runs (TAG-sSEED, each with log.csv): reward-curve plots, and every seed's policy of a compared method flown on the same episodes (spread over seeds).", file_okay=False)] = None,
) -> None:
    """Every method on every scene, the same episodes: the paper's Table II.

    Writes table2.md / .csv (success % with Wilson intervals), paired McNemar tests of the first
    method against the others, smoothness and path-length metrics, and trajectory plots."""
    from fwcli.errors import UserError
    from fwcli.evaluate.runner import RunConfig, run_evaluation
    from fwcli.methods.registry import make_method
    from fwcli.report.compare import write_comparison

    scene_list = [s.strip() for s in scenes.split(",") if s.strip()]
    method_list = [m.strip() for m in methods.split(",") if m.strip()]
    if not scene_list or not method_list:
        raise UserError("--scenes and --methods each need at least one name")
    from fwcli.perception.sources import DEPTH_SOURCES

    if depth_source not in DEPTH_SOURCES:
        raise UserError(f"unknown depth source '{depth_source}' (choose from {', '.join(DEPTH_SOURCES)})")
    for m in method_list:
        make_method(m)  # an unknown method, or one without shipped weights, is refused before any work
    runs = {}
    for scene in scene_list:
        for m in method_list:
            run_dir = out / f"{scene}-{m}"
            done = (run_dir / "manifest.json").is_file()
            err_console.print(f"{'resuming' if done else 'running'} {m} on {scene}")
            run_evaluation(RunConfig(scene=scene, mission=None, method=m, episodes=episodes, seed=seed,
                                     depth_source=depth_source), run_dir, workers=workers, resume=done)
            runs[(m, scene)] = run_dir
    seed_runs = None if training is None else _seed_runs(training, method_list, scene_list, runs, out, episodes,
                                                         seed, workers, depth_source)
    written = write_comparison(runs, method_list, scene_list, out, seed_runs)
    if training is not None:
        written += _training_reports(training, out)
    out_console.print((out / "table2.md").read_text())
    out_console.print(f"wrote {', '.join(str(p) for p in written)}")


def _seed_runs(training: Path, methods: list[str], scenes: list[str], runs: dict, out: Path, episodes: int,
               seed: int, workers: int, depth_source: str) -> dict:
    """{(method, scene): [(training seed, run dir)]}: every trained seed of a compared method on
    the same episodes. The seed whose weights are the shipped ones reuses the main run."""
    from fwcli.evaluate.runner import RunConfig, run_evaluation
    from fwcli.learning.runs import method_of, training_runs
    from fwcli.methods.policy import POLICY_DIR
    from fwcli.perception.weights import read_manifest

    found: dict = {}
    for tag, train_seed, run_dir in training_runs(training):
        method = method_of(tag)
        if method not in methods or not (run_dir / "policy.json").is_file():
            continue
        # A seed's policy: the checkpoint chosen on validation worlds if there is one (fwcli select).
        stem = (run_dir / ("selected" if (run_dir / "selected.json").is_file() else "policy")).resolve()
        same = read_manifest(stem)["weights_sha256"] == read_manifest(POLICY_DIR / method)["weights_sha256"]
        for scene in scenes:
            target = runs[(method, scene)] if same else out / "seeds" / f"{scene}-{tag}-s{train_seed}"
            if not same:
                done = (target / "manifest.json").is_file()
                err_console.print(f"{'resuming' if done else 'running'} {tag} seed {train_seed} on {scene}")
                run_evaluation(RunConfig(scene=scene, mission=None, method=method, episodes=episodes, seed=seed,
                                         method_options={"weights": str(stem)}, depth_source=depth_source),
                               target, workers=workers, resume=done)
            found.setdefault((method, scene), []).append((train_seed, target))
    return found


def _training_reports(training: Path, out: Path) -> list[Path]:
    """Every finished training run's cost and flown checkpoint (training.md / .csv); reward curves
    of every run (named TAG-sSEED; seeds of a tag are banded), and the paper's ablation alone:
    IPO against PPO with entropy weights 0.01 and 0.001."""
    from fwcli.learning.runs import training_runs
    from fwcli.report.compare import write_training_table
    from fwcli.report.training_plot import plot_reward_curves

    found = training_runs(training)
    logs = {f"{tag}#{seed}": run_dir / "log.csv" for tag, seed, run_dir in found}
    if not logs:
        return []
    title = "training on worlds of seeds 1-3 (mean, min-max over seeds)"
    written = write_training_table(found, out)
    written.append(plot_reward_curves(logs, out / "training_curves.png", title))
    ablation = {k: v for k, v in logs.items() if k.split("#")[0] in ("ipo", "ppo-ent0.01", "ppo-ent0.001")}
    if ablation:
        written.append(plot_reward_curves(ablation, out / "training_ipo_vs_ppo.png", "IPO against PPO: " + title))
    return written
