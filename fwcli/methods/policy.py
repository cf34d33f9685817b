"""A trained policy as a Method: our IPO/PPO actor-critic, and where shipped policies live.

Every learned policy (ours and the SB3 baselines', ``fwcli.methods.sb3``) loads the same way: a
state dict checked against its manifest, ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import torch

from fwcli.errors import UserError
from fwcli.methods.base import VIEWS, LearnedMethod, frame_view
from fwcli.methods.ipo import ActorCritic, Ensemble
from fwcli.models import ZOO_HINT, ZOO_POLICIES, find_policy, policy_names, user_policy_dir, zoo_dir
from fwcli.perception.weights import beside, load_weights, read_manifest, trim_for_flight


class PolicyMethod(LearnedMethod):
    """Flies a trained actor: the most probable action at each decision (deterministic)."""

    def __init__(self, name: str, model: ActorCritic | Ensemble, encoder, memory: bool = False,
                 geometry: bool = False, wind: bool = False):
        super().__init__(name, encoder, memory, geometry, wind)
        self.model = model.eval()

    def action(self, state: np.ndarray) -> int:
        with torch.no_grad():
            return int(torch.argmax(self.model.pi(torch.from_numpy(state))))


def ship_policy(stem: Path, name: str, curve_png: Path | None = None, to: Path | None = None) -> Path:
    """Copy trained weights and their manifest into ``to`` (default: the user's policy directory,
    ``fwcli.models.user_policy_dir``, never the installed package) as policy ``name``, without
    what only training needs (``trim_for_flight``: the critic, the target networks)."""
    to = to or user_policy_dir()
    to.mkdir(parents=True, exist_ok=True)
    shutil.copy(beside(stem, ".pt"), to / f"{name}.pt")
    manifest = read_manifest(stem)
    (to / f"{name}.json").write_text(json.dumps({**manifest, "weights_file": f"{name}.pt"}, indent=2))
    trim_for_flight(to / name)
    if curve_png is not None and curve_png.is_file():
        shutil.copy(curve_png, to / f"{name}_reward_curve.png")
    return to / f"{name}.pt"


PROVENANCE_KEYS = ("command", "seed", "git_revision", "episodes", "steps", "worlds")
"""What a run's manifest keeps of the policy it flew (``worlds``: what it trained on)."""


def shipped_policies() -> list[str]:
    """Every policy found: the package's, the user's and the zoo's (``fwcli.models.policy_names``)."""
    return sorted(policy_names())



def network(cfg: dict) -> ActorCritic | Ensemble:
    """The untrained network a policy config describes: an ensemble (fwcli ensemble) holds its
    members' actors; one member is one actor-critic."""
    members = [ActorCritic(cfg["state_dim"], cfg["n_actions"], cfg["hidden"], bool(cfg.get("normalize", False)))
               for _ in range(int(cfg.get("ensemble", 1)))]
    return Ensemble(members) if cfg.get("ensemble") else members[0]


def _policy_method(name: str, model: ActorCritic | Ensemble, cfg: dict, encoder) -> PolicyMethod:
    method = PolicyMethod(name, model, encoder, bool(cfg.get("memory", False)), bool(cfg.get("geometry", False)),
                          bool(cfg.get("wind", False)))
    for key in VIEWS:  # trained (or shipped) to read the frame so
        if cfg.get(key):
            setattr(method, key, frame_view(key, setting=cfg[key]))
    return method


def _wind_switch(name: str, stem: Path, manifest: dict):
    """A wind switch (fwcli ensemble --wind-switch): its two policies' networks in one file."""
    from fwcli.methods.wind_switch import SwitchConfig, WindSwitch
    from fwcli.perception.models import policy_encoder

    cfg = manifest["config"]
    models = torch.nn.ModuleDict({role: network(cfg[role]) for role in ("calm", "windy")})
    load_weights(models, stem, manifest)
    encoder = policy_encoder(manifest)  # one encoder: the switch refuses members of two
    calm, windy = (_policy_method(f"{name}:{role}", models[role], cfg[role], encoder) for role in ("calm", "windy"))
    return WindSwitch(name, calm, windy, SwitchConfig(**cfg["switch"]))


def load_policy(name: str, stem: Path | None = None, how: str = "fwcli train ... --ship, or fwcli select RUN --ship"
                ) -> LearnedMethod:
    """The policy ``name`` flies: the shipped one, or the weights at ``stem`` (a training run's).
    ``how`` says how to make one, for the message when none is shipped."""
    from fwcli.perception.models import policy_encoder

    # Episodes run one per worker process, one per core: torch's own intra-op threads would
    # oversubscribe the cores (measured: the 4 ms encoder took ~900 ms a decision with 3 workers).
    torch.set_num_threads(1)
    if stem is not None and not beside(stem, ".json").is_file():
        raise UserError(f"{beside(stem, '.json')}: no policy manifest there")
    stem = stem or find_policy(name)
    if stem is None or not beside(stem, ".json").is_file():
        if name in ZOO_POLICIES and zoo_dir() is None:
            raise UserError(f"policy '{name}' is not in this installation: {ZOO_HINT}")
        have = ", ".join(shipped_policies()) or "none yet"
        raise UserError(f"no trained '{name}' policy is shipped (shipped: {have}); make one with '{how}'")
    manifest = read_manifest(stem)
    cfg = manifest["config"]
    if "switch" in cfg:
        method = _wind_switch(name, stem, manifest)
    elif "sb3" in cfg:
        from fwcli.methods.sb3 import load_sb3_policy

        method = load_sb3_policy(name, stem, manifest, policy_encoder(manifest))
    else:
        model = network(cfg)
        load_weights(model, stem, manifest)
        # The latent must come from the encoder the policy was trained on.
        method = _policy_method(name, model, cfg, policy_encoder(manifest))
    method.provenance = {"weights": str(beside(stem, ".pt")), "weights_sha256": manifest["weights_sha256"],
                         **{k: manifest.get(k) for k in PROVENANCE_KEYS}}
    return method
