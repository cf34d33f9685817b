"""Flight conditions over a run (--set), decision latency, and ``fwcli sweep`` end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from fwcli.errors import UserError
from fwcli.evaluate import conditions as cond
from fwcli.evaluate.episode import run_episode
from fwcli.mdp import Bank
from fwcli.simulation import Simulation, episode_spec
from fwcli.world.mission import load_mission
from tests.worlds import write_world


def test_condition_values_are_parsed_and_bad_ones_refused():
    assert cond.parse_assignment("wind.speed_mps=0,5,10") == ("wind.speed_mps", [0.0, 5.0, 10.0])
    assert cond.parse_assignment("wind.turbulence=none,severe") == ("wind.turbulence", ["none", "severe"])
    for text, says in (("wind.speed=3", "unknown condition 'wind.speed'"),
                       ("wind.speed_mps=fast", "must be a number"),
                       ("airspeed_mps=50", "outside 12..32 m/s"),
                       ("latency_ms=120", "whole number of 50 ms"),
                       ("wind.turbulence=gale", "must be one of none, light"),
                       ("wind.speed_mps=5,5", "given twice"),
                       ("wind.speed_mps", "NAME=VALUE")):
        with pytest.raises(UserError, match=None) as err:
            cond.parse_assignment(text)
        assert says in str(err.value), (text, str(err.value))


def test_conditions_reach_the_mission_the_camera_and_the_depth(tmp_path):
    _, path = write_world(tmp_path, [], start=(40.0, 0.0), target=(700.0, 0.0))
    mission, _ = load_mission(path)
    c = {"wind.speed_mps": 7.0, "wind.turbulence": "light", "airspeed_mps": 25.0, "camera.fov_deg": 60.0,
         "depth.dropout": 0.2}
    m = cond.apply_to_mission(mission, c)
    assert (m.wind.speed_mps, m.wind.turbulence, m.airspeed_mps) == (7.0, "light", 25.0)
    assert mission.wind.speed_mps == 0.0  # the mission itself is unchanged
    assert cond.camera(c).fov_deg == 60.0
    over_oracle = cond.noise(c, "oracle")
    assert (over_oracle.dropout, over_oracle.scale_sigma, over_oracle.blur_px) == (0.2, 0.0, 0.0)
    assert cond.noise(c, "noisy").scale_sigma == 0.10  # over the noisy source: its own values stay
    with pytest.raises(UserError, match="decision period"):
        cond.check({"latency_ms": 1000.0}, mission)


class BankAtStart:
    """Commands a 30 deg bank at every decision (a scripted method)."""

    name, decision_period_s, stat_names = "bank", None, ()

    def reset(self, mission, spec):
        pass

    def act(self, obs):
        return Bank(math.radians(30.0))

    def episode_stats(self):
        return {}


@pytest.mark.parametrize("latency_ms", [0, 300])
def test_a_late_command_is_flown_that_much_later(tmp_path, latency_ms):
    """The bank the method asks for at t = 0 begins only after the latency: before it the UAV
    flies on wings level (its initial course), after it the bank builds up."""
    _, path = write_world(tmp_path, [], start=(40.0, 0.0), target=(700.0, 0.0),
                          bounds=((-800, -800, -5), (800, 800, 300)))
    mission, scene = load_mission(path)
    sim = Simulation(scene, mission)
    rec = run_episode(sim, BankAtStart(), episode_spec(mission, 0, 0), 0, latency_ms / 1e3)
    t = rec.trajectory
    late = latency_ms / 1e3
    assert np.all(np.abs(t.bank_deg[t.t_s <= late + 1e-9]) < 1.0)
    first_banked = float(t.t_s[np.abs(t.bank_deg) > 3.0].iloc[0])
    assert late < first_banked < late + 0.5
    assert rec.row["decisions"] == len(rec.decisions)


def test_sweep_end_to_end_pairs_episodes_and_resumes(cli, tmp_path):
    """Two methods at two wind speeds on an empty world: four runs on the same episodes, a
    table and a plot; a rerun flies nothing again, and a changed sweep in the same folder is
    refused."""
    _, mission = write_world(tmp_path, [], start=(40.0, 0.0), target=(400.0, 0.0), episodes=1,
                             bounds=((-400, -400, -5), (900, 400, 300)))
    out = tmp_path / "sweep"
    args = ("sweep", "--scene", str(mission), "--methods", "direct,mpp", "--param", "wind.speed_mps=0,8",
            "--episodes", "1", "--out", str(out))
    r = cli(*args)
    assert r.code == 0, r.err
    table = pd.read_csv(out / "sweep.csv")
    assert len(table) == 4 and set(table.method) == {"direct", "mpp"} and set(table["wind.speed_mps"]) == {0.0, 8.0}
    assert (out / "sweep.png").is_file() and "| wind.speed_mps |" in (out / "sweep.md").read_text()
    runs = {(m, v): pd.read_csv(out / "runs" / m / f"wind.speed_mps={v:g}" / "episodes.csv")
            for m in ("direct", "mpp") for v in (0.0, 8.0)}
    starts = [tuple(df.sort_values("episode").start_x_m.round(6)) for df in runs.values()]
    assert len(set(starts)) == 1  # the same episodes at every point and for every method
    manifest = json.loads((out / "runs" / "direct" / "wind.speed_mps=8" / "manifest.json").read_text())
    assert manifest["config"]["conditions"] == {"wind.speed_mps": 8.0}
    assert manifest["mission"]["resolved"]["wind"]["speed_mps"] == 8.0
    # The wind moved the flight: the same straight episode takes another time over the ground.
    assert not np.allclose(runs[("direct", 0.0)].flight_time_s, runs[("direct", 8.0)].flight_time_s)
    before = (out / "runs" / "mpp" / "wind.speed_mps=8" / "episodes.csv").read_text()
    assert cli(*args).code == 0
    # Nothing flown again: a new flight would differ at least in its timing columns.
    assert (out / "runs" / "mpp" / "wind.speed_mps=8" / "episodes.csv").read_text() == before
    r = cli(*[a if a != "1" else "2" for a in args])
    assert r.code == 2 and "holds a sweep with other episodes" in r.err


def test_evaluate_set_flies_a_condition_and_refuses_bad_ones(cli, tmp_path):
    _, mission = write_world(tmp_path, [], start=(40.0, 0.0), target=(500.0, 0.0), episodes=1)
    out = tmp_path / "windy"
    r = cli("evaluate", "--mission", str(mission), "--method", "direct", "--set", "wind.speed_mps=6",
            "--set", "latency_ms=100", "--out", str(out))
    assert r.code == 0, r.err
    m = json.loads((out / "manifest.json").read_text())
    assert m["config"]["conditions"] == {"wind.speed_mps": 6.0, "latency_ms": 100.0}
    for args, says in ((("--set", "latency_ms=75"), "whole number of 50 ms"),
                       (("--set", "wind.speed_mps=3,4"), "one value per condition"),
                       (("--set", "depth.dropout=0.1", "--depth-source", "mono"), "depth.* conditions")):
        r = cli("evaluate", "--mission", str(mission), "--method", "direct", *args, "--out", str(tmp_path / "x"))
        assert r.code == 2 and says in r.err and len(r.err.strip().splitlines()) == 1, r.err
