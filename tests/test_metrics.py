"""Metrics against hand-computed values, and the laws they must obey."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fwcli.evaluate import metrics as m


def test_path_length_and_ratio_by_hand():
    xy = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]])
    assert m.path_length(xy) == pytest.approx(11.0)
    assert m.path_length_ratio(xy, np.array([[0.0, 0.0], [0.0, 5.5]])) == pytest.approx(2.0)


def test_cross_track_of_a_parallel_line_is_its_offset():
    flown = np.column_stack([np.linspace(0, 100, 11), np.full(11, 7.0)])
    expected = np.array([[0.0, 0.0], [100.0, 0.0]])
    assert m.cross_track_rms(flown, expected) == pytest.approx(7.0)
    # Half at 3 m, half at 4 m: RMS = sqrt((9 + 16) / 2).
    flown = np.array([[10.0, 3.0], [20.0, -4.0]])
    assert m.cross_track_rms(flown, expected) == pytest.approx(math.sqrt(12.5))


def test_course_rate_unwraps_across_pi():
    t = np.array([0.0, 1.0, 2.0])
    course = np.radians([170.0, -170.0, -150.0])  # +20 deg/s each second, through 180
    assert np.degrees(m.course_rates(t, course)) == pytest.approx([20.0, 20.0])


def test_curvature_integral_of_a_quarter_circle_is_half_pi():
    a = np.linspace(0, np.pi / 2, 200)
    xy = np.column_stack([100 * np.cos(a), 100 * np.sin(a)])
    assert m.curvature_integral(xy) == pytest.approx(np.pi / 2, rel=1e-2)
    assert m.curvature_integral(np.array([[0, 0], [1, 0], [2, 0.0]])) == 0.0


def test_wilson_interval_by_hand():
    # k = 8, n = 10, z = 1.96: centre (0.8 + 0.19208) / 1.38416, half 1.96 sqrt(0.016 + 0.0096040) / 1.38416
    lo, hi = m.wilson_interval(8, 10)
    centre = (0.8 + 1.96**2 / 20) / (1 + 1.96**2 / 10)
    half = 1.96 * math.sqrt(0.8 * 0.2 / 10 + 1.96**2 / 400) / (1 + 1.96**2 / 10)
    assert (lo, hi) == pytest.approx((centre - half, centre + half), abs=1e-4)
    assert (lo, hi) == pytest.approx((0.4902, 0.9433), abs=1e-3)
    assert m.wilson_interval(0, 20)[0] == 0.0 and m.wilson_interval(20, 20)[1] == 1.0


def test_exact_mcnemar_by_hand_and_against_scipy():
    from scipy.stats import binomtest

    # 1 against 5 discordant pairs: 2 (C(6,0) + C(6,1)) / 2^6 = 14 / 64.
    assert m.mcnemar_p(1, 5) == m.mcnemar_p(5, 1) == pytest.approx(14 / 64)
    assert m.mcnemar_p(0, 0) == 1.0 and m.mcnemar_p(3, 3) == 1.0
    for a in range(0, 40, 3):
        for b in range(0, 60, 7):
            if a + b:
                assert m.mcnemar_p(a, b) == pytest.approx(binomtest(a, a + b, 0.5).pvalue, rel=1e-9)


@given(st.integers(1, 500).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_bounds_contain_the_rate(kn):
    k, n = kn
    lo, hi = m.wilson_interval(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


@given(st.lists(st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)), min_size=2, max_size=40))
def test_a_path_is_never_shorter_than_the_straight_line(points):
    xy = np.array(points)
    assert m.path_length(xy) >= np.linalg.norm(xy[-1] - xy[0]) - 1e-6


def test_episode_metrics_of_a_scripted_track():
    t = np.arange(0.0, 10.5, 0.5)
    track = pd.DataFrame({"t_s": t, "x_m": 30.0 * t, "y_m": np.zeros_like(t), "bank_deg": np.where(t > 5, -20.0, 0.0),
                          "course_deg": np.zeros_like(t), "clearance_m": 50.0 - t})
    out = m.episode_metrics(track, np.array([[0.0, 0.0], [300.0, 0.0]]))
    assert out["flight_time_s"] == 10.0
    assert out["path_length_m"] == pytest.approx(300.0)
    assert out["path_length_ratio"] == pytest.approx(1.0)
    assert out["cross_track_rms_m"] == pytest.approx(0.0)
    assert out["max_bank_deg"] == 20.0
    assert out["min_clearance_m"] == 40.0
    assert out["max_abs_course_rate_deg_s"] == 0.0
    assert set(out) == set(m.METRIC_COLUMNS)


def test_clearance_is_summarised_per_episode_not_by_the_one_collision():
    """One collision (clearance 0) must not make the run's clearance 0: median and 5th
    percentile over successful episodes, and over all, from each episode's closest approach."""
    import pandas as pd

    from fwcli.report.tables import success_row

    clearances = [0.0, *range(10, 30)]  # one collision, twenty successes at 10..29 m
    df = pd.DataFrame({"outcome": ["collision"] + ["success"] * 20, "min_clearance_m": clearances,
                       **{m: 1.0 for m in ("flight_time_s", "path_length_ratio", "cross_track_rms_m",
                                           "mean_abs_course_rate_deg_s", "max_bank_deg", "curvature_integral_rad")}})
    row = success_row(df)
    assert row["clearance_median_m"] == 19.5
    assert row["clearance_p5_m"] == pytest.approx(10 + 0.05 * 19)  # linear between order statistics
    assert row["clearance_median_all_m"] == 19.0
    assert row["clearance_p5_all_m"] == pytest.approx(10.0)


def test_plot_legends_name_every_outcome_present_with_its_count():
    import pandas as pd

    from fwcli.report.run_plots import map_handles, outcome_handles

    df = pd.DataFrame({"outcome": ["success"] * 3 + ["collision", "out_of_bounds", "collision"]})
    assert [h.get_label() for h in outcome_handles(df)] == ["success (3)", "collision (2)", "out of bounds (1)"]
    labels = [h.get_label() for h in map_handles({"goal_radius_m": 30.0, "altitude_m": 40.0})]
    assert labels[0] == "goal: within 30 m of the target" and "40 m flight altitude" in labels[-1]
