"""fwcli compare: paired episodes, Table II, McNemar tests, plots."""

from __future__ import annotations

import pandas as pd
import pytest
import torch


def outcomes(*xs: str) -> pd.DataFrame:
    return pd.DataFrame({"episode": range(len(xs)), "outcome": ["success" if x == "S" else "collision" for x in xs]})


def test_mcnemar_against_a_hand_computation():
    from fwcli.report.compare import mcnemar

    # Six discordant pairs, all won by the second method: p = 2 * 0.5**6.
    t = mcnemar(outcomes("S", "F", "F", "F", "F", "F", "F", "F"), outcomes("S", "S", "S", "S", "S", "S", "S", "F"))
    assert (t["paired"], t["only_first"], t["only_second"]) == (8, 0, 6)
    assert t["p_value"] == pytest.approx(2 * 0.5**6)
    # Concordant pairs carry no evidence: identical outcomes give p = 1.
    assert mcnemar(outcomes("S", "F"), outcomes("S", "F"))["p_value"] == 1.0
    # Pairs are matched by episode index, not by row order.
    a = outcomes("S", "F", "F")
    b = outcomes("F", "S", "S").iloc[::-1]
    assert mcnemar(a, b)["only_first"] == 1 and mcnemar(a, b)["only_second"] == 2


def test_compare_end_to_end_on_the_shipped_valley(cli, tmp_path):
    import shutil

    from fwcli.models import find_policy
    from fwcli.perception.weights import read_manifest

    # Training runs: seed 0 holds the shipped IPO weights, "seed 1" the shipped PPO's (other
    # weights, so it must be flown; it must then fly exactly as PPO does); a run of another IPO
    # recipe (its tag not a compared name) holds IPO's weights and is flown as that recipe.
    training = tmp_path / "train"
    for run, ret, weights in (("ipo-s0", 10.0, "ipo"), ("ipo-s1", 20.0, "ppo"), ("ppo-ent0.001-s0", 5.0, None),
                              ("ipo-stream-s2", 10.0, "ipo")):
        (training / run).mkdir(parents=True)
        pd.DataFrame({"episodes": [300, 600, 900], "successes": [30, 60, 10], "batch_episodes": [300, 300, 300],
                      "success_rate": [0.1, 0.2, 1 / 30], "mean_return": [ret, ret + 1, ret]}).to_csv(
            training / run / "log.csv", index=False)
        for suffix in (".pt", ".json") if weights else ():
            shutil.copy(find_policy(weights).with_name(f"{weights}{suffix}"), training / run / f"policy{suffix}")
    (training / "ipo-s1" / "selection.csv").write_text(
        "checkpoint,training_episodes,successes,selected\nep500,500,3,True\nfinal,1000,2,False\n")
    out = tmp_path / "cmp"
    r = cli("compare", "--scenes", "valley", "--methods", "ipo,direct,ppo", "--episodes", "2", "--out", str(out),
            "--training", str(training))
    assert r.code == 0, r.err
    table = pd.read_csv(out / "table2.csv")
    assert set(table.method) == {"ipo", "direct", "ppo"} and set(table.episodes) == {2}
    seeds = pd.read_csv(out / "seeds.csv")
    assert seeds[["method", "seed"]].values.tolist() == [["ipo", 0], ["ipo", 1], ["ipo-stream", 2]]
    assert not (out / "seeds" / "valley-ipo-s0").exists()  # the shipped weights reuse the main run
    for seed_run, method in (("valley-ipo-s1", "ppo"), ("valley-ipo-stream-s2", "ipo")):
        flown = deterministic(out / "seeds" / seed_run / "episodes.csv")
        assert flown.equals(deterministic(out / f"valley-{method}" / "episodes.csv")), seed_run
    assert "| ipo-stream | valley | 1 |" in (out / "table2.md").read_text()
    # Both methods flew the same episodes: the same starts, episode by episode.
    columns = ["episode", "start_x_m", "start_y_m"]
    starts = [pd.read_csv(out / f"valley-{m}" / "episodes.csv")[columns] for m in ("ipo", "direct")]
    assert starts[0].equals(starts[1])
    md = (out / "table2.md").read_text()
    assert "ipo vs direct" in md and "McNemar" in md
    # The training table restates each finished run's manifest (the run without one, still
    # training, is left out).
    cost = pd.read_csv(out / "training.csv").set_index("run")
    assert cost.index.tolist() == ["ipo-s0", "ipo-s1", "ipo-stream-s2"]
    for run, weights, flies in (("ipo-s0", "ipo", "final (no selection)"), ("ipo-s1", "ppo", "ep500")):
        m = read_manifest(find_policy(weights))
        assert cost.loc[run, "env_steps"] == m["steps"] and cost.loc[run, "flies"] == flies
        assert cost.loc[run, "s_per_1000_episodes"] == round(m["wall_s"] / m["episodes"] * 1000)
    # Late success: the rows within the last 500 episodes (600 and 900): 70 of 600.
    assert cost["late_success_pct"].tolist() == [round(100 * 70 / 600, 1)] * 3
    assert "| ipo-s1 |" in (out / "training.md").read_text()
    for png in ("ipo_vs_direct.png", "ipo_vs_ppo.png", "training_curves.png", "training_ipo_vs_ppo.png"):
        assert (out / png).stat().st_size > 10_000, png
    # A second call resumes the finished runs instead of flying them again.
    flown = {p: p.stat().st_mtime_ns for p in (out / "valley-ipo" / "trajectories").glob("ep*.csv")}
    assert len(flown) == 2
    assert cli("compare", "--scenes", "valley", "--methods", "ipo,direct,ppo", "--episodes", "2", "--out", str(out),
               "--training", str(training)).code == 0
    assert {p: p.stat().st_mtime_ns for p in flown} == flown


def deterministic(csv):
    df = pd.read_csv(csv)
    return df[[c for c in df.columns if not c.startswith("time_")]]


def test_compare_refuses_unknown_methods_and_scenes(cli, tmp_path):
    r = cli("compare", "--methods", "ipo,teleport", "--out", str(tmp_path / "x"))
    assert r.code == 2 and "unknown method 'teleport'" in r.err
    # A bad scene after a good one is refused before the good one flies.
    r = cli("compare", "--scenes", "valley,vally", "--methods", "direct", "--out", str(tmp_path / "y"))
    assert r.code == 2 and "unknown scene 'vally'" in r.err and "running" not in r.err
    assert not (tmp_path / "y" / "valley-direct").exists()


@pytest.mark.slow  # 50 s
def test_select_flies_every_checkpoint_on_validation_worlds_and_keeps_the_best(cli, tmp_path):
    import json
    import shutil

    from fwcli.methods.policy import load_policy
    from fwcli.models import find_policy
    from fwcli.perception.weights import read_manifest, sha256

    # A run whose snapshot and final policy are two different trained policies, and whose last
    # snapshot is the final policy itself (flown once, as "final").
    run = tmp_path / "train" / "ipo-s0"
    (run / "snapshots").mkdir(parents=True)
    for src, dst in (("ppo", run / "snapshots" / "policy-ep500"), ("ipo", run / "policy")):
        for suffix in (".pt", ".json"):
            shutil.copy(find_policy(src).with_name(f"{src}{suffix}"), dst.with_suffix(suffix))
    # Saved as the trainer saves a snapshot: the same tensors, other bytes (the archive is named
    # after its file).
    last = run / "snapshots" / "policy-ep1000"
    torch.save(torch.load(find_policy("ipo").with_name("ipo.pt"), weights_only=True), last.with_suffix(".pt"))
    last.with_suffix(".json").write_text(json.dumps({**read_manifest(find_policy("ipo")),
                                                     "weights_sha256": sha256(last.with_suffix(".pt"))}))
    assert sha256(last.with_suffix(".pt")) != sha256(run / "policy.pt")
    r = cli("select", str(run), "--episodes", "2", "--worlds", str(tmp_path / "worlds"))
    assert r.code == 0, r.err
    table = pd.read_csv(run / "selection.csv")
    assert table.checkpoint.tolist() == ["ep500", "final"] and set(table.episodes) == {6}
    assert (table[["city", "line-cruising", "valley"]].sum(axis=1) == table.successes).all()
    # Every candidate flew the same validation episodes (world by world, episode by episode).
    for kind in ("city", "line-cruising", "valley"):
        flown = [next((run / "selection").glob(f"{c}-*-{kind}")) for c in ("ep500", "final")]
        starts = [pd.read_csv(f / "episodes.csv")[["start_x_m", "start_y_m"]] for f in flown]
        assert starts[0].equals(starts[1])
    best = table.successes.max()
    chosen = table[table.selected].checkpoint.tolist()
    assert chosen == [table[table.successes == best].checkpoint.iloc[-1]]  # a tie goes to the later one
    source = run / "snapshots" / "policy-ep500.pt" if chosen == ["ep500"] else run / "policy.pt"
    selected = json.loads((run / "selected.json").read_text())
    assert sha256(run / "selected.pt") == sha256(source) == selected["weights_sha256"]
    assert selected["command"] == read_manifest(run / "policy")["command"]  # provenance of the run kept
    assert selected["validation"]["worlds_seed"] == 4
    load_policy("ipo", run / "selected")  # the hash check passes: it loads
    assert (tmp_path / "worlds" / "scenes" / "city-s4.toml").is_file()

    # A run extended after its selection has a new final policy: selecting again flies that one,
    # not the cached episodes of the old "final".
    shutil.copy(find_policy("trpo").with_name("trpo.pt"), run / "policy.pt")
    shutil.copy(find_policy("trpo").with_name("trpo.json"), run / "policy.json")
    r = cli("select", str(run), "--episodes", "2", "--worlds", str(tmp_path / "worlds"))
    assert r.code == 0, r.err
    assert len(list((run / "selection").glob("final-*-city"))) == 2

    # Asked again with more episodes, it extends the runs it flew (the first two unchanged);
    # with fewer, it counts only their first episodes.
    two = pd.read_csv(next((run / "selection").glob("ep500-*-city")) / "episodes.csv")
    assert cli("select", str(run), "--episodes", "3", "--worlds", str(tmp_path / "worlds")).code == 0
    three = pd.read_csv(next((run / "selection").glob("ep500-*-city")) / "episodes.csv").sort_values("episode")
    assert len(three) == 3 and set(pd.read_csv(run / "selection.csv").episodes) == {9}
    columns = ["episode", "outcome", "start_x_m", "start_y_m"]
    first_two = two.sort_values("episode")[columns].reset_index(drop=True)
    assert three[columns].head(2).reset_index(drop=True).equals(first_two)
    assert cli("select", str(run), "--episodes", "1", "--worlds", str(tmp_path / "worlds")).code == 0
    one = pd.read_csv(run / "selection.csv").set_index("checkpoint")
    assert set(one.episodes) == {3}
    assert one.loc["ep500", "city"] == int(three.outcome.iloc[0] == "success")


def test_select_flies_a_run_on_the_depth_it_trained_on(cli, tmp_path):
    """A student trained on estimated depth is chosen on it: the run's recipe names its source,
    the validation episodes fly on it, and the choice records it; an RGB look without an RGB
    source is refused in one line."""
    import json
    import shutil

    from fwcli.models import find_policy

    run = tmp_path / "train" / "ipo-s0"
    run.mkdir(parents=True)
    for suffix in (".pt", ".json"):
        shutil.copy(find_policy("ipo").with_name(f"ipo{suffix}"), run / f"policy{suffix}")
    (run / "recipe.json").write_text(json.dumps({"method": "ipo", "depth_source": "noisy"}))
    r = cli("select", str(run), "--episodes", "1", "--kinds", "city", "--worlds", str(tmp_path / "worlds"))
    assert r.code == 0, r.err
    (flown,) = (run / "selection").glob("final-*-city-noisy")
    assert json.loads((flown / "manifest.json").read_text())["config"]["depth_source"] == "noisy"
    assert json.loads((run / "selected.json").read_text())["validation"]["depth_source"] == "noisy"
    assert "on --depth-source noisy" in (run / "selection.md").read_text()
    bad = cli("select", str(run), "--depth-source", "oracle", "--looks", "drawn")
    assert bad.code == 2 and "--looks drawn" in bad.err, bad.err


def test_ship_policy_copies_weights_and_manifest_that_load(tmp_path, monkeypatch):
    import json

    import fwcli.models
    from fwcli.methods import policy
    from fwcli.perception.weights import sha256

    source = fwcli.models.find_policy("ipo")
    # Shipped into the user's directory (FWCLI_DATA), the one place policies are found here.
    monkeypatch.setenv("FWCLI_DATA", str(tmp_path))
    monkeypatch.setattr(fwcli.models, "POLICY_DIR", tmp_path / "no-package")
    monkeypatch.setenv("FWCLI_ZOO", str(tmp_path / "no-zoo"))
    # A variant's name may hold a dot (PPO with entropy weight 0.001 ships as 'ppo-ent0.001').
    shipped = policy.ship_policy(source, "ipo-ent0.05", source.parent / "ipo_reward_curve.png")
    assert sha256(shipped) == sha256(source.with_suffix(".pt"))
    assert shipped.name == "ipo-ent0.05.pt"
    manifest = json.loads((tmp_path / "policies" / "ipo-ent0.05.json").read_text())
    assert manifest["weights_file"] == "ipo-ent0.05.pt" and manifest["command"] == json.loads(
        source.with_suffix(".json").read_text())["command"]
    assert policy.shipped_policies() == ["ipo-ent0.05"]
    assert (tmp_path / "policies" / "ipo-ent0.05_reward_curve.png").is_file()
    assert policy.load_policy("ipo-ent0.05").provenance["weights_sha256"] == manifest["weights_sha256"]


@pytest.mark.slow  # 30 s
def test_runs_of_other_weights_are_labelled_and_kept_apart(cli, tmp_path):
    """Two --weights runs of one method are two rows and a real paired test, not 'ipo vs ipo'."""
    import shutil

    from fwcli.models import find_policy

    (tmp_path / "train" / "ppo-s0").mkdir(parents=True)
    for suffix in (".pt", ".json"):
        shutil.copy(find_policy("ppo").with_name(f"ppo{suffix}"), tmp_path / "train" / "ppo-s0" / f"policy{suffix}")
    runs = []
    for name in ("ppo", "ipo"):
        out = tmp_path / f"run-{name}"
        args = ["--weights", str(tmp_path / "train" / "ppo-s0" / "policy.pt")] if name == "ppo" else []
        r = cli("evaluate", "--scene", "valley", "--method", name, "--episodes", "2", "--out", str(out), *args)
        assert r.code == 0, r.err
        runs.append(out)
    assert "ppo [ppo-s0/policy] on valley" in (runs[0] / "summary.md").read_text()
    twice = tmp_path / "run-ipo-again"
    assert cli("evaluate", "--scene", "valley", "--method", "ipo", "--episodes", "2", "--out", str(twice)).code == 0
    r = cli("report", *map(str, [*runs, twice]), "--out", str(tmp_path / "rep"))
    assert r.code == 0, r.err
    table = pd.read_csv(tmp_path / "rep" / "comparison.csv")
    assert table.label.tolist() == ["ppo [ppo-s0/policy]", "ipo (run-ipo)", "ipo (run-ipo-again)"]
    md = (tmp_path / "rep" / "comparison.md").read_text()
    assert "ppo [ppo-s0/policy] vs ipo (run-ipo)" in md and "ipo vs ipo" not in md


def test_runs_of_one_label_and_one_folder_name_are_told_apart_by_their_folders(tmp_path):
    """Two mono runs under one condition in runs/old/city and runs/new/city: two rows named by
    their folders, the depth source and the condition said once, a whole seed shown whole."""
    import json

    from fwcli.report.build import read_run, run_names
    from fwcli.report.tables import distinct_labels, run_label

    runs = []
    for parent in ("old", "new"):
        run = tmp_path / parent / "city"
        run.mkdir(parents=True)
        (run / "manifest.json").write_text(json.dumps(
            {"config": {"method": "dagger-one", "depth_source": "mono", "conditions": {"look": 102.0}, "seed": 0},
             "scene": {"name": "city"}}))
        outcomes("S", "C", "S").to_csv(run / "episodes.csv", index=False)
        runs.append(run)
    labelled = distinct_labels([read_run(r) for r in runs], run_names(runs))
    assert [run_label(m) for m, _ in labelled] == ["dagger-one (old/city) (mono depth) [look=102]",
                                                    "dagger-one (new/city) (mono depth) [look=102]"]
    assert run_names([tmp_path / "a" / "city", tmp_path / "b" / "valley"]) == ["city", "valley"]


def test_table2_marks_a_policy_trained_on_the_shipped_scenes(tmp_path):
    """The paper's protocol gives seen-scene figures: Table II must say so beside the method."""
    import json

    from fwcli.report.compare import write_comparison
    from fwcli.report.tables import SUCCESS_METRICS

    runs = {}
    for method, worlds in (("ipo-seen", "shipped"), ("ipo", "stream")):
        run = tmp_path / method
        run.mkdir()
        (run / "manifest.json").write_text(json.dumps(
            {"config": {"method": method}, "scene": {"name": "valley"}, "method": {"weights": {"worlds": worlds}}}))
        df = outcomes("S", "S", "C")
        df["min_clearance_m"] = [5.0, 7.0, 0.0]
        for m in SUCCESS_METRICS:
            df[m] = 1.0
        df.to_csv(run / "episodes.csv", index=False)
        runs[(method, "valley")] = run
    write_comparison({k: runs[k] for k in [("ipo-seen", "valley")]}, ["ipo-seen"], ["valley"], tmp_path)
    rows = [line for line in (tmp_path / "table2.md").read_text().splitlines() if line.startswith("| ipo")]
    assert rows[0] == "| ipo-seen (trained on the shipped scenes) | 66.7 [20.8, 93.9] |"  # Wilson 2 / 3 by hand
    write_comparison({("ipo", "valley"): runs[("ipo", "valley")]}, ["ipo"], ["valley"], tmp_path)
    rows = [line for line in (tmp_path / "table2.md").read_text().splitlines() if line.startswith("| ipo")]
    assert rows[0] == "| ipo | 66.7 [20.8, 93.9] |"


def test_a_run_in_a_directory_of_any_name_selects_as_its_own_method(tmp_path):
    """``fwcli train --out`` may name the run anything: the manifest says what trained it."""
    from fwcli.learning.runs import run_method
    from fwcli.perception.weights import save_weights

    run = tmp_path / "distill-s3"
    run.mkdir()
    save_weights(torch.nn.Linear(1, 1), run / "policy", {"config": {}, "method": "dagger"})
    assert run_method(run) == "dagger"
    other = tmp_path / "ppo-ent0.01-s2"
    other.mkdir()
    save_weights(torch.nn.Linear(1, 1), other / "policy", {"config": {}})  # no method recorded (ipo, ppo): the name's
    assert run_method(other) == "ppo"


def test_select_every_n_episodes_keeps_those_snapshots_and_the_final_policy(cli, tmp_path):
    """A 30,000-episode run has 60 snapshots; --every 5000 chooses among its six and the final."""
    import json

    from fwcli.learning.select import candidates
    from fwcli.perception.weights import save_weights

    run = tmp_path / "ipo-s0"
    for episodes in range(500, 12_001, 500):  # each its own weights, none the final's
        layer = torch.nn.Linear(1, 1)
        torch.nn.init.constant_(layer.weight, episodes)
        save_weights(layer, run / "snapshots" / f"policy-ep{episodes}", {"config": {}, "episodes": episodes})
    save_weights(torch.nn.Linear(1, 1), run / "policy", {"config": {}, "episodes": 12_034})
    assert [c.label for c in candidates(run, 5000)] == ["ep5000", "ep10000", "final"]
    assert len(candidates(run)) == 25  # every snapshot by default
    assert [c.episodes for c in candidates(run, 6000)] == [6000, 12000, 12_034]
    r = cli("select", str(run), "--every", "750")
    assert r.code == 2 and "--every 750" in r.err and "every 500 episodes" in r.err
    # A run that held the city out of training is not chosen on city worlds (the default kinds).
    (run / "recipe.json").write_text(json.dumps({"method": "ipo", "without_kinds": ["city", "city-hard"]}))
    r = cli("select", str(run), "--worlds", str(tmp_path / "worlds"))
    assert r.code == 2 and "held city out of training" in r.err and len(r.err.strip().splitlines()) == 1
    assert not (run / "selection").exists()


def test_select_on_stream_kinds_flies_fresh_validation_worlds_none_compared_on(cli, tmp_path):
    """--kinds open: every checkpoint flies the same fresh open worlds of the 'select' pool, one
    episode each; the counts in the table are those in selection/worlds.csv."""
    import json
    import shutil

    from fwcli.learning.validation_worlds import world_seed
    from fwcli.models import find_policy

    run = tmp_path / "train" / "dagger-s0"
    (run / "snapshots").mkdir(parents=True)
    for src, dst in (("ppo", run / "snapshots" / "policy-ep500"), ("dagger", run / "policy")):
        for suffix in (".pt", ".json"):
            shutil.copy(find_policy(src).with_name(f"{src}{suffix}"), dst.with_suffix(suffix))
    r = cli("select", str(run), "--episodes", "2", "--kinds", "open", "--worlds", str(tmp_path / "worlds"))
    assert r.code == 0, r.err
    rows = pd.read_csv(run / "selection" / "worlds.csv")
    assert sorted(set(rows.world_seed)) == sorted(world_seed("open", n, "select") for n in (0, 1))
    kept = rows[rows.accepted.astype(bool)]
    table = pd.read_csv(run / "selection.csv").set_index("checkpoint")
    for label, tag_rows in kept.groupby(kept.method.str.split("-").str[0]):
        assert table.loc[label, "open"] == (tag_rows.outcome == "success").sum() == table.loc[label, "successes"]
        assert table.loc[label, "episodes"] == len(tag_rows) == kept.world.nunique()
    assert table.loc["final", "successes"] > table.loc["ep500", "successes"]  # the student flies the open
    assert table.selected.tolist() == [False, True]
    assert json.loads((run / "selected.json").read_text())["validation"]["kinds"] == ["open"]
    assert not (tmp_path / "worlds" / "scenes").exists()  # no paper-kind world was asked for
    # Bad kinds and too many episodes for the pool: one line, exit 2.
    for args, says in ((("--kinds", "moon"), "--kinds: moon not among"),
                       (("--kinds", "field", "--episodes", "26"), "has 25 validation worlds"),
                       (("--kinds", "open", "--episodes", "2", "--set", "wind.speed_mps=8"),
                        "--set applies over the validation worlds"),
                       (("--set", "wind.speed_mps=80"), "wind.speed_mps = 80 is outside")):
        bad = cli("select", str(run), *args)
        assert bad.code == 2 and says in bad.err, bad.err


def write_training_log(run, rows: list[tuple[int, int, int, int, float]]) -> None:
    """A training run's log.csv: (episodes, steps, successes, batch_episodes, wall_s) a row."""
    run.mkdir(parents=True, exist_ok=True)
    lines = ["update,episodes,steps,successes,batch_episodes,success_rate,mean_return,wall_s"]
    lines += [f"{i + 1},{e},{s},{k},{b},{k / b},1.0,{w}" for i, (e, s, k, b, w) in enumerate(rows)]
    (run / "log.csv").write_text("\n".join(lines) + "\n")


def test_report_of_a_training_run_says_where_it_stands_and_redraws_its_curve(cli, tmp_path):
    # 1,000 episodes; the last 500 are the rows past episode 500: 60 + 90 successes in 200 + 300.
    write_training_log(tmp_path / "a", [(300, 6000, 10, 300, 50.0), (500, 10000, 30, 200, 80.0),
                                        (700, 15000, 60, 200, 110.0), (1000, 22000, 90, 300, 160.0)])
    write_training_log(tmp_path / "b", [(100, 2000, 1, 100, 20.0)])
    r = cli("report", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "rep"))
    assert r.code == 0, r.err
    text = " ".join(r.out.split())
    assert "so far 1,000 episodes, 22,000 env steps in 160 s, 137.5 steps/s; success 30.0 % over its last 500" in text
    assert "success 1.0 % over its last 500" in text
    assert (tmp_path / "a" / "reward_curve.png").is_file() and (tmp_path / "rep" / "training_curves.png").is_file()
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "log.csv").write_text("update,episodes,steps,successes,batch_episodes,wall_s\n")
    (tmp_path / "ev").mkdir()
    (tmp_path / "ev" / "episodes.csv").write_text("episode,path,outcome\n")
    for args, says in (((str(tmp_path / "empty"),), "no rows yet"),
                       ((str(tmp_path / "a"), str(tmp_path / "ev")), "not both"),
                       ((str(tmp_path / "a"), str(tmp_path / "rep")), "not a run directory")):
        r = cli("report", *args, "--out", str(tmp_path / "rep2"))
        assert r.code == 2 and says in r.err and len(r.err.strip().splitlines()) == 1, r.err


def test_train_redraws_its_curve_at_every_snapshot_mark(cli, tmp_path, monkeypatch):
    """A long run's reward_curve.png is there to look at while it trains, redrawn when a
    snapshot mark is crossed (not at every update)."""
    import fwcli.learning.train as train_module
    from fwcli.methods.ipo import ActorCritic
    from fwcli.perception.weights import save_weights

    run = tmp_path / "run"
    seen = []

    def fake_train_method(request, on_update):
        out = request.run_dir
        rows = [(10, 200, 1, 10, 1.0), (18, 400, 2, 8, 2.0), (26, 600, 3, 8, 3.0)]  # the mark at 20 crossed last
        for n in range(1, len(rows) + 1):
            write_training_log(out, rows[:n])
            on_update({"episodes": rows[n - 1][0], "success_rate": 0.1, "mean_return": 1.0})
            seen.append((out / "reward_curve.png").is_file())
        pt, _ = save_weights(ActorCritic(4, 8, 8), out / "policy", {"episodes": 26, "steps": 600, "config": {}})
        return pt

    monkeypatch.setattr("fwcli.learning.runs.SNAPSHOT_EVERY_EPISODES", 20)
    monkeypatch.setattr(train_module, "train_method", fake_train_method)
    r = cli("train", "--method", "ppo", "--episodes", "26", "--worlds", "fixed", "--out", str(run))
    assert r.code == 0, r.err
    assert seen == [False, False, True]
