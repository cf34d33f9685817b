"""What the commands share: the stderr console and progress bars."""

from __future__ import annotations

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

# Progress and messages go to stderr; stdout carries only results (tables, paths).
err_console = Console(stderr=True)
out_console = Console()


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
