"""Training run directories: their names (TAG-sSEED, the tag naming the method and its variant),
and the one routine every trainer (ours and the SB3 baselines) writes them with: log.csv row by
row, a checkpoint through a rename, policy snapshots every 500 episodes, the final policy."""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

if TYPE_CHECKING:
    import torch

PPO_DEFAULT_ENTROPY = 0.01
SNAPSHOT_EVERY_EPISODES = 500
"""Policies are also saved every this many episodes (snapshots/policy-epN), so a checkpoint can
be chosen on validation worlds after training."""
LATE_EPISODES = 500
"""Training success is reported over the last this many episodes of a run."""


def run_tag(method: str, entropy: float | None = None, distance_only: bool = False, memory: bool = False,
            finetuned: bool = False, imitation: str = "none", hard_labels: bool = False,
            geometry: bool = False, distilled: bool = False, aimed: bool = False, int8: bool = False,
            wind: bool = False, course_view: bool = False, geofence: bool = False) -> str:
    """'ipo', 'ppo-ent0.001', 'ipo-distonly', 'dagger-memory', 'ipo-ft-imexpert', ...: the run
    directory's name before '-sSEED' ('-ft': started from another policy; '-hard': dagger on
    the expert's actions alone, not soft targets; '-aim': on labels aimed at the target;
    '-distill': dagger taught by a trained policy; '-int8': with the int8 consistency term;
    '-wind': with the wind estimate in its state; '-cv': reading the course view; '-gf': with the
    geofence drawn in)."""
    return (method + ("-ft" if finetuned else "") + (f"-ent{entropy:g}" if entropy is not None else "")
            + ("-distonly" if distance_only else "") + ("-memory" if memory else "")
            + ("-geometry" if geometry else "") + ("-wind" if wind else "") + ("-cv" if course_view else "")
            + ("-gf" if geofence else "")
            + ("-hard" if hard_labels else "")
            + ("-aim" if aimed else "")
            + ("-distill" if distilled else "") + ("-int8" if int8 else "")
            + (f"-im{imitation}" if imitation != "none" else ""))


def method_of(tag: str) -> str:
    """The method name a run of this tag ships as: the method itself, or the variant's tag
    (PPO at its default entropy weight ships as 'ppo')."""
    return tag.replace(f"-ent{PPO_DEFAULT_ENTROPY:g}", "") if tag.startswith("ppo-") else tag


def training_runs(folder: Path) -> list[tuple[str, int, Path]]:
    """(tag, seed, run directory) of every run in ``folder`` with a log or a policy, sorted (a
    member split from an ensemble, ``fwcli ensemble --split``, has its policy but not its log)."""
    runs = []
    for run_dir in sorted(folder.glob("*-s*")):
        tag, _, seed = run_dir.name.rpartition("-s")
        if seed.isdigit() and ((run_dir / "log.csv").is_file() or (run_dir / "policy.json").is_file()):
            runs.append((tag, int(seed), run_dir))
    return runs


def run_method(run: Path) -> str:
    """The method a training run trained: its final manifest's ``method``, else the first word of
    its directory's name (``TAG-sSEED``, the default of ``fwcli train``)."""
    from fwcli.perception.weights import read_manifest

    method = read_manifest(run / "policy").get("method") if (run / "policy.json").is_file() else None
    return method or (run.name.rpartition("-s")[0] or run.name).split("-")[0]


def run_recipe(run: Path) -> dict:
    """A training run's options as it started with them (its recipe.json; empty when it has none)."""
    recipe = run / RECIPE_FILE
    return json.loads(recipe.read_text()) if recipe.is_file() else {}


def held_out_kinds(run: Path) -> tuple[str, ...]:
    """The stream kinds a training run held out of training (``fwcli train --without-kinds``),
    from its recipe (known from its start, before any policy is written)."""
    return tuple(run_recipe(run).get("without_kinds") or ())


def finished_runs(folder: Path) -> list[tuple[str, int, Path]]:
    """The training runs in ``folder`` that have written their final policy."""
    return [r for r in training_runs(folder) if (r[2] / "policy.json").is_file()]


def run_cost(run_dir: Path) -> dict:
    """A finished run's size and cost (from its policy manifest) and the policy it is flown as:
    the checkpoint `fwcli select` chose, or the final one when none was chosen."""
    m = json.loads((run_dir / "policy.json").read_text())
    flies = "final (no selection)"
    if (run_dir / "selection.csv").is_file():
        with (run_dir / "selection.csv").open(newline="") as fh:
            flies = next(r["checkpoint"] for r in csv.DictReader(fh) if r["selected"] == "True")
    episodes, steps, wall_s = int(m["episodes"]), int(m["steps"]), float(m["wall_s"])
    return {"episodes": episodes, "env_steps": steps, "wall_s": round(wall_s),
            "s_per_1000_episodes": round(1000 * wall_s / episodes), "steps_per_s": round(steps / wall_s),
            "late_success_pct": round(100 * late_success(read_log(run_dir)), 1), "flies": flies}


def read_log(run_dir: Path) -> list[dict]:
    with (run_dir / "log.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def late_success(rows: list[dict]) -> float:
    """Success of the sampled flight on the training worlds over the log's last LATE_EPISODES
    episodes, in whole rows (IPO logs per update, the baselines every 20 episodes), so every
    method is measured over about the same span."""
    last = [r for r in rows if int(r["episodes"]) > int(rows[-1]["episodes"]) - LATE_EPISODES]
    return sum(int(r["successes"]) for r in last) / max(sum(int(r["batch_episodes"]) for r in last), 1)


def training_progress(run_dir: Path) -> dict:
    """Where a training run stands, finished or not, from its log: episodes, env steps, training
    time (the log's ``wall_s``: time spent in updates and rollouts), steps a second, late success."""
    from fwcli.errors import UserError

    rows = read_log(run_dir)
    if not rows:
        raise UserError(f"{run_dir}: its log.csv has no rows yet")
    last = rows[-1]
    wall_s = float(last["wall_s"])
    return {"episodes": int(last["episodes"]), "env_steps": int(last["steps"]), "wall_s": round(wall_s),
            "steps_per_s": round(int(last["steps"]) / wall_s, 1) if wall_s > 0 else None,
            "late_success_pct": round(100 * late_success(rows), 1),
            "finished": (run_dir / "policy.json").is_file()}


def snapshot_due(episodes_before: int, episodes_now: int) -> int | None:
    """The snapshot mark crossed by this update, if any."""
    k = episodes_now // SNAPSHOT_EVERY_EPISODES
    return k * SNAPSHOT_EVERY_EPISODES if k > episodes_before // SNAPSHOT_EVERY_EPISODES else None


def write_atomic(path: Path, write: Callable[[BinaryIO], None]) -> None:
    """Write a checkpoint through a temporary file and a rename: a kill mid-write leaves the
    previous checkpoint whole instead of a truncated one that cannot resume."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        with tmp.open("wb") as fh:
            write(fh)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def trim_log(log_path: Path, column: str, last: float) -> list[dict]:
    """Keep the log's rows up to the checkpoint's (``column`` <= ``last``) and return them. A kill
    between a row and its checkpoint leaves one row the checkpoint does not have; resuming
    would log that update twice."""
    if not log_path.is_file():
        return []
    with log_path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        fields, rows = reader.fieldnames, list(reader)
    kept = [r for r in rows if float(r[column]) <= last]
    if len(kept) < len(rows):
        with log_path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=fields)
            writer.writeheader()
            writer.writerows(kept)
    return kept


SNAPSHOT_KEYS = ("encoder", "worlds", "seed", "command", "git_revision")
"""What a snapshot's manifest keeps of its run's."""


RECIPE_FILE = "recipe.json"


def check_recipe(run: Path, recipe: dict) -> None:
    """Refuse to resume ``run`` with options that fly other episodes or train otherwise than
    those it started with (kept in its recipe.json, written here when a run starts); the
    budget, the encoder's runtime and where the envs run may change. A run older than the file
    gets one now, from the command that resumes it."""
    from fwcli.errors import UserError

    path = run / RECIPE_FILE
    recipe = json.loads(json.dumps(recipe))  # as the file would give it back
    if path.is_file():
        started = json.loads(path.read_text())
        changed = [k for k in sorted(set(started) | set(recipe)) if started.get(k) != recipe.get(k)]
        if changed:
            def flag(name: str, value) -> str:
                name = name.replace("_", "-")
                if isinstance(value, bool):
                    return f"--{name}" if value else f"--no-{name}"
                return f"--{name} {'(default)' if value is None else value}"

            def flags(r: dict) -> str:
                return " ".join(flag(k, r.get(k)) for k in changed)
            raise UserError(f"{run} was started with {flags(started)}; this command asks for {flags(recipe)}: "
                            "give the same to resume it, or another --out")
        return
    run.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(recipe, indent=1) + "\n")


class TrainingRun:
    """One training run's directory, as every trainer writes it.

    ``resume(column, value)`` trims the log to the checkpoint's row; ``log`` appends a row and
    flushes; ``checkpoint`` writes through a rename; ``snapshot`` saves the policy when a
    500-episode mark was crossed; ``finish`` writes the final policy with the training curve.
    """

    def __init__(self, out: Path, fields: list[str], checkpoint_name: str, manifest: dict | None = None):
        self.out = out
        self.fields = fields
        # A snapshot flies as its run's policy would: with the same encoder, and saying where it trained.
        self.snapshot_keys = {k: v for k, v in (manifest or {}).items() if k in SNAPSHOT_KEYS}
        self.log_path = out / "log.csv"
        self.checkpoint_path = out / checkpoint_name
        out.mkdir(parents=True, exist_ok=True)

    def resume(self, column: str, last: float) -> list[dict]:
        """The log's rows up to the checkpoint's (``column`` <= ``last``); later ones are dropped."""
        return trim_log(self.log_path, column, last)

    def log(self, row: dict) -> None:
        new = not self.log_path.is_file()
        with self.log_path.open("a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=self.fields)
            if new:
                writer.writeheader()
            writer.writerow(row)

    def checkpoint(self, write: Callable[[BinaryIO], None], path: Path | None = None) -> None:
        write_atomic(path or self.checkpoint_path, write)

    def snapshot(self, module: torch.nn.Module, episodes_before: int, episodes_now: int, policy_config: dict,
                 steps: int) -> None:
        from fwcli.perception.weights import save_weights

        mark = snapshot_due(episodes_before, episodes_now)
        if mark is not None:
            save_weights(module, self.out / "snapshots" / f"policy-ep{mark}",
                         {**self.snapshot_keys, "config": policy_config, "episodes": episodes_now, "steps": steps})

    def finish(self, module: torch.nn.Module, manifest: dict) -> Path:
        """Write policy.pt / .json: ``manifest`` plus the training curve from the log."""
        import pandas as pd

        from fwcli.perception.weights import save_weights

        curve = pd.read_csv(self.log_path)[["episodes", "steps", "success_rate", "mean_return"]].to_dict("list")
        pt, _ = save_weights(module, self.out / "policy", {**manifest, "curve": curve})
        return pt
