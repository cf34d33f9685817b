"""``fwcli train``'s work: a method's trainer on the training worlds, with its manifest."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from fwcli.cluster import LOCAL, Backend
from fwcli.learning.worlds import TRAIN_SEEDS, WORLD_MODES, stream_kinds
from fwcli.perception.weights import beside, read_manifest
from fwcli.world.generators import SCENE_KINDS

if TYPE_CHECKING:
    from torch import nn


def policy_stem(ref: str, option: str = "--init ") -> Path:
    """A policy to start from: a shipped policy's name (e.g. 'dagger') or a weights path;
    ``option`` begins the message when it is neither."""
    from fwcli.errors import UserError
    from fwcli.models import find_policy

    path = Path(ref)
    stem = path.with_name(path.stem) if path.suffix in (".pt", ".json") else path
    for candidate in (find_policy(ref), stem):
        if candidate is not None and beside(candidate, ".json").is_file() and beside(candidate, ".pt").is_file():
            return candidate
    raise UserError(f"{option}{ref}: neither a shipped policy nor a policy file (with its .json beside it)")


def teacher_config(ref: str, stem: Path) -> dict:
    """The state config a teacher's student reads: its own, or a wind switch's wind student's (whose
    state is the calm policy's with the wind estimate after it; another pair is refused)."""
    from fwcli.errors import UserError

    cfg = read_manifest(stem)["config"]
    if "sb3" in cfg:
        raise UserError(f"--teacher {ref}: only our actor-critic students (dagger, ipo, ppo, their ensembles) teach")
    if "switch" not in cfg:
        return cfg
    calm, windy = cfg["calm"], cfg["windy"]
    from fwcli.mdp import WIND_DIM

    if (any(bool(calm.get(k)) != bool(windy.get(k)) for k in ("memory", "geometry", "course_view", "geofence"))
            or calm.get("wind") or calm["state_dim"] != windy["state_dim"] - WIND_DIM):
        raise UserError(f"--teacher {ref}: a wind switch teaches one student only when its calm policy's state is "
                        "its wind student's without the wind estimate (the same memory, geometry and view)")
    return windy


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


ENCODER_RUNTIMES = ("torch", "onnx")
"""Where a training env runs its frozen encoder (``fwcli train --encoder-runtime``)."""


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


def training_encoder(encoder: str | None, init: Path | None, option: str = "--init") -> Path:
    """The weights stem of the encoder a run trains on: ``encoder`` (a shipped name or a path;
    None: the shipped one), or with ``init`` the one that policy reads (another is refused: a
    fine-tuned policy keeps its encoder, a distilled one reads its teacher's); ``option`` names
    ``init`` in the message."""
    from fwcli.errors import UserError
    from fwcli.perception.models import encoder_record, encoder_stem, policy_encoder

    if init is None:
        return encoder_stem(encoder)
    own = policy_encoder(read_manifest(init)).stem
    if encoder is not None and encoder_record(encoder_stem(encoder)) != encoder_record(own):
        raise UserError(f"--encoder {encoder}: the policy of {option} {init.name} reads another encoder "
                        f"({own.name}); a fine-tuned policy keeps its encoder, a distilled one reads its teacher's")
    return own


def train_method(method: str, episodes: int, seed: int, out: Path, entropy: float | None = None,
                 distance_only: bool = False, n_envs: int = 2,
                 on_update: Callable[[dict], None] | None = None, worlds: str = "stream",
                 episodes_per_world: int = 4, memory: bool = False, init: str | None = None,
                 imitation: str = "none", imitation_weight: float = 0.1, critic_warmup: int = 5,
                 label_temperature_m: float | None = None, backend: Backend = LOCAL,
                 encoder: str | None = None, air=None, encoder_runtime: str = "torch",
                 geometry: bool = False, altitudes: str = "uniform", teacher: str | None = None,
                 near_starts: float = 0.0, near_kinds: tuple[str, ...] | None = None,
                 label_aim_m: float | None = None, label_aim_cap_m: float | None = None,
                 label_aim_ties_m: float | None = None, rollouts: str = "lockstep",
                 without_kinds: tuple[str, ...] = (), int8_consistency: float = 0.0,
                 wind_state: bool = False, course_view: bool = False, depth_noise=None,
                 geofence: bool = False) -> Path:
    """Train ``method`` (one of the method table's trainable ones) for ``episodes`` episodes on the
    training worlds (``worlds``: one of ``WORLD_MODES``) into ``out`` (resuming a run there);
    returns the final policy's path. ``memory``: dagger's state with the bank and the previous
    action; ``geometry``: with the target in turn radii (``fwcli.mdp.geometry_features``);
    ``wind_state``: with the wind estimate (``fwcli.mdp.wind_features``); ``course_view``:
    reading the frame re-projected onto the course (``fwcli.perception.course_view``);
    ``geofence``: with the mission's bounds drawn into it (``fwcli.perception.geofence``). ``init``
    (ipo, ppo): a shipped policy's name or a weights stem to start from, the critic trained alone
    for ``critic_warmup`` updates first; ``imitation``: IPO's soft imitation term ('buffer',
    'expert' or 'none') at ``imitation_weight``. ``label_temperature_m``: dagger's soft targets
    (None: ``DaggerConfig``'s; 0: the expert's action alone); ``label_aim_m``, ``label_aim_cap_m``,
    ``label_aim_ties_m``: its labels' aim, the most it adds and where (``DaggerConfig``).
    ``backend``: where dagger's, ipo's and ppo's envs run (the baselines' are always local
    processes). ``encoder``: the encoder the policy reads (a shipped one's name or a weights path;
    None: the shipped 'encoder', or with ``init`` the one that policy reads), named in the manifest.
    ``air``: on a stream, each world's wind and turbulence are drawn within it (a ``DrawnAir``;
    None: calm air); ``altitudes``: how its open and field worlds draw their height
    (``fwcli.world.stream.ALTITUDE_DRAWS``); ``near_starts``: the share of its episodes that start
    late on their path, near the target (in the worlds of ``near_kinds`` only, if given);
    ``without_kinds``: stream kinds held out of training; ``depth_noise``: each stream episode's
    depth error drawn within it (a ``DrawnNoise``; None: the depth as cast).
    ``encoder_runtime``: 'onnx' runs the frozen encoder in the envs on onnxruntime (exported once
    into ``out``); the policy is the same torch policy either way. ``teacher`` (dagger): a trained
    policy (name or weights stem) whose actions are the labels in the expert's place; the state
    (memory, geometry, encoder) is the teacher's. ``rollouts`` (ipo, ppo): how the envs collect a
    batch (``fwcli.learning.rollouts``). ``int8_consistency`` (dagger): ``DaggerConfig``'s, the envs'
    encoder twinned with its int8 path (exported once into ``out``)."""
    from dataclasses import replace

    from fwcli.env import RewardConfig
    from fwcli.learning.trainer import make_env, method_config
    from fwcli.perception.models import encoder_record
    from fwcli.provenance import provenance
    from fwcli.world.stream import CALM

    init_stem = None if init is None else policy_stem(init)
    teacher_stem = None if teacher is None else policy_stem(teacher, option="--teacher ")
    enc = (training_encoder(encoder, init_stem) if teacher_stem is None
           else training_encoder(encoder, teacher_stem, option="--teacher"))

    reward = RewardConfig(distance=1.0, track=0.0) if distance_only else RewardConfig()
    if worlds not in WORLD_MODES:
        raise ValueError(f"worlds must be one of {WORLD_MODES}, got '{worlds}'")
    air = air or CALM
    if worlds in ("fixed", "shipped") and (not air.calm or altitudes != "uniform" or near_starts > 0 or without_kinds
                                           or depth_noise is not None):
        raise ValueError("drawn air, heights, near starts, depth noise and held-out kinds are for stream worlds: the "
                         "fixed and shipped worlds stay as built")
    if not stream_kinds(worlds, without_kinds):
        raise ValueError(f"without_kinds {without_kinds} leaves no kind of {worlds} to train on")
    if worlds == "fixed":
        where = {"worlds": "fixed", "training_worlds_seeds": list(TRAIN_SEEDS)}
    elif worlds == "shipped":
        where = {"worlds": "shipped", "training_scenes": list(SCENE_KINDS), "seen_scenes": True}
    else:
        where = {"worlds": worlds, "kinds": list(stream_kinds(worlds, without_kinds)),
                 **({"without_kinds": list(without_kinds)} if without_kinds else {}),
                 "episodes_per_world": episodes_per_world,
                 "stream_seed": seed, "air": air.record(),
                 "altitudes": altitudes, **({"near_starts": near_starts} if near_starts > 0 else {}),
                 **({"near_kinds": list(near_kinds)} if near_starts > 0 and near_kinds is not None else {}),
                 **({"depth_noise": depth_noise.record()} if depth_noise is not None else {})}
    if encoder_runtime not in ENCODER_RUNTIMES:
        raise ValueError(f"encoder_runtime must be one of {ENCODER_RUNTIMES}, got '{encoder_runtime}'")
    manifest = {**provenance(), "seed": seed, "reward": "distance-only" if distance_only else "full", **where,
                "encoder": encoder_record(enc), "encoder_runtime": encoder_runtime}
    graph = None if encoder_runtime == "torch" else training_graph(enc, out)
    if int8_consistency > 0 and method != "dagger":
        raise ValueError("int8_consistency is dagger's")
    int8_graph = training_graph(enc, out, int8=True) if int8_consistency > 0 else None
    if int8_graph is not None:
        manifest["int8_twin"] = {"graph": int8_graph.name, "quantised": "as fwcli export --int8 quantises the policy"}
    if rollouts != "lockstep" and method not in ("ipo", "ppo"):
        raise ValueError(f"rollouts '{rollouts}' collect ipo's and ppo's batches only")
    if method == "dagger":
        from fwcli.learning.dagger import DaggerConfig, train_dagger

        teacher_net = None
        if teacher_stem is not None:
            teacher_net, memory, geometry, manifest["teacher"] = load_teacher(teacher, teacher_stem)
            taught = teacher_config(teacher, teacher_stem)
            wind_state, course_view = bool(taught.get("wind", False)), bool(taught.get("course_view", False))
            geofence = bool(taught.get("geofence", False))
            label_temperature_m = 0.0  # the teacher's choice, one-hot
        env_fns = [make_env(worlds, i, seed, reward, episodes_per_world, memory, labels=teacher_net is None,
                            encoder=enc, air=air, encoder_graph=graph, geometry=geometry, altitudes=altitudes,
                            near_starts=near_starts, near_kinds=near_kinds, without_kinds=without_kinds,
                            int8_graph=int8_graph, wind=wind_state, course_view=course_view,
                            depth_noise=depth_noise, geofence=geofence)
                   for i in range(n_envs)]
        config = DaggerConfig(episodes=episodes, memory=memory, geometry=geometry, wind=wind_state,
                              course_view=course_view, geofence=geofence,
                              episodes_per_world=episodes_per_world, seed=seed, int8_consistency=int8_consistency)
        if label_temperature_m is not None:
            config = replace(config, label_temperature_m=label_temperature_m)
        if label_aim_m is not None:
            config = replace(config, label_aim_m=label_aim_m)
        if label_aim_cap_m is not None:
            config = replace(config, label_aim_cap_m=label_aim_cap_m)
        if label_aim_ties_m is not None:
            config = replace(config, label_aim_ties_m=label_aim_ties_m)
        return train_dagger(config, out, env_fns, on_update, manifest, backend, teacher_net)
    if method in ("ipo", "ppo"):
        from fwcli.learning.trainer import train

        if init_stem is not None:
            init_config = read_manifest(init_stem)["config"]
            memory, geometry = bool(init_config.get("memory", False)), bool(init_config.get("geometry", False))
        config = method_config(method, episodes, seed, entropy)
        config = replace(config, imitation=imitation, imitation_weight=imitation_weight if imitation != "none" else 0.0,
                         critic_warmup_updates=critic_warmup if init_stem is not None else 0)
        env_fns = [make_env(worlds, i, seed, reward, episodes_per_world, memory, labels=imitation == "expert",
                            encoder=enc, air=air, encoder_graph=graph, geometry=geometry, altitudes=altitudes,
                            near_starts=near_starts, near_kinds=near_kinds, without_kinds=without_kinds,
                            depth_noise=depth_noise)
                   for i in range(n_envs)]
        return train(config, out, env_fns=env_fns, on_update=on_update, manifest={**manifest, "rollouts": rollouts},
                     init=init_stem, backend=backend, rollouts=rollouts)
    if backend.is_ray:
        raise ValueError("--backend ray runs dagger's, ipo's and ppo's envs; the baselines' train in local processes")
    if wind_state or course_view or geofence:
        raise ValueError("--wind-state, --course-view and --geofence are dagger's options")
    if (memory or geometry or label_temperature_m is not None or label_aim_m is not None
            or label_aim_cap_m is not None or label_aim_ties_m is not None or init is not None or imitation != "none"):
        raise ValueError("--memory, --geometry, --label-temperature and --label-aim are dagger's options; "
                         "--init and --imitation are ipo's and ppo's")
    env_fns = [make_env(worlds, i, seed, reward, episodes_per_world, encoder=enc, air=air, encoder_graph=graph,
                        altitudes=altitudes, near_starts=near_starts, near_kinds=near_kinds,
                        without_kinds=without_kinds, depth_noise=depth_noise) for i in range(n_envs)]
    from fwcli.learning.baselines import train_baseline

    return train_baseline(method, env_fns, episodes, seed, out, on_update=on_update, manifest=manifest)
