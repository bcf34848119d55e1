"""The plant state vector, shape (13,), in one place: ``[position (3) [m], quaternion xyzw (4),
velocity (3) [m/s], omega (3) [rad/s]]``, all in the base frame, the velocity that of the
platform origin (:mod:`hexkit.model.dynamics`). Index it with these names, not with bare numbers."""

from __future__ import annotations

import numpy as np

__all__ = ["OMEGA", "POSITION", "QUATERNION", "SIZE", "TWIST", "VELOCITY", "normalise_quaternion", "parts"]

SIZE = 13
POSITION = slice(0, 3)
QUATERNION = slice(3, 7)  # xyzw
VELOCITY = slice(7, 10)
OMEGA = slice(10, 13)
TWIST = slice(7, 13)  # [velocity; omega]


def normalise_quaternion(x: np.ndarray) -> np.ndarray:
    """Renormalise the quaternion of state ``x`` in place (after an integration step); returns x."""
    x[QUATERNION] /= np.linalg.norm(x[QUATERNION])
    return x


def parts(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(position, unit quaternion xyzw, velocity, omega) of state ``x`` (the quaternion copied
    and normalised; the others views), as a run logs them."""
    return x[POSITION], x[QUATERNION] / np.linalg.norm(x[QUATERNION]), x[VELOCITY], x[OMEGA]
