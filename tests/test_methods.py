"""The method table: a new method is one class and one register line, and every command sees it."""

from __future__ import annotations

import pandas as pd
import pytest

from fwcli.mdp import Command, EpisodeSpec, Observation, Waypoint
from tests.worlds import write_world


class Northward:
    """A toy method: fly to a point 500 m north of the target, so it never succeeds straight on."""

    name = "northward"
    decision_period_s: float | None = None
    stat_names = ("toy_decisions",)

    def reset(self, mission, spec: EpisodeSpec) -> None:
        self._target = spec.target_xy
        self.decisions = 0

    def act(self, obs: Observation) -> Command:
        self.decisions += 1
        return Waypoint(self._target[0], self._target[1] + 500.0)

    def episode_stats(self) -> dict[str, float]:
        return {"toy_decisions": float(self.decisions)}


@pytest.fixture
def toy():
    from fwcli.methods import registry

    registry.register("northward", lambda options, camera: Northward(), "a toy for the tests", kind="reference")
    yield "northward"
    registry.unregister("northward")


def test_a_registered_method_flies_through_evaluate_and_compare(cli, tmp_path, toy):
    scene, mission = write_world(tmp_path, boxes=[], episodes=2)
    r = cli("methods")
    assert r.code == 0 and "northward" in r.out and "a toy for the tests" in r.out
    out = tmp_path / "run"
    r = cli("evaluate", "--scene", str(scene), "--mission", str(mission), "--method", toy, "--out", str(out))
    assert r.code == 0, r.err
    df = pd.read_csv(out / "episodes.csv")
    assert len(df) == 2 and (df.outcome != "success").all()
    # Its own per-episode numbers reach episodes.csv: one decision a second until the episode ended.
    assert (df.toy_decisions == df.decisions).all() and (df.decisions >= 1).all()
    r = cli("compare", "--scenes", "valley", "--methods", f"direct,{toy}", "--episodes", "2",
            "--out", str(tmp_path / "cmp"))
    assert r.code == 0, r.err
    table = pd.read_csv(tmp_path / "cmp" / "table2.csv")
    assert table.method.tolist() == ["direct", toy]
    assert f"direct vs {toy}" in (tmp_path / "cmp" / "table2.md").read_text()


def test_the_table_drives_the_cli_choices(cli):
    from fwcli.methods.registry import entries, method_names, trainable_methods

    assert trainable_methods() == ["ipo", "ppo", "trpo", "a3c", "dqn", "ddpg", "dagger"]
    names = method_names()
    assert {"mpp", "direct", "ipo-distonly"} <= set(names) and len(names) == len(set(names))
    assert all(e.kind in ("learned", "planner", "privileged", "reference", "remote", "plug-in") for e in entries())
    r = cli("train", "--method", "mpp", "--episodes", "1")
    assert r.code == 2 and "choose from ipo, ppo, trpo, a3c, dqn, ddpg, dagger" in r.err
    r = cli("evaluate", "--method", "teleport")
    assert r.code == 2 and "unknown method 'teleport'" in r.err and "fwcli methods" in r.err


def test_a_shipped_variant_is_described_by_its_recipe(tmp_path, monkeypatch):
    """A variant's line in ``fwcli methods`` is its training command's recipe, the run's own flags
    dropped; an ensemble's counts its members by recipe."""
    import json

    from fwcli.methods import registry

    assert registry.recipe_flags("fwcli train --method ipo --episodes 3000 --seed 0 --entropy 0.03 "
                                 "--envs 2 --out runs/x --ship") == "--entropy 0.03"
    assert registry.recipe_flags("fwcli ensemble a.pt b.pt --out x") == ""
    member = "fwcli train --method dagger --memory --label-aim 10 --episodes 1500 --seed {} --out r{}"
    plain = "fwcli train --method dagger --memory --episodes 1500 --seed 2 --out r2"
    (tmp_path / "dagger-mix.json").write_text(json.dumps({"members": [
        {"command": member.format(0, 0)}, {"command": member.format(1, 1)}, {"command": plain}]}))
    (tmp_path / "ipo-w.json").write_text(json.dumps({"command": "fwcli train --method ipo --worlds shipped --seed 1"}))
    import fwcli.models

    monkeypatch.setattr(fwcli.models, "POLICY_DIR", tmp_path)
    assert registry._variant_help("dagger-mix") == \
        "the mean of 3 dagger actors: 2 x --memory --label-aim 10; --memory"
    assert registry._variant_help("ipo-w") == "ipo trained with --worlds shipped"


def test_the_method_list_marks_the_default_and_names_no_machines_paths(cli, wide_console):
    from fwcli.methods.registry import default_method, portable

    r = cli("methods")
    assert r.code == 0 and f"{default_method()} (default)" in r.out and r.out.count("(default)") == 1
    assert "/work/" not in r.out and "/home/" not in r.out
    assert portable("fwcli ensemble /work/a/b/runs/x-s0/policy.pt --out runs/ens/policy") == (
        "fwcli ensemble .../x-s0/policy.pt --out runs/ens/policy")
    assert portable("fwcli train --kind-teachers clutter=/work/runs/c-s0/policy.pt,terrain=/a/b/t-s1/selected.pt "
                    "--teacher /x/y") == (
        "fwcli train --kind-teachers clutter=.../c-s0/policy.pt,terrain=.../t-s1/selected.pt --teacher /x/y")


def test_a_misspelt_method_is_answered_with_the_nearest_name(cli):
    r = cli("evaluate", "--method", "dager-aim6", "--episodes", "1")
    assert r.code == 2 and r.err.strip() == ("fwcli: error: unknown method 'dager-aim6'; did you mean 'dagger-aim6'? "
                                             "('fwcli methods' lists them)")


def test_no_condition_help_holds_brackets_that_rich_markup_would_eat():
    from fwcli.evaluate.conditions import PARAMETERS

    assert not [name for name, p in PARAMETERS.items() if "[" in p.help]


def test_weights_trimmed_for_flight_fly_as_before_and_refuse_any_other_missing_part(tmp_path):
    """A policy without its critic (``trim_for_flight``) chooses exactly as with it; a file that
    lacks more than its manifest says was dropped is refused in one line."""
    import json

    import torch

    from fwcli.errors import UserError
    from fwcli.methods.ipo import ActorCritic
    from fwcli.perception.weights import load_weights, save_weights, trim_for_flight

    torch.manual_seed(0)
    model = ActorCritic(20, 8, 32)
    save_weights(model, tmp_path / "p", {"config": {}})
    whole = tmp_path.joinpath("p.pt").stat().st_size
    manifest = trim_for_flight(tmp_path / "p")
    assert manifest["trimmed"]["dropped"] == ["v."] and tmp_path.joinpath("p.pt").stat().st_size < 0.6 * whole
    flying = ActorCritic(20, 8, 32)
    load_weights(flying, tmp_path / "p")
    x = torch.randn(64, 20)
    assert torch.equal(flying.pi(x), model.pi(x))
    state = torch.load(tmp_path / "p.pt", weights_only=True)
    torch.save({k: v for k, v in state.items() if not k.startswith("pi.4")}, tmp_path / "p.pt")
    from fwcli.perception.weights import sha256

    tmp_path.joinpath("p.json").write_text(json.dumps({**manifest, "weights_sha256": sha256(tmp_path / "p.pt")}))
    with pytest.raises(UserError, match="do not fit"):
        load_weights(ActorCritic(20, 8, 32), tmp_path / "p")
