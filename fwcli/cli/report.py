"""``fwcli report``: rebuild summaries and plots from run directories; compare runs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import out_console


def report(
    runs: Annotated[list[Path], typer.Argument(help="Run directories (each with episodes.csv and manifest.json).")],
    out: Annotated[Path, typer.Option(help="Where the side-by-side table goes when several runs are given.")] = Path("runs/report"),
) -> None:
    """Rebuild summaries and plots from run directories; compare runs.

    Rebuilds summary.md and the plots of each run from its episodes.csv; with several runs, also
    writes a methods x scenes table and paired tests (comparison.md, comparison.csv)."""
    from fwcli.report.build import build_comparison, build_run_report

    for run in runs:
        written = build_run_report(run)
        out_console.print(f"{run}: {', '.join(p.name for p in written)}")
    if len(runs) > 1:
        written = build_comparison(runs, out)
        out_console.print((out / "comparison.md").read_text())
        out_console.print(f"wrote {', '.join(str(p) for p in written)}")
