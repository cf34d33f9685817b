"""fwcli evaluate end to end: determinism across workers, resume after kill -9, failures, reports."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from fwcli.evaluate import runner
from fwcli.evaluate.runner import RunConfig, run_evaluation
from tests.worlds import write_world

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    folder = tmp_path_factory.mktemp("evalworld")
    boxes = [((350.0, 10.0, 50.0), (30.0, 30.0, 100.0))]
    return write_world(folder, boxes, target=(700.0, 0.0), episodes=6)


def deterministic_part(csv: Path) -> pd.DataFrame:
    df = pd.read_csv(csv)
    return df[[c for c in df.columns if not c.startswith("time_")]]


def test_one_and_two_workers_give_identical_episodes(world, tmp_path):
    scene, mission = world
    config = RunConfig(scene=str(scene), mission=str(mission), method="mpp", episodes=4, seed=3)
    a = run_evaluation(config, tmp_path / "w1", workers=1)
    b = run_evaluation(config, tmp_path / "w2", workers=2)
    pd.testing.assert_frame_equal(deterministic_part(a.episodes_csv), deterministic_part(b.episodes_csv),
                                  check_exact=True)
    assert (tmp_path / "w1" / "episodes.csv").read_text().count("\n") == 5


@pytest.mark.slow  # 50 s; resume stays covered by test_resume_refuses_other_settings_and_extends_to_more_episodes
def test_killed_run_resumes_to_the_uninterrupted_result(world, tmp_path):
    scene, mission = world
    config = RunConfig(scene=str(scene), mission=str(mission), method="mpp", episodes=6, seed=1)
    full = run_evaluation(config, tmp_path / "full", workers=1)
    out = tmp_path / "killed"
    code = (
        "from pathlib import Path\n"
        "from fwcli.evaluate.runner import RunConfig, run_evaluation\n"
        f"run_evaluation(RunConfig(scene={str(scene)!r}, mission={str(mission)!r}, method='mpp', episodes=6, seed=1),"
        f" Path({str(out)!r}), workers=1)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT)
    csv = out / "episodes.csv"
    deadline = time.time() + 120
    while time.time() < deadline:
        if csv.exists() and csv.read_text().count("\n") >= 3:  # header + 2 episodes
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    kept = csv.read_text().count("\n") - 1
    assert 2 <= kept < 6
    resumed = run_evaluation(None, out, workers=2, resume=True)
    pd.testing.assert_frame_equal(deterministic_part(resumed.episodes_csv), deterministic_part(full.episodes_csv),
                                  check_exact=True)
    episodes = pd.read_csv(resumed.episodes_csv)["episode"]
    assert list(episodes) == list(range(6))  # none repeated, none lost


def test_an_episode_that_raises_is_marked_sim_error_and_the_run_goes_on(world, tmp_path, monkeypatch, capsys):
    scene, mission = world
    real = runner.run_episode

    def flaky(sim, method, spec, seed, *rest):
        if spec.index == 1:
            raise RuntimeError("injected failure")
        return real(sim, method, spec, seed, *rest)

    monkeypatch.setattr(runner, "run_episode", flaky)
    config = RunConfig(scene=str(scene), mission=str(mission), method="direct", episodes=3, seed=0)
    run = run_evaluation(config, tmp_path / "flaky", workers=1)
    df = pd.read_csv(run.episodes_csv)
    assert list(df.outcome)[1] == "sim_error"
    assert len(df) == 3 and df.outcome.iloc[0] != "sim_error"
    assert "injected failure" in (tmp_path / "flaky" / "errors.log").read_text()
    assert "episode 1 failed" in capsys.readouterr().err


def test_evaluate_cli_end_to_end_and_report_from_files(world, tmp_path, cli):
    scene, mission = world
    out = tmp_path / "run"
    r = cli("evaluate", "--scene", str(scene), "--mission", str(mission), "--method", "mpp",
            "--episodes", "2", "--out", str(out))
    assert r.code == 0, r.err
    for name in ("episodes.csv", "manifest.json", "summary.md", "summary.csv", "trajectories.png", "xy_trend.png",
                 "scene_map.npz"):
        assert (out / name).is_file(), name
    assert len(list((out / "trajectories").glob("ep*.csv"))) == 2
    summary = (out / "summary.md").read_text()
    assert "success % [95% CI]" in summary and "all" in summary
    df = pd.read_csv(out / "episodes.csv")
    assert set(df.outcome) <= {"success", "collision", "out_of_bounds", "timeout", "sim_error"}
    for col in ("episode", "path", "seed", "outcome", "path_length_ratio", "min_clearance_m", "time_decision_p50_ms"):
        assert col in df
    # report rebuilds everything from the files alone
    (out / "summary.md").unlink()
    (out / "trajectories.png").unlink()
    r = cli("report", str(out))
    assert r.code == 0, r.err
    assert (out / "summary.md").read_text() == summary
    assert (out / "trajectories.png").is_file()
    # a second run on the same scene and a comparison table
    other = tmp_path / "direct"
    assert cli("evaluate", "--scene", str(scene), "--mission", str(mission), "--method", "direct",
               "--episodes", "2", "--out", str(other)).code == 0
    r = cli("report", str(out), str(other), "--out", str(tmp_path / "cmp"))
    assert r.code == 0, r.err
    table = pd.read_csv(tmp_path / "cmp" / "comparison.csv")
    assert set(table.method) == {"mpp", "direct"} and set(table.episodes) == {2}
    md = (tmp_path / "cmp" / "comparison.md").read_text()
    assert "mpp" in md and "| mpp vs direct | test | 2 |" in md  # paired on the same 2 episodes
    # a root of runs (compare's --out) stands for the runs in it; its fresh worlds' table is
    # rebuilt from worlds.csv: two worlds kept, mpp flies both, direct one of them
    root = tmp_path / "root"
    root.mkdir()
    for run in (out, other):
        run.rename(root / run.name)
    pd.DataFrame({"kind": ["open"] * 4, "world": [0, 0, 1, 1], "world_seed": [901000] * 2 + [901001] * 2,
                  "accepted": [True] * 4, "reason": ["flown"] * 4, "method": ["mpp", "direct"] * 2,
                  "episode": [1] * 4, "path": ["drawn"] * 4,
                  "outcome": ["success", "success", "success", "collision"], "flight_time_s": [40.0] * 4,
                  "path_length_m": [1000.0] * 4, "min_clearance_m": [20.0] * 4}).to_csv(root / "worlds.csv",
                                                                                        index=False)
    r = cli("report", str(root), "--out", str(tmp_path / "cmp2"))
    assert r.code == 0, r.err
    assert set(pd.read_csv(tmp_path / "cmp2" / "comparison.csv").method) == {"mpp", "direct"}
    worlds_md = (root / "worlds.md").read_text()
    assert "| mpp | 100.0 [34.2, 100.0]" in worlds_md and "| direct | 50.0 [9.5, 90.5]" in worlds_md
    bad = cli("report", str(tmp_path / "cmp2" / "nothing-here"))
    assert bad.code == 2 and "not a run directory" in bad.err


def test_the_terminal_shows_a_label_with_its_weights_in_brackets(world, tmp_path, cli):
    """'ppo [ppo-s0/policy]' names the weights flown; read as rich markup it printed as 'ppo ',
    and two runs of other weights looked like one method twice."""
    import shutil

    from fwcli.models import find_policy

    scene, mission = world
    (tmp_path / "ppo-s0").mkdir()
    for suffix in (".pt", ".json"):
        shutil.copy(find_policy("ppo").with_name(f"ppo{suffix}"), tmp_path / "ppo-s0" / f"policy{suffix}")
    r = cli("evaluate", "--scene", str(scene), "--mission", str(mission), "--method", "ppo", "--episodes", "1",
            "--weights", str(tmp_path / "ppo-s0" / "policy.pt"), "--out", str(tmp_path / "a"))
    assert r.code == 0, r.err
    assert "ppo [ppo-s0/policy] on test" in " ".join(r.out.split())
    assert cli("evaluate", "--scene", str(scene), "--mission", str(mission), "--method", "direct", "--episodes", "1",
               "--out", str(tmp_path / "b")).code == 0
    r = cli("report", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "cmp"))
    assert r.code == 0 and "| ppo [ppo-s0/policy] vs direct | test |" in r.out, r.out


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--method", "teleport"], "unknown method"),
        (["--scene", "atlantis"], "unknown scene"),
        (["--episodes", "0"], "0"),
        (["--workers", "0"], "0"),
        (["--bogus"], "No such option"),
        (["--method", "ipo", "--weights", "nope.pt"], "no policy manifest"),
        (["--method", "mpp", "--weights", "nope.pt"], "planner config"),
    ],
)
def test_bad_input_one_line_exit_2(cli, tmp_path, args, needle):
    r = cli("evaluate", *args, "--out", str(tmp_path / "x"))
    assert r.code == 2
    lines = r.err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.err


def test_an_existing_run_is_not_overwritten(world, tmp_path, cli):
    scene, mission = world
    out = tmp_path / "run"
    assert cli("evaluate", "--scene", str(scene), "--mission", str(mission), "--method", "direct",
               "--episodes", "2", "--out", str(out)).code == 0
    before = (out / "episodes.csv").read_text()
    r = cli("evaluate", "--scene", str(scene), "--mission", str(mission), "--method", "direct",
            "--episodes", "2", "--out", str(out))
    assert r.code == 2 and "--resume" in r.err
    assert (out / "episodes.csv").read_text() == before


def test_a_run_directory_that_cannot_be_one_is_refused(world, tmp_path, cli):
    scene, mission = world
    broken = tmp_path / "linked"
    broken.symlink_to(tmp_path / "gone")
    a_file = tmp_path / "file"
    a_file.write_text("kept")
    for out, needle in ((broken, "broken symlink"), (a_file, "not a directory"),
                        (a_file / "run", f"{a_file} is a file"), (a_file / "a" / "b", f"{a_file} is a file")):
        r = cli("evaluate", "--scene", str(scene), "--mission", str(mission), "--method", "direct",
                "--episodes", "1", "--out", str(out))
        lines = r.err.strip().splitlines()
        assert r.code == 2 and len(lines) == 1 and needle in lines[0], r.err
    assert a_file.read_text() == "kept" and not (tmp_path / "gone").exists()


def test_noisy_depth_is_reproducible_across_workers(world, tmp_path):
    scene, mission = world
    config = RunConfig(scene=str(scene), mission=str(mission), method="mpp", episodes=2, seed=4, depth_source="noisy")
    a = run_evaluation(config, tmp_path / "n1", workers=1)
    b = run_evaluation(config, tmp_path / "n2", workers=2)
    pd.testing.assert_frame_equal(deterministic_part(a.episodes_csv), deterministic_part(b.episodes_csv),
                                  check_exact=True)


def test_the_shipped_valley_runs_end_to_end(cli, tmp_path):
    """README's main job, as a user runs it (its default method, the shipped dagger-one), cut to
    two episodes."""
    r = cli("evaluate", "--scene", "valley", "--episodes", "2", "--out", str(tmp_path / "v"))
    assert r.code == 0, r.err
    assert len(pd.read_csv(tmp_path / "v" / "episodes.csv")) == 2
    assert json.loads((tmp_path / "v" / "manifest.json").read_text())["config"]["method"] == "dagger-one"
    assert "dagger-one on valley" in r.out


def test_a_mission_flies_over_its_own_scene_and_a_contradicting_scene_is_refused(world, tmp_path, cli):
    """The mission names its scene: without --scene it is that scene (not the default valley);
    a --scene that is another scene is refused in one line, before anything flies."""
    scene, mission = world
    out = tmp_path / "own"
    r = cli("evaluate", "--mission", str(mission), "--method", "direct", "--episodes", "1", "--out", str(out))
    assert r.code == 0, r.err
    assert json.loads((out / "manifest.json").read_text())["scene"]["name"] == "test"
    r = cli("evaluate", "--scene", "valley", "--mission", str(mission), "--method", "direct", "--out",
            str(tmp_path / "clash"))
    lines = r.err.strip().splitlines()
    assert r.code == 2 and len(lines) == 1 and "is not the scene mission" in lines[0], r.err
    assert not (tmp_path / "clash").exists()


def test_resume_refuses_other_settings_and_extends_to_more_episodes(world, tmp_path, cli):
    scene, mission = world
    out = tmp_path / "run"
    assert cli("evaluate", "--mission", str(mission), "--method", "direct", "--episodes", "2",
               "--out", str(out)).code == 0
    first = deterministic_part(out / "episodes.csv")
    for flags in (("--method", "mpp"), ("--scene", str(scene)), ("--seed", "3")):
        r = cli("evaluate", "--resume", str(out), *flags)
        assert r.code == 2 and flags[0] in r.err and len(r.err.strip().splitlines()) == 1, r.err
    # A run only grows; like a folder that is no run, it is refused in one line, with no bar drawn.
    (tmp_path / "empty").mkdir()
    for args in (["--resume", str(out), "--episodes", "1"], ["--resume", str(tmp_path / "empty")]):
        r = cli("evaluate", *args)
        assert r.code == 2 and len(r.err.strip().splitlines()) == 1 and "/?" not in r.err + r.out, r.err
    r = cli("evaluate", "--resume", str(out), "--episodes", "3")
    assert r.code == 0, r.err
    grown = deterministic_part(out / "episodes.csv")
    # The first two episodes are kept as they were; the third is the one a 3-episode run flies.
    pd.testing.assert_frame_equal(grown.iloc[:2], first)
    fresh = tmp_path / "fresh"
    assert cli("evaluate", "--mission", str(mission), "--method", "direct", "--episodes", "3",
               "--out", str(fresh)).code == 0
    pd.testing.assert_frame_equal(grown, deterministic_part(fresh / "episodes.csv"))
    assert json.loads((out / "manifest.json").read_text())["config"]["episodes"] == 3


def test_ctrl_c_says_what_was_kept_and_how_to_resume(world, tmp_path):
    scene, mission = world
    out = tmp_path / "run"
    # A shell without job control starts background jobs with SIGINT ignored, and Python then
    # never raises KeyboardInterrupt: the child gets the default disposition, as a terminal's would.
    proc = subprocess.Popen([sys.executable, "-m", "fwcli", "evaluate", "--mission", str(mission), "--method",
                             "direct", "--episodes", "500", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (out / "episodes.csv").is_file():
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130
    last = err.strip().splitlines()[-1]
    kept = len(pd.read_csv(out / "episodes.csv"))
    assert last == (f"fwcli: interrupted; kept {kept} finished episodes in {out}; "
                    f"finish them with: fwcli evaluate --resume {out}"), err


def test_a_scene_of_ones_own_flies_the_mission_beside_it_or_says_what_to_add(world, tmp_path, cli):
    import shutil

    scene, mission = world
    mesh = tmp_path / "town.glb"
    shutil.copy(scene.parent / "test.glb", mesh)
    r = cli("evaluate", "--scene", str(mesh), "--method", "direct", "--episodes", "1", "--out", str(tmp_path / "a"))
    assert r.code == 2 and r.err.strip() == (f"fwcli: error: scene 'town' ({mesh}) has no mission: give --mission "
                                             "FILE, a mission TOML whose 'scene' key names it (docs/scenes.md), or put "
                                             "one beside it as town-mission.toml")
    assert not (tmp_path / "a").exists()
    own = mission.read_text().replace('scene = "test.toml"', 'scene = "town.glb"')
    (tmp_path / "town-mission.toml").write_text(own)
    r = cli("evaluate", "--scene", str(mesh), "--method", "direct", "--episodes", "1", "--out", str(tmp_path / "b"))
    assert r.code == 0, r.err
    assert json.loads((tmp_path / "b" / "manifest.json").read_text())["mission"]["file"].endswith("town-mission.toml")


def test_the_terminal_table_fits_80_columns_with_no_header_broken_inside_a_word():
    import pandas as pd
    from rich.console import Console

    from fwcli.cli.common import outcome_table
    from fwcli.report.tables import SUCCESS_METRICS

    n = 4
    df = pd.DataFrame({"episode": range(n), "path": ["sparse", "sparse", "medium", "medium"],
                       "outcome": ["success", "collision", "out_of_bounds", "success"],
                       **{c: [1.0] * n for c in (*SUCCESS_METRICS, "min_clearance_m")}})
    console = Console(width=80, record=True)
    console.print(outcome_table(df, "city"))
    lines = console.export_text().splitlines()
    assert max(map(len, lines)) <= 80
    header = " ".join(lines[1:lines.index(next(x for x in lines if x.startswith("┡")))])
    for word in ("collision", "bounds", "timeout", "error", "success"):
        assert word in header
