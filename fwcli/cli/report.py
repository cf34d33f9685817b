"""``fwcli report``: rebuild summaries and plots from run directories; compare runs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import out_console


def report(
    runs: Annotated[list[Path], typer.Argument(help="Run directories: evaluation runs (episodes.csv and manifest.json) or training runs (log.csv), finished or not.")],
    out: Annotated[Path, typer.Option(help="Where the side-by-side table (or the training curves of several training runs) goes.")] = Path("runs/report"),
) -> None:
    """Rebuild summaries and plots from run directories; compare runs.

    Rebuilds summary.md and the plots of each evaluation run from its episodes.csv; with several,
    also writes a methods x scenes table and paired tests (comparison.md, comparison.csv). A
    training run's reward_curve.png is redrawn from its log.csv, also while it trains, with where
    it stands; several are drawn together in training_curves.png."""
    from fwcli.errors import UserError
    from fwcli.report.build import build_comparison, build_run_report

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
