"""Choosing the checkpoint to ship on validation worlds (DESIGN.md's training protocol).

A training run's snapshots (every 500 episodes) and its final policy are flown on worlds of the
three kinds made with the validation seed (never trained on, and not the shipped scenes); the one
with the most successes is the run's selected policy. Ties go to the later checkpoint.

Asked for other kinds of the stream too (open, field, the hard tier's), each flies that many
fresh validation worlds of the kind, one episode each (a stream world is one path), from seeds
that ``fwcli compare --worlds`` never flies (``validation_worlds``, pool 'select'); a world the
expert does not fly is left out for every checkpoint alike.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from fwcli.errors import UserError
from fwcli.evaluate.metrics import wilson_interval
from fwcli.learning.runs import SNAPSHOT_EVERY_EPISODES
from fwcli.learning.worlds import VALIDATION_SEED
from fwcli.perception.weights import beside, read_manifest, same_weights, sha256
from fwcli.world.build import build, scene_name
from fwcli.world.generators import SCENE_KINDS

KINDS = SCENE_KINDS
"""The kinds a checkpoint is chosen on unless asked for others."""


@dataclass(frozen=True)
class Candidate:
    label: str  # "ep1500" or "final"
    stem: Path
    episodes: int


def candidates(run: Path, every: int = SNAPSHOT_EVERY_EPISODES) -> list[Candidate]:
    """The run's snapshots at multiples of ``every`` episodes in training order, then its final
    policy. A long run chooses among fewer candidates this way: the more are flown, the more the
    best of them owes its place to the validation episodes' luck."""
    if every < 1 or every % SNAPSHOT_EVERY_EPISODES:
        raise UserError(f"--every {every}: snapshots are taken every {SNAPSHOT_EVERY_EPISODES} episodes; "
                        "give a multiple of it")
    if not (run / "policy.json").is_file():
        raise UserError(f"{run}: no finished training run here (no policy.json)")
    found = []
    for js in (run / "snapshots").glob("policy-ep*.json"):
        m = re.fullmatch(r"policy-ep(\d+)", js.stem)
        if m and int(m.group(1)) % every == 0:
            found.append(Candidate(f"ep{m.group(1)}", js.with_suffix(""), int(m.group(1))))
    final = read_manifest(run / "policy")
    # The last snapshot is often the final policy itself (saved by the same update): fly it once.
    found = [c for c in found if not same_weights(beside(c.stem, ".pt"), run / "policy.pt")]
    return sorted(found, key=lambda c: c.episodes) + [Candidate("final", run / "policy", int(final.get("episodes", 0)))]


def validation_worlds(root: Path, seed: int = VALIDATION_SEED,
                      kinds: tuple[str, ...] = KINDS) -> list[tuple[str, Path, Path]]:
    """(kind, scene TOML, mission TOML) of the validation worlds of the paper's ``kinds``,
    generated once under ``root``."""
    worlds = []
    for kind in (k for k in KINDS if k in kinds):
        name = scene_name(kind, seed)
        scene_toml, mission_toml = root / "scenes" / f"{name}.toml", root / "missions" / f"{name}.toml"
        if not (scene_toml.is_file() and mission_toml.is_file()):
            built = build(kind, seed, root / "scenes", root / "missions")
            scene_toml, mission_toml = built.scene_toml, built.mission_toml
        worlds.append((kind, scene_toml, mission_toml))
    return worlds


def select_checkpoint(run: Path, method: str, episodes: int, worlds_root: Path, workers: int = 1,
                      seed: int = VALIDATION_SEED, on_episode: Callable[[dict], None] | None = None,
                      kinds: tuple[str, ...] = KINDS, every: int = SNAPSHOT_EVERY_EPISODES,
                      conditions: dict | None = None, depth_source: str = "oracle",
                      looks: str = "shipped") -> pd.DataFrame:
    """Fly every candidate on the validation worlds of ``kinds`` (``episodes`` episodes on the
    paper kinds' world each, ``episodes`` worlds of each other kind); writes selection.csv / .md
    and selected.pt / .json in ``run``; returns the table (one row per candidate).
    ``conditions``: flight conditions over the paper kinds' worlds (``fwcli.evaluate.conditions``,
    e.g. a wind for a student trained in wind). ``depth_source`` and ``looks``: the depth the
    candidates read and how the RGB frames look (drawn: each world a look of its own, from its
    seed), as a student trained on estimated depth trained on them."""
    from fwcli.evaluate import conditions as cond
    from fwcli.evaluate.runner import RunConfig, run_evaluation

    conditions = conditions or {}
    if conditions and any(k not in KINDS for k in kinds):
        raise ValueError(f"conditions apply over the validation worlds of {', '.join(KINDS)} only")
    # A look is drawn from each world's seed, as a training stream's are (and compare's, from other seeds).
    flown_in = {**conditions, **({"look": seed} if looks == "drawn" else {})}
    where = f"-{cond.label(flown_in)}" if flown_in else ""
    where += "" if depth_source == "oracle" else f"-{depth_source}"

    rows = []
    worlds = validation_worlds(worlds_root, seed, kinds)
    cands = candidates(run, every)
    # Named by the weights too: a run extended after a selection has a new "final".
    tags = [sha256(beside(c.stem, ".pt"))[:8] for c in cands]
    streamed = _fly_stream_kinds(run, method, cands, tags, [k for k in kinds if k not in KINDS], episodes,
                                 workers, on_episode, depth_source, looks)
    for cand, tag in zip(cands, tags, strict=True):
        row = {"checkpoint": cand.label, "training_episodes": cand.episodes}
        counted = 0
        for kind, scene_toml, mission_toml in worlds:
            out = run / "selection" / f"{cand.label}-{tag}-{kind}{where}"
            config = RunConfig(scene=str(scene_toml), mission=str(mission_toml), method=method, episodes=episodes,
                               seed=0, method_options={"weights": str(cand.stem.resolve())}, conditions=flown_in,
                               depth_source=depth_source)
            done = (out / "manifest.json").is_file()
            # A selection asked again with more episodes extends the runs it flew before; with
            # fewer, it counts their first episodes (the same episodes as a fresh run's).
            grown = done and episodes > json.loads((out / "manifest.json").read_text())["config"]["episodes"]
            flown = run_evaluation(config, out, workers=workers, resume=done, on_episode=on_episode,
                                   extend_to=episodes if grown else None)
            df = pd.read_csv(flown.episodes_csv)
            row[kind] = int((df[df.episode < episodes].outcome == "success").sum())
            counted += episodes
        for kind, flown_here in streamed.items():
            mine = flown_here[flown_here.method == f"{cand.label}-{tag}"]
            row[kind] = int((mine.outcome == "success").sum())
            counted += len(mine)
        row["successes"] = sum(row[k] for k in kinds)
        row["episodes"] = counted
        rows.append(row)
    table = pd.DataFrame(rows)
    best = table.iloc[::-1]["successes"].idxmax()  # the later checkpoint wins a tie
    table["selected"] = table.index == best
    table.to_csv(run / "selection.csv", index=False)
    kept = {k: len(f) // len(cands) for k, f in streamed.items()}
    _write_markdown(table, run / "selection.md", episodes, seed, kinds, kept, conditions, depth_source, looks)
    chosen = cands[best]
    final = read_manifest(run / "policy")
    shutil.copy(beside(chosen.stem, ".pt"), run / "selected.pt")
    selected = {**final, "weights_file": "selected.pt", "weights_sha256": sha256(run / "selected.pt"),
                "selected_checkpoint": chosen.label, "selected_at_episodes": chosen.episodes,
                "validation": {"worlds_seed": seed, "episodes_per_world": episodes, "kinds": list(kinds),
                               **({"conditions": conditions} if conditions else {}),
                               **({"depth_source": depth_source} if depth_source != "oracle" else {}),
                               **({"looks": looks} if looks != "shipped" else {}),
                               "snapshots_every": every,
                               **({"stream_worlds_kept": kept} if kept else {}),
                               "successes": {r["checkpoint"]: int(r["successes"]) for r in rows}}}
    (run / "selected.json").write_text(json.dumps(selected, indent=2, default=str))
    return table


def _fly_stream_kinds(run: Path, method: str, cands: list[Candidate], tags: list[str], kinds: list[str],
                      count: int, workers: int, on_episode: Callable[[dict], None] | None,
                      depth_source: str = "oracle", looks: str = "shipped") -> dict[str, pd.DataFrame]:
    """Every candidate on ``count`` validation worlds of each of ``kinds`` (pool 'select', one
    episode each, resumed from selection/worlds[-SOURCE].csv); the kept worlds' rows by kind."""
    from fwcli.learning.validation_worlds import Flier, fly_worlds

    if not kinds:
        return {}
    fliers = [Flier(f"{c.label}-{t}", method, str(c.stem.resolve())) for c, t in zip(cands, tags, strict=True)]
    (run / "selection").mkdir(exist_ok=True)
    name = "worlds" + ("" if depth_source == "oracle" else f"-{depth_source}") + ("-drawn" if looks == "drawn" else "")
    rows = fly_worlds(kinds, count, fliers, 0, run / "selection" / f"{name}.csv", workers, depth_source,
                      pool="select", looks=looks,
                      on_world=None if on_episode is None else lambda got: [on_episode(r) for r in got])
    rows = rows[rows.accepted.astype(bool)]
    return {k: rows[rows.kind == k] for k in kinds}


def _write_markdown(table: pd.DataFrame, path: Path, episodes: int, seed: int, kinds: tuple[str, ...],
                    kept: dict[str, int], conditions: dict, depth_source: str = "oracle",
                    looks: str = "shipped") -> None:
    from fwcli.evaluate import conditions as cond

    streams = "".join(f"; {k}: {n} of {episodes} fresh validation worlds kept, one episode each"
                      for k, n in kept.items())
    air = f", flown with {cond.label(conditions)}" if conditions else ""
    if depth_source != "oracle":
        air += f", on --depth-source {depth_source}" + (" in drawn looks" if looks == "drawn" else "")
    lines = [f"# Checkpoint selection: {episodes} episodes on each validation world (seed {seed}){air}{streams}", "",
             "| checkpoint | training episodes | " + " | ".join(kinds) + " | all: success % [95% CI] | selected |",
             "|---" * (len(kinds) + 4) + "|"]
    for _, r in table.iterrows():
        lo, hi = wilson_interval(int(r["successes"]), int(r["episodes"]))
        cells = " | ".join(str(int(r[k])) for k in kinds)
        lines.append(f"| {r['checkpoint']} | {r['training_episodes']} | {cells} | "
                     f"{100 * r['successes'] / r['episodes']:.1f} [{100 * lo:.1f}, {100 * hi:.1f}] | "
                     f"{'yes' if r['selected'] else ''} |")
    path.write_text("\n".join(lines) + "\n")
