"""Conditioning and the constant-G_n INDI margin of an arm, for comparison with the hexapod's.

For a torque-controlled arm, INDI's control-effectiveness matrix (joint accelerations per joint
torque) is G = M(q)^-1, the inverse of the joint-space mass matrix; its units are mixed ([1/kg]
or [1/(kg m^2)] per joint), so its condition number compares shapes of the response, not
physical magnitudes. The INDI margin of a constant nominal G_n = M(q_0)^-1 at a reference
configuration q_0 (middle of each joint's range) is rho(I - G G_n^-1) = rho(I - M^-1 M_0), the
"true" scheme of :mod:`hexkit.studies.margins` (and its "sync" companion).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..studies.margins import inner_radius
from .robots import configuration, load_robot, mass_matrix, random_configurations

__all__ = ["SerialMap", "serial_conditioning"]


class SerialMap(NamedTuple):
    """Conditioning of G = M^-1 over random configurations of a serial robot.

    Attributes:
        name: Robot name. nv: Number of joints.
        angles: Joint values, (N, nv). reference: q_0, (nv,).
        singular_values: Of G, descending, (N, nv). cond: cond(G) = cond(M), (N,).
        reference_singular_values: Of G(q_0), (nv,).
        rho: scheme -> rho of the constant G_n = M(q_0)^-1 per configuration, (N,).
    """

    name: str
    nv: int
    angles: np.ndarray
    reference: np.ndarray
    singular_values: np.ndarray
    cond: np.ndarray
    reference_singular_values: np.ndarray
    rho: dict


def serial_conditioning(name: str, n: int = 1000, seed: int = 0) -> SerialMap:
    """cond(M^-1) and the constant-G_n INDI margin of robot ``name`` at ``n`` random configurations."""
    model = load_robot(name)
    data = model.createData()
    angles, ref = random_configurations(model, n, seed)
    M0 = mass_matrix(model, data, configuration(model, ref))
    Ms = np.array([mass_matrix(model, data, configuration(model, a)) for a in angles])
    ev = np.linalg.eigvalsh(Ms)  # G = M^-1 is SPD: its singular values are 1 / eig(M)
    ev0 = np.linalg.eigvalsh(M0)
    # Spectrum of G G_n^-1 = M^-1 M_0: generalised symmetric eigenvalues of (M_0, M).
    Linv = np.linalg.inv(np.linalg.cholesky(Ms))
    lam = np.linalg.eigvalsh(Linv @ M0 @ np.swapaxes(Linv, -1, -2))
    rho = {s: inner_radius(lam, s).max(axis=1) for s in ("true", "sync")}
    return SerialMap(name, model.nv, angles, ref, 1.0 / ev, ev[:, -1] / ev[:, 0], 1.0 / ev0, rho)
