"""What the commands share: the consoles, progress bars, the outcome table, the Ctrl-C message."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

# Progress and messages go to stderr; stdout carries only results (tables, paths). Results are
# never read as rich markup: a run's label names its weights in brackets ('dagger [run/policy]'),
# which markup would drop.
err_console = Console(stderr=True)
out_console = Console(markup=False)


def log_line(message: str) -> None:
    """A progress message on stderr, as written (labels and paths keep their brackets)."""
    err_console.print(message, markup=False)


def progress(*extra_columns: TextColumn) -> Progress:
    """A progress bar on stderr with a count, elapsed time and any extra text columns."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        *extra_columns,
        console=err_console,
        transient=False,
    )


def method_help() -> str:
    """--method's help: every method's name, from the method table."""
    from fwcli.methods.registry import default_method, method_names

    return (f"What flies (default {default_method()}): {', '.join(method_names())}. "
            "'fwcli methods' says what each is.")


_interrupt_hint: Callable[[], str] | None = None


def on_interrupt(hint: Callable[[], str] | None) -> None:
    """What to say if the user presses Ctrl-C from now on: what was kept, where, and the command
    that carries on (computed then, so it counts what finished)."""
    global _interrupt_hint
    _interrupt_hint = hint


def interrupt_message() -> str:
    from fwcli.processes import was_terminated

    return ("fwcli: terminated" if was_terminated() else "fwcli: interrupted") + (f"; {_interrupt_hint()}" if _interrupt_hint is not None else "")


def outcome_table(df, title: str):
    """The terminal's outcome table: the columns of summary.md, in its order, the success cells
    kept whole in an 80-column terminal."""
    from rich.table import Table

    from fwcli.mdp import OUTCOMES
    from fwcli.report.tables import fmt_rate, summarize

    t = Table(title=title)
    t.add_column("path", no_wrap=True)
    t.add_column("n", justify="right")
    t.add_column("success %\n[95% CI]", no_wrap=True)
    for outcome in OUTCOMES[1:]:
        # Two-word outcomes head their column on two lines: the table fits 80 columns with no
        # header broken inside a word ('collisi/on').
        words = outcome.split("_")
        t.add_column(" ".join(words[:-1]) + "\n" + words[-1] if len(words) > 1 else outcome, justify="right")
    for r in summarize(df).itertuples():
        t.add_row(r.path, str(r.episodes), fmt_rate(r.successes, r.episodes), *[str(getattr(r, o)) for o in OUTCOMES[1:]])
    return t


def parse_kinds(text: str) -> tuple[str, ...]:
    """Comma-separated stream kinds; one line for an unknown one."""
    from fwcli.errors import UserError
    from fwcli.world.stream import ALL_KINDS

    chosen = tuple(k.strip() for k in text.split(",") if k.strip())
    bad = [k for k in chosen if k not in ALL_KINDS]
    if bad or not chosen:
        raise UserError(f"unknown stream kind(s) {', '.join(bad) or '(none)'} (choose from {', '.join(ALL_KINDS)})")
    return chosen


BackendOption = Annotated[str, typer.Option(help="Where episodes fly: local (--workers processes on this machine) or ray (--workers Ray actors; pip install -e \".\\[ray]\").")]
AddressOption = Annotated[str | None, typer.Option(help="With --backend ray: a running Ray cluster ('auto', HOST:PORT or ray://HOST:PORT); default: a Ray instance started on this machine.")]
ShipToOption = Annotated[Path | None, typer.Option(help="With --ship: the directory to ship into (default: your own policy directory, FWCLI_DATA/policies or ~/.local/share/fwcli/policies, never the installed package; a maintainer shipping a default gives fwcli/models/policies).", file_okay=False)]


def shipped_line(path: Path, name: str) -> str:
    """What to tell after shipping policy ``name`` to ``path``: how to fly it."""
    from fwcli.models import find_policy

    found = find_policy(name)
    if found is not None and found.with_name(found.name + ".pt").resolve() == path.resolve():
        return f"shipped as {path} (+ .json); fly it with --method {name}"
    return (f"shipped as {path} (+ .json), where fwcli does not look for policies"
            + (f" ('{name}' is {found.with_name(found.name + '.pt')})" if found is not None else "")
            + f"; fly it with a --method-config file holding weights = \"{path}\"")


WORKERS_HELP = "Worker processes, or Ray actors with --backend ray (episodes are the same for any number)."
