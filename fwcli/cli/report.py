"""``fwcli report``: rebuild summaries and plots from run directories; compare runs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import out_console


def report(
    runs: Annotated[list[Path] | None, typer.Argument(help="Run directories: evaluation runs (episodes.csv and manifest.json) or training runs (log.csv), finished or not; or a root of runs, such as fwcli compare's --out.", show_default=False)] = None,
    out: Annotated[Path, typer.Option(help="Where the side-by-side table (or the training curves of several training runs) goes.")] = Path("runs/report"),
    results: Annotated[Path | None, typer.Option(help="A results page (docs/results.md) whose marked tables are rebuilt in place from the runs its spec (the .toml beside it) names.", show_default=False)] = None,
    runs_root: Annotated[Path, typer.Option(help="With --results: the root the spec's run paths are relative to.")] = Path("runs"),
    table: Annotated[list[str] | None, typer.Option(help="With --results: rebuild only this table (repeatable; default: all of them).", show_default=False)] = None,
) -> None:
    """Rebuild summaries and plots from run directories; compare runs.

    Rebuilds summary.md and the plots of each evaluation run from its episodes.csv; with several,
    also writes a methods x scenes table and paired tests (comparison.md, comparison.csv). A
    training run's reward_curve.png is redrawn from its log.csv, also while it trains, with where
    it stands; several are drawn together in training_curves.png. A root of runs (fwcli
    compare's --out) stands for the runs in it, and its fresh worlds' table is rebuilt from its
    worlds.csv. With --results, a results page's marked tables are rebuilt from their runs
    (docs/results.md says how)."""
    from fwcli.errors import UserError
    from fwcli.report.build import build_comparison, build_run_report

    if results is not None:
        return _results_page(results, runs_root, table, bool(runs))
    if not runs:
        raise UserError("give run directories, or --results PAGE")
    runs, roots = _expand_roots(runs)
    for root in roots:
        if (root / "worlds.csv").is_file():
            out_console.print(f"{root}: {', '.join(p.name for p in _worlds_report(root))}")
    if not runs:
        return None
    training = [r for r in runs if (r / "log.csv").is_file() and not (r / "episodes.csv").is_file()]
    if training:
        if len(training) < len(runs):
            raise UserError("give evaluation runs or training runs, not both")
        return _training_report(training, out)
    for run in runs:
        written = build_run_report(run)
        out_console.print(f"{run}: {', '.join(p.name for p in written)}")
    if len(runs) > 1:
        written = build_comparison(runs, out)
        out_console.print((out / "comparison.md").read_text())
        out_console.print(f"wrote {', '.join(str(p) for p in written)}")


def _results_page(page: Path, root: Path, only: list[str] | None, runs_given: bool) -> None:
    from fwcli.errors import UserError
    from fwcli.report.results import rebuild_page

    if runs_given:
        raise UserError("--results takes its runs from the page's spec (--runs-root), not as arguments")
    if not page.is_file():
        raise UserError(f"{page}: no such results page")
    spec = page.with_suffix(".toml")
    if not spec.is_file():
        raise UserError(f"{page}: no spec beside it ({spec.name}: the tables' runs)")
    names = rebuild_page(page, spec, root, only)
    out_console.print(f"{page}: rebuilt {len(names)} table(s) from {root}: {', '.join(names)}")


def _training_report(runs: list[Path], out: Path) -> None:
    from fwcli.learning.runs import LATE_EPISODES, training_progress
    from fwcli.report.training_plot import plot_reward_curves

    for run in runs:
        p = training_progress(run)
        png = plot_reward_curves({run.name: run / "log.csv"}, run / "reward_curve.png", f"{run.name}: training")
        rate = "" if p["steps_per_s"] is None else f", {p['steps_per_s']} steps/s"
        out_console.print(f"{run}: {'finished' if p['finished'] else 'so far'} {p['episodes']:,} episodes, "
                          f"{p['env_steps']:,} env steps in {p['wall_s']:,} s{rate}; success "
                          f"{p['late_success_pct']} % over its last {LATE_EPISODES} episodes; wrote {png}")
    if len(runs) > 1:
        out.mkdir(parents=True, exist_ok=True)
        png = plot_reward_curves({r.name: r / "log.csv" for r in runs}, out / "training_curves.png", "training")
        out_console.print(f"wrote {png}")


def _is_run(path: Path) -> bool:
    return (path / "episodes.csv").is_file() or (path / "log.csv").is_file()


def _expand_roots(paths: list[Path]) -> tuple[list[Path], list[Path]]:
    """(runs, roots): each path that is no run but holds runs (or a worlds.csv) stands for the
    evaluation runs directly in it; a path that is neither is refused in one line."""
    from fwcli.errors import UserError

    runs, roots = [], []
    for path in paths:
        if _is_run(path):
            runs.append(path)
            continue
        inside = sorted(d for d in path.iterdir() if d.is_dir() and (d / "episodes.csv").is_file()) \
            if path.is_dir() else []
        if not inside and not (path / "worlds.csv").is_file():
            raise UserError(f"{path}: not a run directory (needs episodes.csv and manifest.json, or a training "
                            "run's log.csv) nor a root of runs")
        runs += inside
        roots.append(path)
    return runs, roots


def _worlds_report(root: Path) -> list[Path]:
    """worlds.md and worlds.png of a compare root, rebuilt from its worlds.csv (the methods in
    the order they first appear there, the first compared with each other one)."""
    import json

    import pandas as pd

    from fwcli.report.worlds import plot_worlds, worlds_table

    frame = pd.read_csv(root / "worlds.csv")
    methods = list(dict.fromkeys(frame.method))
    settings = root / "worlds.json"
    altitudes = json.loads(settings.read_text()).get("altitudes", "uniform") if settings.is_file() else "uniform"
    (root / "worlds.md").write_text(worlds_table(frame, methods, altitudes=altitudes))
    return [root / "worlds.md", plot_worlds(frame, methods, root / "worlds.png")]
