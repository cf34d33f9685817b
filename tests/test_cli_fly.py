"""``fwcli fly`` as a user runs it, and its one-line errors."""

from __future__ import annotations

import pandas as pd
import pytest


def test_fly_writes_trajectory_and_plot(cli, tmp_path):
    r = cli("fly", "--waypoints", "300,0;300,300", "--altitude", "80", "--out", str(tmp_path))
    assert r.code == 0, r.err
    traj = pd.read_csv(tmp_path / "trajectory.csv")
    for col in ("t_s", "x_m", "y_m", "z_m", "airspeed_mps", "bank_deg", "course_deg"):
        assert col in traj
    assert (tmp_path / "flight.png").stat().st_size > 10_000
    assert abs(traj.z_m.iloc[-1] - 80.0) < 2.0
    assert traj.y_m.iloc[-1] > 250.0  # flew north to the second waypoint
    assert "all waypoints reached" in r.out


def test_fly_from_a_plan_file(cli, tmp_path):
    plan = tmp_path / "plan.toml"
    plan.write_text('waypoints = [[200, 0], [200, 200]]\nstart = [0, 0]\naltitude_m = 60\nairspeed_mps = 25\n')
    r = cli("fly", "--plan", str(plan), "--out", str(tmp_path / "out"))
    assert r.code == 0, r.err
    traj = pd.read_csv(tmp_path / "out" / "trajectory.csv")
    assert abs(traj.airspeed_mps.iloc[-1] - 25.0) < 1.0


@pytest.mark.parametrize(
    ("args", "plan_text", "needle"),
    [
        (["--bogus"], None, "No such option"),
        (["--waypoints", "100,nan"], None, "finite"),
        (["--waypoints", "100;200"], None, "expected 'x,y'"),
        (["--waypoints", "100,0", "--airspeed", "-5"], None, "airspeed"),
        (["--plan", "{plan}"], "waypoints = [[100, 0], [200,", "not valid TOML"),
        (["--plan", "{plan}"], "waypoints = [[100, nan]]", "finite"),
        (["--plan", "{plan}"], "waypoints = [[100, 0]]\naltitude = 50", "unknown key"),
        (["--plan", "{plan}"], "waypoints = [[100, 0]]\nairspeed_mps = -3", "outside"),
        (["--plan", "{missing}"], None, "no such file"),
        ([], None, "exactly one of --waypoints or --plan"),
    ],
)
def test_bad_input_gives_one_line_and_exit_2(cli, tmp_path, args, plan_text, needle):
    plan = tmp_path / "plan.toml"
    if plan_text is not None:
        plan.write_text(plan_text)
    args = [a.format(plan=plan, missing=tmp_path / "nope.toml") for a in args]
    r = cli("fly", *args, "--out", str(tmp_path / "out"))
    assert r.code == 2
    lines = r.err.strip().splitlines()
    assert len(lines) == 1, r.err
    assert lines[0].startswith("fwcli: error:") and needle in lines[0]
    assert "Traceback" not in r.err


def test_help_reads_well(cli):
    r = cli("--help")
    assert r.code == 0 and "fly" in r.out
    r = cli("fly", "--help")
    assert r.code == 0 and "--waypoints" in r.out and "--plan" in r.out


def test_help_paragraphs_wrap_at_the_terminal_not_at_the_source(cli, monkeypatch):
    # The docstring wraps "Writes log.csv ... reward_curve.png." over two source lines; on a
    # terminal wide enough for the whole paragraph it must come out on one line.
    import inspect

    from fwcli.cli.train import train

    paragraph = " ".join(inspect.cleandoc(train.__doc__).split("\n\n")[1].split())
    assert 90 < len(paragraph) < 180
    monkeypatch.setenv("COLUMNS", "200")
    r = cli("train", "--help")
    assert r.code == 0
    assert any(line.strip() == paragraph for line in r.out.splitlines()), r.out[:1500]
