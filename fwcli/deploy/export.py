"""A trained policy out of PyTorch: ONNX graphs and an int8 one (``fwcli export``).

Three graphs per policy, at a fixed opset: ``policy.onnx``, depth and the rest of the state to
the 8 action logits in one graph (what flies); ``encoder.onnx``, depth to the latent; and
``actor.onnx``, the state (``fwcli.mdp.policy_state``) to the logits. ``policy-int8.onnx`` is
onnxruntime's static quantisation of the first's later encoder stages (``INT8_STAGES``, or the
ones the policy's manifest names in ``int8_stages``), calibrated on depth frames from the
validation worlds (seed 4), never the shipped scenes.
``export.json`` says what goes in and out, with units, and which weights made them (their
SHA-256).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from torch import nn

from fwcli.deploy.onnxrt import onnx_libs, session
from fwcli.errors import UserError
from fwcli.mdp import BANK_SCALE_RAD, D_MAX_M, Observation, extra_dim, feature_names, state_features

OPSET = 17
CALIBRATION_FRAMES = 150
EXPORT_VERSION = 6
"""Bumped when the graphs an export writes change (2: int8 in the last encoder stages only; 3: no
full-size constant frames, one NaN pass; 4: a policy's own int8 stages; 5: export.json says when
the depth input is the course view; 6: and the geofence, and a wind switch exports), so that cached exports
(``fwcli.deploy.runtime``) are written again."""
INT8_STAGES = (2, 3)
"""The encoder stages quantised to int8 unless a policy names its own: the last two, at 1/16 and
1/32 of the frame."""


class PolicyGraph(nn.Module):
    """(B, 1, H, W) depth in metres (NaN: no estimate, read as 0 as the encoder wrapper does)
    and (B, E) state features -> (B, 8) action logits."""

    def __init__(self, encoder: nn.Module, actor: nn.Module):
        super().__init__()
        self.encoder, self.actor = encoder, actor
        # A pooling encoder reads NaN as no return already (``nearest_pool``): no second pass.
        self.pools = getattr(getattr(encoder, "config", None), "input_pool", 1) > 1

    def forward(self, depth: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        if not self.pools:
            depth = torch.where(torch.isnan(depth), 0.0, depth)
        return self.actor(torch.cat([self.encoder(depth), features], dim=1))


def exportable(name: str, weights: Path | None = None):
    """The shipped policy ``name`` (or the weights at ``weights``) as it flies: one of our
    actor-critic policies (``PolicyMethod``), or a wind switch of two of them."""
    from fwcli.methods.policy import PolicyMethod
    from fwcli.methods.registry import make_method

    method = make_method(name, options={} if weights is None else {"weights": str(weights)})
    if is_switch(method):
        return method
    if not isinstance(method, PolicyMethod):
        raise UserError(f"--method {name}: only our actor-critic policies (ipo, ppo, dagger and their variants) "
                        "export; this one is not")
    return method


def is_switch(method) -> bool:
    return hasattr(method, "calm") and hasattr(method, "windy")


SWITCH_ROLES = ("calm", "windy")
"""A wind switch's policies, each exported into the sub-folder of its name."""


def method_parts(method):
    """(encoder module, actor module, the policy's provenance, the encoder's manifest, its state
    options ``{"memory": bool, "geometry": bool}``, with ``"wind": True`` when its state has the
    wind estimate) of a ``PolicyMethod``."""
    from fwcli.perception.weights import read_manifest

    return (method.encoder.encoder, method.model.pi, method.provenance, read_manifest(method.encoder.stem),
            {"memory": method.memory, "geometry": method.geometry, **({"wind": True} if method.wind else {})})


def policy_parts(name: str, weights: Path | None = None):
    """``method_parts`` of a shipped policy or of the weights at ``weights`` (one policy: a wind
    switch's parts are its two policies')."""
    method = exportable(name, weights)
    if is_switch(method):
        raise UserError(f"--method {name}: a wind switch is two policies; this takes one (its calm policy or its "
                        "wind student: fwcli methods names them)")
    return method_parts(method)


def export_key(name: str, weights: Path | None = None) -> tuple[str, str]:
    """(the policy's weights SHA-256, its encoder's): what an export of it is of."""
    from fwcli.perception.weights import read_manifest

    method = exportable(name, weights)
    one = method.calm if is_switch(method) else method
    return method.provenance["weights_sha256"], read_manifest(one.encoder.stem)["weights_sha256"]


def int8_stages(name: str, weights: Path | None = None) -> tuple[int, ...]:
    """The encoder stages policy ``name``'s int8 graph quantises: those its manifest names in
    ``int8_stages`` (chosen on its own flight states, docs/deploy.md), else ``INT8_STAGES``."""
    from fwcli.models import find_policy
    from fwcli.perception.weights import beside

    stem = (find_policy(name) or Path(name)) if weights is None else weights
    if stem.suffix in (".pt", ".json"):  # the policy file, not its stem
        stem = stem.with_suffix("")
    manifest = beside(stem, ".json")
    chosen = json.loads(manifest.read_text()).get("int8_stages") if manifest.is_file() else None
    return tuple(chosen) if chosen else INT8_STAGES


def check_stages(stages: tuple[int, ...], encoder: nn.Module) -> tuple[int, ...]:
    """``stages`` sorted, or a one-line error if they are not stages of ``encoder``."""
    n = len(encoder.stages)
    if not stages or any(not 0 <= s < n for s in stages):
        raise UserError(f"--int8-stages {','.join(map(str, stages))}: the encoder's stages are 0-{n - 1}; "
                        "name some of them")
    return tuple(sorted(set(stages)))


def export(name: str, out: Path, int8: bool = False, weights: Path | None = None,
           on_step=lambda _: None, stages: tuple[int, ...] | None = None) -> dict:
    """Write the graphs and export.json for policy ``name`` into ``out``; returns the manifest.
    ``stages``: the encoder stages of the int8 graph (default: ``int8_stages``). A wind switch
    writes each of its policies into ``out/calm`` and ``out/windy`` and its rule into ``out``."""
    onnx_libs()  # not installed: the install hint, before any work
    from fwcli.provenance import provenance

    method = exportable(name, weights)
    stages = stages or int8_stages(name, weights)
    if not is_switch(method):
        return _export_policy(method, out, int8, stages, on_step)
    members = {role: _export_policy(getattr(method, role), out / role, int8, stages, on_step,
                                    {**method.provenance, "role": role}) for role in SWITCH_ROLES}
    calm = members["calm"]
    manifest = {
        **provenance(), "method": name, "opset": OPSET, "export_version": EXPORT_VERSION,
        "graphs": [f"{role}/{g}" for role in SWITCH_ROLES for g in members[role]["graphs"]],
        "switch": {**dataclasses.asdict(method.config),
                   "rule": "fly calm/ until the wind estimate (ground velocity less air velocity), smoothed over "
                           "smoothing_s, passes above_mps; windy/ until it falls below below_mps "
                           "(fwcli.methods.wind_switch)"},
        "members": {role: f"{role}/export.json" for role in SWITCH_ROLES},
        "source": {"policy": method.provenance, "encoder_weights_sha256": calm["source"]["encoder_weights_sha256"]},
        "int8": calm["int8"],
    }
    (out / "export.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def _export_policy(method, out: Path, int8: bool, stages: tuple[int, ...], on_step,
                   provenance_of: dict | None = None) -> dict:
    """The three graphs (and the int8 one) of one ``PolicyMethod`` and their export.json."""
    from fwcli.provenance import provenance

    encoder, actor, policy, encoder_manifest, options = method_parts(method)
    policy = provenance_of or policy
    stages = check_stages(stages, encoder)
    encoder, actor = encoder.eval(), actor.eval()
    cfg = encoder.config
    h = w = cfg.image_px
    n_features = 2 + extra_dim(**options)
    out.mkdir(parents=True, exist_ok=True)
    depth = torch.full((1, 1, h, w), 50.0)
    features = torch.zeros((1, n_features))
    state = torch.zeros((1, encoder.latent_dim + n_features))
    graphs = {"policy.onnx": (PolicyGraph(encoder, actor), (depth, features), ["depth", "features"]),
              "encoder.onnx": (encoder, (depth,), ["depth"]),
              "actor.onnx": (actor, (state,), ["state"])}
    for file, (module, args, inputs) in graphs.items():
        on_step(f"exporting {file}")
        write_graph(module, args, inputs, "latent" if file == "encoder.onnx" else "logits", out / file)
    if int8:
        on_step("calibrating int8 on validation-world frames")
        quantize(out / "policy.onnx", out / "policy-int8.onnx", options,
                 lambda node: in_int8_stages(node, stages))
    manifest = {
        **provenance(),
        "method": method.name, "opset": OPSET, "export_version": EXPORT_VERSION,
        "graphs": sorted(p.name for p in out.glob("*.onnx")),
        "inputs": {"depth": {"shape": ["batch", 1, h, w], "dtype": "float32",
                             "units": f"metres of z-depth; NaN: no estimate; beyond {cfg.max_range_m:g} m reads as it",
                             **({"geofence": "the mission's bounds drawn in as walls where nearer, before the course "
                                             "view (fwcli.perception.geofence)"} if method.geofence else {}),
                             **({"course_view": "the frame re-projected onto the ground course "
                                                "(fwcli.perception.course_view)"} if method.course_view else {}),
                             **({"course_view_onto": "wind: the course the mission's steady wind makes of the "
                                                     "heading"}
                                if getattr(method.course_view, "course", True) == "wind" else {})},
                   "features": {"shape": ["batch", n_features], "dtype": "float32",
                                "order": feature_names(**options), "state_options": options},
                   "state (actor.onnx)": {"shape": ["batch", encoder.latent_dim + n_features], "dtype": "float32",
                                          "units": "the encoder latent, then the features"}},
        "outputs": {"logits": {"shape": ["batch", 8], "dtype": "float32",
                               "actions": "0, +30, -30, +45, -45, +60, -60 deg yaw change (CCW), 7 keep the waypoint"},
                    "latent (encoder.onnx)": {"shape": ["batch", encoder.latent_dim], "dtype": "float32"}},
        "source": {"policy": policy, "encoder": encoder_manifest.get("weights_file", "encoder.pt"),
                   "encoder_weights_sha256": encoder_manifest["weights_sha256"]},
        "int8": {"calibration": f"{CALIBRATION_FRAMES} depth frames of the validation worlds (seed 4)",
                 "format": "operator format, per-tensor int8 weights, uint8 activations",
                 "stages": list(stages), "quantized": f"encoder stages {', '.join(map(str, stages))}; the rest fp32"}
        if int8 else None,
    }
    (out / "export.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def write_graph(module: nn.Module, args: tuple, inputs: list[str], output: str, path: Path) -> Path:
    """``module`` as the ONNX graph ``path`` (batch dimension free, the fixed opset), checked, and
    written whole or not at all: processes starting beside it never read half a graph."""
    onnx, _ = onnx_libs()
    partial = path.with_name(path.name + ".partial")
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.onnx.export(module, args, str(partial), input_names=inputs, output_names=[output],
                      dynamic_axes={k: {0: "batch"} for k in [*inputs, output]}, opset_version=OPSET, dynamo=False)
    onnx.checker.check_model(str(partial))
    partial.replace(path)
    return path


def export_encoder(encoder: nn.Module, path: Path) -> Path:
    """The encoder alone as ``path`` (depth -> latent, as ``encoder.onnx``)."""
    px = encoder.config.image_px
    return write_graph(encoder.eval(), (torch.full((1, 1, px, px), 50.0),), ["depth"], "latent", path)


def export_int8_encoder(encoder: nn.Module, path: Path) -> Path:
    """The encoder alone quantised as ``quantize`` quantises a policy graph (its latent is the one
    that graph's actor reads): depth -> int8-path latent, written whole or not at all."""
    fp32 = path.with_name(path.stem + "-fp32.onnx")
    export_encoder(encoder, fp32)
    partial = path.with_name(path.name + ".partial")
    try:
        quantize(fp32, partial, {"memory": False, "geometry": False})
        partial.replace(path)
    finally:
        fp32.unlink(missing_ok=True)
    return path


def world_frames(n: int, seed: int, sample_seed: int) -> np.ndarray:
    """(n, 1, 224, 224) float32 depth frames from the worlds of generator seed ``seed``."""
    from fwcli.perception.dataset import CollectConfig, collect

    frames = collect(CollectConfig(seeds=(seed,), frames_per_scene=-(-n // 3), sample_seed=sample_seed))["depth"]
    return frames[:n, None].astype(np.float32)


def calibration_frames(n: int) -> np.ndarray:
    """Frames of the validation worlds (seed 4), never the shipped scenes."""
    from fwcli.world.seeds import VALIDATION_SEED

    return world_frames(n, VALIDATION_SEED, sample_seed=1)


def random_features(n: int, options: dict, rng: np.random.Generator) -> np.ndarray:
    """Plausible state features (``options``: the policy's state options): a target within
    0-2.6 km at any bearing, a bank within +-45 deg, a random previous action."""
    target = np.stack([rng.uniform(0.0, 2.0, n), rng.uniform(-1.0, 1.0, n)], axis=1)
    bank, previous = rng.uniform(-1.0, 1.0, n) * BANK_SCALE_RAD, rng.integers(0, 8, n)
    rows = []
    for (d, b), phi, a in zip(target, bank, previous, strict=True):
        # The geometry of the same target: the features stay consistent, as in flight.
        obs = Observation(None, 0.0, (0.0, 0.0, 0.0), 0.0, 0.0, float(phi), 0.0, 30.0,
                          (d * D_MAX_M * math.cos(b * math.pi), d * D_MAX_M * math.sin(b * math.pi)), 30.0)
        rows.append(state_features(obs, int(a), **options))
    return np.array(rows, dtype=np.float32).reshape(n, 2 + extra_dim(**options))


def in_int8_stages(node: str, stages: tuple[int, ...] = INT8_STAGES) -> bool:
    """Whether graph node ``node`` is in encoder stages ``stages``, in the policy graph (under
    ``/encoder``) or in the encoder's own."""
    return any(f"/stages/stages.{s}/" in node for s in stages)


def quantize(fp32: Path, int8: Path, options: dict, quantized: Callable[[str], bool] = in_int8_stages,
             per_channel: bool = False, n_frames: int = CALIBRATION_FRAMES) -> None:
    """Static int8 quantisation of the graph's nodes that ``quantized`` names (by node name),
    calibrated on ``n_frames`` frames of the validation worlds."""
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static

    (onnx, _) = onnx_libs()
    graph = onnx.load(str(fp32)).graph
    frames = calibration_frames(n_frames)
    features = random_features(len(frames), options, np.random.default_rng(0))
    inputs = {i.name for i in graph.input}  # the encoder's graph alone takes no features

    class Reader(CalibrationDataReader):
        def __init__(self):
            self.items = iter([{"depth": frames[i:i + 1], "features": features[i:i + 1]} if "features" in inputs
                               else {"depth": frames[i:i + 1]} for i in range(len(frames))])

        def get_next(self):
            return next(self.items, None)

    # Of the formats tried on the shipped student (QDQ per channel, symmetric int8 activations,
    # percentile calibration, Conv only), operator-format per-tensor agreed with torch most; but
    # quantising the stem's convolution alone costs two thirds of the actions. So int8 stops at
    # the last stages, where the feature maps are small (benchmarks/int8_search.py).
    names = [n.name for n in graph.node]
    keep = [n for n in names if not quantized(n)]
    if len(keep) == len(names):
        raise UserError(f"{fp32}: no node of the graph to quantise")
    # Its advice (pre-process the graph) and the unused initialisers its calibration session drops
    # are notes for onnxruntime's developers, not for whoever exports: kept off the terminal.
    _, ort = onnx_libs()
    previous = logging.root.manager.disable
    logging.disable(logging.WARNING)
    ort.set_default_logger_severity(3)
    try:
        quantize_static(str(fp32), str(int8), Reader(), quant_format=QuantFormat.QOperator,
                        per_channel=per_channel, activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8,
                        nodes_to_exclude=keep)
    finally:
        logging.disable(previous)
        ort.set_default_logger_severity(2)


class _StateRecorder:
    """Flies ``policy`` unchanged and keeps each decision's depth frame and state features."""

    reads_depth, decision_period_s, stat_names = True, None, ()

    def __init__(self, policy):
        self.policy, self.depth, self.features = policy, [], []

    def reset(self, mission, spec) -> None:
        self.policy.reset(mission, spec)

    def act(self, obs: Observation):
        p = self.policy
        self.depth.append(np.asarray(obs.depth, dtype=np.float32))
        self.features.append(state_features(obs, p._previous, p.memory, p.geometry, p.wind).astype(np.float32))
        return p.act(obs)

    def episode_stats(self) -> dict[str, float]:
        return {}


def recorded_states(policy, kinds: tuple[str, ...] = ("city", "line-cruising", "valley"),
                    episodes: int = 6, seeds: tuple[int, ...] = (1,)) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """The states a policy (a ``fwcli.methods.policy.PolicyMethod``) meets in flight: it flies
    ``episodes`` episodes in the training world (of each generator seed of ``seeds``) of each of
    ``kinds`` in torch, and every decision's depth frame (N, 1, H, W) and state features (N, E)
    are kept, with how the episodes ended."""
    from collections import Counter

    from fwcli.evaluate.episode import run_episode
    from fwcli.simulation import Simulation, episode_spec
    from fwcli.world.seeds import make_world, partition

    recorder, outcomes = _StateRecorder(policy), Counter()
    for seed in seeds:
        if partition(seed) != "training":
            raise UserError(f"world seed {seed}: states are recorded in training worlds, not {partition(seed)} ones")
        for kind in kinds:
            scene, mission = make_world(kind, seed)
            sim = Simulation(scene, mission)
            for i in range(episodes):
                outcomes[run_episode(sim, recorder, episode_spec(mission, i, seed), seed).row["outcome"]] += 1
    return np.stack(recorder.depth)[:, None], np.stack(recorder.features), dict(outcomes)


def torch_logits(encoder: nn.Module, actor: nn.Module, depth: np.ndarray, features: np.ndarray) -> np.ndarray:
    """Torch's (N, 8) logits on (N, 1, H, W) depth frames and (N, E) state features."""
    with torch.no_grad():
        latent = torch.cat([encoder.eval()(torch.from_numpy(np.nan_to_num(depth[i:i + 32], nan=0.0)))
                            for i in range(0, len(depth), 32)])
        return actor.eval()(torch.cat([latent, torch.from_numpy(features)], dim=1)).numpy()


def graph_logits(graph: Path, depth: np.ndarray, features: np.ndarray) -> np.ndarray:
    """A policy graph's (N, 8) logits on onnxruntime, in batches."""
    s = session(graph)
    return np.concatenate([s.run(None, {"depth": depth[i:i + 256], "features": features[i:i + 256]})[0]
                           for i in range(0, len(depth), 256)])


def check_frames(n: int) -> np.ndarray:
    """Frames of training worlds (seed 1): not the ones the int8 graph was calibrated on."""
    return world_frames(n, 1, sample_seed=2)


def parity(name: str, folder: Path, frames: np.ndarray, per_frame: int = 10, weights: Path | None = None) -> dict:
    """Torch against the exported graphs on ``len(frames)`` x ``per_frame`` states (each frame
    with random state features): the largest logit difference and the share of equal actions,
    fp32 and (if exported) int8, and the median gap between torch's two largest logits (how
    near a tie the policy's choices are, which is what an int8 error can flip). A wind switch:
    the worse of its two policies' figures, each on its own graphs."""
    method = exportable(name, weights)
    if not is_switch(method):
        return _parity(method, folder, frames, per_frame)
    each = [_parity(getattr(method, role), folder / role, frames, per_frame) for role in SWITCH_ROLES]
    worse = {k: (max if "diff" in k else min)(r[k] for r in each) for k in each[0] if k != "states"}
    return {**worse, "states": sum(r["states"] for r in each)}


def _parity(method, folder: Path, frames: np.ndarray, per_frame: int) -> dict:
    encoder, actor, _, _, options = method_parts(method)
    with torch.no_grad():  # torch's latent once per frame, its actor once per state
        latent = torch.cat([encoder.eval()(torch.from_numpy(np.nan_to_num(frames[i:i + 32], nan=0.0)))
                            for i in range(0, len(frames), 32)])
        frames = np.repeat(frames.astype(np.float32), per_frame, axis=0)
        features = random_features(len(frames), options, np.random.default_rng(1))
        reference = actor.eval()(torch.cat([latent.repeat_interleave(per_frame, 0),
                                            torch.from_numpy(features)], dim=1)).numpy()
    top2 = np.sort(reference, axis=1)[:, -2:]
    out = {"states": len(frames), "median_top2_logit_margin": float(np.median(top2[:, 1] - top2[:, 0]))}
    for file in ("policy.onnx", "policy-int8.onnx"):
        if not (folder / file).is_file():
            continue
        logits = graph_logits(folder / file, frames, features)
        key = "int8" if "int8" in file else "fp32"
        out[f"{key}_max_abs_logit_diff"] = float(np.abs(logits - reference).max())
        out[f"{key}_action_agreement"] = float(np.mean(logits.argmax(1) == reference.argmax(1)))
    return out
