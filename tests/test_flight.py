"""The X8 model, its autopilot and guidance, checked against closed forms and Gryte's numbers."""

from __future__ import annotations

import math

import jsbsim
import numpy as np
import pandas as pd
import pytest

from fwcli.config import FlightPlan
from fwcli.errors import SimError
from fwcli.flight import X8, AutopilotGains, GeoReference, Rates
from fwcli.flight.aircraft import aircraft_root
from fwcli.flight.autopilot import _GAIN_PROPERTIES
from fwcli.flight.route import fly_route

G = 9.81
RHO = 1.225  # JSBSim's standard atmosphere at sea level; flights here start at 100 m


def fly_for(aircraft: X8, seconds: float, every: int = 6) -> pd.DataFrame:
    rows = []
    for i in range(round(seconds * aircraft.rates.physics_hz)):
        aircraft.step()
        if i % every == 0:
            s = aircraft.state()
            rows.append((s.t_s, s.x_m, s.y_m, s.z_m, s.airspeed_mps, s.roll_rad, s.course_rad))
    return pd.DataFrame(rows, columns=["t", "x", "y", "z", "v", "bank", "course"])


def test_every_autopilot_property_is_defined_by_the_model():
    # Writing a misspelled property silently creates it in JSBSim; reading a missing one raises.
    fdm = jsbsim.FGFDMExec(root_dir=aircraft_root())
    fdm.set_debug_level(0)
    assert fdm.load_model("x8")
    names = [*_GAIN_PROPERTIES.values(), "ap/bank-limit-rad", "ap/pitch-limit-rad",
             "ap/bank-rate-limit-rad_sec", "ap/course-cmd-rad", "ap/altitude-cmd-m",
             "ap/airspeed-cmd-mps", "ap/engaged", "ap/bank-mode", "ap/bank-direct-rad", "ap/integrator-trigger",
             "ap/pitch-bias-rad",
             "fcs/throttle-total-norm", "fcs/elevator-pos-rad", "fcs/aileron-pos-rad"]
    for name in names:
        fdm[name]  # raises KeyError when the XML does not define it


def test_inertia_tensor_has_gryte_sign():
    aircraft = X8(0, 0, 100, 0.0, 30.0)
    j = aircraft._fdm.get_mass_balance().get_J() * 1.35581795  # slug ft^2 -> kg m^2
    assert j[0, 0] == pytest.approx(1.229, rel=1e-3)
    assert j[0, 2] == pytest.approx(-0.9343, rel=1e-3)


def test_trim_at_18_mps_matches_gryte():
    trim = X8(0, 0, 100, 0.0, 18.0).trim
    # Gryte's simulator trims at alpha 1.77 deg, throttle 0.122 (x8_facts.yaml).
    assert abs(math.degrees(trim["alpha_rad"]) - 1.8) < 1.0
    assert trim["throttle"] == pytest.approx(0.122, abs=0.02)


def test_trim_at_30_mps_balances_thrust_and_drag_by_hand():
    aircraft = X8(0, 0, 100, 0.0, 30.0)
    trim = aircraft.trim
    alpha, de, thr = trim["alpha_rad"], trim["elevator_rad"], trim["throttle"]
    assert -3.0 < math.degrees(alpha) < 3.0
    assert 0.2 < thr < 0.7
    rho = aircraft._fdm["atmosphere/rho-slugs_ft3"] * 515.379
    v = 30.0
    q = 0.5 * rho * v * v
    cd = 0.0197 + 0.079091 * alpha + 1.05547 * alpha**2 + 0.063347 * de**2  # Gryte's polynomial
    drag = q * 0.75 * cd
    vd = v + thr * (40.0 - v)  # Gryte's thrust law with k_motor 40, C_prop 1
    thrust = 0.5 * rho * 0.1017876 * vd * (vd - v)
    # Level flight: thrust along the body axis balances drag along the wind axis.
    assert thrust * math.cos(alpha) == pytest.approx(drag, rel=0.03)
    # ...and lift carries the weight.
    cl = 0.086736 + 4.020328 * alpha + 0.278074 * de
    assert q * 0.75 * cl + thrust * math.sin(alpha) == pytest.approx(3.364 * G, rel=0.02)


def test_level_flight_holds_altitude_and_airspeed_for_60_s():
    aircraft = X8(0, 0, 100, 0.3, 30.0)
    fly_for(aircraft, 10.0)  # settle
    track = fly_for(aircraft, 60.0)
    assert (track.z - 100.0).abs().max() <= 2.0
    assert (track.v - 30.0).abs().max() <= 1.0
    assert np.allclose(np.unwrap(track.course), 0.3, atol=math.radians(1.0))


@pytest.mark.parametrize("limit_deg", [45.0, 30.0])
def test_course_change_of_90_deg_respects_the_bank_limit(limit_deg):
    aircraft = X8(0, 0, 100, 0.0, 30.0, gains=AutopilotGains(bank_limit_deg=limit_deg))
    aircraft.autopilot.command(heading_rad=math.pi / 2)
    track = fly_for(aircraft, 40.0, every=1)
    assert np.degrees(track.bank.abs().max()) <= limit_deg
    assert math.degrees(track.course.iloc[-1]) == pytest.approx(90.0, abs=1.0)
    assert (track.z - 100.0).abs().max() <= 3.0


@pytest.mark.parametrize("limit_deg", [45.0, 30.0])
def test_steady_turn_radius_matches_v2_over_g_tan_phi(limit_deg):
    aircraft = X8(0, 0, 100, 0.0, 30.0, gains=AutopilotGains(bank_limit_deg=limit_deg))
    fly_for(aircraft, 1.0)
    rows = []
    for _ in range(40 * aircraft.rates.guidance_hz):
        # Keep the course command 90 deg to the left: the course loop saturates at the limit.
        aircraft.autopilot.command(heading_rad=aircraft.state().course_rad + math.pi / 2)
        for _ in range(aircraft.rates.steps_per_guidance):
            aircraft.step()
        s = aircraft.state()
        rows.append((s.x_m, s.y_m, s.roll_rad, math.hypot(s.v_east_mps, s.v_north_mps)))
    x, y, bank, speed = map(np.array, zip(*rows[len(rows) // 2:], strict=True))  # steady part
    # Least-squares circle: x^2 + y^2 = 2 a x + 2 b y + c.
    a, b, c = np.linalg.lstsq(np.c_[2 * x, 2 * y, np.ones_like(x)], x**2 + y**2, rcond=None)[0]
    radius = math.sqrt(c + a * a + b * b)
    phi = abs(bank.mean())
    expected = speed.mean() ** 2 / (G * math.tan(phi))
    assert radius == pytest.approx(expected, rel=0.10)
    assert math.degrees(phi) <= limit_deg
    assert math.degrees(phi) >= limit_deg - 5.0  # it really is a turn at the limit


def test_square_of_waypoints_is_captured_within_the_radius():
    plan = FlightPlan(waypoints=((600, 0), (600, 600), (0, 600), (0, 0)), capture_radius_m=30.0)
    result = fly_route(plan)
    assert result.completed
    xy = result.trajectory[["x_m", "y_m"]].to_numpy()
    for w in plan.waypoints:
        assert np.min(np.linalg.norm(xy - np.array(w), axis=1)) <= 30.0 + 1.5  # 1.5 m = one guidance step
    assert result.trajectory.bank_deg.abs().max() <= 45.0


def test_same_inputs_give_identical_trajectories():
    plan = FlightPlan(waypoints=((400, 200), (0, 400)))
    a = fly_route(plan).trajectory
    b = fly_route(plan).trajectory
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_controller_state_persists_across_steps():
    aircraft = X8(0, 0, 100, 0.0, 30.0)
    aircraft.autopilot.command(altitude_m=130.0)
    fly_for(aircraft, 30.0)
    first = aircraft.autopilot.integrators["altitude"]
    fly_for(aircraft, 30.0)
    second = aircraft.autopilot.integrators["altitude"]
    assert abs(aircraft.state().z_m - 130.0) < 1.0
    assert first != 0.0 and second != 0.0  # integrated, not rebuilt each step
    assert first != second


def test_divergence_is_a_sim_error_not_a_crash():
    aircraft = X8(0, 0, 100, 0.0, 30.0)
    aircraft._fdm["ap/engaged"] = 0.0
    aircraft._fdm["fcs/elevator-cmd-norm"] = -1.0  # full nose-up: the linear model leaves its envelope
    with pytest.raises(SimError, match="diverged"):
        for _ in range(1200):
            aircraft.step()
            aircraft.state()


def test_non_finite_command_is_refused():
    aircraft = X8(0, 0, 100, 0.0, 30.0)
    with pytest.raises(ValueError, match="finite"):
        aircraft.autopilot.command(heading_rad=float("nan"))


def test_rates_must_divide_evenly():
    with pytest.raises(ValueError, match="divide"):
        Rates(physics_hz=120, guidance_hz=7)
    with pytest.raises(ValueError, match="whole number"):
        Rates(physics_hz=120, guidance_hz=20, decision_period_s=0.33)
    r = Rates(physics_hz=240, guidance_hz=20, decision_period_s=1.5)
    assert (r.steps_per_guidance, r.steps_per_decision) == (12, 360)


def test_geodetic_mapping_round_trips_and_matches_meridian_arc():
    geo = GeoReference(lat_deg=47.0, lon_deg=8.0, ground_elevation_m=400.0)
    lat, lon, h = geo.to_geodetic(1000.0, 2000.0, 50.0)
    assert geo.to_scene(lat, lon, h) == pytest.approx((1000.0, 2000.0, 50.0), abs=1e-6)
    assert h == 450.0
    # One degree of latitude at 47 deg is 111 182 m on WGS-84 (closed-form meridian arc).
    assert (lat - 47.0) * 111182.0 == pytest.approx(2000.0, rel=1e-3)


def test_start_position_maps_into_jsbsim():
    geo = GeoReference(lat_deg=30.0, lon_deg=-100.0, ground_elevation_m=250.0)
    aircraft = X8(500.0, -300.0, 80.0, math.radians(30.0), 25.0, geo=geo)
    s = aircraft.state()
    assert (s.x_m, s.y_m, s.z_m) == pytest.approx((500.0, -300.0, 80.0), abs=0.05)
    assert aircraft._fdm["position/h-sl-meters"] == pytest.approx(330.0, abs=0.05)
    assert math.degrees(s.heading_rad) == pytest.approx(30.0, abs=0.5)


def test_direct_bank_command_flies_the_closed_form_turn_rate():
    aircraft = X8(0, 0, 100, 0.0, 30.0)
    aircraft.autopilot.command_bank(math.radians(-30.0))  # left bank: heading grows (CCW)
    fly_for(aircraft, 8.0)
    track = fly_for(aircraft, 10.0, every=1)
    rate = np.diff(np.unwrap(track.course)) * aircraft.rates.physics_hz
    bank = track.bank.to_numpy()[1:]
    speed = track.v.to_numpy()[1:]
    expected = -G * np.tan(bank) / speed  # heading rate of a coordinated turn, CCW positive
    assert np.mean(rate) > 0.0
    assert np.mean(rate) == pytest.approx(np.mean(expected), rel=0.08)
    assert math.degrees(abs(np.mean(bank))) == pytest.approx(30.0, abs=3.0)
    aircraft.autopilot.command(heading_rad=0.0)  # hands the bank back to the course loop
    fly_for(aircraft, 30.0)
    assert abs(math.degrees(aircraft.state().course_rad)) < 2.0
