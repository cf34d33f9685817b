"""``fwcli perception``: collect frames, train the encoder and the monocular depth net, show them."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import err_console, out_console, progress

app = typer.Typer(help="Depth frames, the StarNet-style encoder and monocular depth.", no_args_is_help=True)


@app.command("collect")
def collect(
    out: Annotated[Path, typer.Option(help="Where to write the frames (.npz).")] = Path("runs/perception/train.npz"),
    worlds: Annotated[str, typer.Option(help="fixed: poses along the paths of generated worlds of --seeds (depth and RGB); stream, stream-hard or stream-wide: the frames --methods see flying --count worlds of the training stream (depth only).")] = "fixed",
    seeds: Annotated[str, typer.Option(help="fixed: generator seeds of the worlds, comma-separated (0 = the shipped scenes, held out).")] = "1,2,3",
    frames: Annotated[int, typer.Option(help="fixed: frames per scene.", min=1)] = 300,
    sample_seed: Annotated[int, typer.Option(help="fixed: seed of the pose sampling; stream: the stream's seed.", min=0)] = 0,
    count: Annotated[int, typer.Option(help="stream: worlds to fly, the kinds in turn.", min=1)] = 40,
    methods: Annotated[str, typer.Option(help="stream: methods that fly one episode each in every world.")] = "expert",
    every: Annotated[int, typer.Option(help="stream: keep every n-th decision's frame.", min=1)] = 1,
    kinds: Annotated[str | None, typer.Option(help="stream: only these of the stream's kinds, comma-separated (e.g. terrain,clutter: more frames of the kinds a first collection had fewest of); default: all of them.")] = None,
    appearance: Annotated[str, typer.Option(help="fixed: how the worlds look in RGB: shipped (one palette per kind) or drawn (each world its own palette, texture, sun, haze, exposure, sensor noise and blur, from its seed).")] = "shipped",
) -> None:
    """Render depth frames (and RGB, for --worlds fixed) for training perception, never in the
    shipped or validation worlds unless --seeds says 0."""
    import numpy as np

    from fwcli.errors import UserError
    from fwcli.learning.collect import FlownConfig, collect_flown
    from fwcli.learning.worlds import WORLD_MODES, stream_kinds
    from fwcli.perception.dataset import APPEARANCES, CollectConfig
    from fwcli.perception.dataset import collect as collect_frames

    if appearance not in APPEARANCES:
        raise UserError(f"--appearance must be one of {', '.join(APPEARANCES)}, got '{appearance}'")
    if worlds not in WORLD_MODES:
        raise UserError(f"--worlds must be one of {', '.join(WORLD_MODES)}, got '{worlds}'")
    if appearance != "shipped" and worlds != "fixed":
        raise UserError("--appearance colours the RGB frames of --worlds fixed; the stream's frames are depth only")
    if worlds == "fixed":
        try:
            seed_list = tuple(int(s) for s in seeds.split(",") if s.strip())
        except ValueError:
            raise UserError(f"--seeds must be comma-separated whole numbers, got '{seeds}'") from None
        if not seed_list or any(s < 0 for s in seed_list):
            raise UserError("--seeds needs at least one seed >= 0")
        config = CollectConfig(seeds=seed_list, frames_per_scene=frames, sample_seed=sample_seed,
                               appearance=appearance)
        with progress() as bar:
            task = bar.add_task("frames", total=len(config.kinds) * len(seed_list) * frames)
            data = collect_frames(config, on_frame=lambda k: bar.advance(task, k))
    else:
        from fwcli.methods.registry import make_method

        method_list = tuple(m.strip() for m in methods.split(",") if m.strip())
        if not method_list:
            raise UserError("--methods needs at least one method")
        for m in method_list:
            make_method(m)  # a one-line error for an unknown one, before any flying
        kind_list = stream_kinds(worlds)
        if kinds is not None:
            asked = tuple(k.strip() for k in kinds.split(",") if k.strip())
            unknown = [k for k in asked if k not in kind_list]
            if unknown or not asked:
                raise UserError(f"--kinds: {', '.join(unknown) or 'none given'}: --worlds {worlds} draws only "
                                f"{', '.join(kind_list)}")
            kind_list = tuple(k for k in kind_list if k in asked)
        flown = FlownConfig(kinds=kind_list, worlds=count, methods=method_list, every=every,
                            run_seed=sample_seed)
        with progress() as bar:
            task = bar.add_task("stream worlds", total=count)
            data = collect_flown(flown, on_world=lambda k: bar.advance(task, k))
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **data)
    out_console.print(f"wrote {len(data['depth'])} frames from {len(data['scene_names'])} worlds to {out}")


def _train(kind: str, data: list[Path], held_out: Path | None, epochs: int, batch: int, lr: float, seed: int, out: Path,
           encoder_config=None, band_weight: float = 1.0, mono_config=None) -> None:
    import numpy as np

    from fwcli.errors import UserError
    from fwcli.perception.encoder import EncoderConfig
    from fwcli.perception.train import TrainConfig, steps_per_run, train_model
    from fwcli.perception.weights import read_manifest
    from fwcli.report.training_plot import plot_curve

    data = data or [TRAIN_DATA]
    for f in data:
        if not f.is_file():
            raise UserError(f"{f}: no such data file (make one with 'fwcli perception collect')")
    config = TrainConfig(epochs=epochs, batch=batch, lr=lr, seed=seed, band_weight=band_weight)
    n = 0
    for f in data:
        with np.load(f) as frames:
            n += len(frames["scene"])  # one world index a frame: the frames themselves stay compressed
    with progress() as bar:
        task = bar.add_task(f"training {kind}", total=steps_per_run(n, config))
        written, metrics = train_model(kind, data, held_out, config, out, on_batch=lambda e, v: bar.update(
            task, advance=1, description=f"training {kind} (epoch {e + 1}, loss {v:.4f})"),
            encoder_config=encoder_config or EncoderConfig(), mono_config=mono_config)
    written.append(plot_curve(read_manifest(out)["curve"], out.with_suffix(".png"), f"{kind}: loss per epoch"))
    out_console.print(f"wrote {', '.join(map(str, written))}")
    out_console.print(format_metrics(metrics))


def format_metrics(metrics: dict, prefix: str = "") -> str:
    """'val_loss 0.0123, held_out city abs_rel 0.081, ...': metrics as one readable line."""
    parts = []
    for k, v in metrics.items():
        if isinstance(v, dict):
            parts.append(format_metrics(v, f"{prefix}{k} "))
        else:
            parts.append(f"{prefix}{k} {v:.4g}" if isinstance(v, float) else f"{prefix}{k} {v}")
    return ", ".join(parts)


Data = Annotated[list[Path] | None, typer.Option(help="Frames from 'fwcli perception collect' (default runs/perception/train.npz); give it again to train on several files as one set.", dir_okay=False)]
HeldOut = Annotated[Path | None, typer.Option(help="Frames of the shipped scenes, for the held-out figures.", dir_okay=False)]
Epochs = Annotated[int, typer.Option(min=1)]
Batch = Annotated[int, typer.Option(min=1)]
Rate = Annotated[float, typer.Option(min=0.0)]
Seed = Annotated[int, typer.Option(min=0)]
Stem = Annotated[Path, typer.Option(help="Weights stem (.pt, .json and .png are written).")]
TRAIN_DATA = Path("runs/perception/train.npz")


@app.command("train-encoder")
def train_encoder(
    data: Data = None, held_out: HeldOut = None, epochs: Epochs = 8, batch: Batch = 16, lr: Rate = 2e-3,
    seed: Seed = 0, out: Stem = Path("runs/perception/encoder"),
    input_pool: Annotated[int, typer.Option(help="Shrink the 224 px frame by this factor, keeping each block's nearest return, before the network (2: a 112 px network, ~4x cheaper).", min=1)] = 1,
    bands: Annotated[int, typer.Option(help="Also train a read-out of the nearest surface in this many column bands from the latent (0: the autoencoder alone).", min=0)] = 0,
    band_weight: Annotated[float, typer.Option(help="With --bands: that loss's weight against the reconstruction's.", min=0.0)] = 1.0,
) -> None:
    """Train the StarNet-style encoder as a depth autoencoder (resumes from its checkpoint).
    The decoder is written beside it (encoder-x: decoder-x)."""
    from fwcli.errors import UserError
    from fwcli.perception.encoder import DepthDecoder, EncoderConfig

    config = EncoderConfig(input_pool=input_pool, bands=bands)
    try:
        DepthDecoder(config)
    except ValueError as exc:
        raise UserError(f"--input-pool {input_pool}: {exc} (224 px: pool 1, 2, 7 or 14)") from None
    _train("encoder", data, held_out, epochs, batch, lr, seed, out, config, band_weight)


@app.command("train-depth")
def train_depth(data: Data = None, held_out: HeldOut = None, epochs: Epochs = 8, batch: Batch = 16,
                lr: Rate = 2e-3, seed: Seed = 0, out: Stem = Path("runs/perception/mono_depth"),
                input_pool: Annotated[int, typer.Option(help="Area-average the RGB frame by this factor before the network (2: 112 x 112, about a quarter of the cost); the depth comes back at the frame's size.", min=1, max=4)] = 1) -> None:
    """Train the monocular depth network on rendered RGB / depth pairs (resumes from its checkpoint);
    with --held-out, reports AbsRel, RMSE and delta < 1.25 on each shipped scene."""
    from fwcli.perception.mono import MonoConfig

    _train("mono", data, held_out, epochs, batch, lr, seed, out, mono_config=MonoConfig(input_pool=input_pool))


@app.command("show")
def show(
    scene: Annotated[str, typer.Option(help="A shipped scene or a scene path.")] = "city",
    path: Annotated[str | None, typer.Option(help="Flight path whose start is the pose (default: the first).")] = None,
    out: Annotated[Path, typer.Option(help="PNG to write.")] = Path("runs/perception/show.png"),
    look: Annotated[int | None, typer.Option(help="Render the RGB frame under the appearance drawn from this seed (palette, texture, sun, haze, exposure, noise, blur: what --appearance drawn gives a world) instead of the scene's shipped look.", min=0)] = None,
) -> None:
    """RGB, true depth, estimated (mono) depth and the autoencoder's reconstruction, side by side."""
    from fwcli.perception.models import preview
    from fwcli.report.training_plot import plot_perception

    (rgb, depth, est, recon), title, errors = preview(scene, path, look)
    png = out if out.suffix == ".png" else out.with_name(out.name + ".png")
    png.parent.mkdir(parents=True, exist_ok=True)
    plot_perception(rgb, depth, est, recon, png, title)
    err_console.print(f"mono depth on this frame: {format_metrics(errors)}")
    out_console.print(f"wrote {png}")


@app.command("probe")
def probe(
    worlds: Annotated[int, typer.Option(help="Validation worlds of each kind (half fit the probe, half score it).", min=2)] = 6,
    kinds: Annotated[str, typer.Option(help="Comma-separated stream kinds.")] = "city,line-cruising,valley,open,field",
    encoders: Annotated[str, typer.Option(help="Comma-separated encoders to probe: shipped names or weights paths.")] = "encoder",
    out: Annotated[Path, typer.Option(help="Markdown table to write.")] = Path("runs/perception/probe.md"),
) -> None:
    """What the encoder's latent keeps: a linear probe from it to the nearest surface at or above
    flight level in each of 16 column bands (the image's upper half), on frames the expert sees
    in validation worlds, beside the same probe on the depth pooled to as many numbers."""
    import numpy as np

    from fwcli.cli.common import parse_kinds
    from fwcli.errors import UserError
    from fwcli.learning.collect import validation_frames
    from fwcli.perception.models import encoder_stem
    from fwcli.perception.probe import BANDS, NEAR_M, probe_encoder
    from fwcli.world.camera import CameraConfig

    kind_list = parse_kinds(kinds)
    names = tuple(e.strip() for e in encoders.split(",") if e.strip())
    if not names:
        raise UserError("--encoders needs at least one encoder")
    for name in names:
        encoder_stem(name)  # a one-line error for an unknown one, before minutes of flying
    # The frames cost minutes to fly; kept beside the table, they are reused for the same worlds.
    cache = out.with_name(f"probe_frames_{'-'.join(kind_list)}_{worlds}.npz")
    if cache.is_file():
        with np.load(cache) as saved:
            frames, world = saved["frames"], saved["world"]
    else:
        with progress() as bar:
            task = bar.add_task("validation worlds", total=worlds * len(kind_list))
            frames, world = validation_frames(kind_list, worlds, lambda: bar.advance(task))
        cache.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(cache, frames=frames, world=world)
    results, info = probe_encoder(frames, world, worlds, CameraConfig().max_range_m, names)
    lines = [f"# Linear probe: the nearest surface at or above flight level in each of {BANDS} column bands", "",
             f"{info['frames']} frames the expert saw in {worlds} validation worlds of each of {', '.join(kind_list)}; "
             f"fitted on {info['train_frames']} (half the worlds), scored on the rest. "
             f"{100 * info['near_share']:.1f} % of bands have a surface nearer than {NEAR_M:.0f} m.", "",
             f"| features | MAE (m) | R^2 | recall of < {NEAR_M:.0f} m | precision of < {NEAR_M:.0f} m |",
             "|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.features} | {r.mae_m:.1f} | {r.r2:.3f} | {r.near_recall:.3f} | {r.near_precision:.3f} |")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    out_console.print("\n".join(lines[4:]))
    out_console.print(f"wrote {out}")
