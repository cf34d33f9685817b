"""``fwcli scene``: list, show and build scenes."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from fwcli.cli.common import err_console, out_console

app = typer.Typer(help="List, show, (re)build, survey and import scenes.", no_args_is_help=True)


@app.command("list")
def list_scenes() -> None:
    """List the shipped scenes with their size and flight paths."""
    from rich.table import Table

    from fwcli.world.mission import parse_mission, resolve_mission
    from fwcli.world.scene import shipped_scene_names, shipped_scene_outline

    table = Table()
    table.add_column("scene", no_wrap=True)  # the name is what a user types
    for column in ("triangles", "size (m)", "altitude (m)", "flight paths"):
        table.add_column(column)
    for name in shipped_scene_names():
        lo, hi, triangles = shipped_scene_outline(name)
        # Read, not checked: the geometry checks build each scene's collision and ray-cast sets
        # (most of the time a list took); a flight checks its mission when it loads it.
        mission = parse_mission(resolve_mission(name))
        size = " x ".join(f"{b - a:.0f}" for a, b in zip(lo[:2], hi[:2], strict=True))
        table.add_row(name, f"{triangles:,}", size, f"{mission.altitude_m:g}",
                      _path_names([p.name for p in mission.paths]))
    out_console.print(table)


def _path_names(names: list[str]) -> str:
    """All names, or for many the count and the first and last (the open field has 24)."""
    return ", ".join(names) if len(names) <= 4 else f"{len(names)}: {names[0]} ... {names[-1]}"


@app.command("show")
def show(
    scene: Annotated[str, typer.Argument(help="A shipped scene's name, or a scene .toml / mesh path.")],
    mission: Annotated[str | None, typer.Option(help="Mission file (default: the scene's own).")] = None,
    path: Annotated[str | None, typer.Option(help="Flight path for the depth preview (default: the first).")] = None,
    out: Annotated[Path, typer.Option(help="Directory for the PNGs.")] = Path("runs/scene"),
) -> None:
    """Write a top-down map with the flight paths and a depth preview from a path's start."""
    from fwcli.errors import UserError
    from fwcli.report.scene_plot import plot_depth, plot_scene_map
    from fwcli.world.camera import CameraConfig, DepthCamera
    from fwcli.world.mission import load_mission, own_mission
    from fwcli.world.raycast import heightmap
    from fwcli.world.scene import load_scene

    the_scene = load_scene(scene)
    the_mission, _ = load_mission(mission or own_mission(the_scene), the_scene)
    names = [p.name for p in the_mission.paths]
    if path is not None and path not in names:
        raise UserError(f"no flight path '{path}' in {the_scene.name} (paths: {', '.join(names)})")
    fp = the_mission.path(path or names[0])
    out.mkdir(parents=True, exist_ok=True)
    with err_console.status("casting the map"):
        z, extent = heightmap(the_scene)
    map_png = plot_scene_map(z, extent, the_mission, out / f"{the_scene.name}_map.png", the_scene.name)
    config = CameraConfig()
    altitude = the_mission.altitude_of(fp)
    depth = DepthCamera(the_scene.mesh, config).render((*fp.start_xy, altitude), heading_rad=math.radians(fp.heading_deg))
    depth_png = plot_depth(depth, config.max_range_m, out / f"{the_scene.name}_{fp.name}_depth.png",
                           f"{the_scene.name} / {fp.name}: from the start, {altitude:g} m")
    out_console.print(f"wrote {map_png} and {depth_png}")


@app.command("build")
def build(
    kind: Annotated[str, typer.Argument(help="Scene kind: city, line-cruising, valley, open, the hard tier's city-hard, line-cruising-hard, valley-hard, or field (a stream kind only).")],
    seed: Annotated[int, typer.Option(help="Generator seed; 0 makes the shipped scene.", min=0)] = 0,
    stream: Annotated[bool, typer.Option(help="The training stream's world of this kind and seed: parameters and mission drawn (always so for field, terrain, clutter and the held-out kinds).")] = False,
    difficulty: Annotated[float | None, typer.Option(help="City, line-cruising or valley at this difficulty, 0 (the shipped tier) to 1 (the hard tier); docs/scenes.md says what it changes.")] = None,
    altitudes: Annotated[str, typer.Option(help="With --stream, open and field: the height drawn uniform or log-uniform in 20-120 m, as fwcli train --altitudes.")] = "uniform",
    out: Annotated[Path | None, typer.Option(
        help="Root for scenes/ and missions/ (default: this checkout, i.e. regenerate in place).")] = None,
) -> None:
    """(Re)generate a scene and its mission from the seeded generator."""
    from fwcli.errors import UserError
    from fwcli.provenance import project_root
    from fwcli.world.build import build as build_scene
    from fwcli.world.stream import ALL_KINDS, ALTITUDE_DRAWS, DRAWN_ONLY_KINDS, build_stream_world

    stream = stream or kind in DRAWN_ONLY_KINDS
    if stream and kind not in ALL_KINDS:
        raise UserError(f"unknown stream kind '{kind}' (choose from {', '.join(ALL_KINDS)})")
    root = out or project_root()
    if altitudes not in ALTITUDE_DRAWS:
        raise UserError(f"--altitudes must be one of {', '.join(ALTITUDE_DRAWS)}, got '{altitudes}'")
    if altitudes != "uniform" and not stream:
        raise UserError("--altitudes draws a stream world's height: add --stream")
    if difficulty is not None and stream:
        raise UserError("--difficulty makes a scene of a fixed tier; the stream draws its own parameters")
    if stream and out is None:
        root = Path("runs/stream")  # a stream world never overwrites the shipped scenes
    with err_console.status(f"generating {kind} (seed {seed})"):
        if stream:
            built = build_stream_world(kind, seed, root / "scenes", root / "missions", altitudes)
        else:
            built = build_scene(kind, seed, root / "scenes", root / "missions", difficulty)
    out_console.print(f"{built.name}: wrote {built.mesh}, {built.scene_toml}, {built.mission_toml}")
    out_console.print(f"geometry sha256 {built.sha256}")


@app.command("survey")
def survey(
    kinds: Annotated[str, typer.Option(help="Comma-separated stream kinds (the hard tier's too: city-hard, line-cruising-hard, valley-hard).")] = "city,line-cruising,valley,open,field",
    worlds: Annotated[int, typer.Option(help="Worlds of each kind.", min=1)] = 300,
    workers: Annotated[int, typer.Option(help="Worker processes (the rows are the same for any number).", min=1)] = 1,
    by: Annotated[str | None, typer.Option(help="Also break the rates down by quartiles of one drawn parameter of the kinds that draw it (e.g. groups_per_km2, the clutter's density; altitude_agl_m).")] = None,
    out: Annotated[Path, typer.Option(help="Directory for survey.csv and survey.md.", file_okay=False)] = Path("runs/survey"),
) -> None:
    """Draw training-stream worlds and fly the expert in them: how many the stream rejects (the
    expert's first episode fails, or the mission's geometry does), and the expert's success on
    a second episode of each world it keeps."""
    import pandas as pd

    from fwcli.cli.common import parse_kinds, progress
    from fwcli.config import claim_output_dir
    from fwcli.errors import UserError
    from fwcli.learning.worlds import survey_stream
    from fwcli.report.survey import survey_by, survey_table

    chosen = parse_kinds(kinds)
    if by is not None:
        from fwcli.world.stream import stream_world

        drawn = sorted({k for kind in chosen for k in stream_world(kind, 1).params})
        if by not in drawn:
            raise UserError(f"--by {by}: not drawn by {', '.join(chosen)} (they draw {', '.join(drawn)})")
    claim_output_dir(out, "survey directory")
    with progress() as bar:
        task = bar.add_task("surveying the stream", total=worlds * len(chosen))
        rows = survey_stream(chosen, worlds, workers, on_world=lambda _r: bar.advance(task))
    out.mkdir(parents=True, exist_ok=True)
    frame = pd.DataFrame(rows)
    frame.to_csv(out / "survey.csv", index=False)
    text = survey_table(frame)
    if by is not None:
        text += "\n" + survey_by(frame, by)
    (out / "survey.md").write_text(text)
    out_console.print(text)
    out_console.print(f"wrote {out / 'survey.csv'} and {out / 'survey.md'}")


@app.command("import")
def import_(
    dem: Annotated[Path, typer.Option(help="A DEM GeoTIFF (any raster rasterio reads), geographic or projected CRS.", dir_okay=False)],
    name: Annotated[str, typer.Option(help="Scene name: NAME.glb, NAME.toml and NAME-mission.toml are written.")],
    buildings: Annotated[Path | None, typer.Option(help="Building footprints: OSM .osm / .osm.pbf or .geojson (height, else building:levels x 3 m, else --default-height).", dir_okay=False)] = None,
    center: Annotated[str | None, typer.Option(help="Window centre LAT,LON (degrees), with --size.")] = None,
    size: Annotated[str | None, typer.Option(help="Window size WxH in metres (east-west x north-south), e.g. 2000x1200.")] = None,
    bbox: Annotated[str | None, typer.Option(help="Window W,S,E,N in degrees (instead of --center/--size; default: the whole raster).")] = None,
    resolution: Annotated[float | None, typer.Option(help="Grid spacing in metres (default: the raster's own, at least 1 m).")] = None,
    default_height: Annotated[float, typer.Option(help="Height of a building OSM gives no height or levels for, metres.", min=1.0)] = 10.0,
    agl: Annotated[float, typer.Option(help="The mission skeleton's flight altitude above the start's ground, metres.", min=5.0)] = 60.0,
    out: Annotated[Path, typer.Option(help="Directory to write into.", file_okay=False)] = Path("runs/imported"),
    overwrite: Annotated[bool, typer.Option(help="Replace an earlier import of the same --name in --out.")] = False,
) -> None:
    """Make a scene of a real place: terrain from a DEM, buildings from OSM, and a mission to edit."""
    from fwcli.errors import UserError
    from fwcli.world.mission import load_mission
    from fwcli.world.terrain import Window, import_scene

    def numbers(text: str, n: int, what: str, sep: str = ",") -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.lower().split(sep))
        except ValueError:
            values = ()
        if len(values) != n or not all(math.isfinite(v) for v in values):
            raise UserError(f"{what} '{text}': give {n} numbers separated by '{sep}'")
        return values

    if bbox is not None and (center is not None or size is not None):
        raise UserError("give either --bbox or --center with --size, not both")
    window = Window(center=numbers(center, 2, "--center") if center else None,
                    size_m=numbers(size, 2, "--size", "x") if size else None,
                    bbox=numbers(bbox, 4, "--bbox") if bbox else None)
    if window.size_m is not None and window.center is None:
        raise UserError("--size needs --center LAT,LON")
    if not dem.is_file():
        raise UserError(f"{dem}: no such file")
    if buildings is not None and not buildings.is_file():
        raise UserError(f"{buildings}: no such file")
    with err_console.status(f"importing {dem.name}"):
        done = import_scene(dem, name, out, window, resolution, buildings, default_height, agl, overwrite)
    for line in done.report:
        err_console.print(f"[dim]{escape(line)}[/]")
    out_console.print(f"{name}: wrote {done.mesh}, {done.scene_toml}, {done.mission_toml}")
    try:
        mission, _ = load_mission(done.mission_toml)
    except UserError as exc:
        raise UserError(f"the mission skeleton needs editing: {exc}") from None
    out_console.print(f"it flies at altitude_m = {mission.altitude_m:g} in the scene frame (z from the window's "
                      f"lowest ground): {agl:g} m above the start's ground")
    out_console.print(f"fly it: fwcli evaluate --mission {done.mission_toml} --method mpp")
