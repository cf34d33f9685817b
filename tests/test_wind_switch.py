"""The wind switch: the wind estimate by hand, the hand-over with its hysteresis, and a switch
built from shipped policies flying exactly as its calm member in calm air."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from fwcli.mdp import EpisodeSpec, Observation, Waypoint
from fwcli.methods.wind_switch import SwitchConfig, WindSwitch, wind_estimate_en


def air(t_s: float, wind_en: tuple[float, float], heading: float = 0.3, airspeed: float = 30.0) -> Observation:
    """An observation flying ``heading`` through air that moves at ``wind_en`` over the ground."""
    ve = airspeed * math.cos(heading) + wind_en[0]
    vn = airspeed * math.sin(heading) + wind_en[1]
    return Observation(depth=None, t_s=t_s, position=(0.0, 0.0, 40.0), course_rad=math.atan2(vn, ve),
                       heading_rad=heading, bank_rad=0.0, pitch_rad=0.0, airspeed_mps=airspeed,
                       target_xy=(1000.0, 0.0), goal_radius_m=20.0, ground_speed_mps=math.hypot(ve, vn))


def test_the_estimate_is_the_ground_velocity_less_the_air_velocity():
    # 10 m/s from the north (blowing south) under an aircraft heading east: ground velocity (30, -10).
    assert wind_estimate_en(air(0.0, (0.0, -10.0), heading=0.0)) == pytest.approx((0.0, -10.0))
    assert wind_estimate_en(air(0.0, (4.0, 3.0), heading=2.0)) == pytest.approx((4.0, 3.0))
    assert wind_estimate_en(air(0.0, (0.0, 0.0))) == pytest.approx((0.0, 0.0), abs=1e-12)


class Stub:
    """A member that says which it is and remembers what it was handed."""

    def __init__(self, action: int):
        self.action, self.handed = action, []

    def reset(self, mission, spec) -> None:
        self._previous, self._waypoint = None, None

    def act(self, obs: Observation):
        self.handed.append(self._previous)
        self._previous, self._waypoint = self.action, Waypoint(float(self.action), 0.0)
        return self._waypoint


def test_the_switch_hands_over_above_the_threshold_and_back_below_the_lower_one():
    calm, windy = Stub(1), Stub(6)
    switch = WindSwitch("s", calm, windy, SwitchConfig(above_mps=3.0, below_mps=2.0, smoothing_s=2.0))
    switch.reset(None, EpisodeSpec(index=0, path="a", start_xy=(0.0, 0.0), heading_rad=0.0, target_xy=(1.0, 0.0)))
    flown = []
    # 10 s calm, then a 10 m/s wind: smoothed with tau = 2 s it passes 3 m/s after 2 ln(10/7) = 0.71 s.
    for k in range(200):
        t = 0.1 * k
        wind = (0.0, 0.0) if t < 10.0 else (0.0, -10.0)
        flown.append(switch.act(air(t, wind)).x_m)
    first_windy = next(k for k, x in enumerate(flown) if x == 6.0)
    assert set(flown[:100]) == {1.0} and 0.1 * first_windy - 10.0 == pytest.approx(2 * math.log(10 / 7), abs=0.1)
    assert set(flown[first_windy:]) == {6.0}
    assert windy.handed[0] == 1  # the wind student starts from the calm policy's last action
    # The wind drops to 2.5 m/s: between the thresholds, the wind student keeps flying ...
    for k in range(200, 300):
        flown.append(switch.act(air(0.1 * k, (0.0, -2.5))).x_m)
    assert set(flown[250:300]) == {6.0}
    # ... and below 2 m/s it hands back.
    for k in range(300, 400):
        flown.append(switch.act(air(0.1 * k, (1.0, 0.0))).x_m)
    assert flown[-1] == 1.0 and calm.handed[-1] == 1
    assert switch.episode_stats()["switch_windy_share"] == pytest.approx(flown.count(6.0) / len(flown))


def test_a_switch_of_shipped_policies_flies_as_its_calm_member_in_calm_air(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # --runtime onnx exports into ./runs/onnx
    r = cli("ensemble", "dagger-aim6", "dagger-wind-ens3", "--wind-switch", "3", "--out", str(tmp_path / "sw"))
    assert r.code == 0, r.err
    runs = {}
    for name, args in (("switch", ["--method", "dagger", "--weights", str(tmp_path / "sw.pt")]),
                       ("calm", ["--method", "dagger-aim6"])):
        r = cli("evaluate", "--scene", "city", *args, "--episodes", "1", "--workers", "1",
                "--out", str(tmp_path / name))
        assert r.code == 0, r.err
        runs[name] = pd.read_csv(tmp_path / name / "episodes.csv")
    assert runs["switch"].switch_windy_share.tolist() == [0.0]
    same = [c for c in runs["calm"].columns if not c.startswith("time_")]
    pd.testing.assert_frame_equal(runs["switch"][same], runs["calm"][same])
    # Exported, each policy into its own folder with the rule beside them, and flown on
    # onnxruntime: the same episode (the graphs agree with torch to ~1e-5 in the logits).
    r = cli("export", "--method", "dagger", "--weights", str(tmp_path / "sw.pt"), "--check", "4",
            "--out", str(tmp_path / "x"))
    assert r.code == 0, r.err
    top = json.loads((tmp_path / "x" / "export.json").read_text())
    assert top["switch"]["above_mps"] == 3.0 and top["members"] == {"calm": "calm/export.json",
                                                                  "windy": "windy/export.json"}
    windy = json.loads((tmp_path / "x" / "windy" / "export.json").read_text())
    assert windy["inputs"]["features"]["state_options"]["wind"] and "course_view" in windy["inputs"]["depth"]
    r = cli("evaluate", "--scene", "city", "--method", "dagger", "--weights", str(tmp_path / "sw.pt"),
            "--runtime", "onnx", "--episodes", "1", "--workers", "1", "--out", str(tmp_path / "onnx"))
    assert r.code == 0, r.err
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "onnx" / "episodes.csv")[same], runs["calm"][same])
    # The wind student must read the wind: a calm-air policy in its place is refused in one line.
    r = cli("ensemble", "dagger-aim6", "dagger-aim6", "--wind-switch", "3", "--out", str(tmp_path / "bad"))
    assert r.code == 2 and "--wind-state" in r.err and len(r.err.strip().splitlines()) == 1


def test_a_switch_teaches_the_wind_students_choice_in_wind_and_the_calm_policys_on_the_state_without_it():
    import torch

    from fwcli.learning.dagger import SwitchTeacher
    from fwcli.mdp import WIND_SCALE_MPS

    class Fixed(torch.nn.Module):
        """An actor that always prefers one action, and checks the width of the state it reads."""

        def __init__(self, action: int, width: int):
            super().__init__()
            self.action, self.width, self.n_actions = action, width, 8

        def pi(self, x):
            assert x.shape[1] == self.width
            return torch.nn.functional.one_hot(torch.full((len(x),), self.action), 8).float() * 5.0

    teacher = SwitchTeacher(Fixed(2, 10), Fixed(5, 12), above_mps=3.0)
    states = torch.zeros((4, 12))
    # Wind features in units of WIND_SCALE_MPS: 0, 2.9, 3.1 m/s and 10 m/s across.
    states[1, -2], states[2, -1], states[3, -1] = 2.9 / WIND_SCALE_MPS, 3.1 / WIND_SCALE_MPS, 1.0
    assert torch.argmax(teacher.pi(states), -1).tolist() == [2, 2, 5, 5]
