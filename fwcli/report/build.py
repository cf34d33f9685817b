"""Rebuild a run's summary and plots, and side-by-side tables of several runs."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from fwcli.errors import UserError
from fwcli.evaluate.rundir import refuse_repeats
from fwcli.report.run_plots import plot_trajectories, plot_xy_trend
from fwcli.report.tables import (
    comparison,
    comparison_markdown,
    distinct_labels,
    paired_tests,
    run_label,
    summarize,
    summary_markdown,
)


def run_names(run_dirs: Sequence[Path]) -> list[str]:
    """Each run's folder name, with its parent's where two share one (runs/a/city, runs/b/city)."""
    names = [d.name for d in run_dirs]
    return [f"{d.parent.name}/{d.name}" if names.count(d.name) > 1 else d.name for d in run_dirs]


def read_run(run_dir: Path) -> tuple[dict, pd.DataFrame]:
    csv_path = run_dir / "episodes.csv"
    manifest_path = run_dir / "manifest.json"
    if not csv_path.is_file() or not manifest_path.is_file():
        raise UserError(f"{run_dir}: not a run directory (needs episodes.csv and manifest.json)")
    df = pd.read_csv(csv_path)
    if df.empty:
        raise UserError(f"{run_dir}: episodes.csv has no episodes yet")
    refuse_repeats(csv_path, df["episode"])
    return json.loads(manifest_path.read_text()), df.sort_values("episode", kind="stable")


def build_run_report(run_dir: Path) -> list[Path]:
    """summary.md, summary.csv, trajectories.png and xy_trend.png of one run."""
    manifest, df = read_run(run_dir)
    (run_dir / "summary.md").write_text(summary_markdown(df, manifest))
    summarize(df).to_csv(run_dir / "summary.csv", index=False)
    title = f"{run_label(manifest)} on {manifest['scene']['name']}: {len(df)} episodes"
    airspeed = manifest["mission"]["resolved"]["airspeed_mps"]
    return [run_dir / "summary.md", run_dir / "summary.csv",
            plot_trajectories(run_dir, df, title), plot_xy_trend(run_dir, df, airspeed)]


def build_comparison(run_dirs: Sequence[Path], out: Path) -> list[Path]:
    """comparison.md and comparison.csv: methods x scenes, and paired tests of the first run on
    each scene against the later ones."""
    runs = distinct_labels([read_run(d) for d in run_dirs], run_names(run_dirs))
    table = comparison(runs)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "comparison.csv", index=False)
    (out / "comparison.md").write_text(comparison_markdown(table, paired_tests(runs)))
    return [out / "comparison.md", out / "comparison.csv"]
