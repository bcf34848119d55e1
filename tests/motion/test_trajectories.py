"""Reference trajectories: analytic derivatives, leg-space images, CSV input, stroke checks."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import hexkit as hk
from hexkit.model.rotations import rotation_to_euler
from hexkit.motion.trajectories import (
    Circle,
    FadeIn,
    FilteredStep,
    PoseSeries,
    Sine,
    leg_reference,
    platform_reference,
    sample_leg_reference,
)

TRAJECTORIES = [
    Circle(),
    Sine("yaw", 0.2, 0.7, 0.3),
    Sine("pitch", 0.1, 1.3),
    FilteredStep("roll", 0.05, 0.1, 2.0),
]


@pytest.mark.parametrize("traj", TRAJECTORIES, ids=lambda t: repr(t)[:30])
def test_leg_rates_match_finite_differences(hexapod, traj):
    """L_dot_d and L_ddot_d (analytic: H^T x_dot, H^T x_ddot + U) equal central differences of
    the IK lengths along the reference (independent of the Euler-rate and U formulas)."""
    h = 1e-5
    for t in (0.15, 0.4, 1.1):
        L_m, _, _, _ = leg_reference(hexapod, traj, t - h)
        L_0, Ld, Ldd, _ = leg_reference(hexapod, traj, t)
        L_p, _, _, _ = leg_reference(hexapod, traj, t + h)
        assert_allclose(Ld, (L_p - L_m) / (2 * h), atol=1e-8)
        assert_allclose(Ldd, (L_p - 2 * L_0 + L_m) / h**2, atol=2e-4)


def test_angular_velocity_matches_rotation_derivative(hexapod):
    """omega from the z-y-x Euler kinematics equals vee(R_dot R^T) by finite differences."""
    traj = Sine("roll", 0.1, 0.9)
    traj2 = PoseSeries(np.linspace(0, 2, 41), np.column_stack([np.zeros((41, 3)), 0.1 * np.sin(np.linspace(0, 2, 41)[:, None] * [1.0, 2.0, 3.0])]))
    for tr in (traj, traj2):
        t, h = 0.7, 1e-6
        Rm = platform_reference(hexapod, tr, t - h)[0].rotation
        Rp = platform_reference(hexapod, tr, t + h)[0].rotation
        _, twist, acc = platform_reference(hexapod, tr, t)
        W = (Rp - Rm) / (2 * h) @ platform_reference(hexapod, tr, t)[0].rotation.T
        assert_allclose([W[2, 1], W[0, 2], W[1, 0]], twist.omega, atol=1e-8)
        wm = platform_reference(hexapod, tr, t - h)[1].omega
        wp = platform_reference(hexapod, tr, t + h)[1].omega
        assert_allclose(acc[3:], (wp - wm) / (2 * h), atol=1e-6)


def test_circle_matches_paper_geometry(hexapod):
    """The paper circle: the platform origin stays at neutral height at 0.5 m from the
    neutral position, with period 5 s."""
    g = hexapod.geometry
    for t in np.linspace(0, 5, 11):
        pose = platform_reference(hexapod, Circle(), t)[0]
        d = pose.position - g.neutral_position
        assert abs(d[2]) < 1e-15
        assert_allclose(np.hypot(d[0], d[1]), 0.5, rtol=1e-12)
    p0 = platform_reference(hexapod, Circle(), 0.0)[0].position
    p5 = platform_reference(hexapod, Circle(), 5.0)[0].position
    assert_allclose(p0, p5, atol=1e-12)


def test_reference_outside_stroke_is_rejected_naming_time_and_leg(hexapod):
    """A reference that leaves the stroke fails before the run with time, leg and length."""
    traj = Sine("z", 0.8, 0.5)  # 0.8 m heave: beyond the 1.15 m stroke's half
    with pytest.raises(hk.StrokeError, match=r"leg \d length .* outside the actuator stroke .* at t = "):
        sample_leg_reference(hexapod, traj, np.arange(0, 2, 0.01))


def test_csv_reference_roundtrip_and_srs_frame(hexapod, tmp_path):
    """A CSV pose series reproduces its samples; the SRS z-down option flips y, z, pitch, yaw."""
    t = np.linspace(0, 1, 21)
    offs = np.column_stack([0.1 * np.sin(t), 0.05 * t, 0.02 * t**2, 0.01 * t, 0.02 * np.cos(t), -0.03 * t])
    path = tmp_path / "ref.csv"
    np.savetxt(path, np.column_stack([t, offs]), delimiter=",", header="t,x,y,z,roll,pitch,yaw", comments="")
    series = PoseSeries.from_csv(path)
    for k in (0, 7, 20):
        assert_allclose(series.offset(t[k])[0], offs[k], atol=1e-12)
    srs = PoseSeries.from_csv(path, srs_frame=True)
    assert_allclose(srs.offset(t[7])[0], offs[7] * [1, -1, -1, 1, -1, -1], atol=1e-12)
    # the pose built from an SRS-frame yaw of +psi is a z-up yaw of -psi
    pose = platform_reference(hexapod, srs, t[20])[0]
    assert_allclose(rotation_to_euler(pose.rotation)[2], 0.03 * t[20], atol=1e-12)


@pytest.mark.parametrize("content, match", [
    ("t,x,y,z,roll,pitch\n0,0,0,0,0,0\n", "missing column"),
    ("t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n1,0,0,0,0,0,a\n", "not a number"),
    ("t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n0,0,0,0,0,0,0\n0.2,0,0,0,0,0,0\n0.3,0,0,0,0,0,0\n", "increase strictly"),
    ("t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n", "at least 4 samples"),
])
def test_bad_csv_gives_clear_error(tmp_path, content, match):
    """Malformed reference files raise a HexkitError saying what is wrong."""
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(hk.HexkitError, match=match):
        PoseSeries.from_csv(path)


def test_bad_trajectory_parameters():
    """Non-finite or invalid trajectory parameters raise ParameterError naming the field."""
    with pytest.raises(hk.ParameterError, match="period"):
        Circle(period=0.0)
    with pytest.raises(hk.ParameterError, match="amplitude"):
        Sine("x", float("nan"))
    with pytest.raises(hk.ParameterError, match="dof"):
        Sine("surge")


@pytest.mark.parametrize("traj", [
    Circle(), Sine("roll", 0.05, 0.7, 0.3), FilteredStep("z", 0.1, 0.4, 1.5),
    FadeIn(Circle(), 2.0), FadeIn(Sine("x", 0.1, 0.5), 0.5),
], ids=["circle", "sine", "filtered-step", "fade-in-circle", "fade-in-sine"])
def test_vectorised_offsets_equal_the_per_sample_ones(traj):
    """Each trajectory's ``offsets(t)`` (what a run's reference uses) against its scalar
    ``offset(t)`` sample by sample (written separately, with math instead of numpy), over times
    that cross a step, a fade-in's end and t < 0."""
    from hexkit.motion.trajectories import sample_offsets

    t = np.linspace(-0.3, 3.0, 331)
    P, V, A = sample_offsets(traj, t)
    for k in range(t.size):
        p, v, a = traj.offset(float(t[k]))
        np.testing.assert_allclose(P[k], p, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(V[k], v, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(A[k], a, rtol=1e-13, atol=1e-14)


def test_pose_series_offsets_hold_outside_the_span():
    t = np.linspace(0.0, 1.0, 11)
    traj = PoseSeries(t, np.column_stack([np.sin(t)] * 6))
    from hexkit.motion.trajectories import sample_offsets

    tq = np.array([-0.5, 0.25, 0.5, 1.5])
    P, V, A = sample_offsets(traj, tq)
    for k in range(tq.size):
        p, v, a = traj.offset(float(tq[k]))
        np.testing.assert_allclose([P[k], V[k], A[k]], [p, v, a], rtol=1e-14, atol=1e-15)
    assert not V[0].any() and not A[-1].any()  # held constant outside [t0, t1]
