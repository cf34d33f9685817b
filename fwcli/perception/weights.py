"""Shipped and trained weights: a state dict plus a JSON manifest that vouches for it.

The manifest records the command, seed, data, git revision, config, metrics and training curve,
and the SHA-256 of the weights file. Loading checks that hash (a tampered or swapped file is
refused), loads with ``torch.load(weights_only=True)`` (no pickled code runs), and loads the
state dict strictly (a file of the wrong shape is refused), each with a one-line message. Weights
trimmed for flight (``trim_for_flight``: a shipped policy without its critic and target networks)
may lack exactly the parameters their manifest says were dropped, and nothing else.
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


FLIGHT_ONLY_DROPS = ("v.", "mlp_extractor.value_net.", "value_net.", "q_net_target.", "actor_target.", "critic.",
                     "critic_target.")
"""Prefixes of the parameters a policy learns with but never flies with: our actor-critic's critic
(``v``), the SB3 baselines' value networks and their target networks (DQN's, DDPG's) and DDPG's
critic. A shipped policy's weights go without them (half of most baselines' file)."""


def trim_for_flight(stem: Path) -> dict:
    """Drop ``FLIGHT_ONLY_DROPS`` from ``stem.pt`` in place; the manifest gains what was dropped
    (``trimmed``: the prefixes, the parameter count and the untrimmed file's hash) and the new
    hash. Returns the manifest; weights with nothing to drop are left as they are."""
    manifest = read_manifest(stem)
    pt = beside(stem, ".pt")
    state = torch.load(pt, map_location="cpu", weights_only=True)
    dropped = {k for k in state if k.startswith(FLIGHT_ONLY_DROPS)}
    if not dropped:
        return manifest
    prefixes = sorted({p for p in FLIGHT_ONLY_DROPS for k in dropped if k.startswith(p)})
    before = sha256(pt)
    torch.save({k: v for k, v in state.items() if k not in dropped}, pt)
    trimmed = {"dropped": prefixes, "parameters": int(sum(state[k].numel() for k in dropped)), "from_sha256": before}
    manifest = {**manifest, "weights_sha256": sha256(pt), "trimmed": trimmed}
    beside(stem, ".json").write_text(json.dumps(manifest, indent=2, default=str))
    return manifest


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
    dropped = tuple(manifest.get("trimmed", {}).get("dropped", ()))
    try:
        if dropped:  # trimmed for flight: exactly those parameters may be missing (left as initialised)
            missing, unexpected = module.load_state_dict(state, strict=False)
            wrong = unexpected + [k for k in missing if not k.startswith(dropped)]
            if wrong:
                raise RuntimeError(f"unexpected or missing keys: {', '.join(wrong[:5])}")
        else:
            module.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()
        detail = " ".join(line.strip() for line in first[:3])
        raise UserError(f"{pt}: weights do not fit the model ({detail[:300]})") from None
    return manifest
