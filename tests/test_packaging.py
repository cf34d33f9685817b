"""An installed fwcli (not a checkout) finds its scenes, missions, X8 model and weights as package data."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


WHEEL_MAX_BYTES = 16_000_000
"""What the wheel may weigh: its code, the shipped scenes and the weights the default, Table II's
methods and the mono pipeline read (docs/methods.md, where trained policies live), the policies
without their critics (``fwcli.perception.weights.trim_for_flight``)."""


def test_a_wheel_carries_the_shipped_data_and_finds_it_installed(tmp_path):
    import shutil
    import zipfile

    from fwcli.methods.registry import DEFAULT_POLICY
    from fwcli.models import ZOO_POLICIES

    # Built from a clean copy of what the package is made of: a checkout's build/ may hold stale files.
    src = tmp_path / "src"
    for part in ("fwcli", "scenes", "missions"):
        shutil.copytree(ROOT / part, src / part, ignore=shutil.ignore_patterns("__pycache__"))
    for part in ("setup.py", "pyproject.toml", "README.md"):
        shutil.copy(ROOT / part, src / part)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", str(src),
                    "-w", str(tmp_path / "wheel")], check=True, capture_output=True)
    wheel = next((tmp_path / "wheel").glob("fwcli-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert f"fwcli/models/policies/{DEFAULT_POLICY}.pt" in names and "fwcli/models/policies/ipo.pt" in names
    assert not [n for n in names if n.startswith("zoo/") or any(n.endswith(f"/{z}.pt") for z in ZOO_POLICIES)]
    assert wheel.stat().st_size <= WHEEL_MAX_BYTES, wheel.stat().st_size
    assert all("trimmed" in json.loads((ROOT / "fwcli/models/policies" / f"{p}.json").read_text())
               for p in ("ipo", "ppo", "trpo", "a3c", "dqn", "ddpg"))
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(tmp_path / "site"),
                    str(wheel)], check=True, capture_output=True)
    probe = ("import fwcli, fwcli.world.scene as s, fwcli.world.mission as m, fwcli.flight.aircraft as a;"
             "from fwcli.models import POLICY_DIR;"
             "print(fwcli.__file__); print(s.shipped_scene_names()); print(m.load_mission('valley')[0].name);"
             "print(os.path.isfile(os.path.join(a.aircraft_root(), 'aircraft', 'x8', 'x8.xml')));"
             "print((POLICY_DIR / 'ipo.pt').is_file())")
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "site")}
    out = subprocess.run([sys.executable, "-c", "import os;" + probe], cwd=tmp_path, env=env, check=True,
                         capture_output=True, text=True).stdout.splitlines()
    assert out[0].startswith(str(tmp_path / "site"))  # the installed copy, not this checkout
    assert out[1:] == ["['city', 'city-hard', 'line-cruising', 'line-cruising-hard', 'open', 'valley', 'valley-hard']",
                       "valley", "True", "True"]


def test_the_zoo_lists_what_it_holds_and_an_installation_without_it_says_where_it_is(cli, monkeypatch):
    import json
    import tomllib

    from fwcli.models import ZOO_POLICIES, zoo_dir

    zoo = zoo_dir()
    assert zoo == ROOT / "zoo"
    listed = {p["name"]: p for p in tomllib.loads((zoo / "registry.toml").read_text())["policy"]}
    assert sorted(listed) == sorted(ZOO_POLICIES) == sorted(p.stem for p in (zoo / "policies").glob("*.json"))
    for name, entry in listed.items():
        manifest = json.loads((zoo / "policies" / f"{name}.json").read_text())
        assert entry["sha256"] == manifest["weights_sha256"] and entry["status"] in ("superseded", "ablation")
    assert "dagger-soft (zoo)" in cli("methods").out.replace("\n", " ") or "(zoo)" in cli("methods").out
    monkeypatch.setenv("FWCLI_ZOO", str(ROOT / "no-such-zoo"))
    res = cli("evaluate", "--scene", "city", "--method", "dagger-soft", "--episodes", "1")
    assert res.code == 2 and "is in the zoo" in res.err
    assert f"{len(ZOO_POLICIES)} more policies" in cli("methods").out.replace("\n", " ")


def test_an_encoder_only_zoo_policies_read_is_found_in_the_zoo_and_only_there(monkeypatch):
    from fwcli.errors import UserError
    from fwcli.methods.registry import make_method
    from fwcli.perception.models import MODELS_DIR, encoder_stem

    assert encoder_stem("encoder-wide") == ROOT / "zoo" / "models" / "encoder-wide"
    assert not (MODELS_DIR / "encoder-wide.pt").exists()  # the wheel leaves it out with its policies
    assert make_method("dagger-encwide2").encoder.stem == ROOT / "zoo" / "models" / "encoder-wide"
    monkeypatch.setenv("FWCLI_ZOO", str(ROOT / "no-such-zoo"))
    with pytest.raises(UserError, match="no encoder 'encoder-wide'"):
        encoder_stem("encoder-wide")
