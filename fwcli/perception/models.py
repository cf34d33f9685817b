"""The shipped perception models: load them, and wrap the encoder for the env."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch

from fwcli.models import MODELS_DIR
from fwcli.perception.encoder import DepthEncoder, EncoderConfig
from fwcli.perception.mono import MonoConfig, MonoDepthNet
from fwcli.perception.weights import load_weights, read_manifest

ENCODER_STEM = MODELS_DIR / "encoder"
MONO_STEM = MODELS_DIR / "mono_depth"


class LatentEncoder:
    """(H, W) depth in metres -> (K,) float32 latent, the env's 256-d state."""

    def __init__(self, encoder: DepthEncoder):
        self.encoder = encoder.eval()
        self.latent_dim = encoder.latent_dim

    def __call__(self, depth: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            x = torch.from_numpy(np.nan_to_num(depth, nan=0.0).astype(np.float32))[None, None]
            return self.encoder(x)[0].numpy()


def load_encoder(stem: Path = ENCODER_STEM) -> LatentEncoder:
    manifest = read_manifest(stem)
    encoder = DepthEncoder(EncoderConfig.from_dict(manifest["config"]))
    load_weights(encoder, stem, manifest)
    return LatentEncoder(encoder)


def load_mono(stem: Path = MONO_STEM) -> MonoDepthNet:
    manifest = read_manifest(stem)
    net = MonoDepthNet(MonoConfig.from_dict(manifest["config"]))
    load_weights(net, stem, manifest)
    return net.eval()


def preview(scene_ref: str, path: str | None, out: Path) -> tuple[Path, dict]:
    """RGB, true depth, mono depth and the autoencoder's reconstruction from a flight path's start,
    side by side, as a PNG (``.png`` is added when ``out`` lacks it). Returns the PNG's path and
    the mono estimate's errors on that frame."""
    from fwcli.errors import UserError
    from fwcli.perception.encoder import AutoEncoder, EncoderConfig
    from fwcli.perception.mono import depth_errors
    from fwcli.report.training_plot import plot_perception
    from fwcli.world.mission import load_mission
    from fwcli.world.render import RgbCamera, scene_kind
    from fwcli.world.scene import load_scene

    scene = load_scene(scene_ref)
    mission, _ = load_mission(scene.name, scene)
    names = [p.name for p in mission.paths]
    if path is not None and path not in names:
        raise UserError(f"no flight path '{path}' (paths: {', '.join(names)})")
    p = mission.path(path or names[0])
    rgb, depth = RgbCamera(scene.mesh, kind=scene_kind(scene)).render((*p.start_xy, mission.altitude_m), 0.0, 0.0,
                                                                      math.radians(p.heading_deg))
    with torch.no_grad():
        est = load_mono()(torch.from_numpy(rgb).permute(2, 0, 1)[None].float())[0, 0].numpy()
        ae = AutoEncoder(EncoderConfig.from_dict(read_manifest(ENCODER_STEM)["config"]))
        load_weights(ae.encoder, ENCODER_STEM)
        load_weights(ae.decoder, MODELS_DIR / "decoder")
        recon = ae.eval()(torch.from_numpy(depth)[None, None])[0, 0].numpy()
    errors = depth_errors(est, depth)
    png = out if out.suffix == ".png" else out.with_name(out.name + ".png")
    png.parent.mkdir(parents=True, exist_ok=True)
    plot_perception(rgb, depth, est, recon, png, f"{scene.name} / {p.name}: mono AbsRel {errors['abs_rel']:.3f}")
    return png, errors
