"""Table II for our scenes, paired tests, metrics, and comparison plots."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from fwcli.methods.registry import is_privileged  # noqa: E402
from fwcli.report.build import read_run  # noqa: E402
from fwcli.report.run_plots import draw_expected, draw_flights, load_scene_map, map_handles, outcome_handles  # noqa: E402
from fwcli.report.scene_plot import draw_map  # noqa: E402
from fwcli.report.tables import SEEN_SCENES, fmt_rate, markdown_table, mcnemar, success_row, trained_on_shipped  # noqa: E402

PAPER = {"ipo": (86.0, 80.0, 74.0), "ppo": (82.0, 76.0, 69.0), "trpo": (80.0, 74.0, 68.0),
         "a3c": (78.0, 72.0, 66.0), "dqn": (77.0, 70.0, 64.0), "ddpg": (76.0, 68.0, 62.0)}
PAPER_SCENES = ("city", "line-cruising", "valley")
"""The columns of the paper's Table II (their scenes, the kinds of ours)."""


def write_comparison(runs: dict, methods: list[str], scenes: list[str], out: Path,
                     seed_runs: dict | None = None) -> list[Path]:
    """Table II (markdown, CSV), McNemar tests of the first method against the others, metrics,
    trajectory plots; with ``seed_runs`` ({(method, scene): [(seed, run dir)]}) also every
    trained seed's success and their spread beside the shipped policy's."""
    data = {key: read_run(path) for key, path in runs.items()}
    rows = []
    for (m, s), (_, df) in data.items():
        r = success_row(df)
        rows.append({"method": m, "scene": s, **{k: r[k] for k in ("episodes", "successes", "success_rate", "ci95_low",
                     "ci95_high", "path_length_ratio", "mean_abs_course_rate_deg_s", "curvature_integral_rad",
                     "clearance_median_m", "clearance_p5_m")}})
    table = pd.DataFrame(rows)
    table.to_csv(out / "table2.csv", index=False)
    md = ["# Table II on our scenes", "",
          "Success % with Wilson 95% intervals, the same episodes for every method.", ""]
    if any(is_privileged(m) for m in methods):
        md += ["Rows marked privileged see the whole scene, not a camera: a teacher and a ceiling, not a "
               "competitor.", ""]

    def cell(m: str, s: str) -> str:
        hit = table[(table.method == m) & (table.scene == s)]
        return fmt_rate(int(hit.successes.iloc[0]), int(hit.episodes.iloc[0]))

    def label(m: str) -> str:
        seen = any(trained_on_shipped(manifest) for (method, _), (manifest, _) in data.items() if method == m)
        return m + (" (privileged)" if is_privileged(m) else "") + (SEEN_SCENES if seen else "")

    md.append(markdown_table(["method", *scenes], [[label(m), *[cell(m, s) for s in scenes]] for m in methods]))
    shown = [m for m in methods if m in PAPER]
    if shown and tuple(scenes) == PAPER_SCENES:
        md += ["", "The paper's Table II (its scenes, not ours: compare order and spread):", "",
               markdown_table(["method", *scenes], [[m, *PAPER[m]] for m in shown])]
    first = methods[0]
    tests = []
    for other in methods[1:]:
        for s in scenes:
            t = mcnemar(data[(first, s)][1], data[(other, s)][1])
            tests.append([f"{first} vs {other}", s, t["paired"], t["only_first"], t["only_second"],
                          f"{t['p_value']:.3g}"])
    if tests:
        md += ["", "Paired exact McNemar tests (episodes where only one of the two succeeded):", "",
               markdown_table(["comparison", "scene", "paired episodes", f"only {first}", "only other", "p"], tests)]
    md += ["", "Smoothness and path length (means over successful episodes; clearance: each successful episode's "
           "closest approach, median and 5th percentile):", "",
           markdown_table(["method", "scene", "path length ratio", "mean abs course rate (deg/s)",
                           "curvature integral (rad)", "clearance median (m)", "clearance 5th pct (m)"],
                          [[r.method, r.scene, r.path_length_ratio, r.mean_abs_course_rate_deg_s,
                            r.curvature_integral_rad, r.clearance_median_m, r.clearance_p5_m]
                           for r in table.itertuples()])]
    written = [out / "table2.md", out / "table2.csv"]
    if seed_runs:
        spread = seed_table(seed_runs, methods, scenes)
        spread.to_csv(out / "seeds.csv", index=False)
        written.append(out / "seeds.csv")
        md += ["", "Over training seeds (each seed's policy on the same episodes; the shipped one is one of them):", "",
               markdown_table(["method", "scene", "seeds", "success % per seed", "mean", "min-max"], [
                   [m, s, len(g), ", ".join(f"s{r.seed}: {r.success_pct:.0f}" for r in g.itertuples()),
                    f"{g.success_pct.mean():.1f}", f"{g.success_pct.min():.0f}-{g.success_pct.max():.0f}"]
                   for (m, s), g in spread.groupby(["method", "scene"], sort=False)])]
    (out / "table2.md").write_text("\n".join(md) + "\n")
    for other in methods[1:]:  # trajectories side by side: the first method against each other one
        written.append(plot_pair(runs, data, first, other, scenes, out / f"{first}_vs_{other}.png"))
    return written


def write_training_table(runs: list[tuple[str, int, Path]], out: Path) -> list[Path]:
    """training.csv / .md: episodes, env steps, wall time and late training success of finished
    training runs (TAG, seed, run directory), and the checkpoint each is flown as."""
    from fwcli.learning.runs import LATE_EPISODES, run_cost

    rows = [{"run": d.name, **run_cost(d)} for _, _, d in runs]
    if not rows:
        return []
    table = pd.DataFrame(rows)
    table.to_csv(out / "training.csv", index=False)
    header = ["run", "episodes", "env steps", "wall time (s)", "s per 1000 episodes", "steps/s",
              f"training success, last {LATE_EPISODES} episodes (%)", "flies"]
    (out / "training.md").write_text("\n".join([
        "# Training cost", "",
        f"From each run's manifest (policy.json) and log.csv. Training success: on the training "
        f"worlds, over the last {LATE_EPISODES} episodes. `flies`: the checkpoint fwcli select chose "
        "on the validation worlds, or the final policy.", "",
        markdown_table(header, table.values.tolist()), ""]))
    return [out / "training.csv", out / "training.md"]


def seed_table(seed_runs: dict, methods: list[str], scenes: list[str]) -> pd.DataFrame:
    """One row per (recipe, scene, training seed): episodes, successes, success %; the compared
    methods first, then recipes of theirs that were not compared by name ('ipo-stream')."""
    recipes = [*methods, *dict.fromkeys(r for r, _ in seed_runs if r not in methods)]
    rows = []
    for m in recipes:
        for s in scenes:
            for seed, run_dir in sorted(seed_runs.get((m, s), [])):
                df = read_run(run_dir)[1]
                k = int((df.outcome == "success").sum())
                rows.append({"method": m, "scene": s, "seed": seed, "episodes": len(df), "successes": k,
                             "success_pct": 100.0 * k / len(df)})
    return pd.DataFrame(rows, columns=["method", "scene", "seed", "episodes", "successes", "success_pct"])


def plot_pair(runs, data, a: str, b: str, scenes: list[str], out_png: Path) -> Path:
    """The two methods' flights side by side on every scene, over the map, coloured by outcome."""
    fig, axes = plt.subplots(len(scenes), 2, figsize=(14, 4.5 * len(scenes) + 0.8), squeeze=False,
                             constrained_layout=True)
    for r, s in enumerate(scenes):
        for c, m in enumerate((a, b)):
            ax = axes[r, c]
            run_dir = runs[(m, s)]
            smap = load_scene_map(run_dir)
            draw_map(ax, smap["z"], tuple(smap["extent"]), float(smap["altitude_m"]))
            df = data[(m, s)][1]
            draw_flights(ax, run_dir, df)
            draw_expected(ax, smap)
            k = int((df.outcome == "success").sum())
            ax.set_title(f"{m} on {s}: {fmt_rate(k, len(df))} % success")
            ax.legend(handles=outcome_handles(df), loc="upper right", fontsize=7)
    smap = load_scene_map(runs[(a, scenes[0])])
    handles = [Line2D([], [], color="k", ls="--", label="expected paths (dashed, one colour per path)"),
               *map_handles(smap, altitude=False)]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    fig.savefig(out_png, dpi=90)
    plt.close(fig)
    return out_png


def training_reports(training: Path, out: Path) -> list[Path]:
    """Every finished training run's cost and flown checkpoint (training.md / .csv); reward curves
    of those runs (named TAG-sSEED; seeds of a tag are banded), and the entropy ablation alone:
    IPO against PPO with entropy weights 0.01 and 0.001 (the paper's), and IPO at other w2."""
    from fwcli.learning.runs import finished_runs
    from fwcli.report.training_plot import plot_reward_curves

    # Finished runs only: a run still training would pull its method's mean curve short. A member
    # split from an ensemble has no log here: it flies, but has no cost or curve to show.
    found = [r for r in finished_runs(training) if (r[2] / "log.csv").is_file()]
    logs = {f"{tag}#{seed}": run_dir / "log.csv" for tag, seed, run_dir in found}
    if not logs:
        return []
    title = "training (mean, min-max over seeds)"
    written = write_training_table(found, out)
    written.append(plot_reward_curves(logs, out / "training_curves.png", title))
    ablation = {k: v for k, v in logs.items() if k.split("#")[0] == "ipo" or k.startswith(("ppo-ent", "ipo-ent"))}
    if ablation:
        written.append(plot_reward_curves(ablation, out / "training_ipo_vs_ppo.png", "IPO against PPO: " + title))
    return written
