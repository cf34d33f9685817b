"""A trained policy as a Method: depth -> encoder latent -> most probable action -> waypoint.

Our IPO/PPO actor-critics and the SB3 baselines' policy networks load the same way: a state dict
checked against its manifest, ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from fwcli.errors import UserError
from fwcli.mdp import Command, EpisodeSpec, Observation, action_to_waypoint, policy_state
from fwcli.methods.ipo import ActorCritic
from fwcli.methods.registry import LEARNED
from fwcli.perception.weights import MODELS_DIR, beside, load_weights, read_manifest
from fwcli.world.mission import Mission

POLICY_DIR = MODELS_DIR / "policies"


class PolicyMethod:
    """Flies a trained actor: the most probable action at each decision (deterministic)."""

    decision_period_s: float | None = None
    stat_names: tuple[str, ...] = ()

    def __init__(self, name: str, model: ActorCritic, encoder):
        self.name = name
        self.model = model.eval()
        self.encoder = encoder
        self.provenance: dict = {}
        """Which weights fly (path, hash, the command and seed that trained them), for manifests."""

    def reset(self, mission: Mission, spec: EpisodeSpec) -> None:
        self._waypoint = None
        self._distance = mission.waypoint_distance_m

    def act(self, obs: Observation) -> Command:
        state = policy_state(self.encoder(obs.depth), obs)
        self._waypoint = action_to_waypoint(self.action(state), obs, self._waypoint, self._distance)
        return self._waypoint

    def action(self, state: np.ndarray) -> int:
        with torch.no_grad():
            return int(torch.argmax(self.model.pi(torch.from_numpy(state))))

    def episode_stats(self) -> dict[str, float]:
        return {}


class BaselinePolicy(PolicyMethod):
    """An SB3 baseline's policy network, deterministic; DDPG's continuous yaw change is mapped
    to the nearest yaw action, as in training."""

    def __init__(self, name: str, algorithm: str, policy, encoder):
        from fwcli.learning.baselines import yaw_to_action

        super().__init__(name, policy, encoder)
        self._to_action = (lambda a: yaw_to_action(float(a[0]))) if algorithm == "ddpg" else int

    def action(self, state: np.ndarray) -> int:
        action, _ = self.model.predict(state, deterministic=True)
        return self._to_action(action)


def ship_policy(stem: Path, name: str, curve_png: Path | None = None) -> Path:
    """Copy trained weights and their manifest into the package as policy ``name``."""
    import json
    import shutil

    POLICY_DIR.mkdir(parents=True, exist_ok=True)
    shutil.copy(beside(stem, ".pt"), POLICY_DIR / f"{name}.pt")
    manifest = read_manifest(stem)
    (POLICY_DIR / f"{name}.json").write_text(json.dumps({**manifest, "weights_file": f"{name}.pt"}, indent=2))
    if curve_png is not None and curve_png.is_file():
        shutil.copy(curve_png, POLICY_DIR / f"{name}_reward_curve.png")
    return POLICY_DIR / f"{name}.pt"


def shipped_policies() -> list[str]:
    return sorted(p.stem for p in POLICY_DIR.glob("*.json")) if POLICY_DIR.is_dir() else []


def load_policy(name: str, stem: Path | None = None) -> PolicyMethod:
    from fwcli.perception.models import load_encoder

    # Episodes run one per worker process, one per core: torch's own intra-op threads would
    # oversubscribe the cores (measured: the 4 ms encoder took ~900 ms a decision with 3 workers).
    torch.set_num_threads(1)
    if stem is not None and not beside(stem, ".json").is_file():
        raise UserError(f"{beside(stem, '.json')}: no policy manifest there")
    stem = stem or POLICY_DIR / name
    if not beside(stem, ".json").is_file():
        have = ", ".join(shipped_policies()) or "none yet"
        how = (f"fwcli train --method {name} --ship" if name in LEARNED
               else "fwcli train ... --ship, or fwcli select RUN --ship")
        raise UserError(f"no trained '{name}' policy is shipped (shipped: {have}); make one with '{how}'")
    manifest = read_manifest(stem)
    cfg = manifest["config"]
    if "sb3" in cfg:
        from fwcli.learning.baselines import load_baseline

        method = BaselinePolicy(name, cfg["sb3"], load_baseline(cfg["sb3"], stem, manifest), load_encoder())
    else:
        model = ActorCritic(cfg["state_dim"], cfg["n_actions"], cfg["hidden"])
        # The latent must come from the encoder the policy was trained on.
        load_weights(model, stem, manifest)
        method = PolicyMethod(name, model, load_encoder())
    method.provenance = {"weights": str(beside(stem, ".pt")), "weights_sha256": manifest["weights_sha256"],
                         **{k: manifest.get(k) for k in ("command", "seed", "git_revision", "episodes", "steps")}}
    return method

