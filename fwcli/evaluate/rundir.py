"""The run directory: episodes.csv written row by row, trajectories, decisions, manifest.

A row of episodes.csv is the commit mark of an episode: its trajectory and decisions are written
first, then the row, flushed and synced. A run killed at any point keeps every finished episode
and ``--resume`` runs only the rest. When the run completes, episodes.csv is rewritten sorted by
episode, so it is the same file whatever the number of workers and the order they finished in.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import pandas as pd

from fwcli.config import check_output_dir, claim_output_dir
from fwcli.errors import UserError
from fwcli.evaluate.episode import EpisodeRecord

EPISODES_CSV = "episodes.csv"
MANIFEST = "manifest.json"


def refuse_repeats(csv_path: Path, episodes: pd.Series) -> None:
    """An episode index recorded twice means two runs wrote one file: counting it twice would
    be a wrong result, so it is refused, naming the first."""
    repeated = episodes[episodes.duplicated()]
    if len(repeated):
        raise UserError(f"{csv_path}: episode {int(repeated.iloc[0])} is recorded more than once "
                        f"({repeated.nunique()} indices repeated): two runs wrote this file; fly it again "
                        "into a new --out")


class RunDir:
    def __init__(self, path: Path):
        self.path = path
        self.episodes_csv = path / EPISODES_CSV
        self.manifest_path = path / MANIFEST
        self.trajectories = path / "trajectories"
        self.decisions = path / "decisions"

    def check(self) -> None:
        """Refuse a path that cannot become a run directory, before any work is done."""
        check_output_dir(self.path, "run directory")

    def claim(self) -> None:
        """Make the directory this process's to write (``claim_output_dir``): one writer a run."""
        claim_output_dir(self.path, "run directory")

    def create(self) -> None:
        self.trajectories.mkdir(parents=True, exist_ok=True)
        self.decisions.mkdir(parents=True, exist_ok=True)

    # -- manifest -----------------------------------------------------------------------------

    def write_manifest(self, manifest: dict) -> None:
        tmp = self.manifest_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True, default=str))
        os.replace(tmp, self.manifest_path)

    def read_manifest(self) -> dict:
        return json.loads(self.manifest_path.read_text())

    # -- episodes -----------------------------------------------------------------------------

    def _repair(self) -> None:
        """Drop a partial last line left by a kill in the middle of a write."""
        if not self.episodes_csv.exists():
            return
        data = self.episodes_csv.read_bytes()
        if data and not data.endswith(b"\n"):
            self.episodes_csv.write_bytes(data[: data.rfind(b"\n") + 1])

    def done(self) -> set[int]:
        """Episode indices already recorded."""
        self._repair()
        if not self.episodes_csv.exists() or self.episodes_csv.stat().st_size == 0:
            return set()
        episodes = pd.read_csv(self.episodes_csv, usecols=["episode"])["episode"].astype(int)
        refuse_repeats(self.episodes_csv, episodes)
        return set(episodes)

    def header(self) -> list[str] | None:
        if not self.episodes_csv.exists() or self.episodes_csv.stat().st_size == 0:
            return None
        with self.episodes_csv.open() as fh:
            return next(csv.reader(fh))

    def append(self, record: EpisodeRecord) -> None:
        stem = f"ep{record.row['episode']:05d}"
        record.trajectory.to_csv(self.trajectories / f"{stem}.csv", index=False)
        record.decisions.to_csv(self.decisions / f"{stem}.csv", index=False)
        header = self.header()
        columns = header or list(record.row)
        if header is not None and set(record.row) != set(header):
            raise RuntimeError(f"episode columns changed within a run: {sorted(set(record.row) ^ set(header))}")
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        if header is None:
            writer.writerow(columns)
        writer.writerow([record.row[c] for c in columns])
        # One write of whole lines, then fsync: the row is either there or not.
        fd = os.open(self.episodes_csv, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, buf.getvalue().encode())
            os.fsync(fd)
        finally:
            os.close(fd)

    def finalize(self) -> pd.DataFrame:
        """Rewrite episodes.csv sorted by episode (atomically) and return it."""
        self._repair()
        with self.episodes_csv.open() as fh:
            rows = list(csv.reader(fh))
        header, body = rows[0], rows[1:]
        index = header.index("episode")
        body.sort(key=lambda r: int(r[index]))
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(body)
        tmp = self.episodes_csv.with_suffix(".tmp")
        tmp.write_text(buf.getvalue())
        os.replace(tmp, self.episodes_csv)
        return pd.read_csv(self.episodes_csv)
