"""Leg-length sensors and the numerical differentiation INDI needs.

The SRS measures leg lengths only (magnetostrictive position sensors), so L_dot and L_ddot are
estimated from the samples: L_ddot_k = (L_k - 2 L_{k-1} + L_{k-2}) / dt^2, the second difference,
and L_dot_k = (L_k - L_{k-1}) / dt + dt/2 L_ddot_k (the backward difference advanced by half a
sample). For a double integrator under a zero-order-hold force, the second difference equals
exactly the mean of the accelerations produced by F_{k-1} and F_{k-2}; INDI's F_0 must be aligned
with it (see :mod:`hexkit.control.indi`).

The measured length is ``quantise(L + bias + noise)``, delayed by ``delay_samples`` samples
(white Gaussian noise from a generator seeded with ``seed``, so runs are reproducible).

Options beyond the paper:

- ``accel_filter_hz``: a second-order Butterworth low-pass (:class:`hexkit.devices.filters.ButterworthLowPass`,
  discretised at the control rate) on the acceleration estimate, the usual way to tame the
  1/dt^2 noise gain of the second difference. The rate estimate stays unfiltered (a filtered
  rate would add its lag to the outer loop's damping term). INDI must then pass its F_0 through
  the same filter (synchronised filtering, :mod:`hexkit.control.indi`).
- ``imu``: a platform-mounted IMU (:class:`ImuParams`): specific force and angular rate in the
  platform frame at the IMU location, with white noise and constant bias, from its own random
  stream derived from ``seed`` (so adding an IMU does not change the leg-length noise). The
  measurement carries it in ``Measurement.imu``; the controllers here do not use it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._kernel.fastmath import cross3
from .._kernel.layout import SensorKind
from ..errors import ParameterError, UnknownOptionError
from ..validate import finite_array, integer, limited, number
from .filters import ButterworthLowPass

__all__ = ["ImuParams", "ImuSample", "LegSensor", "Measurement", "PlatformImu", "SensorParams"]

_MODES = ("difference", "true")


def _vector3(obj, name: str) -> None:
    arr = finite_array(getattr(obj, name), name, 3, broadcast=True)
    object.__setattr__(obj, name, tuple(float(x) for x in arr))


@dataclass(frozen=True)
class ImuParams:
    """A platform IMU (three-axis accelerometer and gyroscope, platform frame).

    Defaults are of the order of an industrial MEMS IMU sampled at 1 kHz (assumed values).

    Attributes:
        accel_noise_std: White noise on each specific-force axis in [m/s^2].
        gyro_noise_std: White noise on each angular-rate axis in [rad/s].
        accel_bias: Constant specific-force bias, scalar or 3-vector, platform frame [m/s^2].
        gyro_bias: Constant angular-rate bias, scalar or 3-vector, platform frame [rad/s].
        position: IMU location in the platform frame [m] (3-vector; default the platform origin).
    """

    accel_noise_std: float = 0.02
    gyro_noise_std: float = 2e-3
    accel_bias: float | tuple = 0.0
    gyro_bias: float | tuple = 0.0
    position: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ("accel_noise_std", "gyro_noise_std"):
            object.__setattr__(self, name, number(getattr(self, name), name, minimum=0.0, inclusive_min=True))
        for name in ("accel_bias", "gyro_bias", "position"):
            _vector3(self, name)


class ImuSample(NamedTuple):
    """An IMU reading.

    Attributes:
        specific_force: a - g at the IMU point, in the platform frame (3,) [m/s^2] (+g upwards
            at rest).
        angular_rate: Platform angular velocity in the platform frame (3,) [rad/s].
    """

    specific_force: np.ndarray
    angular_rate: np.ndarray


class PlatformImu:
    """Samples an :class:`ImuParams` IMU from the true platform motion.

    Args:
        params: The IMU.
        gravity: Gravity vector in the base frame (3,) [m/s^2] (z-up: (0, 0, -9.81)).
        rng: The random generator of its noise.
    """

    def __init__(self, params: ImuParams, gravity: np.ndarray, rng: np.random.Generator):
        self.params, self.gravity, self.rng = params, np.asarray(gravity, dtype=float), rng
        self._r = np.asarray(params.position)
        self._ba, self._bg = np.asarray(params.accel_bias), np.asarray(params.gyro_bias)

    def sample(self, rotation: np.ndarray, omega: np.ndarray, linear: np.ndarray, angular: np.ndarray) -> ImuSample:
        """Reading for the platform rotation R (base <- platform), angular velocity, classical
        acceleration of the platform origin and angular acceleration, all in the base frame."""
        p = self.params
        r = rotation @ self._r  # IMU offset in the base frame
        a = linear + cross3(angular, r) + cross3(omega, cross3(omega, r))
        f = rotation.T @ (a - self.gravity) + self._ba
        w = rotation.T @ omega + self._bg
        if p.accel_noise_std:
            f = f + self.rng.normal(0.0, p.accel_noise_std, 3)
        if p.gyro_noise_std:
            w = w + self.rng.normal(0.0, p.gyro_noise_std, 3)
        return ImuSample(f, w)


@dataclass(frozen=True)
class SensorParams:
    """Leg-length sensor model.

    Attributes:
        acceleration: "difference" (numerical differentiation of the sampled lengths, as on the
            SRS) or "true" (ideal L_dot and L_ddot from the plant).
        noise_std: White noise standard deviation on each length in [m].
        bias: Constant offset added to the lengths in [m]: a scalar (same on all legs) or six
            values (one per leg).
        quantisation: Resolution in [m] (0: none). Magnetostrictive sensors: ~1-2e-6 m.
        delay_samples: Transport delay in whole control samples (>= 0).
        seed: Seed of the noise generator (reproducible runs).
        accel_filter_hz: Cut-off of the 2nd-order Butterworth low-pass on the acceleration
            estimate in [Hz] (None: unfiltered); must be below half the control rate.
        imu: A platform IMU (None: no IMU).
    """

    acceleration: str = "difference"
    noise_std: float = 0.0
    bias: float | tuple = 0.0
    quantisation: float = 0.0
    delay_samples: int = 0
    seed: int = 0
    accel_filter_hz: float | None = None
    imu: ImuParams | None = None

    def __post_init__(self):
        if self.acceleration not in _MODES:
            raise UnknownOptionError("acceleration mode", self.acceleration, _MODES)
        for name in ("noise_std", "quantisation"):  # numpy scalars accepted, stored as float
            object.__setattr__(self, name, number(getattr(self, name), name, minimum=0.0, maximum=1.0,
                                                  inclusive_min=True, unit="m"))
        if np.ndim(self.bias) == 0:
            object.__setattr__(self, "bias", number(self.bias, "bias", unit="m"))
        else:
            object.__setattr__(self, "bias", tuple(float(x) for x in finite_array(self.bias, "bias", 6)))
        object.__setattr__(self, "delay_samples", integer(self.delay_samples, "delay_samples", minimum=0, maximum=10_000))
        object.__setattr__(self, "seed", integer(self.seed, "seed", minimum=0))  # numpy's generators need >= 0
        if self.accel_filter_hz is not None:
            object.__setattr__(self, "accel_filter_hz", limited(self.accel_filter_hz, "accel_filter_hz", "filter_hz"))
        if self.imu is not None and not isinstance(self.imu, ImuParams):
            raise ParameterError("imu", f"must be None or an ImuParams, got {type(self.imu).__name__}")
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
        imu: IMU reading (:class:`ImuSample`) when the sensor has an IMU, else None.
    """

    t: float
    L: np.ndarray
    Ld: np.ndarray
    Ldd: np.ndarray
    pose: object = None
    imu: ImuSample | None = None


class LegSensor:
    """Samples leg lengths and estimates their rates and accelerations.

    Args:
        params: The sensor model.
        dt: Control period in [s] (the filter is discretised at 1 / dt).
        gravity: Gravity vector in the base frame (3,) [m/s^2], for the IMU's specific force.
    """

    def __init__(self, params: SensorParams, dt: float, gravity=(0.0, 0.0, -9.81)):
        self.params = params
        self.dt = dt
        self.gravity = np.asarray(gravity, dtype=float)
        self._rng = np.random.default_rng(params.seed)
        self._hist: list[np.ndarray] = []
        self._bias = np.asarray(params.bias, dtype=float)
        self.filter = None if params.accel_filter_hz is None else ButterworthLowPass(params.accel_filter_hz, 1.0 / dt)
        self.imu = None
        if params.imu is not None:
            self.imu = PlatformImu(params.imu, self.gravity, self._imu_rng())

    def _imu_rng(self) -> np.random.Generator:
        # A stream of its own, derived from the seed: the length noise is the same with or without IMU.
        return np.random.default_rng([self.params.seed, 0x1D0])

    def reset(self, L0: np.ndarray, Ld0: np.ndarray, Ldd0: np.ndarray) -> None:
        """Seed the history as if the legs had moved with (Ld0, Ldd0) before t = 0."""
        self._rng = np.random.default_rng(self.params.seed)
        if self.imu is not None:
            self.imu.rng = self._imu_rng()
        if self.filter is not None:
            self.filter.reset(Ldd0)
        dt = self.dt
        # The samples before t = 0 (the one at t = 0 arrives with the first measure()).
        n = 2 + self.params.delay_samples
        self._hist = [self._corrupt(L0 - j * dt * Ld0 + 0.5 * (j * dt) ** 2 * Ldd0) for j in range(n, 0, -1)]

    def _corrupt(self, L: np.ndarray) -> np.ndarray:
        p = self.params
        y = L + self._bias
        if p.noise_std:
            y = y + self._rng.normal(0.0, p.noise_std, size=L.shape)
        if p.quantisation:
            y = np.round(y / p.quantisation) * p.quantisation
        return y

    def measure(self, t: float, L: np.ndarray, Ld: np.ndarray, Ldd: np.ndarray | None, pose=None,
                platform: tuple | None = None) -> Measurement:
        """Measurement at sample time ``t`` from the true lengths (and, in "true" mode, the true
        rates and accelerations).

        Args:
            platform: For the IMU: (rotation (3, 3), omega (3,), linear acceleration (3,),
                angular acceleration (3,)) of the platform, base frame; needed when the sensor
                has an IMU, ignored otherwise.
        """
        imu = None
        if self.imu is not None:
            if platform is None:
                raise ParameterError("imu", "the sensor has an IMU but measure() got no platform motion")
            imu = self.imu.sample(*platform)
        if self.params.acceleration == "true":
            acc = Ldd.copy() if self.filter is None else self.filter.step(Ldd)
            return Measurement(t, L.copy(), Ld.copy(), acc, pose, imu)
        h = self._hist
        h.append(self._corrupt(L))
        if len(h) > 3 + self.params.delay_samples:
            del h[0]
        d = self.params.delay_samples
        y0, y1, y2 = h[-1 - d], h[-2 - d], h[-3 - d]
        dt = self.dt
        acc = (y0 - 2.0 * y1 + y2) / (dt * dt)
        Ld_est = (y0 - y1) / dt + 0.5 * dt * acc
        if self.filter is not None:
            acc = self.filter.step(acc)
        return Measurement(t, y0, Ld_est, acc, pose, imu)

    @property
    def adds_noise(self) -> bool:
        """Whether :meth:`measure` draws length noise (a noise level, and the lengths measured:
        the "true" mode draws none)."""
        return self.params.noise_std > 0 and self.params.acceleration != "true"

    # -- the compiled loop's interface (hexkit._kernel.layout)
    @property
    def kernel_kind(self) -> SensorKind | None:
        """:attr:`~hexkit._kernel.layout.SensorKind.LEG_LENGTHS`, or None with an IMU (the
        compiled loop does not run it)."""
        return SensorKind.LEG_LENGTHS if self.params.imu is None else None

    def kernel_config(self) -> dict:
        """The sensor's configuration values, keyed by the names of
        :data:`hexkit._kernel.layout.CONFIG_INT` / :data:`~hexkit._kernel.layout.CONFIG_FLOAT`."""
        p = self.params
        return {"sensor_true": p.acceleration == "true", "delay": p.delay_samples, "noise": self.adds_noise,
                "sensor_filter": self.filter is not None, "quant": p.quantisation}

    def kernel_state(self) -> dict:
        """The state for the compiled loop, keyed by :class:`hexkit._kernel.layout.SensorArrays`
        fields (all but ``noise``, :meth:`kernel_noise`); copies."""
        hist = np.zeros((3 + self.params.delay_samples, 6))
        if self._hist:
            hist[:len(self._hist)] = np.array(self._hist)
        z, b, a = (np.zeros((2, 6)), np.zeros(3), np.zeros(3)) if self.filter is None else self.filter.kernel_arrays()
        return {"history": hist, "rows": np.array([len(self._hist)], dtype=np.int64), "filter_z": z, "b": b, "a": a,
                "bias": np.broadcast_to(self._bias, (6,)).copy()}

    def load_kernel_state(self, arrays) -> None:
        """Take the state back from the compiled loop's :class:`hexkit._kernel.layout.SensorArrays`."""
        self._hist = [row.copy() for row in arrays.history[:int(arrays.rows[0])]]
        if self.filter is not None:
            self.filter.load_kernel_state(arrays.filter_z)

    def kernel_noise(self, n: int) -> np.ndarray:
        """The length noise of the next ``n`` samples (n, 6) [m], drawn from the sensor's own
        generator in the order :meth:`measure` draws it; (0, 6) when the sensor adds none."""
        if self.adds_noise:
            return self._rng.normal(0.0, self.params.noise_std, size=(n, 6))
        return np.zeros((0, 6))
