"""``fwcli train``'s work: a method's trainer on the training worlds, with its manifest."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from fwcli.learning.request import TrainRequest, policy_stem, teacher_config, training_encoder
from fwcli.learning.worlds import TRAIN_SEEDS, stream_kinds
from fwcli.perception.weights import beside, read_manifest
from fwcli.world.generators import SCENE_KINDS

if TYPE_CHECKING:
    from torch import nn

Trainer = Callable[["Training"], Path]


def load_teacher(ref: str, stem: Path) -> tuple[nn.Module, bool, bool, dict]:
    """A distillation teacher at ``stem``: its actor (one actor-critic, an ensemble or a wind
    switch's two), whether its state has memory and geometry, and its record for the manifest."""
    from fwcli.methods.policy import load_policy

    manifest = read_manifest(stem)
    cfg = teacher_config(ref, stem)
    record = {"name": ref, "weights": str(beside(stem, ".pt")), "weights_sha256": manifest["weights_sha256"],
              **{k: manifest[k] for k in ("command", "seed", "git_revision") if k in manifest}}
    policy = load_policy(stem.name, stem)
    if "switch" in manifest["config"]:
        from fwcli.learning.dagger import SwitchTeacher

        record["switch"] = manifest["config"]["switch"]
        actor = SwitchTeacher(policy.calm.model, policy.windy.model, policy.config.above_mps)
    else:
        actor = policy.model
    return actor, bool(cfg.get("memory", False)), bool(cfg.get("geometry", False)), record


def training_graph(encoder: Path, out: Path, int8: bool = False) -> Path:
    """The run's encoder exported once into its folder (with ``int8``: quantised as a policy's
    int8 graph is), named by the weights' hash (a resumed run finds it there)."""
    from fwcli.deploy.export import export_encoder, export_int8_encoder
    from fwcli.perception.models import encoder_record, load_encoder

    path = out / f"encoder-{encoder_record(encoder)['weights_sha256'][:12]}{'-int8' if int8 else ''}.onnx"
    if path.is_file():
        return path
    out.mkdir(parents=True, exist_ok=True)
    return (export_int8_encoder if int8 else export_encoder)(load_encoder(encoder).encoder, path)


@dataclass(frozen=True)
class Training:
    """What a method's trainer is handed (``register(..., trainer=...)``): the request, checked and
    with its teacher's state filled in; the run directory; the manifest's part every trainer writes
    (provenance, the worlds, the encoder); the encoder's weights and, with ``--encoder-runtime onnx``
    or the int8 term, its exported graphs; the progress callback, called with each log row."""

    request: TrainRequest
    out: Path
    manifest: dict
    encoder: Path
    graph: Path | None = None
    int8_graph: Path | None = None
    on_update: Callable[[dict], None] | None = None

    def env_fns(self, labels: bool = False, memory: bool = False, geometry: bool = False, **state) -> list:
        """One env thunk per ``--envs``, on the request's worlds, air, heights, starts, kinds and depth
        error, the encoder in each; ``labels``: the expert's labels in each step's info; ``memory``,
        ``geometry`` and ``state`` (wind, course_view, geofence, int8_graph) as ``make_env`` takes them."""
        from fwcli.env import RewardConfig
        from fwcli.learning.trainer import make_env

        r = self.request
        reward = RewardConfig(distance=1.0, track=0.0) if r.distance_only else RewardConfig()
        return [make_env(r.worlds, i, r.seed, reward, r.episodes_per_world, memory, labels=labels, encoder=self.encoder,
                         air=r.air, encoder_graph=self.graph, geometry=geometry, altitudes=r.altitudes,
                         near_starts=r.near_starts, near_kinds=r.near_kind_list, without_kinds=r.held_out,
                         depth_noise=r.noise, kind_weights=r.weights, depth_source=r.depth_source, looks=r.looks,
                         **state)
                for i in range(r.envs)]


def train_method(request: TrainRequest, on_update: Callable[[dict], None] | None = None) -> Path:
    """Train what ``request`` asks for (checked here: a ``UserError`` for a wrong option) into its run
    directory, resuming a run there, by the trainer its method registered; returns the final
    policy's path. The manifest records the worlds (``fwcli.learning.worlds``), the air and depth
    error drawn on a stream, and the encoder the policy reads, by name and hash."""
    from fwcli.methods.registry import entry
    from fwcli.perception.models import encoder_record
    from fwcli.provenance import provenance

    r = request.validated()
    stem = (policy_stem(r.teacher, option="--teacher ") if r.teacher is not None
            else None if r.init is None else policy_stem(r.init))
    enc = training_encoder(r.encoder, stem, option="--teacher" if r.teacher is not None else "--init")
    if r.worlds == "fixed":
        where = {"worlds": "fixed", "training_worlds_seeds": list(TRAIN_SEEDS)}
    elif r.worlds == "shipped":
        where = {"worlds": "shipped", "training_scenes": list(SCENE_KINDS), "seen_scenes": True}
    else:
        where = {"worlds": r.worlds, "kinds": list(stream_kinds(r.worlds, r.held_out)),
                 **({"without_kinds": list(r.held_out)} if r.held_out else {}),
                 **({"kind_weights": r.weights} if r.kind_weights is not None else {}),
                 "episodes_per_world": r.episodes_per_world, "stream_seed": r.seed, "air": r.air.record(),
                 "altitudes": r.altitudes, **({"near_starts": r.near_starts} if r.near_starts > 0 else {}),
                 **({"near_kinds": list(r.near_kind_list)} if r.near_starts > 0 and r.near_kinds is not None else {}),
                 **({"depth_noise": r.noise.record()} if r.noise is not None else {}),
                 **({"looks": r.looks} if r.looks != "shipped" else {})}
    out = r.run_dir
    manifest = {**provenance(), "seed": r.seed, "reward": "distance-only" if r.distance_only else "full", **where,
                **({"depth_source": r.depth_source} if r.depth_source != "oracle" else {}),
                "encoder": encoder_record(enc), "encoder_runtime": r.encoder_runtime}
    graph = None if r.encoder_runtime == "torch" else training_graph(enc, out)
    int8_graph = training_graph(enc, out, int8=True) if r.int8_consistency > 0 else None
    if int8_graph is not None:
        manifest["int8_twin"] = {"graph": int8_graph.name, "quantised": "as fwcli export --int8 quantises the policy"}
    return trainer_of(entry(r.method).trainer)(Training(r, out, manifest, enc, graph, int8_graph, on_update))


def trainer_of(ref: Trainer | str) -> Trainer:
    """A registered trainer: the callable, or one named 'module:function' (as the method table names
    the built-in ones, so that the table stays free of the trainers' imports), imported now."""
    if callable(ref):
        return ref
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


def dagger_trainer(training: Training) -> Path:
    """DAgger: the student taught by the privileged expert's labels on its own states, or by a
    trained policy's choices (``--teacher``: distillation, on hard labels)."""
    from fwcli.learning.dagger import DaggerConfig, train_dagger

    r, manifest = training.request, dict(training.manifest)
    teacher_net, specialists = None, {}
    if r.teacher is not None:
        teacher_net, _, _, manifest["teacher"] = load_teacher(r.teacher, policy_stem(r.teacher, option="--teacher "))
    for kind, ref in r.specialists.items():
        specialists[kind], _, _, record = load_teacher(ref, policy_stem(ref, option=f"--kind-teachers {kind}="))
        manifest.setdefault("kind_teachers", {})[kind] = record
    # A teacher reads the clean frame where the student's is an estimate: its labels stay its own.
    clean_twin = teacher_net is not None and (r.depth_source != "oracle" or r.depth_noise)
    env_fns = training.env_fns(labels=teacher_net is None, memory=r.memory, geometry=r.geometry,
                               int8_graph=training.int8_graph, wind=r.wind_state, course_view=r.course_view,
                               geofence=r.geofence, clean_twin=clean_twin)
    config = DaggerConfig(episodes=r.episodes, memory=r.memory, geometry=r.geometry, wind=r.wind_state,
                          course_view=r.course_view, geofence=r.geofence, episodes_per_world=r.episodes_per_world,
                          seed=r.seed, int8_consistency=r.int8_consistency)
    # Unset label options keep DaggerConfig's defaults; a teacher's choice is the label, one-hot.
    labels = {"label_temperature_m": 0.0 if r.teacher is not None else r.label_temperature,
              "label_aim_m": r.label_aim, "label_aim_cap_m": r.label_aim_cap, "label_aim_ties_m": r.label_aim_ties}
    config = replace(config, **{k: v for k, v in labels.items() if v is not None})
    return train_dagger(config, training.out, env_fns, training.on_update, manifest, r.backend_place, teacher_net,
                        specialists or None)


def ppo_trainer(training: Training) -> Path:
    """IPO and PPO (our code): on the request's worlds, from ``--init``'s policy if given (its state
    then the student's), with the soft imitation term if asked."""
    from fwcli.learning.trainer import method_config, train

    r = training.request
    init = None if r.init is None else policy_stem(r.init)
    memory, geometry = r.memory, r.geometry
    if init is not None:
        init_config = read_manifest(init)["config"]
        memory, geometry = bool(init_config.get("memory", False)), bool(init_config.get("geometry", False))
    config = replace(method_config(r.method, r.episodes, r.seed, r.entropy), imitation=r.imitation,
                     imitation_weight=r.imitation_weight if r.imitation != "none" else 0.0,
                     critic_warmup_updates=r.critic_warmup if init is not None else 0)
    env_fns = training.env_fns(labels=r.imitation == "expert", memory=memory, geometry=geometry)
    return train(config, training.out, env_fns=env_fns, on_update=training.on_update,
                 manifest={**training.manifest, "rollouts": r.rollouts}, init=init, backend=r.backend_place,
                 rollouts=r.rollouts)


def sb3_trainer(training: Training) -> Path:
    """The RL baselines of Table II (Stable-Baselines3 and sb3-contrib), in local processes."""
    from fwcli.learning.baselines import train_baseline

    r = training.request
    return train_baseline(r.method, training.env_fns(), r.episodes, r.seed, training.out,
                          on_update=training.on_update, manifest=training.manifest)
