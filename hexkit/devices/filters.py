"""Discrete low-pass filters that run sample by sample on vectors (one channel per component).

INDI needs the measured acceleration and the force increment base F_0 to go through the *same*
filter (synchronised filtering, DESIGN.md section 3), so the filter is a small object with its own
state that the sensor and the controller each instantiate with identical coefficients.

:class:`ButterworthLowPass` takes its coefficients from ``scipy.signal.butter(order, cutoff_hz,
fs=rate_hz)`` (bilinear transform with pre-warping, so the -3 dB point is exactly at
``cutoff_hz``; unit gain at DC) and runs the transposed direct form II recursion

    y_k = b_0 x_k + z1_k
    z_i,k+1 = b_i x_k + z_i+1,k - a_i y_k   (i = 1 .. n, z_n+1 = 0)

per channel, the same recursion as ``scipy.signal.lfilter`` (which the tests use as the
independent reference).
"""

from __future__ import annotations

import numpy as np

from .._kernel.layout import FilterKind
from ..errors import ParameterError

__all__ = ["ButterworthLowPass", "butterworth_coefficients"]


def butterworth_coefficients(cutoff_hz: float, rate_hz: float, order: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) of a digital Butterworth low-pass, normalised so that a[0] = 1.

    Args:
        cutoff_hz: -3 dB frequency in [Hz], 0 < cutoff_hz < rate_hz / 2.
        rate_hz: Sampling rate in [Hz].
        order: Filter order (>= 1).

    Raises:
        ParameterError: a cut-off that is not finite, not positive, or not below Nyquist.
    """
    from scipy.signal import butter

    from ..validate import number

    rate_hz = number(rate_hz, "rate_hz", minimum=0.0, unit="Hz")
    cutoff_hz = number(cutoff_hz, "accel_filter_hz", minimum=0.0, maximum=0.5 * rate_hz, inclusive_max=False,
                       unit="Hz (below the Nyquist frequency)")
    if not (isinstance(order, int) and order >= 1):
        raise ParameterError("order", f"must be an int >= 1, got {order!r}")
    b, a = butter(order, cutoff_hz, btype="low", fs=rate_hz)
    return np.asarray(b, dtype=float) / a[0], np.asarray(a, dtype=float) / a[0]


class ButterworthLowPass:
    """A Butterworth low-pass on ``channels`` parallel signals, stepped one sample at a time.

    Args:
        cutoff_hz: -3 dB frequency in [Hz].
        rate_hz: Sampling rate in [Hz].
        order: Filter order (2 by default).
        channels: Number of parallel channels (6: one per leg).
    """

    def __init__(self, cutoff_hz: float, rate_hz: float, order: int = 2, channels: int = 6):
        self.cutoff_hz, self.rate_hz, self.order, self.channels = cutoff_hz, rate_hz, order, channels
        self.b, self.a = butterworth_coefficients(cutoff_hz, rate_hz, order)
        self._z = np.zeros((order, channels))
        # State of the transposed direct form II for a unit constant input at steady state.
        from scipy.signal import lfilter_zi

        self._zi_unit = np.asarray(lfilter_zi(self.b, self.a), dtype=float)

    def reset(self, value: np.ndarray | float = 0.0) -> None:
        """Put the filter at steady state for a constant input ``value`` (the output then equals
        ``value``: the DC gain is 1)."""
        v = np.broadcast_to(np.asarray(value, dtype=float), (self.channels,))
        self._z = self._zi_unit[:, None] * v[None, :]

    def step(self, x: np.ndarray) -> np.ndarray:
        """Filter one sample ``x`` (channels,); returns the output sample (channels,)."""
        b, a, z = self.b, self.a, self._z
        y = b[0] * x + z[0]
        n = self.order
        for i in range(n - 1):
            z[i] = b[i + 1] * x + z[i + 1] - a[i + 1] * y
        z[n - 1] = b[n] * x - a[n] * y
        return y

    def state(self) -> np.ndarray:
        """A copy of the internal state (order, channels), in scipy's ``lfilter`` ``zi`` layout."""
        return self._z.copy()

    # -- the compiled loop's interface (hexkit._kernel.layout)
    @property
    def kernel_kind(self) -> FilterKind | None:
        """The compiled loop's filter kind (:attr:`hexkit._kernel.layout.FilterKind.BIQUAD` for
        order 2), or None: it cannot run this filter."""
        return FilterKind.BIQUAD if self.order == 2 else None

    def kernel_state(self) -> np.ndarray:
        """A copy of the state (order, channels) for the compiled loop (:meth:`state`)."""
        return self.state()

    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(state (order, channels), b, a) for the compiled loop (copies): the ``filter_z``,
        ``b``, ``a`` fields of :class:`hexkit._kernel.layout.SensorArrays` /
        :class:`~hexkit._kernel.layout.ControllerArrays`."""
        return self.kernel_state(), self.b.copy(), self.a.copy()

    def load_kernel_state(self, z: np.ndarray) -> None:
        """Take the state (order, channels) back from the compiled loop (copied)."""
        self._z = np.array(z, dtype=float)
