"""``fwcli compare``: the same paired episodes for every method and scene; the paper's Table II."""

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
from fwcli.methods.registry import method_names, trainable_methods

# The paper's Table II: its six learned methods, and the planner.
DEFAULT_METHODS = ",".join([*trainable_methods(), "mpp"])


def compare(
    scenes: Annotated[str, typer.Option(help="Comma-separated scenes: shipped names, scene .toml / mesh paths, or mission .toml files (each flown over its own scene).")] = "city,line-cruising,valley",
    methods: Annotated[str, typer.Option(help=f"Comma-separated methods, the first compared with each other one; any of {', '.join(method_names())} ('fwcli methods' says what each is).")] = DEFAULT_METHODS,
    episodes: Annotated[int, typer.Option(help="Episodes per method and scene, the same ones for every method.", min=1)] = 100,
    seed: Annotated[int, typer.Option(help="Seed of the episodes' randomisation.", min=0)] = 0,
    workers: Annotated[int, typer.Option(help=WORKERS_HELP, min=1)] = 1,
    backend: BackendOption = "local",
    address: AddressOption = None,
    depth_source: Annotated[str, typer.Option(help="Depth every method sees: oracle (ray cast), noisy, mono or mono-drawn.")] = "oracle",
    out: Annotated[Path, typer.Option(help="Root of the runs and tables; existing runs are resumed, not redone.")] = Path("runs/compare"),
    worlds: Annotated[int, typer.Option(help="Also fly this many fresh worlds of each --world-kinds kind from the validation partition (never trained on; kept when the expert flies them), one episode each, every method paired world by world: worlds.md / .csv / .png. With --worlds, --scenes may be empty.", min=0, max=100)] = 0,
    world_kinds: Annotated[str, typer.Option(help="The stream kinds --worlds draws (the hard tier's too: city-hard, line-cruising-hard, valley-hard).")] = "city,line-cruising,valley,open,field",
    world_looks: Annotated[str, typer.Option(help="With --worlds and --depth-source mono or mono-drawn: how each world's RGB frame looks: shipped (its kind's palette) or drawn (a look of its own, drawn from its seed: palette, texture, sun, haze, exposure, sensor noise, blur; no training world's).")] = "shipped",
    world_altitudes: Annotated[str, typer.Option(help="How --worlds' open and field worlds draw their height above the ground, 20-120 m: uniform (as the training stream), or log (log-uniform: low flight as often as high; other worlds than the uniform ones, so give them an --out of their own).")] = "uniform",
    training: Annotated[Path | None, typer.Option(help="Folder of training runs (TAG-sSEED, each with log.csv, or a member from fwcli ensemble --split): reward-curve plots, each run's cost (training.md), and every seed's policy of a compared method flown on the same episodes (spread over seeds); with --worlds, every finished run of a compared method also flies the worlds, labelled with the name its run ships as and its seed ('ipo s1'), and each recipe's spread over seeds is reported.", file_okay=False)] = None,
) -> None:
    """Every method on every scene, the same episodes: the paper's Table II.

    Writes table2.md / .csv (success % with Wilson intervals), paired McNemar tests of the first
    method against the others, smoothness and path-length metrics, and trajectory plots. The
    defaults fly every trainable method's shipped policy (the paper's six and dagger) and the
    planner, 100 episodes each on the three shipped scenes; finished runs are resumed, so
    adding a method or a seed flies only what is new."""
    from fwcli.cli.common import parse_kinds, progress
    from fwcli.cluster import Backend
    from fwcli.config import check_output_dir, claim_output_dir
    from fwcli.errors import UserError
    from fwcli.evaluate.compare import Comparison, fly_methods
    from fwcli.learning.seeds import fly_seeds
    from fwcli.learning.validation_worlds import checked_fliers
    from fwcli.methods import plugins
    from fwcli.provenance import command
    from fwcli.report.compare import training_reports, write_comparison
    from fwcli.world.stream import ALTITUDE_DRAWS

    scene_list = [s.strip() for s in scenes.split(",") if s.strip()]
    method_list = [plugins.normalise(m.strip()) if plugins.is_reference(m) else m.strip()
                   for m in methods.split(",") if m.strip()]
    if (not scene_list and not worlds) or not method_list:
        raise UserError("--methods needs at least one name, and --scenes too unless --worlds is given")
    kinds = parse_kinds(world_kinds)
    if world_altitudes not in ALTITUDE_DRAWS:
        raise UserError(f"--world-altitudes must be one of {', '.join(ALTITUDE_DRAWS)}, got '{world_altitudes}'")
    from fwcli.perception.sources import check_looks

    check_looks(world_looks, depth_source, "--world-looks")
    if worlds and backend != "local":
        raise UserError("--worlds flies in local worker processes; drop --backend, or fly the worlds in a run of their own")
    if training is not None and not (scene_list or worlds):
        raise UserError("--training flies every seed on the --scenes or --worlds; give one of them")
    if len(set(method_list)) < len(method_list) or len(set(scene_list)) < len(scene_list):
        raise UserError("--scenes and --methods must not name the same one twice")
    check_output_dir(out, "--out")
    if worlds:
        from fwcli.learning.validation_worlds import run_settings, settings_conflict

        conflict = settings_conflict(out / "worlds.csv",
                                     run_settings(seed, depth_source, world_altitudes, looks=world_looks))
        if conflict:
            raise UserError(f"{out / 'worlds.csv'} was flown with {conflict}: give another --out, or the same settings")
    c = Comparison(scene_list, method_list, out, episodes, seed, workers, depth_source, Backend(backend, address))
    with err_console.status("checking scenes, missions and methods"):
        c.check()  # everything is refused before anything flies
        seeds = checked_fliers(training, method_list) if worlds and training is not None else []
    claim_output_dir(out, "--out")  # once everything is checked: a refused command leaves no folder
    on_interrupt(lambda: f"finished runs are kept under {out}; the same command carries on from them: {command()}")
    shown = {m: plugins.short(m) if plugins.is_reference(m) else m for m in method_list}  # tables name plug-ins short
    written = []
    if scene_list:
        runs = fly_methods(c, log=log_line)
        seed_runs = None if training is None else fly_seeds(c, training, runs, log=log_line)
        runs = {(shown[m], s): path for (m, s), path in runs.items()}
        written += write_comparison(runs, list(shown.values()), scene_list, out, seed_runs)
        out_console.print((out / "table2.md").read_text())
    if worlds:
        from fwcli.learning.validation_worlds import Flier, fly_worlds, missing
        from fwcli.report.worlds import write_worlds_report

        fliers = [Flier(m, m) for m in method_list] + seeds
        out.mkdir(parents=True, exist_ok=True)
        todo = len(missing(list(kinds), worlds, fliers, out / "worlds.csv"))
        with progress() as bar:
            task = bar.add_task(f"validation worlds ({len(fliers)} policies each)", total=worlds * len(kinds),
                                completed=worlds * len(kinds) - todo)
            frame = fly_worlds(list(kinds), worlds, fliers, seed, out / "worlds.csv", workers, depth_source,
                               on_world=lambda _rows: bar.advance(task), altitudes=world_altitudes,
                               looks=world_looks)
        named = shown | {f.label: f.label for f in seeds}
        frame = frame.assign(method=frame.method.map(named))
        labels = [named[f.label] for f in fliers]
        written += write_worlds_report(frame, labels, out, {f.label: f.weights for f in seeds}, world_altitudes,
                                       world_looks)
        out_console.print((out / "worlds.md").read_text())
    if training is not None:
        written += training_reports(training, out)
    out_console.print(f"wrote {', '.join(str(p) for p in written)}")

