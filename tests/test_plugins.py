"""Methods as plug-ins: a file, a module and an installed entry point fly through evaluate and
compare like built-ins; what is not a method is refused in one line; a crash marks its episode."""

from __future__ import annotations

import hashlib
import json
import textwrap

import pandas as pd

from tests.worlds import write_world

PLUGIN = textwrap.dedent('''
    from fwcli.mdp import Waypoint


    class Forward:
        """Flies at the target, ``gain`` of the way there each decision (1: straight at it)."""

        stat_names = ("decisions_seen",)

        def __init__(self, gain=1.0, camera=None):
            self.gain, self.camera = gain, camera

        def reset(self, mission, spec):
            self.seen = 0

        def act(self, obs):
            self.seen += 1
            x, y, _ = obs.position
            tx, ty = obs.target_xy
            return Waypoint(x + self.gain * (tx - x), y + self.gain * (ty - y))

        def episode_stats(self):
            return {"decisions_seen": float(self.seen)}


    class Crash(Forward):
        def act(self, obs):
            if self.seen == 2:
                raise RuntimeError("boom in a plug-in")
            return super().act(obs)


    class NoAct:
        def reset(self, mission, spec):
            pass
''')


def world(tmp_path, episodes=2):
    _, mission = write_world(tmp_path, [], start=(40.0, 0.0), target=(400.0, 0.0), episodes=episodes)
    plugin = tmp_path / "mine.py"
    plugin.write_text(PLUGIN)
    return mission, plugin


def test_a_plugin_file_flies_through_evaluate_and_compare(cli, tmp_path):
    mission, plugin = world(tmp_path)
    (tmp_path / "opts.toml").write_text("gain = 0.9\n")
    out = tmp_path / "run"
    r = cli("evaluate", "--mission", str(mission), "--method", f"{plugin}:Forward", "--method-config",
            str(tmp_path / "opts.toml"), "--workers", "2", "--out", str(out))
    assert r.code == 0, r.err
    df = pd.read_csv(out / "episodes.csv")
    assert list(df.outcome) == ["success", "success"]
    assert (df.decisions_seen == df.decisions).all()  # the plug-in's own stat, in episodes.csv
    m = json.loads((out / "manifest.json").read_text())
    assert m["method"]["plugin"]["file_sha256"] == hashlib.sha256(plugin.read_bytes()).hexdigest()
    assert m["config"]["method"] == f"{plugin.resolve()}:Forward" and m["config"]["method_options"] == {"gain": 0.9}
    r = cli("compare", "--scenes", str(mission), "--methods", f"{plugin}:Forward,direct", "--episodes", "2",
            "--out", str(tmp_path / "cmp"))
    assert r.code == 0, r.err
    assert "| mine.py:Forward |" in (tmp_path / "cmp" / "table2.md").read_text()


def test_a_plugin_that_raises_marks_its_episode_and_the_run_goes_on(cli, tmp_path):
    mission, plugin = world(tmp_path)
    out = tmp_path / "run"
    r = cli("evaluate", "--mission", str(mission), "--method", f"{plugin}:Crash", "--out", str(out))
    assert r.code == 0, r.err
    assert list(pd.read_csv(out / "episodes.csv").outcome) == ["sim_error", "sim_error"]
    log = (out / "errors.log").read_text()
    assert log.count("RuntimeError: boom in a plug-in") == 2 and "Traceback" in log


def test_what_is_not_a_method_is_refused_in_one_line(cli, tmp_path):
    mission, plugin = world(tmp_path)
    for ref, says in ((f"{plugin}:NoAct", "NoAct is not a Method: it has no act()"),
                      (f"{plugin}:Missing", "has no class 'Missing'"),
                      (f"{tmp_path / 'nothere.py'}:Forward", "no such file"),
                      ("no_such_module_here:Forward", "cannot import module 'no_such_module_here'"),
                      (f"{plugin}:", "give MODULE:CLASS or FILE.py:CLASS")):
        r = cli("evaluate", "--mission", str(mission), "--method", ref, "--out", str(tmp_path / "x"))
        assert r.code == 2 and says in r.err and len(r.err.strip().splitlines()) == 1, (ref, r.err)
    assert not (tmp_path / "x").exists()


def test_an_installed_entry_point_is_a_method_by_name(cli, tmp_path, monkeypatch):
    """A package's ``fwcli.methods`` entry point, installed as a dist-info on the path (nothing
    installed globally), appears in ``fwcli methods`` and flies by its name."""
    mission, _ = world(tmp_path, episodes=1)
    site = tmp_path / "site"
    (site / "fwcli_demo_plugin").mkdir(parents=True)
    (site / "fwcli_demo_plugin" / "__init__.py").write_text(PLUGIN)
    info = site / "fwcli_demo_plugin-0.3.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fwcli-demo-plugin\nVersion: 0.3.1\n")
    (info / "top_level.txt").write_text("fwcli_demo_plugin\n")
    (info / "entry_points.txt").write_text("[fwcli.methods]\ndemo-forward = fwcli_demo_plugin:Forward\n")
    monkeypatch.syspath_prepend(str(site))
    r = cli("methods")
    assert r.code == 0 and "demo-forward" in r.out and "plug-in" in r.out
    out = tmp_path / "run"
    r = cli("evaluate", "--mission", str(mission), "--method", "demo-forward", "--out", str(out))
    assert r.code == 0, r.err
    assert pd.read_csv(out / "episodes.csv").outcome.tolist() == ["success"]
    plugin = json.loads((out / "manifest.json").read_text())["method"]["plugin"]
    assert plugin["plugin"] == "fwcli_demo_plugin:Forward" and plugin["version"] == "0.3.1"
    assert plugin["module"] == "fwcli_demo_plugin" and plugin["file_sha256"] is not None
