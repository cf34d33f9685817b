"""Flying an exported policy with onnxruntime (``fwcli evaluate --runtime onnx|onnx-int8``).

The graphs are exported once per policy weights into ``runs/onnx/NAME-SHA8`` (the first eight
hex digits of the weights' SHA-256) and reused; a run's workers load them from there.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from fwcli.deploy.onnxrt import session
from fwcli.errors import UserError
from fwcli.mdp import Command, Observation, action_to_waypoint, state_features
from fwcli.methods.base import VIEWS, LearnedMethod, frame_view
from fwcli.perception.noise import fill_holes

RUNTIMES = ("torch", "onnx", "onnx-int8")
EXPORT_ROOT = Path("runs/onnx")
USER_EXPORT_ROOT = Path("runs/export")
"""Where ``fwcli export`` writes by default (``runs/export/METHOD``)."""


class OnnxPolicy(LearnedMethod):
    """An exported policy graph: depth and the state features in, the most probable action out."""

    def __init__(self, name: str, graph: Path, memory: bool, geometry: bool = False, wind: bool = False):
        super().__init__(name, encoder=None, memory=memory, geometry=geometry, wind=wind)
        self.graph = graph
        self._session = session(graph)

    def act(self, obs: Observation) -> Command:
        features = state_features(obs, self._previous, self.memory, self.geometry, self.wind)
        logits = self._session.run(None, {"depth": fill_holes(self.view(obs))[None, None].astype(np.float32),
                                          "features": features[None].astype(np.float32)})[0]
        action = int(np.argmax(logits[0]))
        self._previous = action
        self._waypoint = action_to_waypoint(action, obs, self._waypoint, self._distance)
        return self._waypoint


class OnnxLatentEncoder:
    """A ``LatentEncoder``'s latent from its exported graph on onnxruntime, one thread: a training
    env's frozen encoder at a fraction of torch eager's cost (``fwcli train --encoder-runtime``)."""

    def __init__(self, graph: Path, like):
        self._session = session(graph)
        self.latent_dim = like.latent_dim
        self.stem = like.stem  # the weights it was exported from: what a policy's manifest names

    def __call__(self, depth: np.ndarray) -> np.ndarray:
        x = fill_holes(depth).astype(np.float32)[None, None]
        return self._session.run(None, {"depth": x})[0][0]


class Int8TwinEncoder:
    """A training env's encoder that also computes each frame's latent on the int8 path
    (``fwcli.deploy.export.export_int8_encoder``), kept in ``twin``: what the policy's int8 graph
    would read of the same frame, for ``fwcli train --int8-consistency``. The latent it returns
    is ``latent``'s own."""

    def __init__(self, latent, int8_graph: Path):
        self._latent, self._int8 = latent, OnnxLatentEncoder(int8_graph, latent)
        self.latent_dim, self.stem = latent.latent_dim, latent.stem
        self.twin: np.ndarray | None = None

    def __call__(self, depth: np.ndarray) -> np.ndarray:
        self.twin = self._int8(depth)
        return self._latent(depth)


def check_runtime(runtime: str) -> None:
    if runtime not in RUNTIMES:
        raise UserError(f"--runtime must be one of {', '.join(RUNTIMES)}, got '{runtime}'")


def export_dir(name: str, weights: str | None, int8: bool, on_step=lambda _: None) -> Path:
    """The folder of the policy's exported graphs, exporting them first when they are missing."""
    from fwcli.deploy.export import export, export_key, int8_stages

    stem = None if weights is None else Path(weights)
    weights_sha256, encoder_sha256 = export_key(name, stem)
    # Keyed by both weights: one actor over another encoder is another graph.
    folder = EXPORT_ROOT / f"{name}-{weights_sha256[:8]}-{encoder_sha256[:8]}"
    need = "policy-int8.onnx" if int8 else "policy.onnx"
    stages = int8_stages(name, stem)
    # What `fwcli export` wrote to its default folder flies as it is, if it is of these weights.
    exported = USER_EXPORT_ROOT / name
    if _has(exported, need) and _current(exported / "export.json", stages, weights_sha256, encoder_sha256):
        return exported.resolve()
    if not _has(folder, need) or not _current(folder / "export.json", stages):
        export(name, folder, int8=int8 or (folder / "policy-int8.onnx").is_file(), weights=stem, on_step=on_step)
    return folder.resolve()


def _has(folder: Path, graph: str) -> bool:
    """Whether ``folder`` holds the graph (a wind switch's: each of its policies' folders)."""
    from fwcli.deploy.export import SWITCH_ROLES

    return (folder / graph).is_file() or all((folder / role / graph).is_file() for role in SWITCH_ROLES)


def _current(manifest: Path, stages: tuple[int, ...], weights_sha256: str | None = None,
             encoder_sha256: str | None = None) -> bool:
    """Whether the export is of this version, its int8 graph (if any) of ``stages``, and (when
    given) of these policy and encoder weights."""
    from fwcli.deploy.export import EXPORT_VERSION

    if not manifest.is_file():
        return False
    m = json.loads(manifest.read_text())
    source = m.get("source", {})
    return (m.get("export_version") == EXPORT_VERSION and (m["int8"] is None or tuple(m["int8"]["stages"]) == stages)
            and weights_sha256 in (None, source.get("policy", {}).get("weights_sha256"))
            and encoder_sha256 in (None, source.get("encoder_weights_sha256")))


def onnx_method(name: str, weights: str | None, int8: bool):
    """Policy ``name`` flown on its exported graphs (a wind switch: each of its policies on its own)."""
    folder = export_dir(name, weights, int8)
    manifest = json.loads((folder / "export.json").read_text())
    if "switch" not in manifest:
        return _onnx_policy(name, folder, manifest, int8)
    from fwcli.deploy.export import SWITCH_ROLES
    from fwcli.methods.wind_switch import SwitchConfig, WindSwitch

    calm, windy = (_onnx_policy(f"{name}:{role}", folder / role,
                                json.loads((folder / role / "export.json").read_text()), int8)
                   for role in SWITCH_ROLES)
    rule = {k: v for k, v in manifest["switch"].items() if k != "rule"}
    switch = WindSwitch(name, calm, windy, SwitchConfig(**rule))
    switch.provenance = {**manifest["source"]["policy"], "onnx": str(folder), "runtime": calm.provenance["runtime"]}
    return switch


def _onnx_policy(name: str, folder: Path, manifest: dict, int8: bool) -> OnnxPolicy:
    features = manifest["inputs"]["features"]
    # An export from before the geometry option: more than the two target features is memory.
    options = features.get("state_options", {"memory": features["shape"][1] > 2, "geometry": False})
    graph = folder / ("policy-int8.onnx" if int8 else "policy.onnx")
    method = OnnxPolicy(name, graph, **options)
    depth = manifest["inputs"]["depth"]
    for key in VIEWS:
        if depth.get(key):
            wind = key == "course_view" and depth.get("course_view_onto", "").startswith("wind")
            setattr(method, key, frame_view(key, setting="wind" if wind else True))
    method.provenance = {**manifest["source"]["policy"], "onnx": str(graph), "runtime": "onnx-int8" if int8 else "onnx"}
    return method
