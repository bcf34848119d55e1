"""Serial arms (:mod:`hexkit.arms`): robots load from the installed example-robot-data, the
inertia mismatch is what it says, the RK4 plant is accurate, the INDI law and its tau_0
alignment are as documented, and INDI tracks a UR5 joint reference through a 30 % inertia
mismatch where computed torque does not."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from importlib import metadata

import numpy as np
import pinocchio as pin
import pytest

from hexkit.arms import (
    JointSines,
    SerialComputedTorqueController,
    SerialIndiController,
    add_payload,
    compare_mismatch,
    joint_sensor,
    load_serial_robot,
    rk4_step,
    scale_inertias,
    simulate_serial,
)
from hexkit.control import LoopGains
from hexkit.control.protocol import ReferenceSample
from hexkit.devices.sensors import Measurement, SensorParams
from hexkit.errors import ModelError, ParameterError, UnknownOptionError


@pytest.fixture(scope="module")
def ur5():
    return load_serial_robot("ur5")


def _mass_matrix(model, q):
    M = pin.crba(model, model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


def test_ur5_loads_from_the_installed_package(ur5):
    """"ur5" resolves to ur5_robot.urdf of the installed example-robot-data distribution; the
    model has 6 revolute joints and the link masses of the URDF file (parsed as XML)."""
    dist = metadata.distribution("example-robot-data")
    files = {str(dist.locate_file(f)) for f in dist.files if f.name == "ur5_robot.urdf"}
    assert str(ur5.urdf_path) in files
    assert ur5.model.nq == ur5.model.nv == 6
    masses = [float(m.get("value")) for m in ET.parse(ur5.urdf_path).getroot().iter("mass")]
    # The fixed base link (4.0 kg in ur_description) is lumped into the universe body.
    np.testing.assert_allclose(pin.computeTotalMass(ur5.model) + ur5.model.inertias[0].mass, sum(masses),
                               rtol=1e-12)


def test_robot_loading_errors(tmp_path):
    """Unknown names list the valid robots; a missing file and a model with non-Euclidean joint
    coordinates (Kinova's continuous joints, nq != nv) are ModelErrors."""
    with pytest.raises(UnknownOptionError, match="ur5"):
        load_serial_robot("ur6")
    with pytest.raises(ModelError, match="not found"):
        load_serial_robot(str(tmp_path / "nothing.urdf"))
    dist = metadata.distribution("example-robot-data")
    kinova = next(dist.locate_file(f) for f in dist.files if f.name == "kinova.urdf")
    with pytest.raises(ModelError, match="nq == nv"):
        load_serial_robot(str(kinova))


def test_scaling_all_inertias_scales_mass_matrix_and_gravity(ur5):
    """Scaling every body by 1.3 multiplies M(q) and the gravity torque by exactly 1.3 and leaves
    the original model untouched."""
    rng = np.random.default_rng(0)
    heavy = scale_inertias(ur5.model, 1.3)
    for _ in range(3):
        q = rng.uniform(-2, 2, 6)
        np.testing.assert_allclose(_mass_matrix(heavy, q), 1.3 * _mass_matrix(ur5.model, q), rtol=1e-12, atol=1e-12)
        g0 = pin.computeGeneralizedGravity(ur5.model, ur5.model.createData(), q)
        np.testing.assert_allclose(pin.computeGeneralizedGravity(heavy, heavy.createData(), q), 1.3 * g0,
                                   rtol=1e-12, atol=1e-12)
    assert ur5.model.inertias[2].mass == 8.393


def test_scaling_the_last_body_adds_its_jacobian_term(ur5):
    """Scaling only the last body by s changes M by (s - 1) J^T I J of that body (its local
    joint Jacobian and spatial inertia, the composite-inertia identity M = sum J_i^T I_i J_i)."""
    q = np.random.default_rng(1).uniform(-2, 2, 6)
    m, d = ur5.model, ur5.model.createData()
    pin.computeJointJacobians(m, d, q)
    J = pin.getJointJacobian(m, d, 6, pin.LOCAL)
    expected = _mass_matrix(m, q) + 0.5 * J.T @ m.inertias[6].matrix() @ J
    np.testing.assert_allclose(_mass_matrix(scale_inertias(m, 1.5, "last"), q), expected, rtol=1e-12, atol=1e-12)


def test_payload_adds_mass_at_the_offset(ur5):
    """A 5 kg payload raises the total mass by 5 kg and moves the last body's centre of mass
    towards the payload offset by the lever rule."""
    heavy = add_payload(ur5.model, 5.0, offset=(0.0, 0.0, 0.1))
    np.testing.assert_allclose(pin.computeTotalMass(heavy) - pin.computeTotalMass(ur5.model), 5.0, rtol=1e-12)
    Y0 = ur5.model.inertias[6]
    expected = (Y0.mass * Y0.lever + 5.0 * np.array([0.0, 0.0, 0.1])) / (Y0.mass + 5.0)
    np.testing.assert_allclose(heavy.inertias[6].lever, expected, rtol=1e-12, atol=1e-15)


def test_rk4_plant_matches_an_adaptive_reference(ur5):
    """1000 RK4 steps of 1 ms under a held torque agree with scipy's DOP853 (rtol 1e-12) on the
    same pin.aba dynamics to 1e-9 rad."""
    from scipy.integrate import solve_ivp

    m, d = ur5.model, ur5.model.createData()
    q0, v0 = np.array([0.1, -1.0, 1.2, -0.5, 0.3, 0.0]), np.array([0.5, -0.2, 0.3, 1.0, -1.0, 2.0])
    tau = np.array([1.0, 30.0, 10.0, 1.0, -1.0, 0.1])
    q, v = q0, v0
    for _ in range(1000):
        q, v = rk4_step(m, d, q, v, tau, 1e-3)
    sol = solve_ivp(lambda t, x: np.r_[x[6:], pin.aba(m, d, x[:6], x[6:], tau)], (0, 1.0), np.r_[q0, v0],
                    method="DOP853", rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(q, sol.y[:6, -1], atol=1e-9)
    np.testing.assert_allclose(v, sol.y[6:, -1], atol=1e-8)


@pytest.mark.parametrize("sensor, synchronised, weights", [
    (SensorParams(), True, (0.5, 0.5, 0.0)),
    (SensorParams(), False, (1.0, 0.0, 0.0)),
    (SensorParams(delay_samples=1), True, (0.0, 0.5, 0.5)),
])
def test_indi_law_and_torque_alignment(ur5, sensor, synchronised, weights):
    """Each step returns tau_0 + M_n(q) (nu - qdd_0) with M_n from a fresh crba at the measured q
    and tau_0 the documented mix of the commands 1, 2 and 3 samples back."""
    rng = np.random.default_rng(2)
    nominal = scale_inertias(ur5.model, 1.3)
    gains = LoopGains(bandwidth_hz=5.0, damping=0.8)
    ctl = SerialIndiController(nominal, gains, sensor, synchronised)
    start = rng.normal(size=6)
    ctl.reset(start)
    past = [start, start, start]  # newest first
    for k in range(4):
        meas = Measurement(k * 1e-3, rng.uniform(-1, 1, 6), rng.normal(size=6), rng.normal(size=6))
        ref = ReferenceSample(k * 1e-3, rng.uniform(-1, 1, 6), rng.normal(size=6), rng.normal(size=6), None)
        nu = ref.Ldd + gains.kp * (ref.L - meas.L) + gains.kd * (ref.Ld - meas.Ld)
        tau0 = sum(w * t for w, t in zip(weights, past))
        expected = tau0 + _mass_matrix(nominal, meas.L) @ (nu - meas.Ldd)
        got = ctl.step(meas, ref)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9)
        past = [got] + past[:2]


def test_computed_torque_law(ur5):
    """Computed torque returns M_n(q) nu + h_n(q, qd) (mass matrix and nonlinear effects
    evaluated separately)."""
    rng = np.random.default_rng(3)
    nominal = scale_inertias(ur5.model, 0.8)
    gains = LoopGains()
    ctl = SerialComputedTorqueController(nominal, gains)
    meas = Measurement(0.0, rng.uniform(-1, 1, 6), rng.normal(size=6), rng.normal(size=6))
    ref = ReferenceSample(0.0, rng.uniform(-1, 1, 6), rng.normal(size=6), rng.normal(size=6), None)
    nu = ref.Ldd + gains.kp * (ref.L - meas.L) + gains.kd * (ref.Ld - meas.Ld)
    h = pin.nonLinearEffects(nominal, nominal.createData(), meas.L, meas.Ld)
    np.testing.assert_allclose(ctl.step(meas, ref), _mass_matrix(nominal, meas.L) @ nu + h, rtol=1e-12, atol=1e-9)


def test_indi_tracks_ur5_through_30_percent_inertia_mismatch():
    """With every link's inertia 30 % too large in the controllers' model, INDI keeps the UR5
    joint error below 0.1 mrad over 2 s of per-joint sines while computed torque is over 20x
    worse; neither run diverges or exceeds the URDF torque limits."""
    r = compare_mismatch("ur5", 1.3, "all", duration=2.0)
    indi, ct = r["indi"], r["computed_torque"]
    assert not indi["diverged"] and not ct["diverged"]
    assert not indi["torque_limit_exceeded"] and not ct["torque_limit_exceeded"]
    assert indi["max_abs_joint_error_rad"] < 1e-4
    assert ct["max_abs_joint_error_rad"] > 20 * indi["max_abs_joint_error_rad"]


def test_indi_error_is_first_order_in_the_sample_time():
    """Under the 30 % mismatch the INDI error halves when the rate doubles (1 -> 2 kHz):
    the residual error is the sampling (time-scale separation) error, not the model error."""
    e1 = compare_mismatch("ur5", 1.3, duration=1.0, rate_hz=1000)["indi"]["max_abs_joint_error_rad"]
    e2 = compare_mismatch("ur5", 1.3, duration=1.0, rate_hz=2000)["indi"]["max_abs_joint_error_rad"]
    assert 1.7 < e1 / e2 < 2.3


def test_noisy_sensor_is_seeded(ur5):
    """Encoder noise is reproducible per seed and different across seeds."""
    ref = JointSines.default(ur5.model)

    def run(seed):
        s = SensorParams(noise_std=1e-6, seed=seed)
        return simulate_serial(ur5.model, SerialIndiController(ur5.model, sensor=s), ref, 0.1, sensor=s).q

    a, b, c = run(1), run(1), run(2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_arm_sensor_is_the_leg_sensor_on_n_channels():
    """joint_sensor gives the hexapod's LegSensor on 7 channels: with a seeded noise the
    measured values are q + bias + N(0, s) from that seed, and the second difference of three
    exact quadratic samples returns their acceleration (to 1e-6 after division by dt^2)."""
    from hexkit.devices.sensors import LegSensor

    dt, n = 1e-3, 7
    sensor = joint_sensor(SensorParams(noise_std=1e-5, bias=0.01, seed=5), dt, n)
    assert isinstance(sensor, LegSensor)
    q0 = np.linspace(-1.0, 1.0, n)
    sensor.reset(q0, np.zeros(n), np.zeros(n))
    got = sensor.measure(0.0, q0, np.zeros(n), None).L
    rng = np.random.default_rng(5)
    for _ in range(2):  # the two history samples before t = 0 drew first
        rng.normal(0.0, 1e-5, n)
    np.testing.assert_allclose(got, q0 + 0.01 + rng.normal(0.0, 1e-5, n), rtol=0, atol=1e-15)
    exact = joint_sensor(SensorParams(), dt, n)
    acc = np.arange(1.0, n + 1.0)
    exact.reset(q0, np.zeros(n), acc)
    m = exact.measure(0.0, q0, np.zeros(n), None)
    np.testing.assert_allclose(m.Ldd, acc, rtol=0, atol=1e-6)
    with pytest.raises(ParameterError, match="bias"):
        joint_sensor(SensorParams(bias=(0.0,) * 6), dt, n)


@pytest.mark.parametrize("call, field", [
    (lambda m: scale_inertias(m, float("nan")), "inertia_scale"),
    (lambda m: scale_inertias(m, 1.3, [0]), "joints"),
    (lambda m: JointSines((0.0, 0.0), (0.1,), (1.0, 1.0)), "amplitude"),
    (lambda m: simulate_serial(m, SerialComputedTorqueController(m), JointSines.default(m), 0.0), "duration"),
    (lambda m: simulate_serial(m, SerialComputedTorqueController(m), JointSines((0.0,), (0.1,), (1.0,)), 0.1),
     "reference"),
])
def test_bad_input_is_a_parameter_error(ur5, call, field):
    """Invalid scales, joint ids, reference shapes and durations raise ParameterError naming the field."""
    with pytest.raises(ParameterError, match=field):
        call(ur5.model)
