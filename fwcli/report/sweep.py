"""The tables and the plot of ``fwcli sweep``: success against each condition, per method."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from fwcli.evaluate import conditions as cond  # noqa: E402
from fwcli.evaluate.sweep import Sweep  # noqa: E402
from fwcli.mdp import OUTCOMES  # noqa: E402
from fwcli.methods.plugins import is_reference, short  # noqa: E402
from fwcli.report.build import read_run  # noqa: E402
from fwcli.report.tables import fmt_rate, markdown_table, mcnemar, success_row  # noqa: E402


def display(method: str) -> str:
    """A method as tables name it (a plug-in reference, short)."""
    return short(method) if is_reference(method) else method


def sweep_table(s: Sweep, runs: dict[tuple[str, str], Path]) -> pd.DataFrame:
    """One row per method and point: the point's values, success with its Wilson interval,
    the failures by kind, and McNemar against the same method at the grid's first point."""
    rows = []
    points = s.points()
    for m in s.methods:
        base = read_run(runs[(m, cond.label(points[0]))])[1]
        for point in points:
            df = read_run(runs[(m, cond.label(point))])[1]
            r = success_row(df)
            test = mcnemar(base, df) if point != points[0] else {"p_value": float("nan")}
            rows.append({"method": display(m), **point,
                         **{k: r[k] for k in ("episodes", "successes", "success_rate", "ci95_low", "ci95_high")},
                         **{o: r[o] for o in OUTCOMES[1:]}, "p_vs_first": test["p_value"]})
    return pd.DataFrame(rows)


def write_sweep(s: Sweep, table: pd.DataFrame) -> list[Path]:
    csv_path, md_path, png_path = s.out / "sweep.csv", s.out / "sweep.md", s.out / "sweep.png"
    table.to_csv(csv_path, index=False)
    names = list(s.grid)
    md = [f"# Sweep on {s.scene}", "",
          f"Success % with Wilson 95% intervals; {s.episodes} paired episodes (seed {s.seed}) at every point, "
          f"depth source {s.depth_source}. p: McNemar against the same method at the first point "
          f"({cond.label(s.points()[0])}).", ""]
    shown = [display(m) for m in s.methods]
    header = [*names, *shown, *[f"p {m}" for m in shown]]
    body = []
    for point in s.points():
        hit = table
        for k, v in point.items():
            hit = hit[hit[k] == v]
        cells = [fmt_rate(int(hit[hit.method == m].successes.iloc[0]), int(hit[hit.method == m].episodes.iloc[0]))
                 for m in shown]
        ps = [float(hit[hit.method == m].p_vs_first.iloc[0]) for m in shown]
        body.append([*(f"{v:g}" if isinstance(v, float) else v for v in point.values()), *cells,
                     *("-" if p != p else f"{p:.3g}" for p in ps)])
    md.append(markdown_table(header, body))
    md += ["", "Failures by kind: sweep.csv. Each point's run (episodes.csv, trajectories): runs/METHOD/POINT/.", ""]
    md_path.write_text("\n".join(md))
    plot_sweep(s, table, png_path)
    return [csv_path, md_path, png_path]


def plot_sweep(s: Sweep, table: pd.DataFrame, out_png: Path) -> Path:
    """Success against the grid's first parameter: a line per method (and per value of any
    other parameter), with Wilson intervals as bars."""
    x_name, others = next(iter(s.grid)), list(s.grid)[1:]
    x_values = s.grid[x_name]
    numeric = not cond.PARAMETERS[x_name].choices
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    groups = table.groupby(["method", *others], sort=False) if others else table.groupby("method", sort=False)
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        g = g.set_index(x_name).loc[x_values]
        xs = list(g.index) if numeric else list(range(len(x_values)))
        y = 100 * g.success_rate
        err = [100 * (g.success_rate - g.ci95_low), 100 * (g.ci95_high - g.success_rate)]
        name = key[0] + "".join(f", {o}={v}" for o, v in zip(others, key[1:], strict=True))
        ax.errorbar(xs, y, yerr=err, marker="o", capsize=3, label=name)
    if not numeric:
        ax.set_xticks(range(len(x_values)), x_values)
    p = cond.PARAMETERS[x_name]
    ax.set(xlabel=f"{x_name}" + (f" ({p.unit})" if p.unit else ""), ylabel="success % (Wilson 95%)",
           ylim=(-3, 103), title=f"{s.scene}: success against {x_name} ({s.episodes} paired episodes each)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png
