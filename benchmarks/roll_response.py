"""How fast the X8's autopilot rolls: time from wings level to 50% and 90% of a 40 deg bank,
and the reversal to -40 deg (sets the planner's delay t_d)."""

from __future__ import annotations

import math

from fwcli.flight import X8, AutopilotGains


def time_to(aircraft: X8, bank_deg: float, fraction: float, start_deg: float) -> float:
    aircraft.autopilot.command_bank(math.radians(bank_deg))
    goal = start_deg + fraction * (bank_deg - start_deg)
    for i in range(1, 1200):
        aircraft.step()
        b = math.degrees(aircraft.state().roll_rad)
        if (bank_deg > start_deg and b >= goal) or (bank_deg < start_deg and b <= goal):
            return i / aircraft.rates.physics_hz
    return math.inf


def course_change(gains: AutopilotGains) -> tuple[float, float]:
    """Peak |bank| and |sideslip| (deg) of a 90 deg course change, or inf if the flight diverges."""
    from fwcli.errors import SimError

    a = X8(0, 0, 100, 0.0, 30.0, gains=gains)
    a.autopilot.command(heading_rad=math.pi / 2)
    bank = beta = 0.0
    try:
        for _ in range(20 * 120):
            a.step()
            bank = max(bank, abs(math.degrees(a.state().roll_rad)))
            beta = max(beta, abs(math.degrees(a._fdm["aero/beta-rad"])))
    except SimError:
        return math.inf, math.inf
    return bank, beta


def main() -> None:
    for fraction in (0.5, 0.9):
        a = X8(0, 0, 100, 0.0, 30.0)
        t_in = time_to(a, 40.0, fraction, 0.0)
        for _ in range(600):
            a.step()
        t_rev = time_to(a, -40.0, fraction, math.degrees(a.state().roll_rad))
        print(f"to {fraction:.0%}: wings level -> 40 deg {t_in:.2f} s; 40 -> -40 deg {t_rev:.2f} s")
    for label, gains in (("shipped gains", AutopilotGains()),
                         ("stiff roll loop, no rate limit", AutopilotGains(roll_kp=1.0, roll_kd=0.05,
                                                                          bank_rate_limit_deg_s=1000.0))):
        bank, beta = course_change(gains)
        print(f"90 deg course change, {label}: peak bank {bank:.1f} deg, peak sideslip {beta:.1f} deg")


if __name__ == "__main__":
    main()
