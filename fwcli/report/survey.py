"""The stream survey's table: rejection and the expert's success per kind, with intervals."""

from __future__ import annotations

import pandas as pd

from fwcli.evaluate.metrics import wilson_interval


def _rate(k: int, n: int) -> str:
    if n == 0:
        return "-"
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:.1f} [{100 * lo:.1f}, {100 * hi:.1f}]"


def survey_table(frame: pd.DataFrame) -> str:
    """Markdown: per kind, worlds drawn, rejected % (and why), the expert's success % on its first
    episode of the worlds with a route and on a second episode of the kept ones, its decision time
    and the time of the check (the expert's set-up and first episode)."""
    lines = [
        "# The training stream, surveyed",
        "",
        "Rejected: the mission's geometry is refused, the expert's lattice has no route from the start "
        "(`no route`: the world's fault), or the expert's first episode fails (its own). First episode: "
        "the expert's success on the worlds with a route. Kept: its success on a second episode "
        "(another start jitter) of each kept world. Wilson 95% intervals.",
        "",
        "| kind | worlds | rejected % | why rejected | expert, first episode % (with a route) "
        "| expert, second episode % (kept) | decision p50 ms | check s (median) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for kind, g in frame.groupby("kind", sort=False):
        kept = g[g.accepted.astype(bool)]
        why = g[~g.accepted.astype(bool)].reason.str.split(":").str[0].value_counts()
        flown = g[~g.reason.str.startswith(("geometry", "no route"))]
        lines.append(
            f"| {kind} | {len(g)} | {_rate(len(g) - len(kept), len(g))} | "
            f"{', '.join(f'{r} {c}' for r, c in why.items()) or '-'} | "
            f"{_rate(len(kept), len(flown))} | "
            f"{_rate(int((kept.outcome == 'success').sum()), len(kept))} | "
            f"{kept.decision_p50_ms.median():.2f} | {g.check_s.median():.1f} |")
    return "\n".join(lines) + "\n"


def survey_by(frame: pd.DataFrame, param: str, bins: int = 4) -> str:
    """Markdown: per kind that draws ``param``, the same rates in ``bins`` quantile bins of it
    (e.g. the clutter's density: how dense a world the expert still flies)."""
    column = f"param_{param}"
    if column not in frame:
        raise ValueError(f"no surveyed kind draws '{param}'")
    lines = [f"## By {param}", "",
             f"| kind | {param} | worlds | rejected % | expert, first episode % (with a route) "
             "| expert, second episode % (kept) |", "|---|---|---|---|---|---|"]
    for kind, g in frame.groupby("kind", sort=False):
        values = pd.to_numeric(g[column], errors="coerce")
        if values.isna().all():
            continue
        for interval, b in g.groupby(pd.qcut(values, bins, duplicates="drop"), observed=True):
            kept = b[b.accepted.astype(bool)]
            flown = b[~b.reason.str.startswith(("geometry", "no route"))]
            lines.append(f"| {kind} | {interval.left:.3g}-{interval.right:.3g} | {len(b)} | "
                         f"{_rate(len(b) - len(kept), len(b))} | {_rate(len(kept), len(flown))} | "
                         f"{_rate(int((kept.outcome == 'success').sum()), len(kept))} |")
    return "\n".join(lines) + "\n"
