"""Wind, turbulence and gusts from JSBSim's atmosphere, checked against closed forms and orderings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwcli.errors import UserError
from fwcli.flight import X8
from fwcli.flight.wind import Wind, toward_en
from fwcli.world.mission import parse_mission
from tests.worlds import write_world

AIRSPEED = 30.0


def fly(wind: Wind, seconds: float, seed: int = 0, heading_rad: float = 0.0) -> dict[str, np.ndarray]:
    """Straight and level, heading held (the autopilot's heading hold), states every 0.05 s."""
    aircraft = X8(0.0, 0.0, 100.0, heading_rad, AIRSPEED, wind=wind, seed=seed)
    rows = []
    for i in range(round(seconds * aircraft.rates.physics_hz)):
        aircraft.step()
        if i % 6 == 0:
            s = aircraft.state()
            rows.append((s.t_s, s.x_m, s.y_m, s.z_m, s.airspeed_mps, s.heading_rad, s.course_rad,
                         math.hypot(s.v_east_mps, s.v_north_mps), s.p_rad_s, s.q_rad_s, s.r_rad_s))
    names = ("t", "x", "y", "z", "airspeed", "heading", "course", "ground_speed", "p", "q", "r")
    return dict(zip(names, np.array(rows).T, strict=True))


def test_compass_directions_point_where_the_air_goes():
    east, north = toward_en(10.0, 0.0)  # from the north: the air moves south
    assert east == pytest.approx(0.0, abs=1e-12) and north == pytest.approx(-10.0)
    east, north = toward_en(10.0, 90.0)  # from the east: the air moves west
    assert east == pytest.approx(-10.0) and north == pytest.approx(0.0, abs=1e-12)


def test_a_steady_crosswind_makes_the_course_hold_crab_by_the_wind_triangle():
    """Course east at 30 m/s through the air, 10 m/s from the north: the autopilot holds the
    ground track, so the aircraft crabs into the wind by asin(10/30) (the nose north of east)
    and makes sqrt(30^2 - 10^2) m/s over the ground, along x."""
    f = fly(Wind(speed_mps=10.0, from_deg=0.0), 20.0)
    late = f["t"] > 5.0
    crab = float(np.mean(np.angle(np.exp(1j * (f["heading"][late] - f["course"][late])))))
    assert crab == pytest.approx(math.asin(10.0 / 30.0), rel=0.02)
    assert np.mean(np.abs(f["course"][late])) < math.radians(0.5)
    assert np.mean(f["ground_speed"][late]) == pytest.approx(math.sqrt(30.0**2 - 10.0**2), rel=0.01)
    assert np.all(np.abs(f["airspeed"] - AIRSPEED) < 0.5)  # the trim holds: the wind changes no force
    assert np.ptp(f["z"]) < 1.0


def test_a_headwind_slows_the_ground_speed_and_leaves_the_airspeed():
    f = fly(Wind(speed_mps=8.0, from_deg=90.0), 10.0)  # heading east into a wind from the east
    late = f["t"] > 3.0
    assert np.mean(f["ground_speed"][late]) == pytest.approx(AIRSPEED - 8.0, rel=0.01)
    assert np.mean(f["airspeed"][late]) == pytest.approx(AIRSPEED, abs=0.3)
    assert f["x"][-1] == pytest.approx(22.0 * f["t"][-1], rel=0.02)


def body_rate_rms(wind: Wind, seconds: float, seed: int) -> float:
    """RMS of (p, q, r) after the first 2 s, each the mean of two consecutive physics steps:
    the X8's lateral rates chatter at the 60 Hz Nyquist rate of the 120 Hz step in calm air
    too (about 0.07 rad/s, alternating sign, the bank still within 0.05 deg), which that mean
    cancels."""
    aircraft = X8(0.0, 0.0, 100.0, 0.0, AIRSPEED, wind=wind, seed=seed)
    rates = []
    for _ in range(round(seconds * aircraft.rates.physics_hz)):
        aircraft.step()
        s = aircraft.state()
        rates.append((s.p_rad_s, s.q_rad_s, s.r_rad_s))
    r = np.array(rates)[2 * aircraft.rates.physics_hz:]
    paired = (r[0:-1:2] + r[1::2]) / 2
    return float(np.sqrt(np.mean(paired**2)))


def test_stronger_turbulence_shakes_the_body_rates_more():
    rms = {severity: body_rate_rms(Wind(turbulence=severity), 30.0, seed=3)
           for severity in ("none", "light", "moderate", "severe")}
    assert rms["none"] < 0.01 < rms["light"] < rms["moderate"] < rms["severe"], rms


def test_turbulence_is_a_function_of_the_seed():
    a = fly(Wind(turbulence="moderate"), 5.0, seed=11)
    b = fly(Wind(turbulence="moderate"), 5.0, seed=11)
    c = fly(Wind(turbulence="moderate"), 5.0, seed=12)
    np.testing.assert_array_equal(a["p"], b["p"])
    assert not np.array_equal(a["p"], c["p"])


def test_a_head_on_gust_raises_the_airspeed_by_its_peak_and_passes():
    """A 1 - cos gust of 5 m/s from ahead, 0.2 s up, 1 s held, 0.2 s down: the airspeed rises
    by about 5 m/s while the aircraft's inertia keeps its ground speed, then comes back."""
    f = fly(Wind(gust_mps=5.0, gust_from_deg=90.0, gust_at_s=2.0, gust_ramp_s=0.2, gust_hold_s=1.0), 14.0)
    before = f["t"] < 2.0
    during = (f["t"] > 2.0) & (f["t"] < 3.4)
    assert np.ptp(f["airspeed"][before]) < 0.05
    assert f["airspeed"][during].max() - AIRSPEED == pytest.approx(5.0, rel=0.2)
    onset = (f["t"] > 2.0) & (f["t"] < 2.25)
    assert np.all(np.abs(f["ground_speed"][onset] - AIRSPEED) < 0.5)
    assert abs(f["airspeed"][-1] - AIRSPEED) < 1.0


@pytest.mark.parametrize(("lines", "needle"), [
    ('turbulence = "stormy"', "'turbulence' must be one of none, light, moderate, severe"),
    ("speed_mps = 35", "'speed_mps' = 35 is outside 0..20 (m/s)"),
    ("speed_mps = -1", "outside 0..20"),
    ("from_deg = 400", "'from_deg' = 400 is outside 0..360 (deg)"),
    ("gusts = 3", "unknown key(s) gusts"),
])
def test_bad_wind_keys_are_refused_in_one_line(tmp_path, lines, needle):
    _, mission = write_world(tmp_path, [], start=(40.0, 0.0), target=(400.0, 0.0))
    mission.write_text(mission.read_text() + f"\n[wind]\n{lines}\n")
    with pytest.raises(UserError, match=None) as err:
        parse_mission(mission)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_the_mission_wind_reaches_the_aircraft(tmp_path):
    from fwcli.simulation import Simulation, episode_spec
    from fwcli.world.mission import load_mission

    _, path = write_world(tmp_path, [], start=(40.0, 0.0), target=(700.0, 0.0))
    path.write_text(path.read_text() + '\n[wind]\nspeed_mps = 6\nfrom_deg = 180\nturbulence = "light"\n')
    mission, scene = load_mission(path)
    assert mission.wind == Wind(speed_mps=6.0, from_deg=180.0, turbulence="light")
    sim = Simulation(scene, mission)
    sim.reset(episode_spec(mission, 0, 0))
    assert sim.aircraft.wind == mission.wind
    assert sim.aircraft._fdm["atmosphere/total-wind-north-fps"] * 0.3048 == pytest.approx(6.0, abs=2.0)


def test_a_written_mission_keeps_its_wind(tmp_path):
    from dataclasses import replace

    from fwcli.world.mission import mission_toml

    _, path = write_world(tmp_path, [], start=(40.0, 0.0), target=(700.0, 0.0))
    windy = replace(parse_mission(path), wind=Wind(7.5, 225.0, "severe", 3.0, 45.0, 9.0, 0.5, 1.5))
    again = tmp_path / "again.toml"
    again.write_text(mission_toml(windy))
    assert parse_mission(again).wind == windy.wind
    assert "[wind]" not in mission_toml(parse_mission(path))  # calm missions stay as they were


def test_a_ground_speed_time_limit_stretches_by_the_wind_triangle(tmp_path):
    """60 decisions over a path due east at 30 m/s: a 10 m/s headwind leaves 20 m/s of ground
    speed (x 1.5), a crosswind sqrt(30^2 - 10^2) (x 30 / 28.28); a tailwind never shortens it."""
    from dataclasses import replace

    _, path = write_world(tmp_path, [], start=(40.0, 0.0), target=(1640.0, 0.0))
    mission = replace(parse_mission(path), time_limit="ground-speed")
    east = mission.paths[0]
    for from_deg, limit in ((90.0, 90.0), (0.0, 60 * 30 / 800 ** 0.5), (180.0, 60 * 30 / 800 ** 0.5), (270.0, 60.0)):
        windy = replace(mission, wind=Wind(10.0, from_deg))
        assert windy.time_limit_s(east) == pytest.approx(limit, rel=1e-12), from_deg
        assert replace(windy, time_limit="still-air").time_limit_s(east) == 60.0
    assert mission.time_limit_s(east) == 60.0  # calm air
    assert replace(mission, wind=Wind(40.0, 90.0)).time_limit_s(east) == 300.0  # at most five times


def test_a_headwind_mission_times_out_in_still_air_time_and_not_in_ground_speed_time(cli, tmp_path):
    import pandas as pd

    scene, mission = write_world(tmp_path, [], start=(40.0, 0.0), target=(1640.0, 0.0),
                                 bounds=((0, -300, -5), (1700, 300, 300)), episodes=1)
    wind = ["--set", "wind.speed_mps=10", "--set", "wind.from_deg=90"]
    outcomes = []
    for extra in ([], ["--set", "time_limit=ground-speed"]):
        out = tmp_path / f"run{len(outcomes)}"
        r = cli("evaluate", "--scene", str(scene), "--mission", str(mission), "--method", "direct", "--episodes", "1",
                "--workers", "1", *wind, *extra, "--out", str(out))
        assert r.code == 0, r.err
        outcomes.append(pd.read_csv(out / "episodes.csv").outcome.iloc[0])
    assert outcomes == ["timeout", "success"]  # 1600 m at 20 m/s is 80 s: over 60, under 90
    assert cli("evaluate", "--scene", str(scene), "--mission", str(mission), "--set", "time_limit=forever").code == 2
