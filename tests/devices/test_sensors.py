"""Leg-length sensors: quantisation, noise, bias, delay, the difference estimates, the
Butterworth-filtered acceleration, the platform IMU, seeding, and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import lfilter, lfilter_zi

from hexkit.devices.sensors import ImuParams, LegSensor, SensorParams
from hexkit.errors import ParameterError, UnknownOptionError
from hexkit.motion.trajectories import Circle
from hexkit.sim.simulation import Simulation

DT = 1e-3
L0 = np.array([2.70, 2.71, 2.72, 2.69, 2.705, 2.695])


def _run(params: SensorParams, L_of_k, n: int, dt: float = DT):
    """Measurements of n samples of the length sequence L_of_k(k) (6,), history seeded at rest."""
    s = LegSensor(params, dt)
    s.reset(L_of_k(0), np.zeros(6), np.zeros(6))
    return [s.measure(k * dt, L_of_k(k), np.zeros(6), None) for k in range(n)]


def test_difference_estimates_are_exact_for_constant_acceleration():
    """For L(t) = L0 + v t + a t^2 / 2 the second difference returns a exactly and the rate
    estimate (backward difference + dt/2 L_ddot) returns v + a t_k exactly (to rounding)."""
    v = np.linspace(-0.3, 0.3, 6)
    a = np.linspace(1.0, -2.0, 6)
    s = LegSensor(SensorParams(), DT)
    s.reset(L0, v, a)
    for k in range(5):
        t = k * DT
        m = s.measure(t, L0 + v * t + 0.5 * a * t * t, v + a * t, None)
        assert_allclose(m.Ldd, a, atol=1e-6)  # rounding: 1e-16 m / 1e-6 s^2 * a few
        assert_allclose(m.Ld, v + a * t, atol=1e-9)


def test_quantisation_rounds_to_the_resolution():
    """With quantisation q and no noise every measured length is a multiple of q within q/2 of
    the true length."""
    q = 1e-6
    rng = np.random.default_rng(3)
    Ls = L0 + rng.uniform(-0.1, 0.1, size=(200, 6))
    ms = _run(SensorParams(quantisation=q), lambda k: Ls[k], 200)
    y = np.array([m.L for m in ms])
    assert_allclose(y / q, np.round(y / q), atol=1e-6)
    assert np.abs(y - Ls).max() <= 0.5 * q * (1 + 1e-6)


def test_scalar_and_per_leg_bias_shift_lengths_not_accelerations():
    """A constant bias shifts every measured length by exactly the bias (scalar or one per leg)
    and leaves the second difference untouched (it cancels)."""
    v = np.full(6, 0.1)
    for bias in (1e-3, (1e-3, -2e-3, 0.0, 5e-4, 1e-4, -1e-4)):
        ms = _run(SensorParams(bias=bias), lambda k: L0 + v * k * DT, 10)
        ref = _run(SensorParams(), lambda k: L0 + v * k * DT, 10)
        for m, r in zip(ms[3:], ref[3:]):
            assert_allclose(m.L - r.L, np.broadcast_to(bias, (6,)), atol=1e-15)
            assert_allclose(m.Ldd, r.Ldd, atol=1e-6)


def test_noise_has_the_requested_statistics():
    """The length noise is zero-mean white with the requested standard deviation (20000 samples:
    sample std within 3 % and mean within 4 standard errors), and the second-difference noise has
    the variance 6 sigma^2 / dt^4 that three independent samples with weights (1, -2, 1) give."""
    sigma, n = 1e-6, 20000
    ms = _run(SensorParams(noise_std=sigma, seed=11), lambda k: L0, n)
    e = np.array([m.L for m in ms]) - L0
    assert abs(e.std() / sigma - 1) < 0.03
    assert abs(e.mean()) < 4 * sigma / math.sqrt(e.size)
    acc = np.array([m.Ldd for m in ms[5:]])
    assert abs(acc.std() / (math.sqrt(6) * sigma / DT**2) - 1) < 0.03
    # white: lag-1 autocorrelation of the length noise is ~0 (standard error 1/sqrt(n))
    c = np.mean(e[1:] * e[:-1]) / e.var()
    assert abs(c) < 4 / math.sqrt(e.size)


def test_seeded_noise_is_reproducible_and_seed_dependent():
    """The same seed gives identical measurements, also after reset(); another seed does not."""
    p = SensorParams(noise_std=1e-6, quantisation=1e-6, seed=5)
    a = [m.L for m in _run(p, lambda k: L0, 20)]
    b = [m.L for m in _run(p, lambda k: L0, 20)]
    c = [m.L for m in _run(SensorParams(noise_std=1e-6, quantisation=1e-6, seed=6), lambda k: L0, 20)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))
    s = LegSensor(p, DT)
    for _ in range(2):
        s.reset(L0, np.zeros(6), np.zeros(6))
        again = [s.measure(k * DT, L0, np.zeros(6), None).L for k in range(20)]
        assert all(np.array_equal(x, y) for x, y in zip(a, again))


def test_delay_shifts_the_measurement_by_whole_samples():
    """With delay_samples = d the measurement at sample k (length, rate and acceleration) is the
    undelayed one of sample k - d."""
    rng = np.random.default_rng(4)
    Ls = L0 + np.cumsum(rng.normal(0, 1e-4, size=(60, 6)), axis=0)
    d = 3
    ref = _run(SensorParams(), lambda k: Ls[k], 60)
    dl = _run(SensorParams(delay_samples=d), lambda k: Ls[k], 60)
    for k in range(d + 3, 60):
        assert_allclose(dl[k].L, ref[k - d].L, rtol=0, atol=0)
        assert_allclose(dl[k].Ldd, ref[k - d].Ldd, rtol=1e-12, atol=1e-9)
        assert_allclose(dl[k].Ld, ref[k - d].Ld, rtol=1e-12, atol=1e-12)


def test_filtered_acceleration_is_lfilter_of_the_raw_estimate():
    """With accel_filter_hz the acceleration is the raw second difference passed through
    scipy's lfilter with the same Butterworth, started at steady state on the initial
    acceleration; lengths and the rate estimate are those of the unfiltered sensor."""
    from hexkit.devices.filters import butterworth_coefficients

    t = np.arange(300) * DT
    Ls = L0 + 0.01 * np.sin(2 * math.pi * 0.5 * t)[:, None] * np.linspace(0.5, 1.0, 6)
    raw = _run(SensorParams(noise_std=1e-6, seed=2), lambda k: Ls[k], 300)
    filt = _run(SensorParams(noise_std=1e-6, seed=2, accel_filter_hz=40.0), lambda k: Ls[k], 300)
    b, a = butterworth_coefficients(40.0, 1 / DT)
    acc = np.array([m.Ldd for m in raw])
    ref, _ = lfilter(b, a, acc, axis=0, zi=lfilter_zi(b, a)[:, None] * np.zeros((1, 6)))
    assert_allclose(np.array([m.Ldd for m in filt]), ref, rtol=1e-10, atol=1e-9)
    assert all(np.array_equal(f.L, r.L) and np.array_equal(f.Ld, r.Ld) for f, r in zip(filt, raw))


def test_filtered_acceleration_noise_matches_its_impulse_response():
    """The noise left in the filtered acceleration has the standard deviation
    sigma / dt^2 sqrt(sum h_k^2), h the impulse response of the second difference (1, -2, 1)
    followed by the Butterworth (computed with scipy's lfilter), within 5 % over 20000 samples;
    at 40 Hz and 1 kHz that is over 50x below the unfiltered 2nd-difference noise."""
    from hexkit.devices.filters import butterworth_coefficients

    sigma, n = 1e-6, 20000
    b, a = butterworth_coefficients(40.0, 1 / DT)
    ms = _run(SensorParams(noise_std=sigma, seed=4, accel_filter_hz=40.0), lambda k: L0, n)
    acc = np.array([m.Ldd for m in ms[200:]])
    imp = np.zeros(2000)
    imp[0] = 1.0
    h = lfilter(b, a, np.convolve(imp, [1.0, -2.0, 1.0])[:2000])
    expected = sigma / DT**2 * math.sqrt(np.sum(h * h))
    assert abs(acc.std() / expected - 1) < 0.05
    assert expected < math.sqrt(6) * sigma / DT**2 / 50


def test_filter_cutoff_above_nyquist_is_rejected_at_the_sensor():
    """A cut-off valid at 1 kHz but above the Nyquist frequency of a 60 Hz loop raises
    ParameterError naming accel_filter_hz when the sensor is built."""
    p = SensorParams(accel_filter_hz=40.0)
    LegSensor(p, 1e-3)
    with pytest.raises(ParameterError, match="accel_filter_hz"):
        LegSensor(p, 1.0 / 60.0)


def test_imu_reads_gravity_and_centripetal_acceleration():
    """A noise-free IMU on a platform turned 30 deg about x reads R^T (0, 0, g); spinning at
    omega about z with the IMU at r = (1, 0, 0) m it adds the centripetal -omega^2 r; the gyro
    reads R^T omega; biases add as given."""
    g = 9.81
    imu = ImuParams(accel_noise_std=0.0, gyro_noise_std=0.0, accel_bias=(0.1, 0.0, 0.0), gyro_bias=0.01,
                    position=(1.0, 0.0, 0.0))
    s = LegSensor(SensorParams(imu=imu), DT, gravity=(0, 0, -g))
    s.reset(L0, np.zeros(6), np.zeros(6))
    c, sn = math.cos(math.pi / 6), math.sin(math.pi / 6)
    Rx = np.array([[1, 0, 0], [0, c, -sn], [0, sn, c]])
    m = s.measure(0.0, L0, np.zeros(6), None, platform=(Rx, np.zeros(3), np.zeros(3), np.zeros(3)))
    assert_allclose(m.imu.specific_force, Rx.T @ [0, 0, g] + [0.1, 0, 0], atol=1e-12)
    assert_allclose(m.imu.angular_rate, np.full(3, 0.01), atol=1e-15)
    w = 2.0
    m = s.measure(DT, L0, np.zeros(6), None, platform=(np.eye(3), np.array([0, 0, w]), np.zeros(3), np.zeros(3)))
    assert_allclose(m.imu.specific_force, [-w * w * 1.0 + 0.1, 0.0, g], atol=1e-12)
    assert_allclose(m.imu.angular_rate, [0.01, 0.01, w + 0.01], atol=1e-15)


def test_imu_noise_statistics_and_independence_from_length_noise():
    """IMU noise has the requested standard deviations (5000 samples, within 5 %), is
    reproducible, and adding the IMU leaves the seeded leg-length noise unchanged."""
    imu = ImuParams(accel_noise_std=0.02, gyro_noise_std=2e-3)
    p_imu = SensorParams(noise_std=1e-6, seed=9, imu=imu)
    p = SensorParams(noise_std=1e-6, seed=9)
    motion = (np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))

    def run(params):
        s = LegSensor(params, DT)
        s.reset(L0, np.zeros(6), np.zeros(6))
        return [s.measure(k * DT, L0, np.zeros(6), None, platform=motion) for k in range(5000)]

    a, b, plain = run(p_imu), run(p_imu), run(p)
    f = np.array([m.imu.specific_force for m in a]) - [0, 0, 9.81]
    w = np.array([m.imu.angular_rate for m in a])
    assert abs(f.std() / 0.02 - 1) < 0.05 and abs(w.std() / 2e-3 - 1) < 0.05
    assert all(np.array_equal(x.imu.specific_force, y.imu.specific_force) for x, y in zip(a, b))
    assert all(np.array_equal(x.L, y.L) for x, y in zip(a, plain))


def test_simulation_feeds_the_imu_the_platform_motion(hexapod):
    """In a closed-loop run the IMU reading (noise-free) equals the specific force computed from
    the plant's own acceleration at the sample, and the run is unchanged by having an IMU."""
    from hexkit.control import IndiController

    seen = []

    class Spy(IndiController):
        def step(self, measurement, reference):
            seen.append(measurement)
            return super().step(measurement, reference)

    imu = ImuParams(accel_noise_std=0.0, gyro_noise_std=0.0)
    sp = SensorParams(imu=imu)
    sim = Simulation(hexapod, Spy(hexapod, sensor=sp), Circle(), sensor=sp)
    r = sim.run(0.02)
    ref = Simulation(hexapod, IndiController(hexapod), Circle()).run(0.02)
    assert np.array_equal(r.L, ref.L) and np.array_equal(r.F, ref.F)
    m = seen[-1]
    pose = m.pose
    i = len(seen) - 1
    omega = r.platform_omega[i]
    assert_allclose(m.imu.angular_rate, pose.rotation.T @ omega, atol=1e-12)
    # specific force: at rest vertical component ~ +g; the circle's centripetal 0.79 m/s^2 is
    # small: check against the plant acceleration recomputed independently from the state.
    from hexkit.model.dynamics import ConstrainedDynamics
    from hexkit.model.kinematics import Twist

    plant = ConstrainedDynamics(hexapod, sim.plant.friction)
    # the acceleration at t_i is that of the force held up to t_i (the left limit), F[i - 1]
    acc = plant.accelerations(pose, Twist(r.platform_velocity[i], omega), r.F[i - 1])
    assert_allclose(m.imu.specific_force, pose.rotation.T @ (acc.linear - hexapod.model.gravity.linear), atol=1e-9)


@pytest.mark.parametrize("kwargs, field", [
    (dict(noise_std=float("nan")), "noise_std"),
    (dict(noise_std=-1e-6), "noise_std"),
    (dict(quantisation=float("inf")), "quantisation"),
    (dict(bias=float("nan")), "bias"),
    (dict(bias=(0.0, 1.0)), "bias"),
    (dict(delay_samples=-1), "delay_samples"),
    (dict(delay_samples=1.5), "delay_samples"),
    (dict(accel_filter_hz=-10.0), "accel_filter_hz"),
    (dict(accel_filter_hz=float("nan")), "accel_filter_hz"),
    (dict(imu="yes"), "imu"),
    (dict(acceleration="true", noise_std=1e-6), "acceleration"),
])
def test_bad_sensor_parameters_raise_naming_the_field(kwargs, field):
    """Invalid sensor parameters raise ParameterError whose field names the culprit."""
    with pytest.raises(ParameterError) as err:
        SensorParams(**kwargs)
    assert err.value.field == field


@pytest.mark.parametrize("kwargs, field", [
    (dict(accel_noise_std=float("nan")), "accel_noise_std"),
    (dict(gyro_noise_std=-1.0), "gyro_noise_std"),
    (dict(accel_bias=(1.0, 2.0)), "accel_bias"),
    (dict(position=(0.0, float("inf"), 0.0)), "position"),
])
def test_bad_imu_parameters_raise_naming_the_field(kwargs, field):
    """Invalid IMU parameters raise ParameterError whose field names the culprit."""
    with pytest.raises(ParameterError) as err:
        ImuParams(**kwargs)
    assert err.value.field == field


def test_unknown_acceleration_mode_lists_choices():
    """An unknown acceleration mode raises UnknownOptionError with the valid choices."""
    with pytest.raises(UnknownOptionError) as err:
        SensorParams(acceleration="magic")
    assert err.value.choices == ["difference", "true"]


def test_imu_needs_the_platform_motion():
    """A sensor with an IMU refuses a measurement without the platform motion (ParameterError
    naming imu) rather than inventing one."""
    s = LegSensor(SensorParams(imu=ImuParams()), DT)
    s.reset(L0, np.zeros(6), np.zeros(6))
    with pytest.raises(ParameterError, match="imu"):
        s.measure(0.0, L0, np.zeros(6), None)
