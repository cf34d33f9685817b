"""``fwcli methods``: every method --method takes, what it is, and how a shipped policy was made."""

from __future__ import annotations

from fwcli.cli.common import out_console


def methods() -> None:
    """List every method and shipped policy.

    For each: its name, kind and what it is, and for a trained policy the command and seed that
    made it (from its manifest)."""
    from rich.table import Table

    from fwcli.methods.registry import default_method, entries, policy_manifest, portable
    from fwcli.models import ZOO_HINT, ZOO_POLICIES, policy_names, zoo_dir

    t = Table(title="methods (--method NAME)")
    for col in ("name", "kind", "what it is", "trained by", "seed"):
        # What a method is stays readable beside a long training command (an ensemble's names
        # every member's weights).
        t.add_column(col, overflow="fold", min_width=24 if col == "what it is" else None)
    where = policy_names()
    for e in entries():
        m = policy_manifest(e.name) if e.kind == "learned" else None
        if e.kind != "learned":
            trained, seed = "-", "-"
        elif m is None:
            trained, seed = f"not shipped (fwcli train --method {e.name} --ship)", "-"
        else:
            seeds = m.get("seed", "?")
            trained = portable(m["command"]) if m.get("command") else "unknown"
            seed = ", ".join(map(str, seeds)) if isinstance(seeds, list) else str(seeds)
        label = f"{e.name} (default)" if e.name == default_method() else e.name
        if where.get(e.name, "package") != "package":
            label += f" ({where[e.name]})"  # the user's own, or the zoo's
        t.add_row(label, e.kind, e.help, trained, seed)
    out_console.print(t)
    if zoo_dir() is None:
        out_console.print(f"{len(ZOO_POLICIES)} more policies (superseded students and ablations) are not listed: "
                          f"{ZOO_HINT}.")
