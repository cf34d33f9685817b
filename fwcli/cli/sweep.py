"""``fwcli sweep``: the same paired episodes for every method at every value of flight conditions."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import (
    WORKERS_HELP,
    AddressOption,
    BackendOption,
    err_console,
    log_line,
    on_interrupt,
    out_console,
)
from fwcli.evaluate.conditions import PARAMETERS
from fwcli.methods.registry import method_names

PARAM_HELP = "; ".join(f"{name}: {p.help}" + (f" ({p.low:g}..{p.high:g} {p.unit})" if not p.choices else
                                               f" ({', '.join(p.choices)})") for name, p in PARAMETERS.items())


def sweep(
    scene: Annotated[str, typer.Option(help="A shipped scene, a scene .toml / mesh path, or a mission .toml (over its own scene).")] = "valley",
    methods: Annotated[str, typer.Option(help=f"Comma-separated methods; any of {', '.join(method_names())}.")] = "mpp",
    param: Annotated[list[str] | None, typer.Option(help=f"NAME=VALUE[,VALUE...], repeatable (a grid over all given). {PARAM_HELP}.")] = None,
    episodes: Annotated[int, typer.Option(help="Episodes at every point, the same ones for every value and method.", min=1)] = 100,
    seed: Annotated[int, typer.Option(help="Seed of the episodes' randomisation.", min=0)] = 0,
    workers: Annotated[int, typer.Option(help=WORKERS_HELP, min=1)] = 1,
    backend: BackendOption = "local",
    address: AddressOption = None,
    depth_source: Annotated[str, typer.Option(help="Depth every method sees: oracle (ray cast), noisy, mono or mono-drawn.")] = "oracle",
    out: Annotated[Path | None, typer.Option(help="Root of the runs and tables (default runs/sweep/SCENE-PARAMS); existing runs are resumed, not redone.")] = None,
) -> None:
    """Success against flight conditions: every method at every value, the same episodes.

    The conditions: wind, turbulence, gusts, airspeed, field of view, depth error, decision
    latency. Writes sweep.csv, sweep.md (success % with Wilson intervals; McNemar against the first
    value) and sweep.png (success against the first parameter). Rerunning the same command
    carries on from the runs it finished."""
    from fwcli.cluster import Backend
    from fwcli.config import check_output_dir, claim_output_dir
    from fwcli.errors import UserError
    from fwcli.evaluate.conditions import parse_assignment
    from fwcli.evaluate.sweep import Sweep, fly_sweep
    from fwcli.methods import plugins
    from fwcli.provenance import command
    from fwcli.report.sweep import sweep_table, write_sweep

    grid: dict[str, list] = {}
    for text in param or []:
        name, values = parse_assignment(text)
        if name in grid:
            raise UserError(f"--param {name} is given twice; list its values in one --param")
        grid[name] = values
    method_list = [plugins.normalise(m.strip()) if plugins.is_reference(m) else m.strip()
                   for m in methods.split(",") if m.strip()]
    if not method_list or len(set(method_list)) < len(method_list):
        raise UserError("--methods needs at least one method, none twice")
    root = out or Path("runs/sweep") / f"{Path(scene).stem}-{'-'.join(grid) or 'none'}"
    check_output_dir(root, "--out")
    s = Sweep(scene, method_list, grid, root, episodes, seed, workers, depth_source, Backend(backend, address))
    with err_console.status("checking the scene, the methods and every point"):
        s.check()
    claim_output_dir(root, "--out")  # once every point is checked: a refused sweep leaves no folder
    on_interrupt(lambda: f"finished runs are kept under {root}; the same command carries on from them: {command()}")
    runs = fly_sweep(s, log=log_line)
    written = write_sweep(s, sweep_table(s, runs))
    out_console.print((root / "sweep.md").read_text())
    out_console.print(f"wrote {', '.join(str(p) for p in written)}")
