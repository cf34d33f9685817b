"""The results page's tables, rebuilt from the run directories that made them.

A page (``docs/results.md``) marks each table it can rebuild with two comments,
``<!-- results: NAME -->`` and ``<!-- /results: NAME -->``; a spec beside it (``results.toml``)
says, for table NAME, its columns and, for each row, where its runs are: an evaluation run per
column (``run``, a path with ``{column}`` in it, or a table of column to path), or a compare
root (``worlds``, its worlds.csv) and the method in it, whose columns are world kinds and
``all kinds``. ``versus`` names a row that every other row is tested against, episode by
episode (McNemar). Paths are relative to a root of runs. Everything else on the page is kept
byte for byte, and nothing is written unless every table's every run is found.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from fwcli.errors import UserError
from fwcli.evaluate.metrics import mcnemar_p
from fwcli.report.build import read_run
from fwcli.report.tables import fmt_rate, markdown_table
from fwcli.report.worlds import ALL

NOT_FLOWN = "-"


@dataclass(frozen=True)
class Row:
    key: str
    label: str
    runs: dict[str, str] = field(default_factory=dict)
    """Column -> an evaluation run's path (a column not in it is a point not flown)."""
    worlds: str | None = None
    method: str | None = None


@dataclass(frozen=True)
class Table:
    name: str
    columns: list[str]
    rows: list[Row]
    digits: int = 1
    versus: str | None = None


def read_spec(path: Path) -> list[Table]:
    """The tables of a results spec; a malformed one is refused in one line."""
    try:
        spec = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise UserError(f"{path}: {e}") from None
    tables = []
    for t in spec.get("table", []):
        where = f"{path}: table {t.get('name', '?')!r}"
        if not t.get("name") or not t.get("columns") or not t.get("row"):
            raise UserError(f"{where}: needs name, columns and at least one [[table.row]]")
        rows = [_row(r, t["columns"], where) for r in t["row"]]
        keys = [r.key for r in rows]
        if t.get("versus") is not None and t["versus"] not in keys:
            raise UserError(f"{where}: versus = {t['versus']!r} is none of its rows' keys ({', '.join(keys)})")
        tables.append(Table(t["name"], list(t["columns"]), rows, int(t.get("digits", 1)), t.get("versus")))
    if not tables:
        raise UserError(f"{path}: no [[table]] in it")
    return tables


def _row(r: dict, columns: list[str], where: str) -> Row:
    label = r.get("label")
    if not label or ("run" in r) == ("worlds" in r):
        raise UserError(f"{where}: each row needs a label and either run (evaluation runs) or worlds (a compare "
                        "root) with method")
    if "worlds" in r:
        if not r.get("method"):
            raise UserError(f"{where}: row {label!r}: worlds needs the method to read from it")
        return Row(r.get("key", label), label, worlds=r["worlds"], method=r["method"])
    run = r["run"]
    runs = {c: run.format(column=c) for c in columns} if isinstance(run, str) else dict(run)
    if unknown := set(runs) - set(columns):
        raise UserError(f"{where}: row {label!r} names columns the table does not have: {', '.join(sorted(unknown))}")
    return Row(r.get("key", label), label, runs=runs)


def outcomes(row: Row, column: str, root: Path) -> pd.Series | None:
    """Success (bool) per paired unit (an episode, or a world) of ``row`` in ``column``; None
    where the row has no run there."""
    if row.worlds is not None:
        frame = pd.read_csv(_found(root / row.worlds / "worlds.csv"))
        kept = frame[frame.accepted.astype(bool) & (frame.method == row.method)]
        if column != ALL:
            kept = kept[kept.kind == column]
        if kept.empty:
            raise UserError(f"{root / row.worlds}: no kept world of kind {column!r} flown by {row.method}")
        units = pd.MultiIndex.from_frame(kept[["kind", "world"]])
        return pd.Series((kept.outcome == "success").to_numpy(), index=units)
    if column not in row.runs:
        return None
    run = _found(root / row.runs[column])
    manifest, df = read_run(run)
    asked = (manifest.get("config") or {}).get("episodes")
    if asked is not None and len(df) < asked:
        raise UserError(f"{run}: {len(df)} of its {asked} episodes so far (still flying, or stopped: --resume it)")
    return pd.Series((df.outcome == "success").to_numpy(), index=df.episode.to_numpy())


def _found(path: Path) -> Path:
    if not path.exists():
        raise UserError(f"{path}: not found (run the table's command first, or give --runs-root)")
    return path


def cell(wins: pd.Series | None, digits: int, versus: pd.Series | None = None) -> str:
    """'93.0 [86.3, 96.6]', with ``versus``: '... (5 / 7, p = 0.77)', the units only this row
    flies / only the other does, over the units both flew."""
    if wins is None:
        return NOT_FLOWN
    text = fmt_rate(int(wins.sum()), len(wins), digits)
    if versus is None:
        return text
    both = wins.index.intersection(versus.index)
    if both.empty:
        raise UserError("a row and the row it is tested against share no episode or world: pair runs of one kind")
    a, b = wins.loc[both], versus.loc[both]
    only_a, only_b = int((a & ~b).sum()), int((~a & b).sum())
    return f"{text} ({only_a} / {only_b}, p = {mcnemar_p(only_a, only_b):.2g})"


def render(table: Table, root: Path) -> str:
    """The table's markdown, from its runs under ``root``."""
    wins = {(r.key, c): outcomes(r, c, root) for r in table.rows for c in table.columns}
    body = []
    for r in table.rows:
        tested = table.versus is not None and r.key != table.versus
        body.append([r.label, *(cell(wins[r.key, c], table.digits,
                                     wins[table.versus, c] if tested and wins[r.key, c] is not None else None)
                                for c in table.columns)])
    text = markdown_table(["method", *table.columns], body)
    if table.versus is not None:
        text += (f"\n\n(Against {table.versus}: units only the row flies / only {table.versus} flies, "
                 "exact McNemar p.)")
    return text


def _block(name: str) -> re.Pattern:
    name = re.escape(name)
    return re.compile(rf"(<!-- results: {name} -->\n)(?:.*?\n)??(<!-- /results: {name} -->)", re.S)


def rebuild_page(page: Path, spec: Path, root: Path, only: list[str] | None = None) -> list[str]:
    """Rewrite the marked tables of ``page`` (all, or those named in ``only``) from the runs
    under ``root``; the names of the tables rewritten. Nothing is written on any error."""
    tables = read_spec(spec)
    if only:
        if unknown := set(only) - {t.name for t in tables}:
            names = ", ".join(t.name for t in tables)
            raise UserError(f"{spec}: no table {', '.join(sorted(unknown))} (it has {names})")
        tables = [t for t in tables if t.name in only]
    text = page.read_text()
    for t in tables:
        if len(_block(t.name).findall(text)) != 1:
            raise UserError(f"{page}: needs exactly one '<!-- results: {t.name} -->' ... "
                            f"'<!-- /results: {t.name} -->' block")
    for t in tables:
        rendered = render(t, root)
        text = _block(t.name).sub(lambda m, r=rendered: m.group(1) + r + "\n" + m.group(2), text)
    page.write_text(text)
    return [t.name for t in tables]
