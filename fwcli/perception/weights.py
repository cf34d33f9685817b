"""Shipped and trained weights: a state dict plus a JSON manifest that vouches for it.

The manifest records the command, seed, data, git revision, config, metrics and training curve,
and the SHA-256 of the weights file. Loading checks that hash (a tampered or swapped file is
refused), loads with ``torch.load(weights_only=True)`` (no pickled code runs), and loads the
state dict strictly (a file of the wrong shape is refused), each with a one-line message.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import torch

from fwcli.errors import UserError


def beside(stem: Path, ext: str) -> Path:
    """``stem`` + ``ext``. Not with_suffix, which would cut a dotted name ('ppo-ent0.001')."""
    return stem.with_name(stem.name + ext)


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_weights(module: torch.nn.Module, stem: Path, manifest: dict) -> tuple[Path, Path]:
    """Write ``stem.pt`` and ``stem.json``; the manifest gains the weights' hash."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    pt = beside(stem, ".pt")
    torch.save({k: v.detach().cpu() for k, v in module.state_dict().items()}, pt)
    js = beside(stem, ".json")
    js.write_text(json.dumps({**manifest, "weights_file": pt.name, "weights_sha256": sha256(pt)}, indent=2,
                             default=str))
    return pt, js


def same_weights(a: Path, b: Path) -> bool:
    """Whether two weight files hold the same tensors. Their bytes differ even then: torch.save
    names its archive's records after the file."""
    x, y = (torch.load(p, map_location="cpu", weights_only=True) for p in (a, b))
    return x.keys() == y.keys() and all(torch.equal(x[k], y[k]) for k in x)


def read_manifest(stem: Path) -> dict:
    js = beside(stem, ".json")
    if not js.is_file():
        raise UserError(f"{js}: no manifest beside the weights")
    try:
        manifest = json.loads(js.read_text())
    except json.JSONDecodeError as exc:
        raise UserError(f"{js}: manifest is not valid JSON ({exc})") from None
    for key in ("weights_sha256", "config"):
        if key not in manifest:
            raise UserError(f"{js}: manifest lacks '{key}'")
    return manifest


def load_weights(module: torch.nn.Module, stem: Path, manifest: dict | None = None) -> dict:
    """Load ``stem.pt`` into ``module`` after checking it against ``stem.json``."""
    manifest = manifest or read_manifest(stem)
    pt = beside(stem, ".pt")
    if not pt.is_file():
        raise UserError(f"{pt}: no such weights file")
    if sha256(pt) != manifest["weights_sha256"]:
        raise UserError(f"{pt}: SHA-256 does not match its manifest (tampered or swapped); retrain or restore it")
    try:
        state = torch.load(pt, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for a bad file; all mean "unreadable"
        raise UserError(f"{pt}: cannot load weights ({type(exc).__name__}: {exc})") from None
    try:
        module.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()
        detail = " ".join(line.strip() for line in first[:3])
        raise UserError(f"{pt}: weights do not fit the model ({detail[:300]})") from None
    return manifest
