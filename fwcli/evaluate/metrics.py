"""Episode metrics and aggregates: pure functions of arrays, checked against hand values."""

from __future__ import annotations

import math

import numpy as np


def path_length(xy: np.ndarray) -> float:
    """Length of a polyline (N, 2), metres."""
    if len(xy) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))


def path_length_ratio(flown_xy: np.ndarray, expected_xy: np.ndarray) -> float:
    """Flown length over the expected path's length."""
    expected = path_length(expected_xy)
    return path_length(flown_xy) / expected if expected > 0 else math.nan


def point_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance from each point (N, 2) to the nearest point of a polyline (M, 2)."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    ap = points[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("nij,ij->ni", ap, ab) / denom, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - closest, axis=2), axis=1)


def cross_track_rms(flown_xy: np.ndarray, expected_xy: np.ndarray) -> float:
    """RMS distance of the flown points from the expected path, metres."""
    d = point_to_polyline(flown_xy, expected_xy)
    return float(np.sqrt(np.mean(d * d)))


def course_rates(t_s: np.ndarray, course_rad: np.ndarray) -> np.ndarray:
    """Course rate between samples (rad/s), with the course unwrapped across +-pi."""
    return np.diff(np.unwrap(course_rad)) / np.diff(t_s)


def curvature_integral(xy: np.ndarray) -> float:
    """Integral of |curvature| along the path = total absolute heading change, rad."""
    d = np.diff(xy, axis=0)
    keep = np.linalg.norm(d, axis=1) > 1e-9
    heading = np.unwrap(np.arctan2(d[keep, 1], d[keep, 0]))
    return float(np.sum(np.abs(np.diff(heading))))


def percentile(values, q: float) -> float:
    values = np.asarray(values, dtype=np.float64)
    return float(np.percentile(values, q)) if len(values) else math.nan


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar p from the discordant counts: twice the binomial(n, 1/2) tail at
    the smaller count, at most 1 (scipy's ``binomtest`` gives the same; this spares reports the
    second it takes to import scipy.stats)."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(only_a, only_b) + 1))
    return min(1.0, 2 * tail / 2**n)


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (default 95%)."""
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= successes <= n:
        raise ValueError("successes must be within 0..n")
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    # At k = 0 and k = n the bound is exactly 0 or 1; floating point would miss it by an ulp.
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


METRIC_COLUMNS = (
    "flight_time_s", "path_length_m", "path_length_ratio", "cross_track_rms_m",
    "mean_abs_course_rate_deg_s", "max_abs_course_rate_deg_s", "max_bank_deg",
    "curvature_integral_rad", "min_clearance_m",
)


def episode_metrics(trajectory, expected_xy: np.ndarray) -> dict[str, float]:
    """The per-episode metrics of a trajectory table (t_s, x_m, y_m, bank_deg, course_deg,
    clearance_m)."""
    xy = trajectory[["x_m", "y_m"]].to_numpy()
    t = trajectory["t_s"].to_numpy()
    course = np.radians(trajectory["course_deg"].to_numpy())
    rates = np.degrees(np.abs(course_rates(t, course))) if len(t) > 1 else np.array([0.0])
    return {
        "flight_time_s": float(t[-1] - t[0]) if len(t) else 0.0,
        "path_length_m": path_length(xy),
        "path_length_ratio": path_length_ratio(xy, expected_xy),
        "cross_track_rms_m": cross_track_rms(xy, expected_xy),
        "mean_abs_course_rate_deg_s": float(np.mean(rates)) if len(rates) else 0.0,
        "max_abs_course_rate_deg_s": float(np.max(rates)) if len(rates) else 0.0,
        "max_bank_deg": float(np.max(np.abs(trajectory["bank_deg"].to_numpy()))),
        "curvature_integral_rad": curvature_integral(xy),
        "min_clearance_m": float(np.min(trajectory["clearance_m"].to_numpy())),
    }
