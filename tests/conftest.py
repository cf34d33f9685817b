"""Shared helpers for the tests."""

from __future__ import annotations

import pytest

from fwcli.cli import run


class CliResult:
    def __init__(self, code: int, out: str, err: str):
        self.code, self.out, self.err = code, out, err


@pytest.fixture
def cli(capsys):
    """Run ``fwcli ARGS`` in-process; returns exit code, stdout and stderr."""

    def invoke(*args: str) -> CliResult:
        code = run(list(args))
        captured = capsys.readouterr()
        return CliResult(code, captured.out, captured.err)

    return invoke


@pytest.fixture
def wide_console(monkeypatch):
    """The CLI's consoles at 400 columns, whatever width the process started with (an xdist
    worker's consoles fix theirs at import, from its COLUMNS)."""
    from fwcli.cli import common

    for console in (common.out_console, common.err_console):
        monkeypatch.setattr(console, "_width", 400)
