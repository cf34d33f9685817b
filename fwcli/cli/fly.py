"""``fwcli fly``: fly the X8 along waypoints with no obstacles."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import err_console, out_console, progress
from fwcli.errors import UserError


def fly(
    waypoints: Annotated[
        str | None, typer.Option(help="Waypoints as 'x,y;x,y;...' in metres (x east, y north).")
    ] = None,
    plan: Annotated[
        Path | None,
        typer.Option(help="A TOML flight plan instead of --waypoints (see docs/flight.md).",
                     dir_okay=False),
    ] = None,
    altitude: Annotated[float | None, typer.Option(help="Altitude to hold, m (default 100, or the plan's).")] = None,
    airspeed: Annotated[float | None, typer.Option(help="Airspeed to hold, m/s (default 30, or the plan's).")] = None,
    start: Annotated[str, typer.Option(help="Start point 'x,y', m.")] = "0,0",
    out: Annotated[Path, typer.Option(help="Directory for trajectory.csv and flight.png.")] = Path("runs/fly"),
) -> None:
    """Fly the X8 through waypoints in empty sky; write trajectory.csv and a plot."""
    from dataclasses import replace

    from fwcli.config import FlightPlan, load_flight_plan, parse_waypoints
    from fwcli.flight.route import fly_route
    from fwcli.report.flight_plot import plot_flight

    if (waypoints is None) == (plan is None):
        raise UserError("give exactly one of --waypoints or --plan")
    if plan is not None:
        flight_plan = load_flight_plan(plan)
        overrides = {k: v for k, v in (("altitude_m", altitude), ("airspeed_mps", airspeed)) if v is not None}
        flight_plan = replace(flight_plan, **overrides)
    else:
        (start_xy,) = parse_waypoints(start)
        flight_plan = FlightPlan(
            waypoints=parse_waypoints(waypoints),
            start_xy=start_xy,
            altitude_m=100.0 if altitude is None else altitude,
            airspeed_mps=30.0 if airspeed is None else airspeed,
        )
    out.mkdir(parents=True, exist_ok=True)
    limit = int(flight_plan.time_limit_s)
    with progress() as bar:
        task = bar.add_task("flying (sim s)", total=limit)
        result = fly_route(flight_plan, on_progress=lambda t: bar.update(task, completed=min(t, limit)))
        bar.update(task, completed=limit if result.completed else bar.tasks[0].completed)
    csv_path = out / "trajectory.csv"
    result.trajectory.to_csv(csv_path, index=False, float_format="%.4f")
    png_path = plot_flight(result.trajectory, flight_plan.waypoints, out / "flight.png",
                           flight_plan.capture_radius_m)
    traj = result.trajectory
    status = "all waypoints reached" if result.completed else "time limit reached before the last waypoint"
    if not result.completed:
        err_console.print(f"[yellow]warning:[/] {status}")
    out_console.print(
        f"{status}: {traj.t_s.iloc[-1]:.1f} s, closest approach per waypoint "
        + ", ".join(f"{d:.1f}" for d in result.closest_m)
        + f" m; max |bank| {traj.bank_deg.abs().max():.1f} deg"
    )
    out_console.print(f"wrote {csv_path} and {png_path}")
