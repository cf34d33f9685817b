"""Where a result came from, for every manifest (run, training, perception): the command, the git
revision, the versions of what computed it, and the hashes of the files it read."""

from __future__ import annotations

import hashlib
import platform
import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path

from fwcli import __version__

_COMMAND: list[str] | None = None


def set_command(argv: list[str]) -> None:
    """Record the command line (the CLI calls this; in-process callers such as tests may too)."""
    global _COMMAND
    _COMMAND = list(argv)


def command() -> str:
    """The fwcli command that is running, as a user would type it."""
    argv = _COMMAND if _COMMAND is not None else ["fwcli", *sys.argv[1:]]
    return " ".join(argv)


def project_root() -> Path:
    """The checkout fwcli runs from."""
    return Path(__file__).resolve().parents[1]


def git_revision() -> str:
    """The checkout's commit, with '-dirty' when tracked files differ from it; 'unknown' outside git."""
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=project_root(), capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=project_root(),
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def file_sha256(path: Path | None) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path and path.is_file() else None


def versions() -> dict[str, str]:
    """Versions of the packages that decide a result; the heavy ones only when already loaded."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"fwcli": __version__, "python": platform.python_version()}
    for dist in ("jsbsim", "numpy", "trimesh", "gymnasium", "python-fcl", "torch", "stable-baselines3",
                 "sb3-contrib"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            pass
    return out


def provenance() -> dict:
    """The keys every manifest starts with."""
    return {"command": command(), "git_revision": git_revision(), "versions": versions(),
            "created_at": datetime.now(UTC).isoformat(timespec="seconds")}
