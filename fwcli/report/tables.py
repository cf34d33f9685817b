"""Success rates with Wilson intervals and metric summaries, from episodes.csv alone."""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from fwcli.evaluate.metrics import mcnemar_p, wilson_interval
from fwcli.mdp import OUTCOMES

# Metrics summarised over successful episodes (a crash's path length says little).
SUCCESS_METRICS = ("flight_time_s", "path_length_ratio", "cross_track_rms_m", "mean_abs_course_rate_deg_s",
                   "max_bank_deg", "curvature_integral_rad")


def success_row(df: pd.DataFrame) -> dict:
    n = len(df)
    k = int((df["outcome"] == "success").sum())
    lo, hi = wilson_interval(k, n)
    row = {"episodes": n, "successes": k, "success_rate": k / n if n else math.nan, "ci95_low": lo, "ci95_high": hi}
    for outcome in OUTCOMES[1:]:
        row[outcome] = int((df["outcome"] == outcome).sum())
    ok = df[df["outcome"] == "success"]
    for m in SUCCESS_METRICS:
        row[m] = float(ok[m].mean()) if len(ok) else math.nan
    # Each episode's closest approach; one collision's 0 must not stand for the whole run.
    for suffix, group in (("", ok["min_clearance_m"]), ("_all", df["min_clearance_m"])):
        row[f"clearance_median{suffix}_m"] = float(group.median()) if len(group) else math.nan
        row[f"clearance_p5{suffix}_m"] = float(group.quantile(0.05)) if len(group) else math.nan
    if "time_decision_p50_ms" in df:
        row["decision_p50_ms"] = float(df["time_decision_p50_ms"].median())
        row["decision_p95_ms"] = float(df["time_decision_p95_ms"].median())
    return row


def summarize(df: pd.DataFrame) -> pd.DataFrame:
    """One row per flight path and one 'all' row."""
    rows = [{"path": name, **success_row(group)} for name, group in df.groupby("path", sort=True)]
    rows.append({"path": "all", **success_row(df)})
    return pd.DataFrame(rows)


def fmt_rate(k: int, n: int, digits: int = 1) -> str:
    """'74.0 [64.6, 81.6]': success % with its Wilson 95% interval."""
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:.{digits}f} [{100 * lo:.{digits}f}, {100 * hi:.{digits}f}]"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    def cell(v):
        if isinstance(v, float):
            return "-" if math.isnan(v) else f"{v:.2f}"
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)


def summary_markdown(df: pd.DataFrame, manifest: dict) -> str:
    s = summarize(df)
    cfg = manifest.get("config", {})
    scene = manifest.get("scene", {}).get("name", cfg.get("scene"))
    lines = [
        f"# {run_label(manifest)} on {scene}",
        "",
        f"{len(df)} episodes, seed {cfg.get('seed')}, depth {cfg.get('depth_source', 'oracle')}; "
        f"git {manifest.get('git_revision', 'unknown')}. Success rates with Wilson 95% intervals.",
        "",
        "## Outcomes",
        "",
        markdown_table(
            ["path", "episodes", "success % [95% CI]", *OUTCOMES[1:]],
            [[r.path, r.episodes, fmt_rate(r.successes, r.episodes), *[getattr(r, o) for o in OUTCOMES[1:]]]
             for r in s.itertuples()],
        ),
        "",
        "## Metrics (means over successful episodes)",
        "",
        markdown_table(
            ["path", "flight time (s)", "path length ratio", "cross-track RMS (m)", "mean abs course rate (deg/s)",
             "max bank (deg)", "curvature integral (rad)"],
            [[r.path, r.flight_time_s, r.path_length_ratio, r.cross_track_rms_m, r.mean_abs_course_rate_deg_s,
              r.max_bank_deg, r.curvature_integral_rad] for r in s.itertuples()],
        ),
        "",
        "## Clearance (each episode's closest approach to a surface, metres)",
        "",
        markdown_table(
            ["path", "successful: median", "successful: 5th percentile", "all episodes: median",
             "all episodes: 5th percentile"],
            [[r.path, r.clearance_median_m, r.clearance_p5_m, r.clearance_median_all_m, r.clearance_p5_all_m]
             for r in s.itertuples()],
        ),
    ]
    if "decision_p50_ms" in s:
        lines += ["", f"Decision latency: p50 {s['decision_p50_ms'].iloc[-1]:.2f} ms, "
                      f"p95 {s['decision_p95_ms'].iloc[-1]:.2f} ms (median over episodes)."]
    return "\n".join(lines) + "\n"


def mcnemar(a: pd.DataFrame, b: pd.DataFrame) -> dict:
    """Exact McNemar test on the episodes both runs share (paired by episode index)."""
    m = a[["episode", "outcome"]].merge(b[["episode", "outcome"]], on="episode", suffixes=("_a", "_b"))
    sa, sb = m.outcome_a == "success", m.outcome_b == "success"
    only_a, only_b = int((sa & ~sb).sum()), int((~sa & sb).sum())
    return {"paired": len(m), "only_first": only_a, "only_second": only_b, "p_value": mcnemar_p(only_a, only_b)}


SEEN_SCENES = " (trained on the shipped scenes)"
"""The paper's protocol: a seen-scene figure, which a reader must not take for a held-out one."""


def trained_on_shipped(manifest: dict) -> bool:
    """Whether the run flew a policy that trained on the shipped scenes (``--worlds shipped``)."""
    return ((manifest.get("method") or {}).get("weights") or {}).get("worlds") == "shipped"


def run_label(manifest: dict) -> str:
    """The run's label (its method, or the weights it flew: 'ipo [ppo-s1/policy]'), and its depth
    source when it is not the oracle: 'mpp', 'mpp (mono depth)'; a policy trained on the shipped
    scenes says so."""
    from fwcli.methods.registry import is_privileged

    cfg = manifest["config"]
    depth = cfg.get("depth_source", "oracle")
    privileged = " (privileged)" if is_privileged(cfg["method"]) else ""
    if trained_on_shipped(manifest):
        privileged = SEEN_SCENES
    conditions = cfg.get("conditions") or {}
    where = "" if not conditions else " [" + ", ".join(
        f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in conditions.items()) + "]"
    from fwcli.methods.plugins import is_reference, short

    name = cfg.get("label") or (short(cfg["method"]) if is_reference(cfg["method"]) else cfg["method"])
    runtime = cfg.get("runtime", "torch")
    return (name + privileged + ("" if depth == "oracle" else f" ({depth} depth)")
            + ("" if runtime == "torch" else f" ({runtime})") + where)


def distinct_labels(runs: Sequence[tuple[dict, pd.DataFrame]], names: Sequence[str]) -> list[tuple[dict, pd.DataFrame]]:
    """The runs with labels that tell apart two runs of one label on one scene (by their
    directory ``names``), so no table row or paired test stands for two runs."""
    keys = [(run_label(m), m["scene"]["name"]) for m, _ in runs]
    out = []
    for (m, df), key, name in zip(runs, keys, names, strict=True):
        if keys.count(key) > 1:
            # The name goes before the depth source and conditions, which run_label adds again.
            base = m["config"].get("label") or m["config"]["method"]
            m = {**m, "config": {**m["config"], "label": f"{base} ({name})"}}
        out.append((m, df))
    return out


def comparison(runs: Sequence[tuple[dict, pd.DataFrame]]) -> pd.DataFrame:
    """Methods x scenes: success counts and Wilson intervals, one row per (method, scene)."""
    rows = []
    for manifest, df in runs:
        cfg = manifest["config"]
        r = success_row(df)
        rows.append({"label": run_label(manifest), "method": cfg["method"], "scene": manifest["scene"]["name"],
                     "seed": cfg["seed"],
                     "depth": cfg.get("depth_source", "oracle"), **{k: r[k] for k in
                     ("episodes", "successes", "success_rate", "ci95_low", "ci95_high", "path_length_ratio",
                      "mean_abs_course_rate_deg_s", "clearance_median_m", "clearance_p5_m")}})
    return pd.DataFrame(rows)


def paired_tests(runs: Sequence[tuple[dict, pd.DataFrame]]) -> list[list[object]]:
    """McNemar rows: per scene, its first run against each later one with the same episode seed."""
    by_scene: dict[str, list[tuple[dict, pd.DataFrame]]] = {}
    for manifest, df in runs:
        by_scene.setdefault(manifest["scene"]["name"], []).append((manifest, df))
    rows = []
    for scene, ((ma, a), *rest) in by_scene.items():
        for mb, b in rest:
            if ma["config"]["seed"] == mb["config"]["seed"]:
                t = mcnemar(a, b)
                rows.append([f"{run_label(ma)} vs {run_label(mb)}", scene, t["paired"], t["only_first"],
                             t["only_second"], f"{t['p_value']:.3g}"])
    return rows


def comparison_markdown(table: pd.DataFrame, tests: list[list[object]] | None = None) -> str:
    scenes = list(dict.fromkeys(table["scene"]))
    labels = list(dict.fromkeys(table["label"]))
    rows = []
    for m in labels:
        row = [m]
        for sc in scenes:
            hit = table[(table.label == m) & (table.scene == sc)]
            row.append(fmt_rate(int(hit.successes.iloc[0]), int(hit.episodes.iloc[0])) if len(hit) else "-")
        rows.append(row)
    text = "Success % with Wilson 95% intervals.\n\n" + markdown_table(["method", *scenes], rows) + "\n"
    if tests:
        text += ("\nPaired exact McNemar tests (the same episodes; counts of episodes only one run succeeded in):\n\n"
                 + markdown_table(["comparison", "scene", "paired episodes", "only first", "only second", "p"], tests)
                 + "\n")
    return text
