"""The fwcli command line: a thin typer layer over the fwcli library.

Errors the user can cause (a bad option, a malformed file) end as one line on stderr and exit
code 2; ``main`` is where that happens, so every command gets it.
"""

from __future__ import annotations

import inspect
import sys

import click
import typer

from fwcli.errors import UserError

app = typer.Typer(
    name="fwcli",
    help="A bench for obstacle avoidance of a fixed-wing UAV (Skywalker X8, JSBSim): fly, "
    "build scenes, evaluate methods, report.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


@app.callback()
def _root() -> None:
    """A bench for obstacle avoidance of a fixed-wing UAV (Skywalker X8 in JSBSim)."""


def _register() -> None:
    """Add the commands (importing their modules: the CLI's start-up cost), once."""
    if app.registered_commands:
        return
    from fwcli.cli import (
        compare,
        ensemble,
        evaluate,
        export,
        fly,
        methods,
        perception,
        report,
        scene,
        select,
        serve,
        sweep,
        train,
    )

    app.command("evaluate")(evaluate.evaluate)
    app.command("report")(report.report)
    app.command("train")(train.train)
    app.command("select")(select.select)
    app.command("ensemble")(ensemble.ensemble)
    app.command("compare")(compare.compare)
    app.command("sweep")(sweep.sweep)
    app.command("export")(export.export)
    app.command("serve")(serve.serve)
    app.command("methods")(methods.methods)
    app.command("fly")(fly.fly)
    app.add_typer(scene.app, name="scene")
    app.add_typer(perception.app, name="perception")


def run(argv: list[str] | None = None) -> int:
    """Run the CLI on ``argv`` and return the exit code (the console script's body)."""
    from fwcli.cli.common import on_interrupt
    from fwcli.processes import interrupt_on_sigint, raise_if_interrupted, terminate_on_sigterm, was_terminated
    from fwcli.provenance import set_command

    terminate_on_sigterm()
    interrupt_on_sigint()
    try:
        _register()
    except KeyboardInterrupt:  # Ctrl-C while the commands import: an interruption, not a traceback
        print("fwcli: interrupted", file=sys.stderr)
        return 130
    set_command(["fwcli", *(sys.argv[1:] if argv is None else argv)])
    on_interrupt(None)
    command = typer.main.get_command(app)
    _unwrap_help(command)
    try:
        result = command.main(args=argv, prog_name="fwcli", standalone_mode=False)
        if result in (None, 0):
            raise_if_interrupted()  # a Ctrl-C that a library swallowed still ends the run as one
    except KeyboardInterrupt:
        result = 130
    except click.UsageError as exc:
        hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx else ""
        print(f"fwcli: error: {exc.format_message()}{hint}", file=sys.stderr)
        return 2
    except click.ClickException as exc:
        print(f"fwcli: error: {exc.format_message()}", file=sys.stderr)
        return 2
    except UserError as exc:
        print(f"fwcli: error: {exc}", file=sys.stderr)
        return 2
    except click.exceptions.Abort:  # EOF at a prompt
        print("fwcli: aborted", file=sys.stderr)
        return 1
    if result == 130:  # typer's answer to Ctrl-C and SIGTERM (KeyboardInterrupt becomes Exit(130))
        from fwcli.cli.common import interrupt_message

        print(interrupt_message(), file=sys.stderr)
        return 143 if was_terminated() else 130  # 128 + the signal, as a shell reports it
    return result if isinstance(result, int) else 0


def _unwrap_help(command: click.Command) -> None:
    """Join the lines of each paragraph of the commands' help. The docstrings are wrapped for the
    source; typer's rich help keeps their line breaks and wraps again at the terminal's width, so
    every paragraph would come out ragged."""
    if command.help:
        command.help = "\n\n".join(" ".join(p.split()) for p in inspect.cleandoc(command.help).split("\n\n"))
    for sub in getattr(command, "commands", {}).values():
        _unwrap_help(sub)


def main() -> None:
    sys.exit(run(sys.argv[1:]))

