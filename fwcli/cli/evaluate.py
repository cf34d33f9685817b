"""``fwcli evaluate``: run a method over a mission's episodes and report."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import err_console, method_help, out_console, progress


def evaluate(
    scene: Annotated[str, typer.Option(help="A shipped scene (city, line-cruising, valley) or a scene .toml / mesh path.")] = "valley",
    method: Annotated[str | None, typer.Option(help=method_help())] = None,
    mission: Annotated[Path | None, typer.Option(help="A mission TOML (default: the scene's own).", dir_okay=False)] = None,
    episodes: Annotated[int | None, typer.Option(help="Episodes to run (default: the mission's, 100).", min=1)] = None,
    seed: Annotated[int, typer.Option(help="Seed of the episodes' randomisation.", min=0)] = 0,
    workers: Annotated[int, typer.Option(help="Worker processes (episodes are the same for any number).", min=1)] = 1,
    out: Annotated[Path | None, typer.Option(help="Run directory (default: runs/SCENE-METHOD-sSEED).")] = None,
    resume: Annotated[Path | None, typer.Option(help="Finish a killed run in this directory; its manifest decides the rest.", file_okay=False)] = None,
    method_config: Annotated[Path | None, typer.Option(help="TOML of method parameters (e.g. the planner's).", dir_okay=False)] = None,
    weights: Annotated[Path | None, typer.Option(help="A learned method's policy file to fly instead of the shipped one (e.g. runs/train/ipo-s1/policy.pt).", dir_okay=False)] = None,
    depth_source: Annotated[str, typer.Option(help="Depth the method sees: oracle (ray cast), noisy (error model) or mono (our network on the RGB frame).")] = "oracle",
) -> None:
    """Fly a method through a mission's episodes; write episodes.csv, trajectories, summary.md and plots."""
    from fwcli.evaluate.runner import RunConfig, load_world, run_evaluation
    from fwcli.methods.registry import default_method, make_method, method_options
    from fwcli.report.build import build_run_report, read_run
    from fwcli.report.tables import fmt_rate, summarize

    method = method or default_method()
    if resume is not None:
        run_dir = resume
        config = None
    else:
        options = method_options(method_config)
        if weights is not None:
            options["weights"] = str(weights.resolve())
        make_method(method, options=options)  # refuse bad names and parameters before any work
        from fwcli.perception.sources import check_depth_source

        check_depth_source(depth_source)
        config = RunConfig(scene=scene, mission=str(mission) if mission else None, method=method,
                           episodes=1, seed=seed, method_options=options, depth_source=depth_source)
        _, the_mission = load_world(config)
        config = RunConfig(scene=scene, mission=config.mission, method=method,
                           episodes=episodes or the_mission.episodes, seed=seed, method_options=options,
                           depth_source=depth_source)
        suffix = "" if depth_source == "oracle" else f"-{depth_source}"
        run_dir = out or Path("runs") / f"{Path(scene).stem}-{method}{suffix}-s{seed}"
    from fwcli.evaluate.rundir import RunDir

    RunDir(run_dir).check()
    counts = {"done": 0, "success": 0}
    t0 = time.perf_counter()
    with progress() as bar:
        task = bar.add_task("episodes", total=None, status="")

        def on_episode(row: dict) -> None:
            counts["done"] += 1
            counts["success"] += row["outcome"] == "success"
            per_min = counts["done"] / max(time.perf_counter() - t0, 1e-9) * 60
            bar.update(task, advance=1, description=(
                f"episodes (success {counts['success']}/{counts['done']}, {per_min:.1f}/min)"))

        if config is not None:
            bar.update(task, total=config.episodes)
        else:
            manifest = RunDir(run_dir).read_manifest() if (run_dir / "manifest.json").is_file() else None
            if manifest is not None:
                done = len(RunDir(run_dir).done())
                bar.update(task, total=manifest["config"]["episodes"], completed=done)
        run = run_evaluation(config, run_dir, workers=workers, resume=resume is not None, on_episode=on_episode)
    paths = build_run_report(run.path)
    manifest, df = read_run(run.path)
    table = summarize(df)
    from rich.table import Table

    t = Table(title=f"{manifest['config']['method']} on {manifest['scene']['name']} ({len(df)} episodes)")
    for col in ("path", "success % [95% CI]", "collision", "timeout", "out_of_bounds", "sim_error"):
        t.add_column(col)
    for r in table.itertuples():
        t.add_row(r.path, fmt_rate(r.successes, r.episodes), str(r.collision), str(r.timeout),
                  str(r.out_of_bounds), str(r.sim_error))
    out_console.print(t)
    out_console.print(f"run directory: {run.path} ({', '.join(p.name for p in paths)})")
    err_console.print(f"[dim]{time.perf_counter() - t0:.1f} s[/]")
