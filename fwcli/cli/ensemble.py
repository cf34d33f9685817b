"""``fwcli ensemble``: several trained students flown as one policy."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import ShipToOption, out_console, shipped_line


def ensemble(
    members: Annotated[list[str], typer.Argument(help="The policies: shipped names or policy files (e.g. runs/train/RUN/selected.pt), two or more, one encoder and one state; an ensemble joins with its members, each weighing as one. With --split: the one ensemble to split.")],
    out: Annotated[Path, typer.Option(help="Where it is written: OUT.pt and OUT.json (with --split, a folder: OUT/TAG-sSEED/policy.pt per member).")] = Path("runs/ensemble/policy"),
    split: Annotated[bool, typer.Option(help="The reverse: write each member of one ensemble as a policy of its own, in a folder named after the run that trained it, so that fwcli compare --training OUT flies each member as a seed of its recipe.")] = False,
    wind_switch: Annotated[float | None, typer.Option(min=0.0, help="Not a mean: a wind switch of two policies, the first flying in calm air and the second (a wind student, --wind-state) once the autopilot's wind estimate, smoothed over 2 s, passes this speed in m/s, until it falls below 0.7 of it.")] = None,
    ship: Annotated[bool, typer.Option(help="Ship it (as NAME, with its manifest and the members' training curves) into your policy directory or --ship-to.")] = False,
    ship_as: Annotated[str | None, typer.Option(help="The name to ship it as (default: the members' method, then '-ensemble').")] = None,
    ship_to: ShipToOption = None,
) -> None:
    """Average trained students: the policy flies the mean of their action probabilities.

    Seeds and checkpoints of one recipe differ by up to 23 points on a scene; the mean keeps what
    they agree on. The members share the encoder, so a decision costs one latent and one small
    actor per member. Fly it with fwcli evaluate --method dagger --weights OUT.pt."""
    import re

    from fwcli.errors import UserError
    from fwcli.learning.ensemble import build_ensemble, member_logs
    from fwcli.perception.weights import read_manifest

    if split:
        from fwcli.config import check_output_dir
        from fwcli.learning.ensemble import split_ensemble

        if len(members) != 1 or ship or ship_as is not None:
            raise UserError("--split takes one ensemble and writes run folders; it ships nothing")
        check_output_dir(out, "--out")
        folders = split_ensemble(members[0], out)
        out_console.print(f"wrote {len(folders)} members of {members[0]}: {', '.join(str(f) for f in folders)}; "
                          f"fly them as seeds with fwcli compare --training {out}")
        return
    if wind_switch is not None:
        from fwcli.learning.ensemble import build_switch

        if len(members) != 2 or split:
            raise UserError("--wind-switch takes two policies: the calm-air one, then the wind student")
        stem = out.with_name(out.stem) if out.suffix in (".pt", ".json") else out
        pt = build_switch(members[0], members[1], stem, wind_switch)
        out_console.print(f"wrote {pt} (+ .json): {members[0]} in calm air, {members[1]} above {wind_switch:g} m/s "
                          f"of wind; fly it with fwcli evaluate --method dagger --weights {pt}")
        if ship:
            from fwcli.methods.policy import ship_policy

            name = ship_as or "dagger-switch"
            out_console.print(shipped_line(ship_policy(stem, name, None, ship_to), name))
        return
    if ship_as is not None and not re.fullmatch(r"[a-z0-9][a-z0-9.-]*", ship_as):
        raise UserError(f"--ship-as {ship_as!r}: a method name is lowercase letters, digits, '.' and '-'")
    stem = out.with_name(out.stem) if out.suffix in (".pt", ".json") else out
    pt = build_ensemble(members, stem)
    manifest = read_manifest(stem)
    out_console.print(f"wrote {pt} (+ .json): the mean of {manifest['config']['ensemble']} policies; "
                      f"fly it with fwcli evaluate --method {manifest.get('method', 'dagger')} --weights {pt}")
    if ship:
        from fwcli.methods.policy import ship_policy
        from fwcli.report.training_plot import plot_reward_curves

        name = ship_as or f"{manifest.get('method', 'dagger')}-ensemble"
        logs = member_logs(manifest)
        png = plot_reward_curves(logs, stem.with_suffix(".png"), f"{name}: its members' training") if logs else None
        out_console.print(shipped_line(ship_policy(stem, name, png, ship_to), name))
