"""The shipped perception models: load them, and wrap the encoder for the env."""

from __future__ import annotations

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

    def batch(self, depth: np.ndarray) -> np.ndarray:
        """(B, H, W) -> (B, K), for parallel envs."""
        with torch.no_grad():
            x = torch.from_numpy(np.nan_to_num(depth, nan=0.0).astype(np.float32))[:, None]
            return self.encoder(x).numpy()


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
