"""Our flight loop (guidance + autopilot + JSBSim step + state read) against a raw JSBSim loop.

Both fly the same packaged X8 (whose autopilot is part of its JSBSim model) at the same physics
rate; the raw loop only calls ``fdm.run()``. Target: ours costs at most 1.5x the raw loop.
"""

from __future__ import annotations

import math
import statistics
import time

from fwcli.flight import X8, WaypointFollower

SECONDS = 60.0
REPEATS = 5


def raw_loop(aircraft: X8, steps: int) -> float:
    fdm = aircraft._fdm
    t0 = time.perf_counter()
    for _ in range(steps):
        fdm.run()
    return time.perf_counter() - t0


def our_loop(aircraft: X8, steps: int) -> float:
    follower = WaypointFollower((0.0, 0.0), [(800.0, 0.0), (800.0, 800.0), (0.0, 800.0), (0.0, 0.0)])
    per_guidance = aircraft.rates.steps_per_guidance
    t0 = time.perf_counter()
    for _ in range(steps // per_guidance):
        for _ in range(per_guidance):
            aircraft.step()
        state = aircraft.state()
        heading = follower.heading(state.x_m, state.y_m)
        if heading is not None:
            aircraft.autopilot.command(heading_rad=heading)
    return time.perf_counter() - t0


def main() -> None:
    steps = round(SECONDS * 120)
    ratios, raw_us, ours_us = [], [], []
    for _ in range(REPEATS):
        raw = raw_loop(X8(0, 0, 100, 0.0, 30.0), steps)
        ours = our_loop(X8(0, 0, 100, 0.0, 30.0), steps)
        ratios.append(ours / raw)
        raw_us.append(raw / steps * 1e6)
        ours_us.append(ours / steps * 1e6)
    print(f"physics steps per repeat: {steps} (120 Hz, {SECONDS:.0f} s of flight), repeats: {REPEATS}")
    print(f"raw JSBSim loop:   {statistics.median(raw_us):6.2f} us/step "
          f"({1e6 / statistics.median(raw_us) / 120:.0f}x real time)")
    print(f"fwcli flight loop: {statistics.median(ours_us):6.2f} us/step")
    print(f"ratio ours/raw: median {statistics.median(ratios):.2f} "
          f"(min {min(ratios):.2f}, max {max(ratios):.2f}); target <= 1.5")
    assert math.isfinite(statistics.median(ratios))


if __name__ == "__main__":
    main()
