"""The compiled plant kernels against independent routes (Pinocchio, numpy)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.testing import assert_allclose

import hexkit as hk
from hexkit._kernel.tree import joint_forces, platform_rates, quaternion_xyzw, rotation


def test_quaternion_conversions_match_pinocchio():
    """Matrix <-> xyzw quaternion in the kernels equals Pinocchio's on random rotations,
    including those near 180 deg about each axis (every branch of Shepperd's method)."""
    rng = np.random.default_rng(0)
    rotations = [pin.exp3(rng.normal(size=3)) for _ in range(50)]
    rotations += [pin.exp3(np.pi * 0.999 * e) for e in np.eye(3)]
    for R in rotations:
        q = np.zeros(4)
        quaternion_xyzw(R, q, 0)
        ref = pin.Quaternion(R).coeffs()
        assert_allclose(q * np.sign(q @ ref), ref, atol=1e-12)
        x = np.zeros(13)
        x[3:7] = 3.0 * q  # not normalised on purpose
        R2 = np.empty((3, 3))
        rotation(x, R2)
        assert_allclose(R2, R, atol=1e-12)


def test_joint_forces_match_the_friction_law():
    """tau = F on the prismatic joints minus c_v qd + c_c tanh(qd / v_s), computed by hand."""
    h = hk.load()
    f = hk.FrictionParams()
    lay = h.kernel_layout
    rng = np.random.default_rng(1)
    v = rng.normal(size=h.nv) * 0.01
    F = rng.uniform(0, 1e4, 6)
    tau = np.empty(h.nv)
    joint_forces(v, F, lay.act_v, lay.gimbal_v, np.array([f.prismatic_viscous, f.prismatic_coulomb, f.gimbal_viscous,
                                                          f.gimbal_coulomb, f.smoothing_velocity]), tau)
    ia, ig = h.act_idx_v, lay.gimbal_v
    assert_allclose(tau[ia], F - f.prismatic_viscous * v[ia] - f.prismatic_coulomb * np.tanh(v[ia] / f.smoothing_velocity))
    assert_allclose(tau[ig], -f.gimbal_viscous * v[ig] - f.gimbal_coulomb * np.tanh(v[ig] / f.smoothing_velocity))
    others = np.setdiff1d(np.arange(h.nv), np.concatenate([ia, ig]))
    assert np.all(tau[others] == 0)


def test_platform_rates_is_the_classical_acceleration():
    """platform_rates maps Pinocchio's LOCAL spatial acceleration to the base-frame classical
    acceleration R (dv + w x v), checked with numpy on a random state."""
    rng = np.random.default_rng(2)
    R = pin.exp3(rng.normal(size=3))
    x = np.concatenate([rng.normal(size=3), pin.Quaternion(R).coeffs(), rng.normal(size=6)])
    ddq = rng.normal(size=24)
    out = np.empty(13)
    platform_rates(x, ddq, 18, out)
    vl, wl = R.T @ x[7:10], R.T @ x[10:13]
    assert_allclose(out[7:10], R @ (ddq[18:21] + np.cross(wl, vl)), atol=1e-12)
    assert_allclose(out[10:13], R @ ddq[21:24], atol=1e-12)
    assert_allclose(out[:3], x[7:10])


def test_spd_solve_matches_numpy_and_refuses_indefinite():
    """The Cholesky solve equals numpy.linalg.solve on random SPD systems and reports failure
    (without writing) on an indefinite or NaN matrix."""
    from hexkit._kernel.tree import spd_solve

    rng = np.random.default_rng(4)
    for _ in range(20):
        A = rng.normal(size=(6, 6))
        A = A @ A.T + 1e-3 * np.eye(6)
        b = rng.normal(size=6)
        x = np.empty(6)
        assert spd_solve(A, b, x)
        assert_allclose(x, np.linalg.solve(A, b), rtol=1e-9, atol=1e-12)
    x = np.full(6, 7.0)
    assert not spd_solve(np.diag([1.0, 1, 1, -1, 1, 1]), np.ones(6), x)
    assert not spd_solve(np.full((6, 6), np.nan), np.ones(6), x)
    assert np.all(x == 7.0)


def test_rotated_free_flyer_placement_closes(tmp_path):
    """A URDF whose floating joint carries a 60 deg yaw (platform joints rotated back, so the
    mechanism is the SRS) loads, and the kernel's configuration closes every loop and maps back
    to the same pose: the general (non-identity) free-flyer branch."""
    import re

    text = hk.generate_urdf()
    yaw = np.pi / 3
    text, n = re.subn(r'(<joint name="platform_free" type="floating">.*?<origin xyz="[^"]+") rpy="0 0 0"',
                      lambda m: f'{m.group(1)} rpy="0 0 {yaw!r}"', text)
    assert n == 1
    c, s = np.cos(-yaw), np.sin(-yaw)

    def rotate(m):
        x, y, z = (float(v) for v in m.group(2).split())
        return f'{m.group(1)}<origin xyz="{float(c * x - s * y)!r} {float(s * x + c * y)!r} {z!r}" rpy="0 0 0"/>'

    text = re.sub(r'(<joint name="platform_sph\d_fixed" type="fixed"><parent link="platform"/>'
                  r'<child link="platform_sph\d"/>)<origin xyz="([^"]+)" rpy="0 0 0"/>', rotate, text)
    path = tmp_path / "rotated.urdf"
    path.write_text(text)
    h = hk.load(path)
    assert not np.allclose(h.T_world_ffjoint.rotation, np.eye(3))
    data = h.create_data()
    rng = np.random.default_rng(5)
    for off in rng.uniform(-1, 1, (20, 6)) * [0.2, 0.2, 0.1, 0.1, 0.1, 0.1]:
        pose = hk.model.pose_from_offset(h, off)
        q, v = hk.model.configuration(h, pose, hk.Twist(rng.normal(size=3) * 0.2, rng.normal(size=3) * 0.2))
        assert h.closure_residuals(data, q).max() < 1e-10
        assert np.abs(h.constraint_jacobian(data, q) @ v).max() < 1e-10
        back = hk.model.kinematics.pose_from_configuration(h, q)
        assert_allclose(back.position, pose.position, atol=1e-12)
        assert_allclose(back.rotation, pose.rotation, atol=1e-12)
