"""Leg-length sensors and the numerical differentiation INDI needs.

The SRS measures leg lengths only (magnetostrictive position sensors), so L_dot and L_ddot are
estimated from the samples: L_ddot_k = (L_k - 2 L_{k-1} + L_{k-2}) / dt^2, the second difference,
and L_dot_k = (L_k - L_{k-1}) / dt + dt/2 L_ddot_k (the backward difference advanced by half a
sample). For a double integrator under a zero-order-hold force, the second difference equals
exactly the mean of the accelerations produced by F_{k-1} and F_{k-2}; INDI's F_0 must be aligned
with it (see :mod:`hexkit.controllers.indi`).

The measured length is ``quantise(L + bias + noise)``, delayed by ``delay_samples`` samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .errors import ParameterError, UnknownOptionError

__all__ = ["LegSensor", "Measurement", "SensorParams"]

_MODES = ("difference", "true")


@dataclass(frozen=True)
class SensorParams:
    """Leg-length sensor model.

    Attributes:
        acceleration: "difference" (numerical differentiation of the sampled lengths, as on the
            SRS) or "true" (ideal L_dot and L_ddot from the plant).
        noise_std: White noise standard deviation on each length in [m].
        bias: Constant offset added to every length in [m] (scalar, same on all legs).
        quantisation: Resolution in [m] (0: none). Magnetostrictive sensors: ~1-2e-6 m.
        delay_samples: Transport delay in whole control samples (>= 0).
        seed: Seed of the noise generator (reproducible runs).
    """

    acceleration: str = "difference"
    noise_std: float = 0.0
    bias: float = 0.0
    quantisation: float = 0.0
    delay_samples: int = 0
    seed: int = 0

    def __post_init__(self):
        if self.acceleration not in _MODES:
            raise UnknownOptionError("acceleration mode", self.acceleration, _MODES)
        for name in ("noise_std", "quantisation"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(name, f"must be finite and >= 0, got {v!r}")
        if not math.isfinite(self.bias):
            raise ParameterError("bias", f"must be finite, got {self.bias!r}")
        if not (isinstance(self.delay_samples, int) and self.delay_samples >= 0):
            raise ParameterError("delay_samples", f"must be an int >= 0, got {self.delay_samples!r}")
        if self.acceleration == "true" and (self.noise_std or self.quantisation or self.delay_samples):
            raise ParameterError("acceleration", "'true' acceleration is for ideal sensors only")


class Measurement(NamedTuple):
    """What the controller sees at control sample k.

    Attributes:
        t: Sample time [s].
        L: Measured leg lengths (6,) [m].
        Ld: Estimated leg rates (6,) [m/s].
        Ldd: Estimated (or true) leg accelerations (6,) [m/s^2], L_ddot_0 of Eq. (12).
        pose: True platform pose (for controllers that use "real state feedback"; None if hidden).
    """

    t: float
    L: np.ndarray
    Ld: np.ndarray
    Ldd: np.ndarray
    pose: object = None


class LegSensor:
    """Samples leg lengths and estimates their rates and accelerations."""

    def __init__(self, params: SensorParams, dt: float):
        self.params = params
        self.dt = dt
        self._rng = np.random.default_rng(params.seed)
        self._hist: list[np.ndarray] = []

    def reset(self, L0: np.ndarray, Ld0: np.ndarray, Ldd0: np.ndarray) -> None:
        """Seed the history as if the legs had moved with (Ld0, Ldd0) before t = 0."""
        self._rng = np.random.default_rng(self.params.seed)
        dt = self.dt
        # The samples before t = 0 (the one at t = 0 arrives with the first measure()).
        n = 2 + self.params.delay_samples
        self._hist = [self._corrupt(L0 - j * dt * Ld0 + 0.5 * (j * dt) ** 2 * Ldd0) for j in range(n, 0, -1)]

    def _corrupt(self, L: np.ndarray) -> np.ndarray:
        p = self.params
        y = L + p.bias
        if p.noise_std:
            y = y + self._rng.normal(0.0, p.noise_std, size=6)
        if p.quantisation:
            y = np.round(y / p.quantisation) * p.quantisation
        return y

    def measure(self, t: float, L: np.ndarray, Ld: np.ndarray, Ldd: np.ndarray | None, pose=None) -> Measurement:
        """Measurement at sample time ``t`` from the true lengths (and, in "true" mode, the true
        rates and accelerations)."""
        if self.params.acceleration == "true":
            return Measurement(t, L.copy(), Ld.copy(), Ldd.copy(), pose)
        h = self._hist
        h.append(self._corrupt(L))
        if len(h) > 3 + self.params.delay_samples:
            del h[0]
        d = self.params.delay_samples
        y0, y1, y2 = h[-1 - d], h[-2 - d], h[-3 - d]
        dt = self.dt
        acc = (y0 - 2.0 * y1 + y2) / (dt * dt)
        return Measurement(t, y0, (y0 - y1) / dt + 0.5 * dt * acc, acc, pose)
