"""``fwcli evaluate``: run a method over a mission's episodes and report."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import (
    WORKERS_HELP,
    AddressOption,
    BackendOption,
    err_console,
    method_help,
    on_interrupt,
    out_console,
    outcome_table,
    progress,
)


def evaluate(
    scene: Annotated[str | None, typer.Option(help="A shipped scene ('fwcli scene list': city, line-cruising, valley, their -hard tier, open) or a scene .toml / mesh path, which flies the NAME-mission.toml beside it unless --mission is given (default: the mission's own scene, else valley).")] = None,
    method: Annotated[str | None, typer.Option(help=method_help())] = None,
    mission: Annotated[Path | None, typer.Option(help="A mission TOML; it flies over the scene its 'scene' key names (default: the scene's own mission).", dir_okay=False)] = None,
    episodes: Annotated[int | None, typer.Option(help="Episodes to run (default: the mission's, 100); with --resume, a larger count extends the run.", min=1)] = None,
    seed: Annotated[int | None, typer.Option(help="Seed of the episodes' randomisation (default 0).", min=0)] = None,
    workers: Annotated[int, typer.Option(help=WORKERS_HELP, min=1)] = 1,
    backend: BackendOption = "local",
    address: AddressOption = None,
    out: Annotated[Path | None, typer.Option(help="Run directory (default: runs/SCENE-METHOD-sSEED).")] = None,
    resume: Annotated[Path | None, typer.Option(help="Finish a killed run in this directory; its manifest decides everything else.", file_okay=False)] = None,
    method_config: Annotated[Path | None, typer.Option(help="TOML of method parameters (e.g. the planner's).", dir_okay=False)] = None,
    weights: Annotated[Path | None, typer.Option(help="A learned method's policy file to fly instead of the shipped one (e.g. runs/train/ipo-s1/policy.pt).", dir_okay=False)] = None,
    depth_source: Annotated[str | None, typer.Option(help="Depth the method sees: oracle (ray cast, the default), noisy (error model), mono (our network on the RGB frame, trained under our looks) or mono-drawn (one trained under drawn looks, for scenes that look unlike ours).")] = None,
    runtime: Annotated[str | None, typer.Option(help="A learned policy runs on torch (the default) or exported to ONNX on onnxruntime: onnx, onnx-int8 (exported once into runs/onnx/; pip install -e \".\\[deploy]\").")] = None,
    policy_endpoint: Annotated[str | None, typer.Option(help="Fly the policy a policy server answers at this address (fwcli serve; e.g. tcp://127.0.0.1:5555) instead of --method: hardware-in-the-loop.")] = None,
    policy_timeout_ms: Annotated[int, typer.Option(help="With --policy-endpoint: how long to wait for an answer before the episode ends as sim_error.", min=1)] = 2000,
    set_: Annotated[list[str] | None, typer.Option("--set", help="A flight condition NAME=VALUE over the mission, repeatable, e.g. wind.speed_mps=8 or latency_ms=100 ('fwcli sweep --help' lists them).")] = None,
) -> None:
    """Fly a method through a mission's episodes; write episodes.csv, trajectories, summary.md and plots."""
    from fwcli.cluster import Backend
    from fwcli.config import check_output_dir
    from fwcli.errors import UserError
    from fwcli.evaluate.conditions import parse_settings
    from fwcli.evaluate.rundir import RunDir
    from fwcli.evaluate.runner import check_resume, default_run_dir, plan_run, run_evaluation
    from fwcli.methods.registry import default_method, method_options

    where = Backend(backend, address)
    if resume is not None:
        given = {"--scene": scene, "--method": method, "--mission": mission, "--seed": seed, "--out": out,
                 "--method-config": method_config, "--weights": weights, "--depth-source": depth_source,
                 "--set": set_, "--runtime": runtime, "--policy-endpoint": policy_endpoint}
        clash = [flag for flag, value in given.items() if value is not None]
        if clash:
            raise UserError(f"--resume takes the run's own settings from its manifest; drop {', '.join(clash)} "
                            "(only --episodes, to extend the run, --workers and --backend may change)")
        run_dir, config = resume, None
        check_output_dir(run_dir, "run directory")
    else:
        options = method_options(method_config)
        if policy_endpoint is not None:
            if method not in (None, "remote") or weights is not None or runtime not in (None, "torch"):
                raise UserError("--policy-endpoint flies the server's policy: drop --method, --weights and --runtime")
            method, options = "remote", {"endpoint": policy_endpoint, "timeout_ms": policy_timeout_ms}
        if weights is not None:
            options["weights"] = str(weights.resolve())
        if out is not None:
            check_output_dir(out, "run directory")
        conditions = parse_settings(set_)
        config, the_scene = plan_run(scene, str(mission) if mission else None, method or default_method(),
                                     episodes, seed or 0, options, depth_source or "oracle", conditions,
                                     runtime or "torch")
        run_dir = out or default_run_dir(config, the_scene)
    run = RunDir(run_dir)
    if resume is not None:
        check_resume(run, episodes)  # before the bar: no '4/2' or '0/?' drawn above the error
    if resume is None or run.manifest_path.is_file():
        run.claim()  # before the bar: a directory another fwcli writes is refused in one line
    # The report's modules (matplotlib: half a second) load after the flights, unless a resumed
    # run's finished episodes are read first.
    if resume is not None and run.header() is not None:
        from fwcli.report.build import read_run

        kept = read_run(run_dir)[1].outcome
    else:
        kept = ()
    counts = {"done": len(kept), "success": sum(o == "success" for o in kept)}
    on_interrupt(lambda: f"kept {len(run.done())} finished episodes in {run_dir}; "
                         f"finish them with: fwcli evaluate --resume {run_dir}")
    t0 = time.perf_counter()
    with progress() as bar:
        if config is not None:
            total = config.episodes
        elif run.manifest_path.is_file():
            total = episodes or run.read_manifest()["config"]["episodes"]
        else:
            total = None
        task = bar.add_task("episodes", total=total, completed=counts["done"])

        def on_episode(row: dict) -> None:
            counts["done"] += 1
            counts["success"] += row["outcome"] == "success"
            per_min = counts["done"] / max(time.perf_counter() - t0, 1e-9) * 60
            bar.update(task, advance=1, description=(
                f"episodes (success {counts['success']}/{counts['done']}, {per_min:.1f}/min)"))

        flown = run_evaluation(config, run_dir, workers=workers, resume=resume is not None, on_episode=on_episode,
                               extend_to=episodes if resume else None, backend=where)
    from fwcli.report.build import build_run_report, read_run
    from fwcli.report.tables import run_label

    paths = build_run_report(flown.path)
    manifest, df = read_run(flown.path)
    out_console.print(outcome_table(df, f"{run_label(manifest)} on {manifest['scene']['name']} ({len(df)} episodes)"))
    out_console.print(f"run directory: {flown.path} ({', '.join(p.name for p in paths)})")
    err_console.print(f"[dim]{time.perf_counter() - t0:.1f} s[/]")
