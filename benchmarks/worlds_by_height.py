"""Success on fresh worlds split by the height they were flown at (``fwcli compare --worlds``).

    python benchmarks/worlds_by_height.py runs/worlds-log [--below 30]

worlds.csv holds no height: each kept open and field world is rebuilt from its seed (with the
run's ``altitudes`` from worlds.json) to read the height above the ground it drew. Prints, per
kind, how many worlds fly below ``--below`` metres (and how many of those over rolling ground),
and each method's successes below and above it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from fwcli.learning.validation_worlds import world_seed
from fwcli.world.stream import stream_world


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("run", type=Path, help="an --out of fwcli compare --worlds")
    parser.add_argument("--below", type=float, default=30.0)
    args = parser.parse_args()
    altitudes = json.loads((args.run / "worlds.json").read_text())["altitudes"]
    rows = pd.read_csv(args.run / "worlds.csv")
    rows = rows[rows.accepted.astype(bool) & rows.kind.isin(["open", "field"])]
    drawn = {(k, n): stream_world(k, world_seed(k, n), altitudes).params
             for k, n in rows[["kind", "world"]].drop_duplicates().itertuples(index=False)}
    low = pd.Series([drawn[k, n]["altitude_agl_m"] < args.below for k, n in zip(rows.kind, rows.world, strict=True)],
                    index=rows.index)
    for kind, g in rows.groupby("kind", sort=False):
        worlds = g.drop_duplicates("world")
        n_low = int(low[worlds.index].sum())
        rolling = sum(drawn[kind, n]["rolling"] for n in worlds.world[low[worlds.index]])
        print(f"{kind}: {len(worlds)} worlds kept, {n_low} below {args.below:g} m ({rolling} of them rolling)")
        print(f"| method | below {args.below:g} m | {args.below:g} m and up |")
        print("|---|---|---|")
        for method, m in g.groupby("method", sort=False):
            wins = m.outcome == "success"
            print(f"| {method} | {int(wins[low[m.index]].sum())} / {int(low[m.index].sum())} "
                  f"| {int(wins[~low[m.index]].sum())} / {int((~low[m.index]).sum())} |")


if __name__ == "__main__":
    main()
