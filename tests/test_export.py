"""``fwcli export`` and ``--runtime onnx``: the graphs match torch, fly the same episodes, and
int8 keeps every action whose logit margin its error cannot bridge."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("onnxruntime", reason='the deploy extra: pip install -e ".[deploy]"')

from fwcli.deploy import export as ex  # noqa: E402
from fwcli.models import find_policy  # noqa: E402
from fwcli.world.camera import DepthCamera  # noqa: E402
from fwcli.world.scene import load_scene  # noqa: E402


def valley_frames(n: int) -> np.ndarray:
    """(n, 1, 224, 224) depth frames from random poses over the Valley (a check, not calibration)."""
    scene = load_scene("valley")
    camera = DepthCamera(scene.mesh)
    rng = np.random.default_rng(0)
    frames = [camera.render((rng.uniform(100, 1100), rng.uniform(200, 500), rng.uniform(40, 70)),
                            rng.uniform(-0.5, 0.5), 0.0, rng.uniform(-math.pi, math.pi)) for _ in range(n)]
    return np.stack(frames)[:, None]


def test_the_exported_graphs_match_torch_on_2000_states(tmp_path):
    manifest = ex.export("dagger", tmp_path)
    assert set(manifest["graphs"]) == {"policy.onnx", "encoder.onnx", "actor.onnx"}
    assert manifest["inputs"]["features"]["shape"] == ["batch", 11] and manifest["opset"] == ex.OPSET
    shipped = json.loads(find_policy("dagger").with_name("dagger.json").read_text())
    assert manifest["source"]["policy"]["weights_sha256"] == shipped["weights_sha256"]
    result = ex.parity("dagger", tmp_path, valley_frames(100), per_frame=20)
    assert result["states"] == 2000
    assert result["fp32_max_abs_logit_diff"] < 1e-4 and result["fp32_action_agreement"] >= 0.999


@pytest.fixture(scope="module")
def int8_export(tmp_path_factory):
    """``dagger`` exported with its int8 graph (calibrated on 30 frames, not 150: a test's time)."""
    folder = tmp_path_factory.mktemp("int8")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ex, "CALIBRATION_FRAMES", 30)
        ex.export("dagger", folder, int8=True)
        ex.export_int8_encoder(ex.policy_parts("dagger")[0], folder / "encoder-int8.onnx")
    return folder


def test_quantising_and_flying_int8_print_no_onnxruntime_warnings(int8_export, tmp_path, capfd):
    """onnxruntime's advice on pre-processing (Python logging) and the unused initialisers it
    drops (its C++ logger, straight to the terminal) stay off a user's screen."""
    from fwcli.deploy.onnxrt import session

    capfd.readouterr()
    ex.quantize(int8_export / "encoder.onnx", tmp_path / "e.onnx", {"memory": False, "geometry": False}, n_frames=8)
    session(int8_export / "policy-int8.onnx")
    err = capfd.readouterr().err
    assert "WARNING" not in err and "[W:onnxruntime" not in err, err[:300]


def test_int8_keeps_every_action_its_error_cannot_flip(int8_export):
    """Where torch's two best logits are further apart than twice int8's largest logit error,
    int8 must choose as torch does; and that error is small enough for most states to be such
    (quantising the stem too made it larger than most margins: 33 % of actions kept)."""
    from fwcli.deploy.onnxrt import session

    tmp_path = int8_export
    frames = valley_frames(60)
    features = ex.random_features(len(frames), {"memory": True, "geometry": False}, np.random.default_rng(3))
    fp32 = session(tmp_path / "policy.onnx").run(None, {"depth": frames, "features": features})[0]
    int8 = session(tmp_path / "policy-int8.onnx").run(None, {"depth": frames, "features": features})[0]
    err = np.abs(int8 - fp32).max()
    top2 = np.sort(fp32, axis=1)[:, -2:]
    safe = top2[:, 1] - top2[:, 0] > 2 * err
    assert np.array_equal(int8[safe].argmax(1), fp32[safe].argmax(1))
    assert safe.mean() >= 0.8 and np.mean(int8.argmax(1) == fp32.argmax(1)) >= 0.97


def test_the_int8_twin_reads_the_latent_that_the_int8_graphs_actor_reads(int8_export):
    """``fwcli train --int8-consistency`` teaches on the latent of ``export_int8_encoder``: the
    actor on it must give the int8 policy graph's logits, and the twin encoder the fp32 latent."""
    import torch

    from fwcli.deploy.onnxrt import session
    from fwcli.deploy.runtime import Int8TwinEncoder
    from fwcli.methods.registry import make_method

    _, actor, _, _, options = ex.policy_parts("dagger")
    frames = valley_frames(8)
    features = ex.random_features(len(frames), options, np.random.default_rng(4))
    graph = session(int8_export / "policy-int8.onnx").run(None, {"depth": frames, "features": features})[0]
    fp32 = make_method("dagger").encoder
    twin = Int8TwinEncoder(fp32, int8_export / "encoder-int8.onnx")
    latents, twins = [], []
    for frame in frames[:, 0]:
        latents.append(twin(frame))
        twins.append(twin.twin)
    latents, twins = np.stack(latents), np.stack(twins)
    np.testing.assert_array_equal(latents, np.stack([fp32(f) for f in frames[:, 0]]))
    assert np.sqrt(np.mean((twins - latents) ** 2)) > 1e-4  # the int8 path's own latent, not a copy
    with torch.no_grad():
        logits = actor(torch.cat([torch.from_numpy(twins), torch.from_numpy(features)], 1)).numpy()
    np.testing.assert_allclose(logits, graph, atol=1e-4)


def test_the_int8_student_keeps_99_percent_of_its_choices_on_2000_recorded_flight_states(tmp_path):
    """``dagger-int8`` (trained with the int8 term) flies 17 episodes in each of a city, a power
    line and a valley of training worlds, every decision recorded (2,067 states); its int8 graph,
    quantised as the export ships it, must choose torch's action wherever torch's two best logits
    are further apart than twice int8's largest error there (most of them), and on 99 % of all
    states (99.32 % in docs/deploy.md, where the default, an ensemble that ties, keeps 93.9 %).
    The export quantises the stage the policy's manifest names, stage 2, and nothing else."""
    import onnx

    from fwcli.methods.registry import make_method

    depth, features, _ = ex.recorded_states(make_method("dagger-int8"), episodes=17)
    assert ex.int8_stages("dagger-int8") == (2,) and ex.int8_stages("dagger") == ex.INT8_STAGES
    manifest = ex.export("dagger-int8", tmp_path, int8=True)
    assert manifest["int8"]["stages"] == [2]
    quantized = [n.name for n in onnx.load(str(tmp_path / "policy-int8.onnx")).graph.node if n.op_type == "QLinearConv"]
    assert quantized and all("/stages/stages.2/" in n for n in quantized)
    fp32, int8 = (ex.graph_logits(tmp_path / g, depth, features) for g in ("policy.onnx", "policy-int8.onnx"))
    top2 = np.sort(fp32, axis=1)[:, -2:]
    safe = top2[:, 1] - top2[:, 0] > 2 * np.abs(int8 - fp32).max()
    assert len(depth) >= 2000 and safe.mean() >= 0.7
    assert np.array_equal(int8[safe].argmax(1), fp32[safe].argmax(1))
    assert np.mean(int8.argmax(1) == fp32.argmax(1)) >= 0.99


def test_a_cached_export_of_other_int8_stages_is_written_again(tmp_path):
    """``--runtime onnx-int8`` flies the policy's own stages: a cached export of other stages (or
    of an older version) is stale; one without an int8 graph is current for fp32."""
    from fwcli.deploy.runtime import _current

    manifest = tmp_path / "export.json"
    cases = (({"int8": {"stages": [2, 3]}}, (2,), False), ({"int8": {"stages": [2]}}, (2,), True),
             ({"int8": None}, (2,), True), ({"int8": None, "export_version": 3}, (2, 3), False))
    for written, stages, current in cases:
        manifest.write_text(json.dumps({"export_version": ex.EXPORT_VERSION, **written}))
        assert _current(manifest, stages) is current, written


def test_runtime_onnx_flies_what_fwcli_export_wrote_if_it_is_of_the_same_weights(cli, tmp_path, monkeypatch):
    from fwcli.deploy.runtime import _current, export_dir

    monkeypatch.chdir(tmp_path)
    assert cli("export", "--method", "dagger", "--check", "0").code == 0
    assert export_dir("dagger", None, False) == (tmp_path / "runs" / "export" / "dagger").resolve()
    assert not (tmp_path / "runs" / "onnx").exists()  # nothing exported twice
    manifest = tmp_path / "runs" / "export" / "dagger" / "export.json"
    source = json.loads(manifest.read_text())["source"]
    mine = (source["policy"]["weights_sha256"], source["encoder_weights_sha256"])
    assert _current(manifest, (2,), *mine) and not _current(manifest, (2,), "0" * 64, mine[1])
    assert not _current(manifest, (2,), mine[0], "0" * 64)  # another encoder under the same actor


def test_runtime_onnx_flies_the_same_episodes_as_torch(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the graphs are exported into ./runs/onnx
    for runtime in ("torch", "onnx"):
        r = cli("evaluate", "--scene", "valley", "--method", "dagger", "--episodes", "2", "--runtime", runtime,
                "--out", f"{runtime}")
        assert r.code == 0, r.err
    a, b = (pd.read_csv(tmp_path / rt / "episodes.csv") for rt in ("torch", "onnx"))
    keep = [c for c in a.columns if not c.startswith("time_")]
    pd.testing.assert_frame_equal(a[keep], b[keep])
    assert json.loads((tmp_path / "onnx" / "manifest.json").read_text())["config"]["runtime"] == "onnx"


def test_what_cannot_export_is_refused_in_one_line(cli, tmp_path, monkeypatch):
    import sys

    r = cli("export", "--method", "mpp", "--out", str(tmp_path / "x"), "--check", "0")
    assert r.code == 2 and "only our actor-critic policies" in r.err and len(r.err.strip().splitlines()) == 1
    r = cli("evaluate", "--scene", "valley", "--method", "dagger", "--runtime", "tensorrt",
            "--out", str(tmp_path / "y"))
    assert r.code == 2 and "--runtime must be one of torch, onnx, onnx-int8" in r.err
    r = cli("export", "--method", "dagger", "--format", "rknn", "--out", str(tmp_path / "w"), "--check", "0")
    assert r.code == 2 and "onnx only" in r.err and not (tmp_path / "w").exists()
    for stages, message in (("5", "the encoder's stages are 0-3"), ("2;3", "comma-separated stage numbers")):
        r = cli("export", "--method", "dagger", "--int8", "--int8-stages", stages, "--out", str(tmp_path / "s"))
        assert r.code == 2 and message in r.err and len(r.err.strip().splitlines()) == 1
        assert not (tmp_path / "s").exists()
    r = cli("export", "--method", "dagger", "--int8-stages", "2", "--out", str(tmp_path / "s"))
    assert r.code == 2 and "add --int8" in r.err
    r = cli("export", "--method", "dagger", "--format", "onnx", "--out", str(tmp_path / "ok"), "--check", "0")
    assert r.code == 0 and (tmp_path / "ok" / "policy.onnx").is_file(), r.err
    monkeypatch.setitem(sys.modules, "onnxruntime", None)
    r = cli("export", "--method", "dagger", "--out", str(tmp_path / "z"), "--check", "0")
    assert r.code == 2 and 'pip install -e ".[deploy]"' in r.err


def test_a_policy_on_a_pooled_encoder_exports_and_matches_torch(tmp_path):
    """The nearest-return shrink before the stem is in the graph too (Where and MaxPool), and
    the export names the encoder the policy reads."""
    import shutil

    import torch

    from fwcli.models import find_policy
    from fwcli.perception.encoder import DepthEncoder, EncoderConfig
    from fwcli.perception.models import encoder_record
    from fwcli.perception.weights import save_weights

    torch.manual_seed(0)
    config = EncoderConfig(input_pool=2)
    save_weights(DepthEncoder(config), tmp_path / "encoder-pooled", {"config": config.to_dict()})
    shutil.copy(find_policy("dagger").with_name("dagger.pt"), tmp_path / "p.pt")
    manifest = json.loads((find_policy("dagger").with_name("dagger.json")).read_text())
    (tmp_path / "p.json").write_text(json.dumps({**manifest, "encoder": encoder_record(tmp_path / "encoder-pooled")}))
    frames = valley_frames(20)
    frames[:, :, 100:104, :] = np.nan  # rows of no estimate: read as 0, the shrink keeps them 0
    out = ex.export("dagger", tmp_path / "export", weights=tmp_path / "p")
    assert out["source"]["encoder"] == "encoder-pooled.pt"
    result = ex.parity("dagger", tmp_path / "export", frames, per_frame=10, weights=tmp_path / "p")
    assert result["fp32_max_abs_logit_diff"] < 1e-4 and result["fp32_action_agreement"] >= 0.999


def test_a_training_env_on_onnxruntime_sees_torchs_latent(tmp_path):
    """``fwcli train --encoder-runtime onnx``: the frozen encoder's latent from onnxruntime is
    torch's within 1e-4 (both shipped encoders, NaN rows included); an env flying the same
    actions over a wall sees the same states within that, and ends the same way; the run
    exports its encoder once, into its folder, and its manifest says where the latent ran."""
    from fwcli.deploy.runtime import OnnxLatentEncoder
    from fwcli.env import FixedWingAvoidEnv
    from fwcli.learning.request import TrainRequest
    from fwcli.learning.train import train_method, training_graph
    from fwcli.perception.models import encoder_stem, load_encoder
    from tests.worlds import write_world

    frames = valley_frames(12)[:, 0]
    frames[3, 100:104, :] = np.nan
    for name in ("encoder", "encoder-stream"):
        stem = encoder_stem(name)
        torch_latent = load_encoder(stem)
        onnx_latent = OnnxLatentEncoder(training_graph(stem, tmp_path / name), torch_latent)
        assert onnx_latent.stem == stem and onnx_latent.latent_dim == torch_latent.latent_dim
        diff = max(np.abs(onnx_latent(f) - torch_latent(f)).max() for f in frames)
        assert diff < 1e-4, (name, diff)
    scene_toml, mission_toml = write_world(tmp_path, [((300.0, 0.0, 50.0), (6.0, 100.0, 100.0))], episodes=1)
    flights = []
    for encoder in (torch_latent, onnx_latent):
        env = FixedWingAvoidEnv(scene_toml, mission_toml, encoder=encoder, memory=True)
        obs, _ = env.reset(seed=0, options={"episode": 0})
        flight = [obs]
        for action in [1, 1, 7, 2, 2, 0, 0, 7] * 3:
            obs, reward, terminated, truncated, info = env.step(action)
            flight.append(obs)
            if terminated or truncated:
                break
        flights.append((np.stack(flight), info["outcome"]))
    (a, end_a), (b, end_b) = flights
    assert a.shape == b.shape and len(a) > 5 and end_a == end_b
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-4)
    final = train_method(TrainRequest(method="dagger", episodes=1, out=tmp_path / "run", envs=1, worlds="stream",
                                      episodes_per_world=1, encoder="encoder-stream", encoder_runtime="onnx"))
    assert json.loads(final.with_suffix(".json").read_text())["encoder_runtime"] == "onnx"
    assert [p.name for p in (tmp_path / "run").glob("encoder-*.onnx")] == [training_graph(stem, tmp_path / "run").name]
    with pytest.raises(ValueError, match="--encoder-runtime must be one of"):
        train_method(TrainRequest(method="dagger", episodes=1, out=tmp_path / "other", encoder_runtime="tensorrt"))


def test_export_and_serve_default_to_the_method_evaluate_flies(cli, tmp_path):
    import inspect

    from fwcli.cli import serve
    from fwcli.methods.registry import default_method

    r = cli("export", "--check", "0", "--out", str(tmp_path / "x"))
    assert r.code == 0, r.err
    assert json.loads((tmp_path / "x" / "export.json").read_text())["method"] == default_method()
    assert inspect.signature(serve.serve).parameters["method"].default is None  # resolved as export's is
