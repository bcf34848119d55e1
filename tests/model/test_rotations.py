"""The rotation convention (hexkit.model.rotations) and the one skew helper: the scalar and batched
routes give the same numbers, and both agree with an independent construction (Pinocchio's
axis-angle exponential and matrixToRpy, numpy's cross product, finite differences)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.testing import assert_allclose

from hexkit._kernel.fastmath import skew
from hexkit.model.rotations import euler_angular_motion, euler_to_rotation, rotation_to_euler
from hexkit.motion.trajectories import FadeIn, Sine, leg_reference, sample_leg_reference


def _angles(n, seed):
    rng = np.random.default_rng(seed)
    a = rng.uniform(-np.pi, np.pi, (n, 3))
    a[:, 1] = rng.uniform(-1.5, 1.5, n)  # away from the pitch = +-pi/2 lock
    return a


def _exp3_product(r, p, y):
    # Rz(y) Ry(p) Rx(r) from Pinocchio's exponential map, a route independent of the trigonometric formula.
    return pin.exp3(np.array([0.0, 0.0, y])) @ pin.exp3(np.array([0.0, p, 0.0])) @ pin.exp3(np.array([r, 0.0, 0.0]))


def test_euler_to_rotation_scalar_and_batched_agree_with_exp3_product():
    """One rotation (float angles, math path) and a stack (array angles, numpy path) give the
    same matrices to 1e-15, both equal to Rz(y) Ry(p) Rx(r) built from pin.exp3 to 1e-15."""
    a = _angles(200, 1)
    batched = euler_to_rotation(a[:, 0], a[:, 1], a[:, 2])
    assert batched.shape == (200, 3, 3)
    for k, (r, p, y) in enumerate(a):
        one = euler_to_rotation(float(r), float(p), float(y))
        assert_allclose(one, batched[k], rtol=0, atol=1e-15)
        assert_allclose(one, _exp3_product(r, p, y), rtol=0, atol=1e-15)


def test_rotation_to_euler_matches_pinocchio_and_inverts():
    """rotation_to_euler returns Pinocchio's matrixToRpy (to 1e-14) for rotations with
    |pitch| < 1.5 rad, one by one and as a stack, and recovers the angles it was built from."""
    a = _angles(200, 2)
    R = euler_to_rotation(a[:, 0], a[:, 1], a[:, 2])
    batched = rotation_to_euler(R)
    assert_allclose(batched, a, rtol=0, atol=1e-14)
    for k in range(len(a)):
        assert_allclose(rotation_to_euler(R[k]), batched[k], rtol=0, atol=0)
        assert_allclose(rotation_to_euler(R[k]), pin.rpy.matrixToRpy(R[k]), rtol=0, atol=1e-14)


def test_rotation_to_euler_at_gimbal_lock_rebuilds_the_matrix():
    """At pitch = +-pi/2 (roll and yaw not separable) the angles returned rebuild R to 1e-15
    and have yaw = 0."""
    for p in (np.pi / 2, -np.pi / 2):
        R = _exp3_product(0.3, p, -0.7)
        rpy = rotation_to_euler(R)
        assert rpy[2] == 0.0
        assert_allclose(euler_to_rotation(*rpy), R, rtol=0, atol=1e-15)


def test_euler_angular_motion_matches_rotation_derivatives():
    """omega and alpha of euler_angular_motion equal vee(R_dot R^T) and its time derivative by
    central differences of euler_to_rotation along angles(t) = a0 + w t + b t^2 / 2, and the
    batched call equals the per-sample calls."""
    rng = np.random.default_rng(3)
    a0, w, b = rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)

    def angles(t):
        return a0 + w * t + 0.5 * b * t * t

    def vee_omega(t, h=1e-6):
        W = (euler_to_rotation(*angles(t + h)) - euler_to_rotation(*angles(t - h))) / (2 * h) @ euler_to_rotation(*angles(t)).T
        return np.array([W[2, 1], W[0, 2], W[1, 0]])

    ts = np.array([0.0, 0.4, 1.3])
    om, al = euler_angular_motion(angles(ts[:, None]), w + b * ts[:, None], np.tile(b, (3, 1)))
    for k, t in enumerate(ts):
        o, a = euler_angular_motion(angles(t), w + b * t, b)
        assert_allclose(o, om[k], rtol=0, atol=1e-15)
        assert_allclose(a, al[k], rtol=0, atol=1e-15)
        assert_allclose(o, vee_omega(t), rtol=0, atol=1e-9)
        h = 1e-4
        assert_allclose(a, (vee_omega(t + h) - vee_omega(t - h)) / (2 * h), rtol=0, atol=1e-6)


def test_skew_scalar_and_batched_are_the_cross_product():
    """skew(w) @ r = w x r (numpy's cross) for one vector and for a (4, 5, 3) stack, and the
    batched matrices equal the one-vector ones exactly."""
    rng = np.random.default_rng(4)
    w, r = rng.normal(size=(4, 5, 3)), rng.normal(size=(4, 5, 3))
    S = skew(w)
    assert S.shape == (4, 5, 3, 3)
    assert_allclose(np.einsum("...ij,...j->...i", S, r), np.cross(w, r), rtol=0, atol=1e-15)
    assert_allclose(skew(w[1, 2]), S[1, 2], rtol=0, atol=0)


def test_sampled_leg_reference_equals_the_per_sample_route(hexapod):
    """The batched leg reference of a run (sample_leg_reference: batched rotations, Euler rates
    and IK) equals leg_reference at each sample (scalar rotation, IK, H and U) to 1e-13."""
    traj = FadeIn(Sine("yaw", 0.2, 0.7, 0.3), 0.5)
    t = np.linspace(0.0, 2.0, 41)
    ref = sample_leg_reference(hexapod, traj, t)
    for k, tk in enumerate(t):
        L, Ld, Ldd, pose = leg_reference(hexapod, traj, float(tk))
        assert_allclose(ref.L[k], L, rtol=0, atol=1e-14)
        assert_allclose(ref.Ld[k], Ld, rtol=0, atol=1e-14)
        assert_allclose(ref.Ldd[k], Ldd, rtol=0, atol=1e-13)
        assert_allclose(ref.rotation[k], pose.rotation, rtol=0, atol=1e-15)
