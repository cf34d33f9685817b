"""What int8's error in the encoder latent does to a policy's actions, and what might shrink it.

    python benchmarks/int8_noise.py [--method dagger-aim6] [--frames 200] [--qat-epochs 4] [--qat-loss latent|policy]

On the export check's states (``fwcli.deploy.export.check_frames`` x 10 random state features,
as ``fwcli export --check`` uses), torch's fp32 action against:

1. the latent of the shipped int8 quantisation (onnxruntime, stages 2-3) with its error scaled
   by k before the actor, and Gaussian noise of a given sd: how small the error must be;
2. a torch model of that quantisation (BN folded into the convolutions, int8 per-tensor weights,
   uint8 per-tensor activations at every tensor's calibrated min / max), checked against
   onnxruntime's error; then each error source alone, ranges clipped at percentiles, ranges taken
   per frame, and onnxruntime's dynamic quantisation of the same stages;
3. with ``--qat-epochs``: quantisation-aware fine-tuning of stages 2-3 through that model on
   frames of other training worlds (seed 2), to match the fp32 latent (``latent``: its squared
   error) or the actor's choices on it (``policy``: the KL between the actor's action
   distributions on the two latents, at random state features, sharpened at temperature 0.1).
"""

from __future__ import annotations

import argparse
import copy
import shutil
import tempfile
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from fwcli.deploy import export as ex
from fwcli.deploy.onnxrt import onnx_libs, session
from fwcli.perception.encoder import nearest_pool

SCALES = (1.0, 0.5, 0.3, 0.2, 0.1, 0.05)
NOISE_SD = (0.001, 0.003, 0.01)
MARGINS = (0.001, 0.01, 0.1)


class ActivationQuant(nn.Module):
    """uint8 per-tensor fake quantisation at a calibrated [lo, hi]; passes through (and widens the
    range) while ``observing``, or quantises at each frame's own range with ``per_frame``."""

    def __init__(self):
        super().__init__()
        self.lo, self.hi = torch.tensor(0.0), torch.tensor(0.0)
        self.observing, self.enabled, self.per_frame = True, True, False

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.observing:
            self.lo, self.hi = torch.minimum(self.lo, x.min().detach()), torch.maximum(self.hi, x.max().detach())
            return x
        if not self.enabled:
            return x
        if self.per_frame:
            lo = x.detach().amin(dim=(1, 2, 3), keepdim=True).clamp(max=0.0)
            hi = x.detach().amax(dim=(1, 2, 3), keepdim=True).clamp(min=0.0)
            scale = (hi - lo).clamp_min(1e-8) / 255.0
            zero = torch.round(-lo / scale)
            return x + ((torch.clamp(torch.round(x / scale) + zero, 0, 255) - zero) * scale - x).detach()
        scale = float((self.hi - self.lo).clamp_min(1e-8)) / 255.0
        zero = int(np.clip(round(-float(self.lo) / scale), 0, 255))
        return torch.fake_quantize_per_tensor_affine(x, scale, zero, 0, 255)


class QuantConv(nn.Module):
    """A convolution (BN folded in) with int8 per-tensor symmetric weights and a quantised output."""

    def __init__(self, conv: nn.Conv2d):
        super().__init__()
        self.conv, self.out, self.int8_weights = conv, ActivationQuant(), True

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        c, w = self.conv, self.conv.weight
        if self.int8_weights:
            scale = float(w.detach().abs().max().clamp_min(1e-8)) / 127.0
            w = torch.fake_quantize_per_tensor_affine(w, scale, 0, -127, 127)
        return self.out(nn.functional.conv2d(x, w, c.bias, c.stride, c.padding, c.dilation, c.groups))


def folded(conv_bn: nn.Sequential) -> nn.Conv2d:
    return fuse_conv_bn_eval(conv_bn[0], conv_bn[1])


class QuantStar(nn.Module):
    """``fwcli.perception.encoder.StarBlock`` with every tensor quantised as onnxruntime does."""

    def __init__(self, block):
        super().__init__()
        self.dw1, self.g = QuantConv(folded(block.dw1)), QuantConv(folded(block.g))
        self.f1, self.f2, self.dw2 = (QuantConv(copy.deepcopy(c)) for c in (block.f1, block.f2, block.dw2))
        self.relu, self.mul, self.add = ActivationQuant(), ActivationQuant(), ActivationQuant()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.dw1(x)
        y = self.mul(self.relu(torch.clamp(self.f1(y), 0.0, 6.0)) * self.f2(y))
        return self.add(x + self.dw2(self.g(y)))


class QuantTail(nn.Module):
    """The encoder's stages 2-3 quantised, then its fp32 pooling and head; ``front`` is the fp32
    part before them (frozen, computed once per frame)."""

    def __init__(self, encoder):
        super().__init__()
        self.encoder, self.first = encoder, min(ex.INT8_STAGES)
        self.input = ActivationQuant()
        self.stages = nn.ModuleList(nn.Sequential(QuantConv(folded(encoder.stages[i][0])),
                                                  *[QuantStar(b) for b in encoder.stages[i][1:]])
                                    for i in ex.INT8_STAGES)

    def front(self, depth: torch.Tensor) -> torch.Tensor:
        e = self.encoder
        x = e.stem(nearest_pool(depth, e.config.input_pool) / e.config.max_range_m)
        return e.stages[:self.first](x)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.input(x)
        for stage in self.stages:
            x = stage(x)
        return self.encoder.head(torch.flatten(nn.functional.adaptive_avg_pool2d(x, 1), 1))

    def quantisers(self) -> list[tuple[str, ActivationQuant]]:
        return [(n, m) for n, m in self.named_modules() if isinstance(m, ActivationQuant)]


def batched(f, x: torch.Tensor, n: int = 64) -> torch.Tensor:
    with torch.no_grad():
        return torch.cat([f(x[i:i + n]) for i in range(0, len(x), n)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="dagger-aim6")
    ap.add_argument("--frames", type=int, default=200, help="check frames (x 10 states each)")
    ap.add_argument("--qat-epochs", type=int, default=0)
    ap.add_argument("--qat-frames", type=int, default=1200)
    ap.add_argument("--qat-loss", choices=("latent", "policy"), default="latent")
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    encoder, actor, _, _, options = ex.policy_parts(args.method)
    encoder, actor = encoder.eval().requires_grad_(False), actor.eval().requires_grad_(False)
    frames = torch.from_numpy(np.nan_to_num(ex.check_frames(args.frames), nan=0.0))
    per = 10
    features = torch.from_numpy(ex.random_features(len(frames) * per, options, np.random.default_rng(1)))
    latent = batched(encoder, frames)

    def actions(z: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            return actor(torch.cat([z.repeat_interleave(per, 0), features], 1)).argmax(1)

    with torch.no_grad():
        logits = actor(torch.cat([latent.repeat_interleave(per, 0), features], 1))
    reference = logits.argmax(1)
    top2 = logits.sort(1).values[:, -2:]
    gap = top2[:, 1] - top2[:, 0]

    def agreement(z: torch.Tensor) -> str:
        return f"{100 * (actions(z) == reference).float().mean():.2f} %"

    def error(z: torch.Tensor) -> str:
        return f"{float(((z - latent) ** 2).mean().sqrt()):.4f}"

    print(f"{args.method}, {len(reference)} states: median gap of torch's two best logits {gap.median():.3f}; "
          + ", ".join(f"{100 * (gap < m).float().mean():.2f} % under {m:g}" for m in MARGINS)
          + f"; latent sd {float(latent.std(0).mean()):.3f} a dimension\n")

    # 1. onnxruntime's int8 latent, its error scaled.
    onnx, _ = onnx_libs()
    from onnxruntime.quantization import QuantType, quantize_dynamic

    calibration = ex.calibration_frames(ex.CALIBRATION_FRAMES)  # for the torch model below
    tmp = Path(tempfile.mkdtemp())
    try:
        ex.export_int8_encoder(encoder, tmp / "static.onnx")  # as the export quantises the policy
        ex.export_encoder(encoder, tmp / "encoder.onnx")
        keep = [n.name for n in onnx.load(str(tmp / "encoder.onnx")).graph.node if not ex.in_int8_stages(n.name)]
        quantize_dynamic(str(tmp / "encoder.onnx"), str(tmp / "dynamic.onnx"), weight_type=QuantType.QInt8,
                         nodes_to_exclude=keep)
        x = frames.numpy()
        ort = {}
        for k in ("static", "dynamic"):
            graph = session(tmp / f"{k}.onnx")  # one session per graph, not one per batch
            ort[k] = torch.from_numpy(np.concatenate([graph.run(None, {"depth": x[i:i + 32]})[0]
                                                      for i in range(0, len(x), 32)]))
    finally:
        shutil.rmtree(tmp)
    int8 = ort["static"]
    print(f"onnxruntime int8 (stages {', '.join(map(str, ex.INT8_STAGES))}): latent error rms {error(int8)} "
          f"(of which the mean {float((int8 - latent).mean()):.4f}), actions equal {agreement(int8)}\n")
    print("| the latent the actor reads | actions equal to torch's |\n|---|---|")
    for k in SCALES:
        print(f"| fp32 + {k:g} x int8's error | {agreement(latent + k * (int8 - latent))} |")
    rng = torch.Generator().manual_seed(0)
    for sd in NOISE_SD:
        noisy = latent + sd * torch.randn(latent.shape, generator=rng)
        print(f"| fp32 + Gaussian noise, sd {sd:g} | {agreement(noisy)} |")

    # 2. the torch model of the same quantisation, and variants of it.
    tail = QuantTail(copy.deepcopy(encoder)).eval()
    cal = torch.from_numpy(np.nan_to_num(calibration, nan=0.0))
    batched(lambda d: tail(tail.front(d)), cal)
    quantisers = tail.quantisers()
    for _, q in quantisers:
        q.observing = False
    front = batched(tail.front, frames)
    model = batched(tail, front)
    print("\n| quantisation | latent error rms | actions equal |\n|---|---|---|")
    print(f"| onnxruntime static (shipped) | {error(int8)} | {agreement(int8)} |")
    print(f"| the torch model of it | {error(model)} | {agreement(model)} |")
    convs = [m for m in tail.modules() if isinstance(m, QuantConv)]
    for _, q in quantisers:
        q.enabled = False
    z = batched(tail, front)
    print(f"| its weights alone (activations fp32) | {error(z)} | {agreement(z)} |")
    for c in convs:
        c.int8_weights = False
    alone = []
    for name, q in quantisers:
        q.enabled = True
        alone.append((float(((batched(tail, front) - latent) ** 2).mean().sqrt()), name))
        q.enabled = False
    worst = sorted(alone, reverse=True)[:3]
    print(f"| one activation alone, of {len(alone)}: the worst three | "
          + ", ".join(f"{e:.4f} ({n})" for e, n in worst) + " | |")
    for c in convs:
        c.int8_weights = True
    for _, q in quantisers:
        q.enabled = True
    ranges = {n: (q.lo.clone(), q.hi.clone()) for n, q in quantisers}
    samples = {n: [] for n, _ in quantisers}
    hooks = [q.register_forward_hook(lambda m, i, o, n=n: samples[n].append(i[0].detach().flatten()[::7]))
             for n, q in quantisers]
    batched(tail, batched(tail.front, cal))
    for h in hooks:
        h.remove()
    for p in (99.999, 99.99, 99.9):
        for n, q in quantisers:
            v = torch.cat(samples[n])[:16_000_000]
            q.lo, q.hi = torch.quantile(v, 1 - p / 100).clamp(max=0.0), torch.quantile(v, p / 100)
        z = batched(tail, front)
        print(f"| ranges clipped at the {p:g}th percentile | {error(z)} | {agreement(z)} |")
    for n, q in quantisers:
        q.lo, q.hi = ranges[n]
        q.per_frame = True
    z = batched(tail, front)
    print(f"| ranges per frame (the torch model) | {error(z)} | {agreement(z)} |")
    print(f"| onnxruntime dynamic (ranges per frame, convolutions only) | {error(ort['dynamic'])} | "
          f"{agreement(ort['dynamic'])} |")
    for _, q in quantisers:
        q.per_frame = False

    # 3. quantisation-aware fine-tuning, ranges fixed at the calibration's.
    if args.qat_epochs:
        train = torch.from_numpy(np.nan_to_num(ex.world_frames(args.qat_frames, 2, sample_seed=5), nan=0.0))
        train_front, train_latent = batched(tail.front, train), batched(encoder, train)
        params = [p for s in tail.stages for p in s.parameters()]
        for p in params:
            p.requires_grad_(True)
        optimiser = torch.optim.Adam(params, lr=1e-4)
        train_features = torch.from_numpy(ex.random_features(20_000, options, np.random.default_rng(7)))
        draw = torch.Generator().manual_seed(1)
        for epoch in range(args.qat_epochs):
            order = torch.randperm(len(train))
            for i in range(0, len(train), 32):
                b = order[i:i + 32]
                z = tail(train_front[b])
                if args.qat_loss == "latent":
                    loss = ((z - train_latent[b]) ** 2).mean()
                else:  # four random states a frame
                    f = train_features[torch.randint(0, len(train_features), (4 * len(b),), generator=draw)]
                    log_p = [nn.functional.log_softmax(actor(torch.cat([y.repeat_interleave(4, 0), f], 1)) / 0.1,
                                                       dim=1) for y in (z, train_latent[b])]
                    loss = nn.functional.kl_div(log_p[0], log_p[1], log_target=True, reduction="batchmean")
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
            z = batched(tail, front)
            print(f"| QAT ({args.qat_loss}) epoch {epoch + 1}, {len(train)} frames of seed-2 worlds | {error(z)} | "
                  f"{agreement(z)} |", flush=True)


if __name__ == "__main__":
    main()
