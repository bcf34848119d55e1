"""Joint-space INDI and computed torque for an arm, on the hexapod's controller interfaces.

The controllers implement :class:`hexkit.control.protocol.Controller`: ``reset(torques)`` then
``step(measurement, reference) -> torques`` with the hexapod's :class:`~hexkit.devices.sensors.Measurement`
and :class:`~hexkit.control.protocol.ReferenceSample`, whose six leg channels are here the n
joints (``L``, ``Ld``, ``Ldd``: joint values, rates, accelerations [rad or m, per s, per s^2];
``pose`` is None). The outer loop is the hexapod's, :meth:`LoopGains.virtual_control` (Eq. 17
per joint), and the measurements come from the hexapod's :class:`~hexkit.devices.sensors.LegSensor`
run on n channels (:func:`joint_sensor`).

INDI: tau = tau_0 + M_n(q) (nu - qdd_0). qdd_0 is the second difference of the sampled joint
values, which for a zero-order-hold torque equals the mean of the accelerations produced by
tau_{k-1-d} and tau_{k-2-d} (d: sensor delay); tau_0 is therefore their mean ("synchronised",
as F_0 in :mod:`hexkit.control.indi`), or tau_{k-1} when not synchronised or with the true
acceleration. The baseline is computed torque, tau = M_n(q) nu + h_n(q, qd).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..control.protocol import LoopGains, ReferenceSample
from ..devices.sensors import LegSensor, Measurement, SensorParams
from ..errors import ParameterError, UnknownOptionError
from ..validate import finite_array
from .robots import mass_matrix

__all__ = ["JointSines", "SerialComputedTorqueController", "SerialIndiController", "joint_sensor"]


def joint_sensor(params: SensorParams, dt: float, n: int) -> LegSensor:
    """The hexapod's leg sensor (noise, quantisation, bias, delay, second-difference
    acceleration) on ``n`` joint channels, sampled every ``dt`` [s].

    Raises:
        ParameterError: an acceleration filter or an IMU (both platform-specific), or a
            per-channel bias whose length is not ``n``.
    """
    if params.accel_filter_hz is not None:
        raise ParameterError("accel_filter_hz", "the arm sensor has no acceleration filter")
    if params.imu is not None:
        raise ParameterError("imu", "an arm has no platform IMU")
    if np.ndim(params.bias) and len(params.bias) != n:
        raise ParameterError("bias", f"needs a scalar or {n} values (one per joint), got {len(params.bias)}")
    return LegSensor(params, dt)


@dataclass(frozen=True)
class JointSines:
    """Joint reference q_d(t) = center + amplitude sin(2 pi f t + phase), per joint.

    Attributes:
        center, amplitude: (n,) [rad or m]. frequency_hz: (n,) [Hz]. phase: (n,) [rad].
    """

    center: tuple[float, ...]
    amplitude: tuple[float, ...]
    frequency_hz: tuple[float, ...]
    phase: tuple[float, ...] | None = None

    def __post_init__(self):
        n = len(self.center)
        for name in ("center", "amplitude", "frequency_hz") + (("phase",) if self.phase is not None else ()):
            v = finite_array(getattr(self, name), name, n)
            object.__setattr__(self, name, tuple(float(x) for x in v))

    @classmethod
    def default(cls, model, amplitude: float = 0.4) -> "JointSines":
        """Sines of ``amplitude`` at 0.3, 0.4, ... Hz about zero, moved inside the joint limits."""
        n = model.nv
        lo, hi = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
        margin = amplitude + 0.05
        center = np.where(hi - lo > 2 * margin, np.clip(0.0, lo + margin, hi - margin), 0.5 * (lo + hi))
        amp = np.where(hi - lo > 2 * margin, amplitude, 0.4 * (hi - lo))
        return cls(tuple(center), tuple(amp), tuple(0.3 + 0.1 * np.arange(n)))

    def sample(self, t: float) -> ReferenceSample:
        """The reference at ``t`` [s]: (t, q_d, qd_d, qdd_d, None), each (n,)."""
        w = 2 * np.pi * np.asarray(self.frequency_hz)
        ph = w * t + (np.asarray(self.phase) if self.phase is not None else 0.0)
        a = np.asarray(self.amplitude)
        return ReferenceSample(t, np.asarray(self.center) + a * np.sin(ph), a * w * np.cos(ph), -a * w * w * np.sin(ph), None)


class SerialIndiController:
    """Joint-space INDI: tau = tau_0 + M_n(q) (nu - qdd_0).

    Args:
        nominal: The controller's model (``pin.Model``; its inertias may differ from the plant's).
        gains: Outer loop (Eq. 17 per joint).
        sensor: The sensor qdd_0 comes from (for the tau_0 alignment).
        synchronised: tau_0 = mean of tau_{k-1-d}, tau_{k-2-d} (default) or tau_{k-1}.
        m_source: M_n at the measured ("measured") or the reference ("setpoint") joint values.
    """

    name = "INDI"

    def __init__(self, nominal, gains: LoopGains = LoopGains(), sensor: SensorParams = SensorParams(),
                 synchronised: bool = True, m_source: str = "measured"):
        if m_source not in ("measured", "setpoint"):
            raise UnknownOptionError("M_n source", m_source, ("measured", "setpoint"))
        self.model, self.data, self.gains, self.m_source = nominal, nominal.createData(), gains, m_source
        if sensor.acceleration == "true" or not synchronised:
            self._weights = {1: 1.0}
        else:
            d = sensor.delay_samples
            self._weights = {1 + d: 0.5, 2 + d: 0.5}
        self._history = [np.zeros(nominal.nv)] * (max(self._weights) + 1)
        self.last_G = None

    def reset(self, forces: np.ndarray) -> None:
        """Start with the joints holding the torques ``forces`` (nv,) [N m or N]."""
        self._history = [np.asarray(forces, dtype=float).copy() for _ in self._history]

    def torque_base(self) -> np.ndarray:
        """tau_0 (nv,), aligned with the acceleration estimate."""
        return sum(w * self._history[-j] for j, w in self._weights.items())

    def step(self, measurement: Measurement, reference: ReferenceSample) -> np.ndarray:
        nu = self.gains.virtual_control(measurement, reference)
        M = mass_matrix(self.model, self.data, measurement.L if self.m_source == "measured" else reference.L)
        tau = self.torque_base() + M @ (nu - measurement.Ldd)
        self._history.append(tau)
        del self._history[0]
        return tau


class SerialComputedTorqueController:
    """Computed torque (NDI): tau = M_n(q) nu + h_n(q, qd) (Coriolis, centrifugal, gravity)."""

    name = "computed torque"

    def __init__(self, nominal, gains: LoopGains = LoopGains()):
        self.model, self.data, self.gains = nominal, nominal.createData(), gains
        self.last_G = None

    def reset(self, forces: np.ndarray) -> None:
        pass

    def step(self, measurement: Measurement, reference: ReferenceSample) -> np.ndarray:
        nu = self.gains.virtual_control(measurement, reference)
        return pin.rnea(self.model, self.data, measurement.L, measurement.Ld, nu)
