"""``fwcli select``: choose a training run's checkpoint on validation worlds, optionally ship it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import ShipToOption, out_console, progress, shipped_line


def select(
    run: Annotated[Path, typer.Argument(help="A training run directory (runs/train/TAG-sSEED).", file_okay=False)],
    episodes: Annotated[int, typer.Option(help="Episodes per validation world and checkpoint (of a kind beyond the paper's three: fresh worlds of it, one episode each, at most 25).", min=1)] = 30,
    kinds: Annotated[str, typer.Option(help="The kinds to choose on, comma-separated: the paper's three (default) and any of the stream's (open, field, city-hard, line-cruising-hard, valley-hard).")] = "city,line-cruising,valley",
    every: Annotated[int, typer.Option(help="Fly the snapshots at multiples of this many episodes (a multiple of 500), and the final policy: fewer candidates for a long run.")] = 500,
    workers: Annotated[int, typer.Option(help="Worker processes (the same episodes for any number).", min=1)] = 1,
    worlds: Annotated[Path, typer.Option(help="Where the validation worlds are generated (once).", file_okay=False)] = Path("runs/validation"),
    set_: Annotated[list[str] | None, typer.Option("--set", help="A flight condition NAME=VALUE over the validation worlds of the paper's three kinds, repeatable (as evaluate's --set, e.g. wind.speed_mps=8): to choose a student trained in wind in wind.")] = None,
    depth_source: Annotated[str | None, typer.Option(help="The depth the candidates read (oracle, noisy, mono, mono-drawn); default: what the run trained on.")] = None,
    looks: Annotated[str | None, typer.Option(help="With an RGB depth source: shipped looks, or drawn (each validation world a look of its own, from its seed); default: the run's.")] = None,
    ship: Annotated[bool, typer.Option(help="Ship the selected policy (as NAME, with its manifest) into your policy directory or --ship-to.")] = False,
    ship_as: Annotated[str | None, typer.Option(help="The name to ship it as (default: the run's method or variant, e.g. dagger-memory).")] = None,
    ship_to: ShipToOption = None,
) -> None:
    """Choose a training run's checkpoint on validation worlds.

    Flies the run's snapshots (every 500 episodes, or those at multiples of --every) and final
    policy on worlds of the three kinds made with the validation seed (4), never the shipped
    scenes, and with --kinds on fresh validation worlds of the stream's other kinds (never a kind
    the run held out of training); the most successful is written as selected.pt / .json with
    the table in selection.md."""
    import re

    from fwcli.errors import UserError
    from fwcli.evaluate.conditions import parse_settings
    from fwcli.learning.runs import held_out_kinds, method_of, run_method, run_recipe
    from fwcli.learning.select import KINDS, candidates, select_checkpoint
    from fwcli.learning.validation_worlds import SELECTION_PER_KIND
    from fwcli.learning.worlds import TRAINABLE_KINDS
    from fwcli.perception.sources import check_depth_source, check_looks
    from fwcli.world.stream import HELD_OUT_KINDS

    if not run.is_dir():
        raise UserError(f"{run}: no such training run")
    chosen_kinds = tuple(dict.fromkeys(k.strip() for k in kinds.split(",") if k.strip()))
    held = [k for k in chosen_kinds if k in HELD_OUT_KINDS]
    if held:
        raise UserError(f"--kinds: {', '.join(held)} held out of checkpoint choice by rule (they measure kinds "
                        f"a policy never met); choose among {', '.join(TRAINABLE_KINDS)}")
    unknown = [k for k in chosen_kinds if k not in TRAINABLE_KINDS]
    if not chosen_kinds or unknown:
        raise UserError(f"--kinds: {', '.join(unknown) or 'none given'} not among {', '.join(TRAINABLE_KINDS)}")
    if episodes > SELECTION_PER_KIND and any(k not in KINDS for k in chosen_kinds):
        raise UserError(f"--episodes {episodes}: a kind beyond {', '.join(KINDS)} has {SELECTION_PER_KIND} "
                        "validation worlds to choose on")
    if ship_as is not None and not re.fullmatch(r"[a-z0-9][a-z0-9.-]*", ship_as):
        raise UserError(f"--ship-as {ship_as!r}: a method name is lowercase letters, digits, '.' and '-'")
    conditions = parse_settings(set_)
    if conditions and any(k not in KINDS for k in chosen_kinds):
        raise UserError(f"--set applies over the validation worlds of {', '.join(KINDS)}; drop the other --kinds")
    recipe = run_recipe(run)
    depth_source = depth_source or recipe.get("depth_source", "oracle")
    looks = looks or recipe.get("looks", "shipped")
    check_depth_source(depth_source)
    check_looks(looks, depth_source)
    tag = run.name.rpartition("-s")[0] or run.name
    base = run_method(run)
    held_out = [k for k in chosen_kinds if k in held_out_kinds(run)]
    if held_out:
        raise UserError(f"--kinds: {run.name} held {', '.join(held_out)} out of training, so that its worlds test a kind "
                        "it never saw; choose on kinds it trained on (--kinds KIND,...)")
    n = len(candidates(run, every)) * len(chosen_kinds) * episodes
    with progress() as bar:
        task = bar.add_task(f"validating {run.name}", total=n)
        table = select_checkpoint(run, base, episodes, worlds, workers, on_episode=lambda _row: bar.advance(task),
                                  kinds=chosen_kinds, every=every, conditions=conditions,
                                  depth_source=depth_source, looks=looks)
    out_console.print((run / "selection.md").read_text())
    chosen = table[table.selected].iloc[0]
    out_console.print(f"selected {chosen.checkpoint}: wrote {run / 'selected.pt'}, {run / 'selected.json'}")
    if ship:
        from fwcli.methods.policy import ship_policy

        name = ship_as or method_of(tag)
        out_console.print(shipped_line(ship_policy(run / "selected", name, run / "reward_curve.png", ship_to), name))
