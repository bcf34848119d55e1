"""Small vector helpers for the 1 kHz hot path (numpy's ``np.cross`` costs ~15 us on (6, 3)
arrays; these cost ~1-2 us)."""

from __future__ import annotations

import numpy as np

_EPS9 = np.zeros((3, 3, 3))
_EPS9[0, 1, 2] = _EPS9[1, 2, 0] = _EPS9[2, 0, 1] = 1.0
_EPS9[0, 2, 1] = _EPS9[2, 1, 0] = _EPS9[1, 0, 2] = -1.0
_EPS9 = np.ascontiguousarray(_EPS9.reshape(3, 9).T)  # (9, 3): (a (x) b).ravel() @ _EPS9 = a x b


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of two (n, 3) arrays."""
    return (a[:, :, None] * b[:, None, :]).reshape(-1, 9) @ _EPS9


def skew(w) -> np.ndarray:
    """[w]x, so that skew(w) @ r = w x r: shape (3, 3) for a 3-vector, (..., 3, 3) for a stack
    of vectors (..., 3). The one skew helper of hexkit (the scalar case costs ~1 us)."""
    if np.ndim(w) == 1:
        x, y, z = w
        return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    w = np.asarray(w, dtype=float)
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return out


def cross3(a, b) -> np.ndarray:
    """Cross product of two 3-vectors."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
