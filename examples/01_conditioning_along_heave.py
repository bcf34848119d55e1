"""Conditioning of G along heave

How well-conditioned is the INDI control-effectiveness matrix G = H^T M^-1 H (Eq. 18) as the
SRS platform heaves from its lowest to its highest reachable position? This prints cond(G)
from the constrained Pinocchio model next to the platform-only G_s of Eq. 24, and the INDI
convergence margin rho(I - G G_s^-1) of the simplified controller at each height.

Features: hexkit.load, pose_from_offset, inverse_kinematics (stroke check), the three G routes,
conditioning, a hexkit.studies.margins-style margin computed by hand.
"""

from __future__ import annotations

import argparse

import numpy as np

import hexkit as hk


def main(points: int = 9) -> list[tuple[float, float, float, float]]:
    """Print and return (heave [m], cond(G), cond(G_s), rho) along heave."""
    print(f"cond(G) and the INDI margin at {points} heights from -0.6 m to +0.6 m about neutral")
    print("loading the SRS model ...", flush=True)
    hexapod = hk.load()
    plant = hk.ConstrainedDynamics(hexapod)
    rows = []
    print(f"{'heave [m]':>10} {'cond(G)':>9} {'cond(G_s)':>10} {'rho(I - G G_s^-1)':>18}", flush=True)
    for z in np.linspace(-0.6, 0.6, points):
        pose = hk.pose_from_offset(hexapod, [0, 0, z, 0, 0, 0])
        try:
            hk.inverse_kinematics(hexapod, pose)
        except hk.StrokeError as exc:
            print(f"{z:>10.3f}  unreachable: {exc}", flush=True)
            continue
        G = hk.effectiveness_pinocchio(plant, pose)
        Gs = hk.model.effectiveness_platform_only(hexapod, None, pose)
        rho = float(np.max(np.abs(np.linalg.eigvals(np.eye(6) - G @ np.linalg.inv(Gs)))))
        row = (float(z), hk.conditioning(G).cond, hk.conditioning(Gs).cond, rho)
        rows.append(row)
        print(f"{row[0]:>10.3f} {row[1]:>9.3f} {row[2]:>10.3f} {row[3]:>18.4f}", flush=True)
    if rows:
        z, cond, _, rho = np.array(rows).T
        print(f"result: over {len(rows)} reachable heights cond(G) goes from {cond.min():.2f} (z = {z[cond.argmin()]:+.2f} m) "
              f"to {cond.max():.2f} (z = {z[cond.argmax()]:+.2f} m); the margin rho is at most {rho.max():.3f}, so the "
              f"simplified INDI {'converges at every height (rho < 1)' if rho.max() < 1 else 'does NOT converge everywhere'}")
    return rows


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=9)
    main(ap.parse_args().points)
