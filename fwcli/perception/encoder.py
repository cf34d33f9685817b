"""A StarNet-style depth encoder ("Rewrite the Stars", Ma et al., CVPR 2024) and its decoder.

The core of a star block is the element-wise product of two linear branches,
act(W1 x) * (W2 x), which maps into a high-dimensional implicit feature space at the cost of a
narrow network. Blocks: depthwise 7x7 -> two 1x1 branches multiplied -> 1x1 -> depthwise 7x7,
residual. Stages downsample with a strided 3x3 conv. Input: one depth map (B, 1, 224, 224) in
metres; output: a K = 256 latent.

``input_pool`` > 1 first shrinks the frame by keeping the nearest return of each block (a min
over its pixels, no-returns aside): a thin cable or a pole's edge survives the shrink, which an
average or a coarser camera would thin out; the network then costs ``input_pool``^2 less.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class EncoderConfig:
    widths: tuple[int, ...] = (16, 32, 64, 128)
    """Channels of each stage (StarNet-S1: 24, 48, 96, 192)."""
    depths: tuple[int, ...] = (1, 1, 2, 1)
    """Star blocks per stage (StarNet-S1: 2, 2, 8, 3)."""
    mlp_ratio: int = 3
    latent_dim: int = 256
    image_px: int = 224
    max_range_m: float = 200.0
    """Depth is divided by this before the network sees it."""
    input_pool: int = 1
    """The frame is shrunk by this factor, nearest return kept, before the stem."""
    bands: int = 0
    """With > 0, training also reads the nearest surface in each of this many column bands out
    of the latent (``BandHead``), so the latent has to say where a near obstacle is."""

    @property
    def network_px(self) -> int:
        """The side of the frame the network itself sees."""
        return self.image_px // self.input_pool

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> EncoderConfig:
        return cls(**{**d, "widths": tuple(d["widths"]), "depths": tuple(d["depths"])})


STARNET_S1 = EncoderConfig(widths=(24, 48, 96, 192), depths=(2, 2, 8, 3), mlp_ratio=4)


def nearest_pool(depth: torch.Tensor, k: int) -> torch.Tensor:
    """(B, 1, H, W) -> (B, 1, H / k, W / k): the nearest positive depth of each k x k block; a
    block with no return at all (0 or NaN: dropout or a hole) stays 0. Scalars, not full-size
    constant frames: an exported graph then builds none per call."""
    if k == 1:
        return depth
    far = torch.finfo(depth.dtype).max
    x = -nn.functional.max_pool2d(-torch.where(depth > 0, depth, far), k)  # NaN > 0 is false: no return
    return torch.where(x < far, x, 0.0)


def conv_bn(cin: int, cout: int, k: int, stride: int = 1, groups: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, k, stride, k // 2, groups=groups, bias=False), nn.BatchNorm2d(cout))


class StarBlock(nn.Module):
    def __init__(self, dim: int, mlp_ratio: int):
        super().__init__()
        self.dw1 = conv_bn(dim, dim, 7, groups=dim)
        self.f1 = nn.Conv2d(dim, mlp_ratio * dim, 1)
        self.f2 = nn.Conv2d(dim, mlp_ratio * dim, 1)
        self.g = conv_bn(mlp_ratio * dim, dim, 1)
        self.dw2 = nn.Conv2d(dim, dim, 7, 1, 3, groups=dim)
        self.act = nn.ReLU6()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.dw1(x)
        y = self.act(self.f1(y)) * self.f2(y)  # the star operation
        return x + self.dw2(self.g(y))


class DepthEncoder(nn.Module):
    """(B, 1, H, W) depth in metres -> (B, K) latent."""

    def __init__(self, config: EncoderConfig = EncoderConfig()):
        super().__init__()
        self.config = config
        c = config
        self.stem = nn.Sequential(conv_bn(1, c.widths[0], 3, stride=2), nn.ReLU6())
        stages, cin = [], c.widths[0]
        for width, depth in zip(c.widths, c.depths, strict=True):
            stages.append(nn.Sequential(conv_bn(cin, width, 3, stride=2),
                                        *[StarBlock(width, c.mlp_ratio) for _ in range(depth)]))
            cin = width
        self.stages = nn.Sequential(*stages)
        self.head = nn.Linear(cin, c.latent_dim)

    @property
    def latent_dim(self) -> int:
        return self.config.latent_dim

    def forward(self, depth: torch.Tensor) -> torch.Tensor:
        x = nearest_pool(depth, self.config.input_pool) / self.config.max_range_m
        x = self.stages(self.stem(x))
        return self.head(torch.flatten(nn.functional.adaptive_avg_pool2d(x, 1), 1))


class DepthDecoder(nn.Module):
    """(B, K) latent -> (B, 1, h, w) depth in metres (the frame the network sees, after its
    ``input_pool``), for training the encoder as an autoencoder."""

    def __init__(self, config: EncoderConfig = EncoderConfig()):
        super().__init__()
        self.config = config
        # A narrow seed (7 x 7 at 224 px) doubled up to five times keeps the decoder small: it
        # only exists to train the encoder.
        px, width = config.network_px, 32
        doublings = next(d for d in range(5, -1, -1) if px % (1 << d) == 0)
        self.start = px >> doublings
        if doublings < 4:
            raise ValueError(f"the decoder needs the network's frame to be a multiple of 16 px, got {px}")
        self.fc = nn.Linear(config.latent_dim, width * self.start * self.start)
        layers, cin = [], width
        for cout in (64, 48, 32, 16, 8)[-doublings:]:
            layers += [nn.ConvTranspose2d(cin, cout, 4, 2, 1), nn.BatchNorm2d(cout), nn.ReLU()]
            cin = cout
        self.up = nn.Sequential(*layers[:-2], nn.Conv2d(cin, 1, 3, 1, 1))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        x = self.fc(z).view(len(z), -1, self.start, self.start)
        return torch.sigmoid(self.up(x)) * self.config.max_range_m


class BandHead(nn.Module):
    """(B, K) latent -> (B, bands) log of the nearest surface in each column band, for training
    only (``nearest_per_band`` gives the target)."""

    def __init__(self, config: EncoderConfig):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(config.latent_dim, 128), nn.ReLU(), nn.Linear(128, config.bands))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.net(z)


class AutoEncoder(nn.Module):
    def __init__(self, config: EncoderConfig = EncoderConfig()):
        super().__init__()
        self.encoder = DepthEncoder(config)
        self.decoder = DepthDecoder(config)
        self.bands = BandHead(config) if config.bands > 0 else None

    def forward(self, depth: torch.Tensor) -> torch.Tensor:
        return self.decoder(self.encoder(depth))


def parameter_count(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
