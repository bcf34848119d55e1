"""A custom reference and a mass-mismatch study

A user-defined platform motion (a yaw sine riding on a heave sine) tracked by the simplified
INDI of Eq. 24 for several platform-mass mismatches, with realistic sensors. Any object with an
``offset(t) -> (offset, rate, acceleration)`` method, each ``[x, y, z, roll, pitch, yaw]``
relative to neutral, is a trajectory.

Features: the Trajectory protocol, Scenario.replace, Simulation.run, SimResult.summary.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import hexkit as hk


class YawOnHeave:
    """yaw = 0.1 sin(2 pi 0.5 t) [rad], z = 0.05 sin(2 pi 0.25 t) [m]."""

    def offset(self, t: float):
        p, v, a = np.zeros(6), np.zeros(6), np.zeros(6)
        for i, amp, f in ((5, 0.1, 0.5), (2, 0.05, 0.25)):
            w = 2 * math.pi * f
            p[i], v[i], a[i] = amp * math.sin(w * t), amp * w * math.cos(w * t), -amp * w * w * math.sin(w * t)
        return p, v, a


def main(duration: float = 2.0, scales: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0)) -> list[dict]:
    """Run the study; print and return one summary per mass scale."""
    hexapod = hk.load()
    base = hk.get_scenario("realistic-sync").replace(trajectory=YawOnHeave(), duration=duration)
    out = []
    print(f"{'model/true mass':>15} {'max err [mm]':>13} {'rms err [mm]':>13} {'max F [kN]':>11}")
    for k in scales:
        s = base.replace(name=f"yaw-on-heave-k{k:g}", mass_scale=k).simulation(hexapod).run(duration).summary()
        out.append(s)
        print(f"{k:>15g} {1e3 * s['max_abs_leg_error_m']:>13.4f} {1e3 * s['rms_leg_error_m']:>13.4f} "
              f"{1e-3 * s['max_abs_force_N']:>11.2f}" + ("  DIVERGED" if s["diverged"] else ""))
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0)
    main(ap.parse_args().duration)
