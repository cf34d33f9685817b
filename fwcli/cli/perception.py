"""``fwcli perception``: collect frames, train the encoder and the monocular depth net, show them."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import err_console, out_console, progress

app = typer.Typer(help="Depth frames, the StarNet-style encoder and monocular depth.", no_args_is_help=True)


@app.command("collect")
def collect(
    out: Annotated[Path, typer.Option(help="Where to write the frames (.npz).")] = Path("runs/perception/train.npz"),
    seeds: Annotated[str, typer.Option(help="Generator seeds of the worlds, comma-separated (0 = the shipped scenes, held out).")] = "1,2,3",
    frames: Annotated[int, typer.Option(help="Frames per scene.", min=1)] = 300,
    sample_seed: Annotated[int, typer.Option(help="Seed of the pose sampling.", min=0)] = 0,
) -> None:
    """Render depth and RGB frames along the missions' paths in generated worlds."""
    import numpy as np

    from fwcli.errors import UserError
    from fwcli.perception.dataset import CollectConfig
    from fwcli.perception.dataset import collect as collect_frames

    try:
        seed_list = tuple(int(s) for s in seeds.split(",") if s.strip())
    except ValueError:
        raise UserError(f"--seeds must be comma-separated whole numbers, got '{seeds}'") from None
    if not seed_list or any(s < 0 for s in seed_list):
        raise UserError("--seeds needs at least one seed >= 0")
    config = CollectConfig(seeds=seed_list, frames_per_scene=frames, sample_seed=sample_seed)
    total = len(config.kinds) * len(seed_list) * frames
    with progress() as bar:
        task = bar.add_task("frames", total=total)
        data = collect_frames(config, on_frame=lambda k: bar.advance(task, k))
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **data)
    out_console.print(f"wrote {len(data['depth'])} frames from {', '.join(map(str, data['scene_names']))} to {out}")


def _train(kind: str, data: Path, held_out: Path | None, epochs: int, batch: int, lr: float, seed: int, out: Path) -> None:
    import numpy as np
    import torch

    from fwcli.errors import UserError
    from fwcli.evaluate.runner import file_sha256, git_revision
    from fwcli.perception import train as T
    from fwcli.perception.encoder import AutoEncoder, EncoderConfig, parameter_count
    from fwcli.perception.mono import MonoConfig, MonoDepthNet, depth_errors
    from fwcli.perception.weights import save_weights
    from fwcli.report.training_plot import plot_curve

    if not data.is_file():
        raise UserError(f"{data}: no such data file (make one with 'fwcli perception collect')")
    frames = np.load(data)
    depth, rgb = frames["depth"], frames["rgb"]
    config = T.TrainConfig(epochs=epochs, batch=batch, lr=lr, seed=seed)
    torch.manual_seed(seed)
    if kind == "encoder":
        model = AutoEncoder(EncoderConfig())
        batches, loss = T.depth_batches(depth), T.ae_loss
    else:
        model = MonoDepthNet(MonoConfig())
        batches, loss = T.rgb_depth_batches(rgb, depth), T.mono_loss
    out.parent.mkdir(parents=True, exist_ok=True)
    checkpoint = out.with_suffix(".ckpt")
    steps = epochs * math.ceil(len(depth) * (1 - config.val_fraction) / batch)
    with progress() as bar:
        task = bar.add_task(f"training {kind}", total=steps)
        curve = T.fit(model, batches, loss, len(depth), config, checkpoint,
                      on_batch=lambda e, v: bar.update(task, advance=1, description=f"training {kind} (epoch {e + 1}, loss {v:.4f})"))
    metrics = {"val_loss": curve["val"][-1]}
    if held_out is not None:
        test = np.load(held_out)
        model.eval()
        with torch.no_grad():
            if kind == "encoder":
                metrics["held_out_l1_m"] = float(T.evaluate(model, T.depth_batches(test["depth"]), loss,
                                                            np.arange(len(test["depth"])), batch) * 200.0)
            else:
                by_scene = {}
                for s, name in enumerate(test["scene_names"]):
                    idx = np.flatnonzero(test["scene"] == s)
                    pred = np.concatenate([model(torch.from_numpy(test["rgb"][idx[i:i + 16]]).permute(0, 3, 1, 2).float())[:, 0].numpy()
                                           for i in range(0, len(idx), 16)])
                    by_scene[str(name)] = depth_errors(pred, test["depth"][idx].astype(np.float32))
                metrics["held_out"] = by_scene
    module = model.encoder if kind == "encoder" else model
    manifest = {
        "command": " ".join(["fwcli", *sys.argv[1:]]),
        "seed": seed, "git_revision": git_revision(),
        "data": {"file": str(data), "sha256": file_sha256(data), "frames": int(len(depth)),
                 "scenes": [str(s) for s in frames["scene_names"]]},
        "held_out_data": None if held_out is None else {"file": str(held_out), "sha256": file_sha256(held_out)},
        "train_config": config.__dict__, "config": module.config.to_dict(),
        "parameters": parameter_count(module), "curve": curve, "metrics": metrics,
    }
    pt, js = save_weights(module, out, manifest)
    if kind == "encoder":
        # The decoder ships beside the encoder only so reconstructions can be shown.
        save_weights(model.decoder, out.with_name("decoder"), {**manifest, "config": model.decoder.config.to_dict(),
                                                                "parameters": parameter_count(model.decoder)})
    png = plot_curve(curve, out.with_suffix(".png"), f"{kind}: loss per epoch")
    checkpoint.unlink(missing_ok=True)
    out_console.print(f"wrote {pt}, {js}, {png}")
    out_console.print(f"metrics: {metrics}")


Data = Annotated[Path, typer.Option(help="Frames from 'fwcli perception collect'.", dir_okay=False)]
HeldOut = Annotated[Path | None, typer.Option(help="Frames of the shipped scenes, for the held-out figures.", dir_okay=False)]
Epochs = Annotated[int, typer.Option(min=1)]
Batch = Annotated[int, typer.Option(min=1)]
Rate = Annotated[float, typer.Option(min=0.0)]
Seed = Annotated[int, typer.Option(min=0)]
Stem = Annotated[Path, typer.Option(help="Weights stem (.pt, .json and .png are written).")]
TRAIN_DATA = Path("runs/perception/train.npz")


@app.command("train-encoder")
def train_encoder(data: Data = TRAIN_DATA, held_out: HeldOut = None, epochs: Epochs = 8, batch: Batch = 16,
                  lr: Rate = 2e-3, seed: Seed = 0, out: Stem = Path("runs/perception/encoder")) -> None:
    """Train the StarNet-style encoder as a depth autoencoder (resumes from its checkpoint)."""
    _train("encoder", data, held_out, epochs, batch, lr, seed, out)


@app.command("train-depth")
def train_depth(data: Data = TRAIN_DATA, held_out: HeldOut = None, epochs: Epochs = 8, batch: Batch = 16,
                lr: Rate = 2e-3, seed: Seed = 0, out: Stem = Path("runs/perception/mono_depth")) -> None:
    """Train the monocular depth network on rendered RGB / depth pairs (resumes from its checkpoint);
    with --held-out, reports AbsRel, RMSE and delta < 1.25 on each shipped scene."""
    _train("mono", data, held_out, epochs, batch, lr, seed, out)


@app.command("show")
def show(
    scene: Annotated[str, typer.Option(help="A shipped scene or a scene path.")] = "city",
    path: Annotated[str | None, typer.Option(help="Flight path whose start is the pose (default: the first).")] = None,
    out: Annotated[Path, typer.Option(help="PNG to write.")] = Path("runs/perception/show.png"),
) -> None:
    """RGB, true depth, estimated (mono) depth and the autoencoder's reconstruction, side by side."""
    import torch

    from fwcli.errors import UserError
    from fwcli.models import MODELS_DIR
    from fwcli.perception.encoder import AutoEncoder, EncoderConfig
    from fwcli.perception.models import ENCODER_STEM, load_mono
    from fwcli.perception.mono import depth_errors
    from fwcli.perception.weights import load_weights, read_manifest
    from fwcli.report.training_plot import plot_perception
    from fwcli.world.mission import load_mission
    from fwcli.world.render import RgbCamera
    from fwcli.world.scene import load_scene

    the_scene = load_scene(scene)
    mission, _ = load_mission(the_scene.name, the_scene)
    names = [p.name for p in mission.paths]
    if path is not None and path not in names:
        raise UserError(f"no flight path '{path}' (paths: {', '.join(names)})")
    p = mission.path(path or names[0])
    kind = str(the_scene.meta.get("generator") or "generic").replace("_", "-")
    rgb, depth = RgbCamera(the_scene.mesh, kind=kind).render((*p.start_xy, mission.altitude_m), 0.0, 0.0,
                                                              math.radians(p.heading_deg))
    mono = load_mono()
    with torch.no_grad():
        est = mono(torch.from_numpy(rgb).permute(2, 0, 1)[None].float())[0, 0].numpy()
        ae = AutoEncoder(EncoderConfig.from_dict(read_manifest(ENCODER_STEM)["config"]))
        decoder_stem = MODELS_DIR / "decoder"
        load_weights(ae.encoder, ENCODER_STEM)
        load_weights(ae.decoder, decoder_stem)
        recon = ae.eval()(torch.from_numpy(depth)[None, None])[0, 0].numpy()
    errors = depth_errors(est, depth)
    png = plot_perception(rgb, depth, est, recon, out, f"{the_scene.name} / {p.name}: mono AbsRel {errors['abs_rel']:.3f}")
    err_console.print(f"mono depth on this frame: {errors}")
    out_console.print(f"wrote {png}")
