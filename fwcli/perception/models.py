"""The shipped perception models: load them, and wrap the encoder for the env."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import torch

from fwcli.models import MODELS_DIR, model_dirs
from fwcli.perception.encoder import DepthEncoder, EncoderConfig
from fwcli.perception.mono import MonoConfig, MonoDepthNet
from fwcli.perception.noise import fill_holes
from fwcli.perception.weights import beside, load_weights, read_manifest

ENCODER_STEM = MODELS_DIR / "encoder"
MONO_STEM = MODELS_DIR / "mono_depth"
MONO_DRAWN_STEM = MODELS_DIR / "mono_depth-drawn"
"""The depth network of ``--depth-source mono-drawn``: trained under drawn looks, half resolution."""


def encoder_stem(name: str | None) -> Path:
    """The weights stem of an encoder: a shipped one by name ('encoder' when None), or a path."""
    from fwcli.errors import UserError

    if name is None:
        return ENCODER_STEM
    for folder in model_dirs():
        if not name.endswith((".pt", ".json")) and beside(folder / name, ".json").is_file():
            return folder / name
    path = Path(name)
    stem = path.with_name(path.stem) if path.suffix in (".pt", ".json") else path
    if not beside(stem, ".json").is_file():
        shipped = sorted(p.stem for d in model_dirs() for p in d.glob("encoder*.json"))
        raise UserError(f"no encoder '{name}' (shipped: {', '.join(shipped)}; or a path to a .pt with its .json)")
    return stem


def decoder_stem(encoder: Path) -> Path:
    """Where the decoder trained with ``encoder`` lives: 'encoder-x' -> 'decoder-x'."""
    name = encoder.name
    return encoder.with_name(name.replace("encoder", "decoder", 1) if "encoder" in name else name + "-decoder")


def find_decoder(encoder: Path) -> Path | None:
    """The decoder of ``encoder`` beside it, else in the zoo's models (the shipped encoder's: it only
    draws reconstructions, so the wheel leaves it out), else None."""
    from fwcli.models import zoo_dir

    stem = decoder_stem(encoder)
    zoo = zoo_dir()
    for candidate in (stem, *([zoo / "models" / stem.name] if zoo else [])):
        if beside(candidate, ".json").is_file():
            return candidate
    return None


class LatentEncoder:
    """(H, W) depth in metres -> (K,) float32 latent, the env's 256-d state."""

    def __init__(self, encoder: DepthEncoder, stem: Path = ENCODER_STEM):
        self.encoder = encoder.eval()
        self.latent_dim = encoder.latent_dim
        self.stem = stem
        """Where its weights are: a policy's manifest records them (``encoder_record``)."""
        self._frozen: dict[tuple[int, ...], torch.nn.Module] = {}

    def __call__(self, depth: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            x = torch.from_numpy(fill_holes(depth).astype(np.float32))[None, None]
            return self._graph(x)(x)[0].numpy()

    def _graph(self, x: torch.Tensor) -> torch.nn.Module:
        """The encoder traced and frozen for this frame size: batch norms folded into the convs
        and one graph instead of eager dispatch, a third of eager's time on one core
        (benchmarks/bench_default.py); the latent agrees with eager's to float rounding (tested)."""
        if x.shape not in self._frozen:
            # torch.jit is deprecated for torch.compile, which needs a compiler and seconds per
            # process: too slow for a worker that may fly a few episodes. Without jit: eager.
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                try:
                    self._frozen[x.shape] = torch.jit.freeze(torch.jit.trace(self.encoder, x))
                except AttributeError:  # a torch without jit
                    self._frozen[x.shape] = self.encoder
        return self._frozen[x.shape]


def load_encoder(stem: Path = ENCODER_STEM) -> LatentEncoder:
    manifest = read_manifest(stem)
    encoder = DepthEncoder(EncoderConfig.from_dict(manifest["config"]))
    load_weights(encoder, stem, manifest)
    return LatentEncoder(encoder, stem)


def encoder_record(stem: Path) -> dict:
    """What a policy's manifest says of the encoder it was trained on."""
    return {"name": stem.name, "path": str(stem), "weights_sha256": read_manifest(stem)["weights_sha256"]}


def policy_encoder(manifest: dict) -> LatentEncoder:
    """The encoder a policy was trained on, as its manifest names it (a shipped one by name,
    else at the path it was trained with), checked by hash; manifests older than the record
    mean the shipped 'encoder'."""
    from fwcli.errors import UserError

    record = manifest.get("encoder")
    if record is None:
        return load_encoder()
    for stem in (*(d / record["name"] for d in model_dirs()), Path(record["path"])):
        if beside(stem, ".json").is_file() and read_manifest(stem)["weights_sha256"] == record["weights_sha256"]:
            return load_encoder(stem)
    raise UserError(f"the policy was trained on encoder '{record['name']}' (sha256 "
                    f"{record['weights_sha256'][:12]}...), found neither in {MODELS_DIR} (nor the zoo's models) "
                    f"nor at {record['path']}")


def load_mono(stem: Path = MONO_STEM) -> MonoDepthNet:
    manifest = read_manifest(stem)
    net = MonoDepthNet(MonoConfig.from_dict(manifest["config"]))
    load_weights(net, stem, manifest)
    return net.eval()


def preview(scene_ref: str, path: str | None, look: int | None = None) -> tuple[tuple[np.ndarray, ...], str, dict]:
    """(RGB, true depth, mono depth, the autoencoder's reconstruction) from a flight path's start,
    a title naming the pose, and the mono estimate's errors on that frame (``fwcli perception
    show`` draws them side by side). ``look``: the RGB frame under the appearance drawn from this
    seed (``Appearance.for_world``); None: the scene's shipped look."""
    from fwcli.errors import UserError
    from fwcli.perception.encoder import AutoEncoder, EncoderConfig
    from fwcli.perception.mono import depth_errors
    from fwcli.world.mission import load_mission
    from fwcli.world.render import Appearance, RgbCamera, scene_kind
    from fwcli.world.scene import load_scene

    scene = load_scene(scene_ref)
    mission, _ = load_mission(scene.name, scene)
    names = [p.name for p in mission.paths]
    if path is not None and path not in names:
        raise UserError(f"no flight path '{path}' (paths: {', '.join(names)})")
    p = mission.path(path or names[0])
    kind = scene_kind(scene)
    appearance = None if look is None else Appearance.for_world(kind, look)
    rgb, depth = RgbCamera(scene.mesh, kind=kind, appearance=appearance).render(
        (*p.start_xy, mission.altitude_m), 0.0, 0.0, math.radians(p.heading_deg))
    with torch.no_grad():
        est = load_mono()(torch.from_numpy(rgb).permute(2, 0, 1)[None].float())[0, 0].numpy()
        ae = AutoEncoder(EncoderConfig.from_dict({**read_manifest(ENCODER_STEM)["config"], "bands": 0}))
        load_weights(ae.encoder, ENCODER_STEM)
        decoder = find_decoder(ENCODER_STEM)
        recon = None
        if decoder is not None:
            load_weights(ae.decoder, decoder)
            recon = ae.eval()(torch.from_numpy(depth)[None, None])[0, 0].numpy()
    errors = depth_errors(est, depth)
    seen = "" if look is None else f", look {look}"
    return (rgb, depth, est, recon), f"{scene.name} / {p.name}{seen}: mono AbsRel {errors['abs_rel']:.3f}", errors
