"""Sample-by-sample Butterworth low-pass: against scipy.signal.lfilter, the closed-form bilinear
coefficients, its DC and cut-off gains, and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import lfilter, lfilter_zi

from hexkit.devices.filters import ButterworthLowPass, butterworth_coefficients
from hexkit.errors import ParameterError


def test_matches_scipy_lfilter_on_random_six_channel_input():
    """Stepping the filter one 6-vector at a time gives the same output as scipy's lfilter run
    over each whole channel (the second, independent implementation), from a zero state."""
    rng = np.random.default_rng(1)
    x = rng.normal(size=(500, 6))
    f = ButterworthLowPass(40.0, 1000.0)
    f.reset(0.0)
    y = np.array([f.step(row) for row in x])
    ref = lfilter(f.b, f.a, x, axis=0)
    assert_allclose(y, ref, rtol=1e-12, atol=1e-13)


def test_reset_matches_lfilter_initial_state():
    """reset(v) is lfilter's steady-state initial condition lfilter_zi * v, per channel."""
    rng = np.random.default_rng(2)
    v = rng.normal(size=6)
    x = v + rng.normal(size=(200, 6))
    f = ButterworthLowPass(25.0, 500.0)
    f.reset(v)
    y = np.array([f.step(row) for row in x])
    zi = lfilter_zi(f.b, f.a)[:, None] * v[None, :]
    ref, _ = lfilter(f.b, f.a, x, axis=0, zi=zi)
    assert_allclose(y, ref, rtol=1e-12, atol=1e-12)


def test_coefficients_equal_the_bilinear_transform_formula():
    """2nd-order coefficients equal the textbook pre-warped bilinear transform of the analogue
    Butterworth: K = tan(pi fc / fs), b = K^2 [1, 2, 1] / D, a = [1, 2 (K^2 - 1) / D,
    (1 - sqrt(2) K + K^2) / D], D = 1 + sqrt(2) K + K^2."""
    fc, fs = 40.0, 1000.0
    b, a = butterworth_coefficients(fc, fs, 2)
    K = math.tan(math.pi * fc / fs)
    D = 1 + math.sqrt(2) * K + K * K
    assert_allclose(b, np.array([1.0, 2.0, 1.0]) * K * K / D, rtol=1e-12)
    assert_allclose(a, [1.0, 2 * (K * K - 1) / D, (1 - math.sqrt(2) * K + K * K) / D], rtol=1e-12)


def test_unit_dc_gain_from_reset():
    """After reset(v) a constant input v comes out unchanged from the first sample on."""
    f = ButterworthLowPass(10.0, 1000.0)
    v = np.array([1.0, -2.0, 3.0, 0.5, 1e4, -7.0])
    f.reset(v)
    for _ in range(50):
        assert_allclose(f.step(v), v, rtol=1e-12)


def test_half_power_at_the_cutoff():
    """A sine at the cut-off comes out, in steady state, with amplitude 1/sqrt(2) (-3 dB) and a
    sine at one tenth of it nearly unattenuated; amplitudes from a least-squares sine fit."""
    fs = 1000.0
    for freq, expected, tol in ((40.0, 1 / math.sqrt(2), 2e-3), (4.0, 1.0, 2e-3)):
        f = ButterworthLowPass(40.0, fs, channels=1)
        f.reset(0.0)
        t = np.arange(4000) / fs
        x = np.sin(2 * math.pi * freq * t)
        y = np.array([f.step(np.array([v]))[0] for v in x])
        ts, ys = t[2000:], y[2000:]  # after the transient
        basis = np.column_stack([np.sin(2 * math.pi * freq * ts), np.cos(2 * math.pi * freq * ts)])
        c, *_ = np.linalg.lstsq(basis, ys, rcond=None)
        assert abs(math.hypot(*c) - expected) < tol


@pytest.mark.parametrize("cutoff", [0.0, -5.0, float("nan"), float("inf"), 500.0, 700.0])
def test_bad_cutoff_raises_naming_the_field(cutoff):
    """A cut-off that is not finite, not positive, or not below Nyquist raises ParameterError
    naming accel_filter_hz."""
    with pytest.raises(ParameterError) as err:
        ButterworthLowPass(cutoff, 1000.0)
    assert err.value.field == "accel_filter_hz"
