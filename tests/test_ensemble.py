"""``fwcli ensemble``: the mean of students' action probabilities, by hand; built, flown,
refused and exported as a user would."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import torch
from torch import nn

from fwcli.methods.ipo import ActorCritic, MeanPolicy
from fwcli.methods.policy import load_policy
from fwcli.models import find_policy
from fwcli.perception.weights import load_weights, save_weights


def constant(logits: list[float]) -> nn.Module:
    """A member that answers ``logits`` for any state of 3 features."""
    layer = nn.Linear(3, len(logits))
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.copy_(torch.tensor(logits))
    return layer


def test_the_mean_policy_is_the_log_of_the_members_mean_probabilities():
    a, b = [0.0, math.log(3.0), 0.0], [math.log(4.0), 0.0, math.log(3.0)]
    # By hand: softmax(a) = (1, 3, 1) / 5, softmax(b) = (4, 1, 3) / 8.
    want = np.log(((np.array([1, 3, 1]) / 5) + (np.array([4, 1, 3]) / 8)) / 2)
    got = MeanPolicy([constant(a), constant(b)])(torch.zeros(2, 3))
    np.testing.assert_allclose(got.detach().numpy(), np.stack([want, want]), atol=1e-6)
    # Copies of one member: that member's log-probabilities, so its choices.
    one = MeanPolicy([constant(a), constant(a)])(torch.zeros(1, 3))
    np.testing.assert_allclose(one.detach().numpy()[0], torch.log_softmax(torch.tensor(a), 0).numpy(), atol=1e-6)


@pytest.fixture
def members(tmp_path):
    """Two students of the shipped dagger-hard's shape: the shipped one and a perturbed copy."""
    manifest = json.loads((find_policy("dagger-hard").with_name("dagger-hard.json")).read_text())
    cfg = manifest["config"]
    model = ActorCritic(cfg["state_dim"], 8, cfg["hidden"], cfg["normalize"])
    load_weights(model, find_policy("dagger-hard"))
    torch.manual_seed(0)
    with torch.no_grad():
        for p in model.pi.parameters():
            p.add_(0.05 * torch.randn_like(p))
    save_weights(model, tmp_path / "other", {**manifest, "seed": 7})
    return ["dagger-hard", str(tmp_path / "other.pt")]


def test_an_ensemble_flies_and_says_what_it_is_made_of(cli, tmp_path, members):
    r = cli("ensemble", *members, "--out", str(tmp_path / "ens"))
    assert r.code == 0, r.err
    manifest = json.loads((tmp_path / "ens.json").read_text())
    assert manifest["config"]["ensemble"] == 2 and manifest["seed"] == [0, 7]
    assert [m["weights_sha256"] for m in manifest["members"]][0] == json.loads(
        (find_policy("dagger-hard").with_name("dagger-hard.json")).read_text())["weights_sha256"]
    r = cli("evaluate", "--scene", "valley", "--method", "dagger", "--weights", str(tmp_path / "ens.pt"),
            "--episodes", "1", "--out", str(tmp_path / "run"))
    assert r.code == 0, r.err
    assert pd.read_csv(tmp_path / "run" / "episodes.csv").outcome.notna().all()
    run = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert run["method"]["weights"]["weights_sha256"] == manifest["weights_sha256"]


def test_members_given_by_a_relative_path_are_found_from_anywhere(cli, tmp_path, members, monkeypatch):
    """A member's weights are recorded whole, so its run's log (the ensemble's curve) is found from
    any folder the ensemble is read in, not only the one it was built in."""
    from fwcli.learning.ensemble import member_logs

    (tmp_path / "log.csv").write_text("update,episodes\n1,10\n")
    monkeypatch.chdir(tmp_path)
    assert cli("ensemble", members[0], "other.pt", "--out", "ens").code == 0
    manifest = json.loads((tmp_path / "ens.json").read_text())
    assert manifest["members"][1]["weights"] == str(tmp_path / "other.pt")
    monkeypatch.chdir("/")
    assert list(member_logs(manifest).values()) == [tmp_path / "log.csv"]


def test_an_ensemble_joins_with_its_members_each_weighing_as_one(cli, tmp_path, members):
    """A seed added to an ensemble of two: the mean of the three, not of the pair and the one."""
    assert cli("ensemble", *members, "--out", str(tmp_path / "pair")).code == 0
    manifest = json.loads((tmp_path / "other.json").read_text())
    cfg = manifest["config"]
    third = ActorCritic(cfg["state_dim"], 8, cfg["hidden"], cfg["normalize"])
    third.load_state_dict(torch.load(tmp_path / "other.pt", weights_only=True))
    with torch.no_grad():
        for p in third.pi.parameters():
            p.add_(0.05 * torch.randn_like(p))
    save_weights(third, tmp_path / "third", {**manifest, "seed": 9})
    r = cli("ensemble", str(tmp_path / "pair.pt"), str(tmp_path / "third.pt"), "--out", str(tmp_path / "three"))
    assert r.code == 0, r.err
    three = json.loads((tmp_path / "three.json").read_text())
    pair = json.loads((tmp_path / "pair.json").read_text())
    assert three["config"]["ensemble"] == 3 and three["seed"] == [*pair["seed"], 9]
    assert [m["weights_sha256"] for m in three["members"][:2]] == [m["weights_sha256"] for m in pair["members"]]
    # Its logits are the equal-weight mean of the three actors' probabilities, by hand.
    actors = [*load_policy("pair", tmp_path / "pair").model.pi.members, third.pi]
    state = torch.randn(16, three["config"]["state_dim"])
    with torch.no_grad():
        want = torch.log(torch.stack([torch.softmax(a(state), -1) for a in actors]).mean(0))
        got = load_policy("three", tmp_path / "three").model.pi(state)
    np.testing.assert_allclose(got.numpy(), want.numpy(), atol=1e-5)


def test_what_cannot_join_an_ensemble_is_refused_in_one_line(cli, tmp_path, members):
    for args, says in (((members[0],), "two members or more"),
                       ((members[0], "dagger"), "another network or state"),  # dagger reads no standardised state
                       ((members[0], str(tmp_path / "nothing.pt")), "neither a shipped policy")):
        r = cli("ensemble", *args, "--out", str(tmp_path / "ens"))
        assert r.code == 2 and says in r.err and len(r.err.strip().splitlines()) == 1, r.err
    assert not (tmp_path / "ens.pt").exists()


def test_an_ensemble_exports_and_matches_torch(tmp_path, members, cli):
    pytest.importorskip("onnxruntime", reason='the deploy extra: pip install -e ".[deploy]"')
    from fwcli.deploy import export as ex
    from tests.test_export import valley_frames

    assert cli("ensemble", *members, "--out", str(tmp_path / "ens")).code == 0
    ex.export("dagger", tmp_path / "export", weights=tmp_path / "ens")
    result = ex.parity("dagger", tmp_path / "export", valley_frames(20), per_frame=10, weights=tmp_path / "ens")
    assert result["fp32_max_abs_logit_diff"] < 1e-4 and result["fp32_action_agreement"] >= 0.999


def test_a_split_ensemble_gives_back_its_members_as_seeds_of_their_runs(cli, tmp_path, members):
    from fwcli.learning.request import policy_stem
    from fwcli.learning.runs import finished_runs, run_method

    assert cli("ensemble", *members, "--out", str(tmp_path / "ens")).code == 0
    r = cli("ensemble", str(tmp_path / "ens.pt"), "--split", "--out", str(tmp_path / "runs"))
    assert r.code == 0, r.err
    # The shipped member keeps its run's name (its command's --out); the copy, trained by the same
    # command but another seed, cannot take it.
    runs = finished_runs(tmp_path / "runs")
    assert [(tag, seed) for tag, seed, _ in runs] == [("dagger-hard", 0), ("member-1", 7)]
    assert all(run_method(d) == "dagger" for _, _, d in runs)
    hard = json.loads(find_policy("dagger-hard").with_name("dagger-hard.json").read_text())
    states = torch.randn(64, hard["config"]["state_dim"])
    for (_, _, run_dir), original in zip(runs, ["dagger-hard", str(tmp_path / "other.pt")], strict=True):
        split, alone = load_policy("dagger", run_dir / "policy"), load_policy("dagger", policy_stem(original))
        torch.testing.assert_close(split.model.pi(states), alone.model.pi(states), rtol=0, atol=0)
    # Flown, the shipped member split out is the shipped policy, episode for episode.
    for name, weights in (("dagger-hard", []), ("dagger", ["--weights", str(runs[0][2] / "policy.pt")])):
        assert cli("evaluate", "--scene", "valley", "--method", name, *weights, "--episodes", "2",
                   "--out", str(tmp_path / f"fly-{name}")).code == 0
    a, b = (pd.read_csv(tmp_path / f"fly-{n}" / "episodes.csv") for n in ("dagger-hard", "dagger"))
    kept = [c for c in a.columns if not c.startswith("time_") and c != "method"]
    pd.testing.assert_frame_equal(a[kept], b[kept])
    # Splitting again into the same folder would write over the runs: refused, in one line.
    again = cli("ensemble", str(tmp_path / "ens.pt"), "--split", "--out", str(tmp_path / "runs"))
    assert again.code == 2 and "exists" in again.err
    assert cli("ensemble", "dagger-hard", "--split", "--out", str(tmp_path / "one")).code == 2  # not an ensemble
