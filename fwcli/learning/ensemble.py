"""Ensembles of trained students: several seeds or checkpoints of one recipe flown as one policy.

The students of one recipe differ by up to 23 points on a scene from one seed or checkpoint to the
next (docs/dagger.md), more than most changes of recipe move them. Averaging their action
probabilities (``fwcli.methods.ipo.MeanPolicy``) is the standard answer to such variance, and
here it is nearly free: the members read one state, so the encoder (the decision's cost) runs
once and only the 0.14 M-parameter actors are repeated.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from fwcli.errors import UserError
from fwcli.learning.request import policy_stem
from fwcli.methods.ipo import ActorCritic, Ensemble
from fwcli.perception.weights import beside, load_weights, read_manifest, save_weights

SAME = ("state_dim", "n_actions", "hidden", "memory", "geometry", "normalize", "wind", "course_view", "geofence")
"""What every member's network and state must share."""
MEMBER_KEYS = ("command", "seed", "git_revision", "episodes", "steps", "selected_checkpoint", "selected_at_episodes")


def build_ensemble(refs: list[str], out: Path) -> Path:
    """Write the ensemble of ``refs`` as ``out.pt`` / ``out.json`` (the members' provenance in
    its manifest); returns the weights' path. Members must read one state with one encoder. An
    ensemble among ``refs`` joins with its members, each weighing as one (a seed added to a
    shipped ensemble is the mean of all the seeds, not of the ensemble and the seed)."""
    from fwcli.provenance import provenance

    if len(refs) < 2:
        raise UserError("an ensemble needs two members or more")
    stems = [policy_stem(r, option="") for r in refs]
    manifests = [read_manifest(s) for s in stems]
    first = manifests[0]
    for ref, m in zip(refs, manifests, strict=True):
        cfg = m["config"]
        if "sb3" in cfg:
            raise UserError(f"{ref}: only our actor-critic students (dagger, ipo, ppo) join an ensemble")
        if any(cfg.get(k) != first["config"].get(k) for k in SAME):
            raise UserError(f"{ref}: another network or state than {refs[0]}'s ({', '.join(SAME)} must agree)")
        if (m.get("encoder") or {}).get("weights_sha256") != (first.get("encoder") or {}).get("weights_sha256"):
            raise UserError(f"{ref}: reads another encoder than {refs[0]}; an ensemble's members share one latent")
    cfg = first["config"]
    members = [member for stem, m in zip(stems, manifests, strict=True) for member in _members(stem, m)]
    inherited = {k: first[k] for k in ("method", "worlds", "kinds", "air", "seen_scenes", "encoder", "reward")
                 if k in first}
    provenances = [p for _, p in members]
    manifest = {
        **provenance(), **inherited,
        "config": {**{k: cfg.get(k) for k in SAME}, "ensemble": len(members)},
        "seed": [p.get("seed") for p in provenances],
        **trained(provenances),
        "members": provenances,
    }
    pt, _ = save_weights(Ensemble([model for model, _ in members]), out, manifest)
    return pt


def build_switch(calm_ref: str, windy_ref: str, out: Path, above_mps: float, below_mps: float | None = None,
                 smoothing_s: float = 2.0) -> Path:
    """Write a wind switch (``fwcli.methods.wind_switch``): ``calm_ref`` flies until the wind
    estimate passes ``above_mps``, ``windy_ref`` above it; both networks in ``out.pt``, their
    manifests' provenance in ``out.json``. Returns the weights' path."""
    import torch

    from fwcli.methods.policy import network
    from fwcli.methods.wind_switch import SwitchConfig
    from fwcli.provenance import provenance

    switch = SwitchConfig(above_mps, round(0.7 * above_mps, 3) if below_mps is None else below_mps, smoothing_s)
    refs = {"calm": calm_ref, "windy": windy_ref}
    stems = {role: policy_stem(ref, option="") for role, ref in refs.items()}
    manifests = {role: read_manifest(stem) for role, stem in stems.items()}
    for role, m in manifests.items():
        if "sb3" in m["config"] or "switch" in m["config"]:
            raise UserError(f"{refs[role]}: only our actor-critic students and their ensembles join a wind switch")
    if len({(m.get("encoder") or {}).get("weights_sha256") for m in manifests.values()}) > 1:
        raise UserError(f"{windy_ref}: reads another encoder than {calm_ref}; a switch's policies share one")
    if not manifests["windy"]["config"].get("wind"):
        raise UserError(f"{windy_ref}: its state has no wind estimate (train it with --wind-state); the switch "
                        "hands it the aircraft only in wind")
    models = torch.nn.ModuleDict({role: network(m["config"]) for role, m in manifests.items()})
    for role, stem in stems.items():
        load_weights(models[role], stem, manifests[role])
    windy = manifests["windy"]
    manifest = {
        **provenance(), **{k: windy[k] for k in ("method", "encoder", "air") if k in windy},
        "config": {"switch": dataclasses.asdict(switch), **{role: m["config"] for role, m in manifests.items()}},
        "seed": [s for m in manifests.values() for s in (m["seed"] if isinstance(m.get("seed"), list)
                                                         else [m.get("seed")])],
        "members": [{"role": role, "ref": refs[role], "weights": str(beside(stems[role], ".pt").resolve()),
                     "weights_sha256": m["weights_sha256"], **{k: m[k] for k in (*MEMBER_KEYS, "members") if k in m}}
                    for role, m in manifests.items()],
    }
    pt, _ = save_weights(models, out, manifest)
    return pt


def split_ensemble(ref: str, out: Path) -> list[Path]:
    """Each member of the ensemble ``ref`` as a policy of its own, in a folder named after the run
    that trained it (``out/TAG-sSEED/policy.pt`` + ``.json``), so that ``fwcli compare --training
    out`` flies every member as a seed of its recipe. Returns the folders. An ensemble keeps only
    its members' actors, so a member's critic is untrained (nothing flies a critic)."""
    from fwcli.provenance import provenance

    stem = policy_stem(ref, option="")
    manifest = read_manifest(stem)
    if not manifest["config"].get("ensemble"):
        raise UserError(f"{ref}: not an ensemble, so it has no members to split")
    inherited = {k: manifest[k] for k in ("method", "worlds", "kinds", "air", "seen_scenes", "encoder", "reward")
                 if k in manifest}
    members = _members(stem, manifest)
    folders: list[Path] = []
    for k, (_, member) in enumerate(members):
        folders.append(out / _run_name(member, k, {f.name for f in folders}))
    for folder in folders:  # a run of that name may be a real one: nothing is written over
        if folder.exists():
            raise UserError(f"{folder} exists; split into another --out")
    for k, ((model, member), folder) in enumerate(zip(members, folders, strict=True)):
        save_weights(model, folder / "policy", {
            **provenance(), **inherited,
            "config": {key: manifest["config"].get(key) for key in SAME},
            **{key: member[key] for key in ("seed", "episodes", "steps") if key in member},
            "trained_as": member,
            "member_of": {"policy": ref, "weights_sha256": manifest["weights_sha256"], "member": k},
        })
    return folders


def _run_name(member: dict, k: int, taken: set[str]) -> str:
    """TAG-sSEED of the run a member came from (its weights' folder, or its command's --out);
    a member of no such run, or a second one from the same run, gets 'member-K' in its tag."""
    found = re.search(r"--out\s+(\S+)", member.get("command") or "")
    for candidate in (Path(member.get("weights", "")).parent.name, Path(found.group(1)).name if found else ""):
        if re.fullmatch(r".+-s\d+", candidate) and candidate not in taken:
            return candidate
    return f"member-{k}-s{member.get('seed', k)}"


def _members(stem: Path, manifest: dict) -> list[tuple[ActorCritic, dict]]:
    """(network, provenance) of the policy at ``stem``: itself, or each member of an ensemble."""
    cfg = manifest["config"]

    def network() -> ActorCritic:
        return ActorCritic(cfg["state_dim"], cfg["n_actions"], cfg["hidden"], bool(cfg.get("normalize", False)))

    if not cfg.get("ensemble"):
        model = network()
        load_weights(model, stem, manifest)
        # The path whole: the member's run log (the curve) is found from wherever the manifest is read.
        return [(model, {"weights": str(beside(stem, ".pt").resolve()), "weights_sha256": manifest["weights_sha256"],
                         **{k: manifest.get(k) for k in MEMBER_KEYS if k in manifest}})]
    ensemble = Ensemble([network() for _ in range(int(cfg["ensemble"]))])
    load_weights(ensemble, stem, manifest)
    # An ensemble keeps only its members' actors: each goes into a fresh network (its critic unused).
    models = [network() for _ in ensemble.pi.members]
    for model, actor in zip(models, ensemble.pi.members, strict=True):
        model.pi = actor
        if model.normalize:  # the critic reads the state through the actor's Standardize, as trained
            model.v[0] = actor[0]
    return list(zip(models, manifest["members"], strict=True))


def trained(manifests: list[dict]) -> dict[str, int]:
    """Episodes and env steps that trained the members, each run counted once (two checkpoints
    of one run share its command and seed: the later one's count includes the earlier's)."""
    runs: dict[tuple, tuple[int, int]] = {}
    for m in manifests:
        key = (m.get("command"), m.get("seed"))
        e, s = int(m.get("episodes") or 0), int(m.get("steps") or 0)
        runs[key] = max(runs.get(key, (0, 0)), (e, s))
    return {"episodes": sum(e for e, _ in runs.values()), "steps": sum(s for _, s in runs.values())}


def member_logs(manifest: dict) -> dict[str, Path]:
    """The training logs of an ensemble's members (a run's log.csv beside or above its weights)."""
    logs = {}
    for i, m in enumerate(manifest.get("members", [])):
        weights = Path(m["weights"])
        for folder in (weights.parent, weights.parent.parent):
            if (folder / "log.csv").is_file():
                logs[f"member {i} (seed {m.get('seed')})"] = folder / "log.csv"
                break
    return logs
