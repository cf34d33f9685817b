"""Perception: shapes and ranges, determinism, learning on tiny data, the error model, safe loading."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
import trimesh

from fwcli.errors import UserError
from fwcli.perception import train as T
from fwcli.perception.encoder import STARNET_S1, AutoEncoder, DepthEncoder, EncoderConfig, parameter_count
from fwcli.perception.mono import MonoDepthNet, depth_errors
from fwcli.perception.noise import NoiseConfig, NoisyDepth
from fwcli.perception.weights import load_weights, save_weights
from fwcli.world.camera import CameraConfig
from fwcli.world.render import RgbCamera


def test_encoder_shapes_dtype_and_determinism():
    enc = DepthEncoder().eval()
    x = torch.rand(3, 1, 224, 224) * 200.0
    with torch.no_grad():
        z1, z2 = enc(x), enc(x)
    assert z1.shape == (3, 256) and z1.dtype == torch.float32
    assert torch.equal(z1, z2)
    assert torch.isfinite(z1).all()
    # The network is the small one; StarNet-S1 is ~7x larger.
    assert parameter_count(enc) < 500_000 < parameter_count(DepthEncoder(STARNET_S1))


def test_a_pooled_mono_net_reads_the_area_average_of_the_frame_and_answers_at_its_size():
    """input_pool 2: a frame made of 2 x 2 blocks of one colour has those colours as its 2 x 2
    means, so the pooled net's first stage reads exactly what the full-size net reads of the
    112 x 112 frame of those colours; its depth comes back at 224 x 224."""
    from fwcli.perception.mono import MonoConfig

    torch.manual_seed(0)
    full, pooled = MonoDepthNet().eval(), MonoDepthNet(MonoConfig(input_pool=2)).eval()
    pooled.load_state_dict(full.state_dict())
    small = torch.randint(0, 256, (1, 3, 112, 112)).float()
    blocks = small.repeat_interleave(2, 2).repeat_interleave(2, 3)
    seen = {}
    for name, net in (("full", full), ("pooled", pooled)):
        net.down[0].register_forward_pre_hook(lambda m, args, name=name: seen.update({name: args[0]}))
    with torch.no_grad():
        est, small_est = pooled(blocks), full(small)
    assert seen["pooled"].shape == (1, 3, 112, 112)
    torch.testing.assert_close(seen["pooled"], seen["full"])
    assert est.shape == (1, 1, 224, 224) and small_est.shape == (1, 1, 112, 112)
    assert MonoConfig.from_dict({"widths": [16, 32], "min_depth_m": 1.0, "max_range_m": 200.0}).input_pool == 1


def test_autoencoder_and_mono_outputs_are_depth_in_range():
    ae = AutoEncoder().eval()
    mono = MonoDepthNet().eval()
    with torch.no_grad():
        rec = ae(torch.rand(2, 1, 224, 224) * 200.0)
        est = mono(torch.randint(0, 256, (2, 3, 224, 224)).float())
    for out in (rec, est):
        assert out.shape == (2, 1, 224, 224)
        assert float(out.min()) >= 0.0 and float(out.max()) <= 200.0 + 1e-3


def test_rgb_render_shapes_and_sky():
    corners = [[-5000, -5000, 0], [5000, -5000, 0], [5000, 5000, 0], [-5000, 5000, 0]]
    ground = trimesh.Trimesh(corners, [[0, 1, 2], [0, 2, 3]])
    cam = RgbCamera(ground, CameraConfig(32, 24, 90.0, 200.0))
    rgb, depth = cam.render((0.0, 0.0, 30.0))
    assert rgb.shape == (24, 32, 3) and rgb.dtype == np.uint8
    assert depth.shape == (24, 32)
    top = rgb[0].astype(int)
    assert top[:, 2].mean() > top[:, 0].mean()  # blue sky above
    assert np.all(depth[0] == 200.0) and np.all(depth[-1] < 200.0)


def test_training_reduces_the_loss_on_a_tiny_set():
    # The same networks at 64 x 64 px, so a few dozen steps fit in a unit test.
    rng = np.random.default_rng(0)
    depth = np.full((24, 64, 64), 200.0, np.float16)
    for i in range(24):  # a wall at a random distance filling a random lower part
        depth[i, rng.integers(16, 48):, :] = rng.uniform(20, 150)
    model = AutoEncoder(EncoderConfig(image_px=64))
    batches = T.depth_batches(depth)
    before = T.evaluate(model, batches, T.ae_loss, np.arange(24), 8)
    curve = T.fit(model, batches, T.ae_loss, 24, T.TrainConfig(epochs=10, batch=4, lr=3e-3, val_fraction=0.1))
    after = T.evaluate(model, batches, T.ae_loss, np.arange(24), 8)
    assert curve["train"][-1] < 0.6 * curve["train"][0]
    assert after < 0.7 * before


def test_error_model_statistics_match_its_parameters():
    config = NoiseConfig(scale_sigma=0.2, blur_px=0.0, dropout=0.1, blob_px=4)
    noisy, rng = NoisyDepth(config), np.random.default_rng(1)
    depth = np.full((224, 224), 50.0, np.float32)
    scales, dropped = [], []
    for _ in range(400):
        out = noisy(depth, None, rng)
        valid = np.isfinite(out)
        dropped.append(1.0 - valid.mean())
        scales.append(np.log(out[valid].mean() / 50.0))
    assert np.std(scales) == pytest.approx(0.2, rel=0.1)
    assert abs(np.mean(scales)) < 0.03
    assert np.mean(dropped) == pytest.approx(0.1, rel=0.05)


def test_error_model_blur_spreads_an_edge():
    depth = np.full((64, 64), 100.0, np.float32)
    depth[:, 32:] = 20.0
    out = NoisyDepth(NoiseConfig(scale_sigma=0.0, blur_px=2.0, dropout=0.0))(depth, None, np.random.default_rng(0))
    assert out[10, 31] < 100.0 - 5 and out[10, 32] > 20.0 + 5
    assert out[10, 5] == pytest.approx(100.0, abs=1e-3)


def test_depth_errors_by_hand():
    true = np.array([[10.0, 20.0, 200.0]])
    pred = np.array([[11.0, 30.0, 5.0]])  # the 200 m pixel is "no hit": ignored
    e = depth_errors(pred, true)
    assert e["abs_rel"] == pytest.approx((0.1 + 0.5) / 2)
    assert e["rmse_m"] == pytest.approx(math.sqrt((1 + 100) / 2))
    assert e["delta_1.25"] == pytest.approx(0.5)


def test_weights_round_trip_and_refusals(tmp_path):
    enc = DepthEncoder()
    stem = tmp_path / "encoder"
    save_weights(enc, stem, {"config": enc.config.to_dict(), "seed": 0})
    other = DepthEncoder()
    load_weights(other, stem)
    for a, b in zip(enc.state_dict().values(), other.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    # A model of another shape is refused with one line.
    with pytest.raises(UserError, match="do not fit"):
        load_weights(DepthEncoder(EncoderConfig(widths=(8, 16, 32, 64))), stem)
    # A tampered manifest (hash) or weights file is refused.
    manifest = json.loads(stem.with_suffix(".json").read_text())
    manifest["weights_sha256"] = "0" * 64
    stem.with_suffix(".json").write_text(json.dumps(manifest))
    with pytest.raises(UserError, match="does not match"):
        load_weights(DepthEncoder(), stem)
    stem.with_suffix(".json").write_text("{not json")
    with pytest.raises(UserError, match="not valid JSON"):
        load_weights(DepthEncoder(), stem)


def test_pickled_code_in_a_weights_file_is_not_run(tmp_path):
    import hashlib
    import pickle

    class Evil:
        def __reduce__(self):
            return (exec, ("raise SystemExit('pwned')",))

    stem = tmp_path / "evil"
    stem.with_suffix(".pt").write_bytes(pickle.dumps(Evil()))
    stem.with_suffix(".json").write_text(json.dumps({
        "config": EncoderConfig().to_dict(),
        "weights_sha256": hashlib.sha256(stem.with_suffix(".pt").read_bytes()).hexdigest()}))
    with pytest.raises(UserError, match="cannot load weights"):
        load_weights(DepthEncoder(), stem)


def test_collect_and_train_encoder_cli(cli, tmp_path):
    data = tmp_path / "frames.npz"
    r = cli("perception", "collect", "--seeds", "1", "--frames", "2", "--out", str(data))
    assert r.code == 0, r.err
    frames = np.load(data)
    assert frames["depth"].shape == (6, 224, 224) and frames["rgb"].shape == (6, 224, 224, 3)
    assert list(frames["scene_names"]) == ["city-s1", "line-cruising-s1", "valley-s1"]
    r = cli("perception", "train-encoder", "--data", str(data), "--epochs", "1", "--batch", "3",
            "--out", str(tmp_path / "enc"))
    assert r.code == 0, r.err
    manifest = json.loads((tmp_path / "enc.json").read_text())
    assert manifest["data"]["frames"] == 6 and "curve" in manifest and manifest["seed"] == 0
    load_weights(DepthEncoder(), tmp_path / "enc")
    r = cli("perception", "train-depth", "--data", str(data), "--held-out", str(data), "--epochs", "1", "--batch", "3",
            "--out", str(tmp_path / "mono"))
    assert r.code == 0, r.err
    held_out = json.loads((tmp_path / "mono.json").read_text())["metrics"]["held_out"]
    assert set(held_out) == {"city-s1", "line-cruising-s1", "valley-s1"}
    for errors in held_out.values():
        assert errors["abs_rel"] > 0 and 0 <= errors["delta_1.25"] <= 1 and errors["rmse_m"] > 0
    assert cli("perception", "collect", "--seeds", "x").code == 2


def test_train_encoder_takes_several_data_files_as_one_set(cli, tmp_path):
    from fwcli.perception.train import load_frames

    files = [tmp_path / "a.npz", tmp_path / "b.npz"]
    for seed, f in zip(("1", "2"), files, strict=True):
        assert cli("perception", "collect", "--seeds", seed, "--frames", "2", "--out", str(f)).code == 0
    frames = load_frames(files)
    assert list(frames["scene_names"]) == [f"{k}-s{s}" for s in (1, 2) for k in ("city", "line-cruising", "valley")]
    # Each frame keeps its own world: the second file's are counted on from the first's three.
    assert list(frames["scene"]) == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]
    np.testing.assert_array_equal(frames["depth"][6:], np.load(files[1])["depth"])
    r = cli("perception", "train-encoder", "--data", str(files[0]), "--data", str(files[1]), "--epochs", "1",
            "--batch", "4", "--out", str(tmp_path / "enc"))
    assert r.code == 0, r.err
    data = json.loads((tmp_path / "enc.json").read_text())["data"]
    assert data["frames"] == 12 and [d["file"] for d in data["files"]] == [str(f) for f in files]
    r = cli("perception", "train-encoder", "--data", str(files[0]), "--data", str(tmp_path / "nope.npz"))
    assert r.code == 2 and "nope.npz: no such data file" in r.err


def test_the_shipped_encoders_load_and_encode():
    from fwcli.perception.models import encoder_stem, load_encoder

    for name in ("encoder", "encoder-stream"):
        enc = load_encoder(encoder_stem(name))
        z = enc(np.full((224, 224), 80.0, np.float32))
        assert z.shape == (256,) and z.dtype == np.float32 and np.isfinite(z).all()
    assert enc.encoder.config.input_pool == 2 and enc.encoder.config.bands == 16


def test_the_frozen_encoder_gives_the_eager_latent():
    """What flies (traced and frozen, batch norms folded) is the module that trained, to float
    rounding: on frames with holes (0, NaN: read as their surroundings) and of another size, which
    traces a graph of its own."""
    from fwcli.perception.models import encoder_stem, load_encoder
    from fwcli.perception.noise import fill_holes

    enc = load_encoder(encoder_stem("encoder-stream"))
    rng = np.random.default_rng(0)
    for shape in ((224, 224), (224, 224), (112, 160)):
        depth = rng.uniform(1.0, 200.0, shape).astype(np.float32)
        depth[rng.random(shape) < 0.05] = 0.0
        depth[rng.random(shape) < 0.05] = np.nan
        with torch.no_grad():
            eager = enc.encoder(torch.from_numpy(fill_holes(depth))[None, None])[0].numpy()
        np.testing.assert_allclose(enc(depth), eager, rtol=0, atol=1e-4 * float(np.abs(eager).max()))
    assert len(enc._frozen) == 2


def test_the_shipped_mono_depth_net_estimates_a_rendered_frame():
    from fwcli.perception.models import load_mono
    from fwcli.world.mission import load_mission

    mission, scene = load_mission("valley")
    p = mission.paths[0]
    rgb, depth = RgbCamera(scene.mesh, kind="valley").render((*p.start_xy, mission.altitude_m), 0.0, 0.0,
                                                             math.radians(p.heading_deg))
    with torch.no_grad():
        est = load_mono()(torch.from_numpy(rgb).permute(2, 0, 1)[None].float())[0, 0].numpy()
    errors = depth_errors(est, depth)
    assert est.shape == depth.shape and errors["abs_rel"] < 0.3 and errors["delta_1.25"] > 0.7


def test_the_drawn_look_depth_net_holds_where_the_shipped_one_fails():
    """--depth-source mono-drawn: a half-resolution net trained under drawn looks. On a City frame
    in the looks drawn for worlds 11-13 (held out of its data), against the ray-cast truth: it is
    within AbsRel 0.2 in each, where the shipped net errs by more than half on average."""
    from fwcli.perception.models import MONO_DRAWN_STEM, load_mono
    from fwcli.perception.sources import make_depth_source
    from fwcli.world.mission import load_mission
    from fwcli.world.render import Appearance

    assert make_depth_source("mono-drawn").net.config.input_pool == 2
    mission, scene = load_mission("city")
    p = mission.paths[0]
    nets = load_mono(MONO_DRAWN_STEM), load_mono()
    errors = []
    for seed in (11, 12, 13):
        camera = RgbCamera(scene.mesh, kind="city", appearance=Appearance.for_world("city", seed))
        rgb, depth = camera.render((*p.start_xy, mission.altitude_m), 0.0, 0.0, math.radians(p.heading_deg))
        x = torch.from_numpy(rgb).permute(2, 0, 1)[None].float()
        with torch.no_grad():
            errors.append([depth_errors(net(x)[0, 0].numpy(), depth)["abs_rel"] for net in nets])
    drawn, shipped = np.array(errors).T
    assert drawn.max() < 0.2 and shipped.mean() > 0.5


def test_a_simulation_builds_its_depth_source_and_feeds_it_the_pose_and_the_episode_seed():
    """The sources see the depth, the pose, the episode's generator and the RGB frame, never the
    simulation: 'mono' infers from the frame at the UAV's pose, 'noisy' draws from [seed, index]."""
    from fwcli.mdp import EpisodeSpec
    from fwcli.perception.models import load_mono
    from fwcli.simulation import Simulation
    from fwcli.world.mission import load_mission

    mission, scene = load_mission("valley")
    p = mission.paths[0]
    spec = EpisodeSpec(index=3, path=p.name, start_xy=p.start_xy, heading_rad=math.radians(p.heading_deg),
                       target_xy=p.target_xy, seed=7)
    oracle = Simulation(scene, mission).reset(spec)
    s = Simulation(scene, mission, depth_source="mono").reset(spec)
    rgb, depth = RgbCamera(scene.mesh, kind="valley").render(s.position, s.bank_rad, s.pitch_rad, s.heading_rad)
    np.testing.assert_array_equal(oracle.depth, depth)
    with torch.no_grad():
        est = load_mono()(torch.from_numpy(rgb).permute(2, 0, 1)[None].float())[0, 0].numpy()
    np.testing.assert_allclose(s.depth, est, rtol=1e-5)
    noisy = Simulation(scene, mission, depth_source="noisy").reset(spec)
    by_hand = NoisyDepth()(oracle.depth, None, np.random.default_rng([7, 3]))
    np.testing.assert_array_equal(np.isnan(noisy.depth), np.isnan(by_hand))
    np.testing.assert_allclose(noisy.depth, by_hand, equal_nan=True)


def test_a_look_condition_renders_the_mono_frame_in_that_drawn_look_the_same_for_any_episode_order():
    """--set look=N: the mono source reads the frame of Appearance.for_world(kind, N), rendered by
    hand here; its sensor noise restarts each episode, so an episode's frame is the same whether or
    not the simulation flew another one first (any worker count); only mono may take it."""
    from dataclasses import replace as with_

    from fwcli.errors import UserError
    from fwcli.evaluate import conditions as cond
    from fwcli.mdp import EpisodeSpec
    from fwcli.simulation import Simulation
    from fwcli.world.mission import load_mission
    from fwcli.world.render import Appearance

    mission, scene = load_mission("valley")
    p = mission.paths[0]
    spec = EpisodeSpec(index=3, path=p.name, start_xy=p.start_xy, heading_rad=math.radians(p.heading_deg),
                       target_xy=p.target_xy, seed=7)
    look = cond.look(cond.parse_settings(["look=5"]), "mono")
    sim = Simulation(scene, mission, depth_source="mono", look=look)
    sim.depth_source = lambda depth, pose, rng, rgb: rgb().astype(np.float32)  # the frame the network reads
    first = sim.reset(spec).depth
    s = sim.state
    drawn = Appearance.for_world("valley", 5)
    assert drawn.noise_sigma > 0  # so the reseeding below is tested, not vacuous
    by_hand = RgbCamera(scene.mesh, kind="valley", appearance=drawn)
    by_hand.reseed([7, 3])
    rgb, _ = by_hand.render(s.position, s.roll_rad, s.pitch_rad, s.heading_rad)
    np.testing.assert_array_equal(first, rgb)
    sim.reset(with_(spec, index=4))
    np.testing.assert_array_equal(sim.reset(spec).depth, first)
    shipped, _ = RgbCamera(scene.mesh, kind="valley").render(s.position, s.roll_rad, s.pitch_rad, s.heading_rad)
    assert np.abs(shipped.astype(float) - rgb).mean() > 10.0
    with pytest.raises(UserError, match="only --depth-source mono or mono-drawn"):
        cond.look({"look": 5.0}, "oracle")
    with pytest.raises(UserError, match="whole number"):
        cond.parse_settings(["look=2.5"])
    assert cond.look({}, "oracle") is None


def test_perception_show_names_the_file_it_wrote(cli, tmp_path, wide_console):
    r = cli("perception", "show", "--scene", "valley", "--out", str(tmp_path / "frame"))
    assert r.code == 0, r.err
    assert (tmp_path / "frame.png").is_file() and r.out.strip() == f"wrote {tmp_path / 'frame.png'}"
    assert "abs_rel" in r.err and "{" not in r.err


def test_the_nearest_pool_keeps_each_blocks_nearest_return():
    from fwcli.perception.encoder import nearest_pool

    d = torch.tensor([[5.0, 0.0, 7.0, 8.0],
                      [3.0, 9.0, 0.0, 0.0],
                      [0.0, 0.0, 60.0, 4.0],
                      [0.0, 0.0, 2.5, 200.0]])[None, None]
    # By hand: the least positive depth of each 2 x 2 block; a block of no returns stays 0.
    assert nearest_pool(d, 2)[0, 0].tolist() == [[3.0, 7.0], [0.0, 2.5]]
    assert torch.equal(nearest_pool(d, 1), d)
    holed = d.clone()
    holed[0, 0, 0, 1] = holed[0, 0, 2, 0] = float("nan")  # NaN (no estimate) reads as no return, as 0 does
    assert nearest_pool(holed, 2)[0, 0].tolist() == [[3.0, 7.0], [0.0, 2.5]]
    # A one-pixel cable across a far frame survives a shrink by 4, which an average would wash out.
    frame = torch.full((1, 1, 224, 224), 200.0)
    frame[..., 101, :] = 35.0
    assert float(nearest_pool(frame, 4)[0, 0, 25].max()) == 35.0
    assert float(torch.nn.functional.avg_pool2d(frame, 4)[0, 0, 25].min()) > 150.0


def test_a_pooled_encoder_sees_a_quarter_of_the_pixels_and_its_decoder_rebuilds_that_frame():
    c = EncoderConfig(input_pool=2, bands=16)
    ae = AutoEncoder(c).eval()
    with torch.no_grad():
        z = ae.encoder(torch.rand(2, 1, 224, 224) * 200.0)
        assert z.shape == (2, 256) and ae.decoder(z).shape == (2, 1, 112, 112) and ae.bands(z).shape == (2, 16)
    assert c.network_px == 112 and AutoEncoder(EncoderConfig()).bands is None
    with pytest.raises(ValueError, match="multiple of 16"):
        AutoEncoder(EncoderConfig(input_pool=3))


def test_the_band_targets_are_the_log_of_each_bands_nearest_surface():
    from fwcli.perception.probe import nearest_per_band

    frame = np.full((1, 224, 224), 200.0, np.float32)
    frame[0, 60:80, 28:42] = 40.0       # a post in columns 28-41: band 2 of 16 (14 px wide)
    frame[0, 150:, :] = 5.0             # ground in the lower half: not counted
    c = EncoderConfig(bands=16)
    target = T.band_targets(frame, c)
    expected = np.full(16, math.log(200.0), np.float32)
    expected[2] = math.log(40.0)
    assert np.allclose(target[0], expected)
    assert np.allclose(np.exp(target), np.clip(nearest_per_band(frame, 200.0, 16), 1.0, 200.0))


def test_the_band_read_out_trains_with_the_autoencoder(cli, tmp_path):
    """A pooled encoder with the band head trains from the CLI; its manifest says so, and a
    pool that does not divide the frame is refused in one line."""
    rng = np.random.default_rng(0)
    depth = np.full((12, 224, 224), 200.0, np.float16)
    for i in range(12):  # a wall at a random distance in a random band
        a = int(rng.integers(0, 200))
        depth[i, 40:112, a:a + 24] = rng.uniform(10, 150)
    np.savez_compressed(tmp_path / "f.npz", depth=depth, scene=np.zeros(12, np.int32),
                        scene_names=np.array(["toy"]))
    r = cli("perception", "train-encoder", "--data", str(tmp_path / "f.npz"), "--epochs", "2", "--batch", "4",
            "--input-pool", "2", "--bands", "16", "--out", str(tmp_path / "encoder-toy"))
    assert r.code == 0, r.err
    manifest = json.loads((tmp_path / "encoder-toy.json").read_text())
    assert manifest["config"]["input_pool"] == 2 and manifest["config"]["bands"] == 16
    assert (tmp_path / "decoder-toy.json").is_file()
    load_weights(DepthEncoder(EncoderConfig(input_pool=2, bands=16)), tmp_path / "encoder-toy")
    r = cli("perception", "train-encoder", "--data", str(tmp_path / "f.npz"), "--input-pool", "3",
            "--out", str(tmp_path / "x"))
    assert r.code == 2 and "input-pool" in r.err


def test_collect_flies_methods_through_the_training_stream(cli, tmp_path):
    """Every decision of `direct` in a stream world gives a frame, seen from where it was."""
    from fwcli.learning.worlds import partition

    out = tmp_path / "s.npz"
    r = cli("perception", "collect", "--worlds", "stream", "--count", "1", "--methods", "direct", "--out", str(out))
    assert r.code == 0, r.err
    data = np.load(out)
    name = str(data["scene_names"][0])
    assert name.startswith("stream-city-s") and partition(int(name.rsplit("-s", 1)[1])) == "training"
    n = len(data["depth"])
    assert n > 10 and data["depth"].shape[1:] == (224, 224) and data["pose"].shape == (n, 6)
    assert set(data["scene"].tolist()) == {0}
    assert cli("perception", "collect", "--worlds", "stream", "--methods", "nonesuch", "--out", str(out)).code == 2
    assert cli("perception", "collect", "--worlds", "everywhere", "--out", str(out)).code == 2


def test_collect_draws_only_the_kinds_asked_and_never_a_held_out_one(cli, tmp_path):
    out = tmp_path / "k.npz"
    r = cli("perception", "collect", "--worlds", "stream-wide", "--kinds", "clutter", "--count", "2",
            "--methods", "direct", "--out", str(out))
    assert r.code == 0, r.err
    assert [str(n).rsplit("-s", 1)[0] for n in np.load(out)["scene_names"]] == ["stream-clutter"] * 2
    for kinds in ("canyons", "clutter,nonesuch", ","):
        r = cli("perception", "collect", "--worlds", "stream-wide", "--kinds", kinds, "--out", str(out))
        assert r.code == 2 and "--kinds" in r.err


def test_a_policy_flies_with_the_encoder_its_manifest_names_and_no_other(tmp_path):
    import shutil

    from fwcli.methods.policy import load_policy
    from fwcli.models import find_policy
    from fwcli.perception.models import ENCODER_STEM, encoder_record, policy_encoder

    assert policy_encoder({}).stem == ENCODER_STEM  # manifests before the record: the shipped one
    encoder_stem = tmp_path / "encoder-x"
    torch.manual_seed(1)
    save_weights(DepthEncoder(EncoderConfig(input_pool=2)), encoder_stem,
                 {"config": EncoderConfig(input_pool=2).to_dict()})
    shutil.copy(find_policy("dagger").with_name("dagger.pt"), tmp_path / "p.pt")
    manifest = json.loads((find_policy("dagger").with_name("dagger.json")).read_text())
    (tmp_path / "p.json").write_text(json.dumps({**manifest, "encoder": encoder_record(encoder_stem)}))
    method = load_policy("p", tmp_path / "p")
    assert method.encoder.stem == encoder_stem and method.encoder.encoder.config.input_pool == 2
    frame = np.full((224, 224), 60.0, np.float32)
    assert not np.allclose(method.encoder(frame), policy_encoder({})(frame))
    # The same name with other weights is another encoder: refused, never flown.
    save_weights(DepthEncoder(EncoderConfig(input_pool=2)), encoder_stem,
                 {"config": EncoderConfig(input_pool=2).to_dict()})
    with pytest.raises(UserError, match="trained on encoder 'encoder-x'"):
        load_policy("p", tmp_path / "p")


def test_a_hole_in_the_depth_reads_as_the_nearest_surface_around_it():
    """fill_holes, by hand: a hole inside a wall is the wall; a hole across the edge of a near
    pole in front of a far wall takes, pixel by pixel, its nearest known pixel's depth, and the
    nearer depth where two are as near; a frame without holes is itself; a frame of no estimate
    at all is max range; and the encoder reads a holed frame as its filled one."""
    from fwcli.perception.models import LatentEncoder
    from fwcli.perception.noise import fill_holes

    wall = np.full((12, 12), 80.0, np.float32)
    holed = wall.copy()
    holed[4:8, 4:8] = np.nan  # a 4 x 4 blob, as the error model drops them
    np.testing.assert_array_equal(fill_holes(holed), wall)
    scene = wall.copy()
    scene[:, 6:] = 20.0  # a pole at 20 m over the right half
    holed = scene.copy()
    holed[3:7, 4:7] = np.nan  # across its edge: columns 4-5 of the wall, 6 of the pole
    filled = fill_holes(holed)
    assert np.all(filled[3:7, 4] == 80.0)  # one pixel from the wall, two from the pole
    assert np.all(filled[3:7, 5:7] == 20.0)  # column 5: two from either, so the nearer surface
    np.testing.assert_array_equal(filled[~np.isnan(holed)], scene[~np.isnan(holed)])
    assert fill_holes(scene) is scene
    np.testing.assert_array_equal(fill_holes(np.full((5, 5), np.nan, np.float32)), np.full((5, 5), 200.0))
    frame = np.full((224, 224), 150.0, np.float32)
    frame[100:, :] = 40.0
    holed = frame.copy()
    holed[96:104:2, ::7] = np.nan
    encoder = LatentEncoder(DepthEncoder())
    np.testing.assert_array_equal(encoder(holed), encoder(fill_holes(holed)))
    assert not np.array_equal(encoder(holed), encoder(np.nan_to_num(holed, nan=0.0)))
