"""A custom reference and a mass-mismatch study

A user-defined platform motion (a yaw sine riding on a heave sine) tracked by the simplified
INDI of Eq. 24 for several platform-mass mismatches, with realistic sensors. Any object with an
``offset(t) -> (offset, rate, acceleration)`` method, each ``[x, y, z, roll, pitch, yaw]``
relative to neutral, is a trajectory.

Features: the Trajectory protocol, Scenario.replace, Simulation.run (with its progress bar),
SimResult.summary.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from tqdm import tqdm

import hexkit as hk

PAPER_BOUND_MM = 2.0  # the paper's claim: every leg within 2 mm (Figs. 4-7)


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
    print(f"{len(scales)} runs of {duration:g} s: a yaw-on-heave reference on realistic-sync (INDI, 1 um "
          f"sensor noise and resolution, 30 Hz actuators) with the model's platform mass x{', x'.join(f'{k:g}' for k in scales)}")
    print("loading the SRS model ...", flush=True)
    hexapod = hk.load()
    base = hk.get_scenario("realistic-sync").replace(trajectory=YawOnHeave(), duration=duration)
    out = []
    tqdm.write(f"{'model/true mass':>15} {'max err [mm]':>13} {'rms err [mm]':>13} {'max F [kN]':>11}")
    for k in tqdm(scales, desc="mass scales", unit="run", disable=None):
        s = base.replace(name=f"yaw-on-heave-k{k:g}", mass_scale=k).simulation(hexapod).run(duration, progress=True)
        s = s.summary()
        out.append(s)
        tqdm.write(f"{k:>15g} {1e3 * s['max_abs_leg_error_m']:>13.4f} {1e3 * s['rms_leg_error_m']:>13.4f} "
                   f"{1e-3 * s['max_abs_force_N']:>11.2f}" + ("  DIVERGED" if s["diverged"] else ""))
    worst = max(range(len(out)), key=lambda i: out[i]["max_abs_leg_error_m"])
    inside = all(not s["diverged"] and 1e3 * s["max_abs_leg_error_m"] < PAPER_BOUND_MM for s in out)
    print(f"result: the largest leg error is {1e3 * out[worst]['max_abs_leg_error_m']:.4f} mm, at model/true mass "
          f"x{scales[worst]:g}; every run {'stays' if inside else 'does NOT stay'} within the paper's "
          f"{PAPER_BOUND_MM:g} mm")
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0)
    main(ap.parse_args().duration)
