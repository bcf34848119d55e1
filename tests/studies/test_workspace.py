"""Tests of hexkit.studies.workspace (workspace sampling, batched G, conditioning maps), hexkit.studies.robustness
(INDI margins and mass-scale bounds), hexkit.studies.margin_study (prediction vs simulation) and
hexkit.arms (example-robot-data arms)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

import hexkit as hk
from hexkit.arms import ROBOTS, load_robot, robots_dir, serial_conditioning
from hexkit.choices import DOFS
from hexkit.control.protocol import LoopGains
from hexkit.model.batch import batch_kinematics, cartesian_mass_batch, effectiveness_batch
from hexkit.model.kinematics import inverse_kinematics, leg_jacobian, pose_from_offset
from hexkit.model.newton_euler import MassProperties
from hexkit.model.rotations import euler_to_rotation, rotation_to_euler
from hexkit.studies.margin_study import predict_bounds, simulate_margin
from hexkit.studies.robustness import NOMINALS, Nominal, inner_radius, margin_map, stable_lambda_interval
from hexkit.studies.workspace import (
    WorkspaceError,
    conditioning_map,
    grid_offsets,
    random_offsets,
    reach_limits,
    sample_workspace,
)

# Offsets [x, y, z, roll, pitch, yaw] in [m, rad]: mostly inside the stroke, some outside.
RANGES = dict(x=(-0.4, 0.4), y=(-0.4, 0.4), z=(-0.3, 0.3), roll=(-0.2, 0.2), pitch=(-0.2, 0.2), yaw=(-0.3, 0.3))


def _reachable_offsets(hexapod, n, seed):
    ws = sample_workspace(hexapod, random_offsets(4 * n, RANGES, seed))
    return ws.offsets[ws.reachable][:n]


def _rel(A, B):
    return float(np.linalg.norm(A - B) / np.linalg.norm(B))


@pytest.fixture(scope="module")
def mp(hexapod):
    return MassProperties.from_model(hexapod)


# --- batched kinematics and G -----------------------------------------------------------------

def test_batch_kinematics_matches_scalar_ik(hexapod):
    """batch_kinematics gives the lengths, unit vectors and H of inverse_kinematics /
    leg_jacobian pose by pose, to 1e-13."""
    offsets = _reachable_offsets(hexapod, 50, 1)
    kin = batch_kinematics(hexapod, offsets)
    for i, off in enumerate(offsets):
        legs = inverse_kinematics(hexapod, pose_from_offset(hexapod, off))
        assert_allclose(kin.lengths[i], legs.lengths, rtol=0, atol=1e-13)
        assert_allclose(kin.units[i], legs.units, rtol=0, atol=1e-13)
        assert_allclose(kin.H[i], leg_jacobian(legs), rtol=0, atol=1e-13)


def test_batched_G_equals_closed_form_without_axial_inertia(hexapod, mp):
    """The batched G (legs as point-mass + transverse inertia at the upper gimbal, DESIGN.md
    3 (c)) equals the full Newton-Euler closed form (hexkit.model.effectiveness_closed_form) when the
    legs' axial inertia is zero, the one term it neglects: 1e-11 relative at 40 poses."""
    mp0 = dataclasses.replace(mp, cylinder_axial_inertia=0.0, piston_axial_inertia=0.0)
    offsets = _reachable_offsets(hexapod, 40, 2)
    kin = batch_kinematics(hexapod, offsets)
    G = effectiveness_batch(kin, sum(cartesian_mass_batch(kin, mp0)))
    for i, off in enumerate(offsets):
        G_cf = hk.model.effectiveness_closed_form(hexapod, mp0, pose_from_offset(hexapod, off))
        assert _rel(G[i], G_cf) < 1e-11


def test_batched_G_matches_pinocchio(hexapod, mp):
    """Against Pinocchio's constrained model (hexkit.effectiveness_pinocchio): 1e-12 relative at
    neutral (the leg spin vanishes there), and within 1e-4 relative elsewhere, the size of the
    neglected axial-inertia term (measured: about 2e-6 over these ranges)."""
    plant = hk.model.ConstrainedDynamics(hexapod)
    offsets = np.vstack([np.zeros(6), _reachable_offsets(hexapod, 40, 3)])
    kin = batch_kinematics(hexapod, offsets)
    G = effectiveness_batch(kin, sum(cartesian_mass_batch(kin, mp)))
    errs = [_rel(G[i], hk.effectiveness_pinocchio(plant, pose_from_offset(hexapod, o))) for i, o in enumerate(offsets)]
    assert errs[0] < 1e-12
    assert max(errs) < 1e-4


def test_platform_only_batch_equals_core(hexapod, mp):
    """The batched platform-only G_s equals hexkit.model.effectiveness_platform_only to 1e-12 relative."""
    offsets = _reachable_offsets(hexapod, 30, 4)
    kin = batch_kinematics(hexapod, offsets)
    Gs = effectiveness_batch(kin, cartesian_mass_batch(kin, mp)[0])
    for i, off in enumerate(offsets):
        assert _rel(Gs[i], hk.model.effectiveness_platform_only(hexapod, mp, pose_from_offset(hexapod, off))) < 1e-12


def test_one_pose_routes_equal_the_batch_and_an_explicit_formula(hexapod, mp):
    """The one-pose platform mass and G (effectiveness.platform_mass_matrix,
    effectiveness_platform_only, which delegate to the batched code) equal the batch rows to
    1e-15 relative, and match an independent construction: M_p = J^T diag(m, m, m, I_world) J
    with J the CoG velocity map [I, -[R c_p]x; 0, I], and G = H^T inv(M_p) H (explicit inverse)
    to 1e-13 relative."""
    from hexkit.model.effectiveness import platform_mass_matrix

    offsets = _reachable_offsets(hexapod, 20, 7)
    kin = batch_kinematics(hexapod, offsets)
    Mp_batch = cartesian_mass_batch(kin, mp)[0]
    Gs_batch = effectiveness_batch(kin, Mp_batch)
    for i, off in enumerate(offsets):
        pose = pose_from_offset(hexapod, off)
        Mp = platform_mass_matrix(mp, pose)
        assert _rel(Mp, Mp_batch[i]) < 1e-15
        G = hk.model.effectiveness_platform_only(hexapod, mp, pose)
        assert _rel(G, Gs_batch[i]) < 1e-15
        R = pose.rotation
        c = R @ mp.platform_cog
        J = np.eye(6)
        J[:3, 3:] = -np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])  # v_cog = v - c x w
        D = np.zeros((6, 6))
        D[:3, :3], D[3:, 3:] = mp.platform_mass * np.eye(3), R @ mp.platform_inertia @ R.T
        assert _rel(Mp, J.T @ D @ J) < 1e-14
        H = leg_jacobian(inverse_kinematics(hexapod, pose))
        assert _rel(G, H.T @ np.linalg.inv(J.T @ D @ J) @ H) < 1e-13


def test_cond_at_neutral_matches_core_model(hexapod):
    """cond(G) at neutral from the conditioning map equals hexkit.conditioning of the Pinocchio G
    (1e-10 relative) and is 8.05 to its printed digits (core model tests: 8.0 +- 0.1, 8.05)."""
    cm = conditioning_map(hexapod, sample_workspace(hexapod, np.zeros((1, 6))))
    ref = hk.conditioning(hk.effectiveness_pinocchio(hk.model.ConstrainedDynamics(hexapod), pose_from_offset(hexapod, np.zeros(6))))
    assert_allclose(cm.cond[0], ref.cond, rtol=1e-10)
    assert_allclose(cm.singular_values[0], ref.singular_values, rtol=1e-10)
    assert round(float(cm.cond[0]), 2) == 8.05


# --- workspace sampling -----------------------------------------------------------------------

def test_sample_workspace_flags_exactly_the_stroke_errors(hexapod):
    """A pose is flagged unreachable iff inverse_kinematics(check_stroke=True) raises StrokeError;
    every pose is kept (300 random poses over ranges wider than the workspace)."""
    wide = {d: (2.5 * a, 2.5 * b) for d, (a, b) in RANGES.items()}
    offsets = random_offsets(300, wide, 5)
    ws = sample_workspace(hexapod, offsets)
    assert len(ws.reachable) == 300 and 0 < ws.reachable.sum() < 300
    for off, ok in zip(offsets, ws.reachable):
        try:
            inverse_kinematics(hexapod, pose_from_offset(hexapod, off), check_stroke=True)
            raised = False
        except hk.StrokeError:
            raised = True
        assert ok != raised


def test_reach_limits_lie_on_the_stroke_boundary(hexapod):
    """Along each DOF from neutral, 1e-6 inside the reported limit the scalar IK accepts the pose
    and 1e-6 beyond it raises StrokeError."""
    for name, (lo, hi) in reach_limits(hexapod).items():
        assert lo < 0 < hi
        for lim in (lo, hi):
            off = np.zeros(6)
            off[DOFS.index(name)] = lim - np.sign(lim) * 1e-6
            inverse_kinematics(hexapod, pose_from_offset(hexapod, off), check_stroke=True)
            off[DOFS.index(name)] = lim + np.sign(lim) * 1e-6
            with pytest.raises(hk.StrokeError):
                inverse_kinematics(hexapod, pose_from_offset(hexapod, off), check_stroke=True)


def test_grid_offsets_layout():
    """A 2-D grid varies its first axis slowest, holds the fixed DOFs, and has the point count."""
    off, shape = grid_offsets({"x": (-1.0, 1.0, 3), "yaw": (0.0, 0.2, 2)}, {"z": 0.1})
    assert shape == (3, 2) and off.shape == (6, 6)
    assert_allclose(off[:, 0], [-1, -1, 0, 0, 1, 1])
    assert_allclose(off[:, 5], [0, 0.2] * 3)
    assert_allclose(off[:, 2], 0.1)
    assert_allclose(off[:, [1, 3, 4]], 0)


@pytest.mark.parametrize("axes, fixed, match", [
    ({"x": (0.2, 0.2, 5)}, None, "empty or inverted"),
    ({"x": (0.3, -0.3, 5)}, None, "empty or inverted"),
    ({"x": (-0.1, 0.1, 0)}, None, "at least 2 points"),
    ({"x": (-0.1, 0.1, 1)}, None, "at least 2 points"),
    ({"x": (-0.1, 0.1, 3)}, {"x": 0.0}, "both a grid axis"),
    ({}, None, "at least one DOF"),
])
def test_grid_offsets_rejects_bad_ranges(axes, fixed, match):
    """Empty, inverted and too-small grids raise ParameterError saying what is wrong."""
    with pytest.raises(hk.ParameterError, match=match):
        grid_offsets(axes, fixed)


def test_unknown_dof_lists_valid_names():
    """An unknown DOF name raises UnknownOptionError listing the six valid names."""
    with pytest.raises(hk.errors.UnknownOptionError, match="pitch, roll, x, y, yaw, z"):
        grid_offsets({"surge": (-0.1, 0.1, 3)})


def test_random_offsets_are_seeded_and_in_range():
    """Same seed, same poses; each DOF uniform within its range; DOFs not given stay 0."""
    a, b = random_offsets(500, {"x": (-0.1, 0.2), "yaw": (0.0, 0.3)}, 7), random_offsets(500, {"x": (-0.1, 0.2), "yaw": (0.0, 0.3)}, 7)
    assert_allclose(a, b, rtol=0, atol=0)
    assert a[:, 0].min() >= -0.1 and a[:, 0].max() <= 0.2 and a[:, 5].min() >= 0 and a[:, 5].max() <= 0.3
    assert_allclose(a[:, 1:5], 0)
    with pytest.raises(hk.ParameterError):
        random_offsets(0, {"x": (-0.1, 0.1)})


def test_pose_set_outside_workspace_raises(hexapod):
    """A pose set entirely outside the stroke raises WorkspaceError (a HexkitError) with the count."""
    off, _ = grid_offsets({"z": (1.0, 1.2, 5)})
    ws = sample_workspace(hexapod, off)
    assert not ws.reachable.any()
    with pytest.raises(WorkspaceError, match="all 5 poses"):
        conditioning_map(hexapod, ws)
    with pytest.raises(hk.HexkitError):
        margin_map(hexapod, ws)


# --- symmetry ---------------------------------------------------------------------------------

def _rotated_offsets(offsets, angle):
    # The pose T -> Rz T Rz^T: position rotated about the base z axis, orientation conjugated.
    Rz = euler_to_rotation(0, 0, angle)
    out = offsets.copy()
    out[:, :3] = offsets[:, :3] @ Rz.T
    for i, o in enumerate(offsets):
        out[i, 3:] = rotation_to_euler(Rz @ euler_to_rotation(*o[3:]) @ Rz.T)
    return out


def test_cond_map_has_120_degree_symmetry(symmetric_hexapod):
    """With platform_ixz = 0 (the only SRS parameter that breaks it) the mechanism is symmetric
    under a 120-degree rotation about the vertical axis: cond(G) and rho at a pose equal their
    values at the rotated pose, to 1e-10, over poses at the neutral height and 6-DOF poses."""
    rng = np.random.default_rng(11)
    r, th = rng.uniform(0.0, 0.9, 300), rng.uniform(0, 2 * np.pi, 300)
    planar = np.zeros((300, 6))
    planar[:, 0], planar[:, 1] = r * np.cos(th), r * np.sin(th)
    for offsets in (planar, _reachable_offsets(symmetric_hexapod, 200, 12)):
        base = sample_workspace(symmetric_hexapod, offsets)
        c0 = conditioning_map(symmetric_hexapod, base).cond
        rho0 = margin_map(symmetric_hexapod, base).rho["true"]
        for angle in (2 * np.pi / 3, 4 * np.pi / 3):
            ws = sample_workspace(symmetric_hexapod, _rotated_offsets(offsets, angle))
            assert np.array_equal(ws.reachable, base.reachable)
            assert_allclose(conditioning_map(symmetric_hexapod, ws).cond, c0, rtol=1e-10)
            assert_allclose(margin_map(symmetric_hexapod, ws).rho["true"], rho0, rtol=1e-10)


def test_srs_map_is_mirror_symmetric_and_nearly_120_degree_symmetric(hexapod):
    """The SRS itself (I_xz = 500 kg m^2) keeps the mirror symmetry y -> -y exactly (1e-12), while
    its 120-degree symmetry at the neutral height holds to 0.5 % (I_xz breaks it: measured 0.14 %)."""
    off, shape = grid_offsets({"x": (-0.9, 0.9, 31), "y": (-0.9, 0.9, 31)})
    c = conditioning_map(hexapod, sample_workspace(hexapod, off, shape)).cond.reshape(shape)
    assert_allclose(c[:, ::-1], c, rtol=1e-12)
    ok = np.isfinite(c.ravel())
    rot = conditioning_map(hexapod, sample_workspace(hexapod, _rotated_offsets(off[ok], 2 * np.pi / 3))).cond
    assert np.nanmax(np.abs(rot / c.ravel()[ok] - 1)) < 5e-3


# --- INDI margins -----------------------------------------------------------------------------

def test_inner_radius_matches_polynomial_roots():
    """The "sync" inner radius is the largest |root| of z^2 - (mu/2) z - mu/2 (numpy.roots) and
    the "true" one is |1 - lambda|, for 200 random lambda in (-1, 5)."""
    lam = np.random.default_rng(13).uniform(-1, 5, 200)
    r = inner_radius(lam, "sync")
    for x, ri in zip(lam, r):
        mu = 1 - x
        assert_allclose(ri, np.abs(np.roots([1, -mu / 2, -mu / 2])).max(), rtol=1e-12)
    assert_allclose(inner_radius(lam, "true"), np.abs(1 - lam), rtol=0, atol=0)


def test_inner_stability_intervals():
    """Inner recursions: stable for lambda in (0, 2) ("true") and (0, 3) ("sync"): the radius is
    below 1 just inside each end and above just outside."""
    for scheme, (lo, hi) in (("true", (0, 2)), ("sync", (0, 3))):
        assert stable_lambda_interval(scheme) == (lo, hi)
        r = inner_radius(np.array([lo - 1e-6, lo + 1e-6, hi - 1e-6, hi + 1e-6]), scheme)
        assert r[1] < 1 < r[0] and r[2] < 1 < r[3]


def _direct_loop_radius(G, Gn, scheme, gains, dt):
    # The frozen-pose leg-space loop written from the controller and sensor equations (not from
    # the per-eigenvalue matrices): L_ddot = G F (deviations from trim), force held over each
    # sample (exact ZOH double integrator), PD outer loop on the measured length and rate, INDI
    # with the scheme's L_ddot_0 and F_0. State (e, e_dot, F_{k-1}, F_{k-2}, L_{k-1}, L_{k-2});
    # the step is linear, so its matrix is built column by column and its spectral radius taken.
    Gn_inv = np.linalg.inv(Gn)

    def step(x):
        e, ed, F1, F2, L1, L2 = x.reshape(6, 6)
        if scheme == "true":
            Ldd0, F0, ed_meas = G @ F1, F1, ed
        else:
            Ldd0 = (e - 2 * L1 + L2) / dt**2  # second difference of the sampled lengths
            F0 = 0.5 * (F1 + F2)
            ed_meas = (e - L1) / dt + 0.5 * dt * Ldd0
        F = F0 + Gn_inv @ (-gains.kp * e - gains.kd * ed_meas - Ldd0)
        a = G @ F
        return np.concatenate([e + dt * ed + 0.5 * dt * dt * a, ed + dt * a, F, F1, e, L1])

    A = np.column_stack([step(col) for col in np.eye(36)])
    return float(np.abs(np.linalg.eigvals(A)).max())


@pytest.mark.parametrize("scheme, k", [("true", 1.0), ("true", 2.3), ("sync", 1.0), ("sync", 3.2), ("true", 0.02),
                                       ("sync", 0.03)])
def test_loop_radius_matches_direct_loop(hexapod, scheme, k):
    """The frozen-pose loop radius at neutral (per-eigenvalue analysis of the module docstring)
    equals the spectral radius of the 6-D sampled loop written directly from the controller and
    sensor equations, with G from Pinocchio and G_n = the k-scaled platform-only G_s, to 1e-9."""
    pose = pose_from_offset(hexapod, np.zeros(6))
    G = hk.effectiveness_pinocchio(hk.model.ConstrainedDynamics(hexapod), pose)
    Gn = hk.model.effectiveness_platform_only(hexapod, MassProperties.from_model(hexapod), pose) / k
    mm = margin_map(hexapod, sample_workspace(hexapod, np.zeros((1, 6))), Nominal("setpoint", "platform", k))
    assert_allclose(mm.rho_loop[scheme][0], _direct_loop_radius(G, Gn, scheme, LoopGains(), 1e-3), rtol=1e-9)


def test_rho_at_neutral_for_platform_only_nominal(hexapod):
    """rho(I - G G_n^-1) at neutral with the platform-only G_n equals the spectral radius computed
    from the core G functions (1e-9), is below 1, and is 0.17 as the prototype measured (+- 0.01)."""
    pose = pose_from_offset(hexapod, np.zeros(6))
    G = hk.effectiveness_pinocchio(hk.model.ConstrainedDynamics(hexapod), pose)
    Gs = hk.model.effectiveness_platform_only(hexapod, MassProperties.from_model(hexapod), pose)
    ref = np.abs(np.linalg.eigvals(np.eye(6) - G @ np.linalg.inv(Gs))).max()
    rho = margin_map(hexapod, sample_workspace(hexapod, np.zeros((1, 6))), Nominal("setpoint", "platform")).rho["true"][0]
    assert_allclose(rho, ref, rtol=1e-9)
    assert rho < 1 and abs(rho - 0.17) < 0.01


def test_exact_nominal_has_zero_inner_radius(hexapod):
    """G_n = G (set-point, full model, k = 1) gives lambda = 1 and rho = 0 at every pose: 1e-9 for
    "true"; 1e-7 for "sync", whose radius grows as sqrt(|1 - lambda| / 2) with round-off."""
    mm = margin_map(hexapod, sample_workspace(hexapod, _reachable_offsets(hexapod, 50, 14)), Nominal("setpoint", "full"))
    assert_allclose(mm.eigenvalues, 1.0, atol=1e-9)
    assert np.nanmax(mm.rho["true"]) < 1e-9 and np.nanmax(mm.rho["sync"]) < 1e-7


@pytest.mark.parametrize("name", NOMINALS)
def test_mass_scale_bounds_are_where_rho_crosses_one(hexapod, name):
    """For each nominal, the closed-form k bounds (generalised eigenproblem) are where the margin,
    evaluated directly at k (1 -+ 1e-6) x bound, crosses 1, at 20 poses, for all four margins."""
    ws = sample_workspace(hexapod, _reachable_offsets(hexapod, 20, 15))
    bounds = margin_map(hexapod, ws, Nominal.parse(name)).k_bounds
    for key, (lo, hi) in bounds.items():
        scheme = key.replace("loop_", "")
        for side, ks in (("lo", lo), ("hi", hi)):
            for i in np.flatnonzero(ks > 0):
                below, above = (margin_map(hexapod, sample_workspace(hexapod, ws.offsets[i:i + 1]),
                                           Nominal.parse(name, ks[i] * f)) for f in (1 - 1e-6, 1 + 1e-6))
                get = (lambda m: m.rho_loop[scheme][0]) if key.startswith("loop") else (lambda m: m.rho[scheme][0])
                inside, outside = (above, below) if side == "lo" else (below, above)
                assert get(inside) < 1 < get(outside), (key, side, ks[i])


def test_platform_nominal_upper_bound_closed_form(hexapod):
    """With the platform-only G_n (G_n^-1 proportional to k), the inner-loop upper bound is
    c / lambda_max at k = 1 with c = 2 ("true") and 3 ("sync"), exactly (1e-10)."""
    ws = sample_workspace(hexapod, _reachable_offsets(hexapod, 30, 16))
    mm = margin_map(hexapod, ws, Nominal("setpoint", "platform"))
    assert_allclose(mm.k_bounds["true"][1], 2 / mm.eigenvalues[:, -1], rtol=1e-10)
    assert_allclose(mm.k_bounds["sync"][1], 3 / mm.eigenvalues[:, -1], rtol=1e-10)
    assert_allclose(mm.k_bounds["true"][0], 0.0)


def test_bad_nominal_and_scheme_raise():
    """Unknown G_n names and schemes raise UnknownOptionError listing the valid ones."""
    with pytest.raises(hk.errors.UnknownOptionError, match="setpoint-platform"):
        Nominal.parse("measured-full")
    with pytest.raises(hk.errors.UnknownOptionError, match="sync, true"):
        inner_radius(np.ones(3), "naive")
    with pytest.raises(hk.ParameterError):
        Nominal("setpoint", "platform", 0.0)


# --- prediction vs simulation -----------------------------------------------------------------

def test_upper_mass_scale_boundary_confirmed_by_simulation(hexapod):
    """"true" scheme, paper-setpoint (circle, set-point platform-only G_n, friction): the loop
    converges at 0.95 x the predicted upper k boundary and diverges at 1.05 x (10 % window),
    and the predicted frozen-pose radius matches the measured pulse-response growth where it
    converges (within 0.01)."""
    pred = predict_bounds(hexapod, "true", duration=0.4)
    k_hi = pred.loop[1]
    assert 2.0 < k_hi < pred.inner[1] < 2.4
    inside, outside = simulate_margin(hexapod, 0.95 * k_hi, "true", duration=0.4), simulate_margin(hexapod, 1.05 * k_hi, "true", duration=0.4)
    assert inside.converged and not outside.converged
    assert abs(inside.growth_per_sample - inside.predicted_rho) < 0.01


def test_lower_mass_scale_boundary_confirmed_by_simulation(hexapod):
    """"true" scheme: a model far too light (k ~ 0.033) makes the inner loop too slow for the
    outer one; the loop converges at 1.1 x the predicted lower boundary and diverges at 0.9 x."""
    k_lo = predict_bounds(hexapod, "true", duration=0.6).loop[0]
    assert 0.02 < k_lo < 0.05
    assert simulate_margin(hexapod, 1.1 * k_lo, "true", duration=0.6).converged
    assert not simulate_margin(hexapod, 0.9 * k_lo, "true", duration=0.6).converged


@pytest.mark.slow
@pytest.mark.parametrize("side", ["lower", "upper"])
def test_sync_boundaries_confirmed_by_simulation(hexapod, side):
    """"sync" scheme (second-difference acceleration, synchronised F_0): converged just inside,
    diverged just outside the predicted boundary (+-5 % upper, +-10 % lower)."""
    pred = predict_bounds(hexapod, "sync", duration=0.6)
    k = pred.loop[0 if side == "lower" else 1]
    f = 0.1 if side == "lower" else 0.05
    ins, out = (1 + f, 1 - f) if side == "lower" else (1 - f, 1 + f)
    assert simulate_margin(hexapod, ins * k, "sync", duration=0.6).converged
    assert not simulate_margin(hexapod, out * k, "sync", duration=0.6).converged


# --- serial robots ----------------------------------------------------------------------------

def test_robot_data_located_from_installed_package():
    """Every registered robot's URDF exists under the installed example-robot-data."""
    base = robots_dir()
    for rel, _, _ in ROBOTS.values():
        assert (base / rel).is_file(), rel


def test_serial_cond_equals_mass_matrix_cond():
    """For ur5, cond(G = M^-1) at each random configuration equals numpy.linalg.cond of the
    symmetrised pin.crba mass matrix built independently from the URDF (1e-9)."""
    m = serial_conditioning("ur5", 30, seed=17)
    model = pin.buildModelFromUrdf(str(robots_dir() / ROBOTS["ur5"][0]))
    data = model.createData()
    for a, c in zip(m.angles, m.cond):
        M = pin.crba(model, data, a)
        M = np.triu(M) + np.triu(M, 1).T
        assert_allclose(c, np.linalg.cond(M), rtol=1e-9)


def test_locked_joints_are_removed():
    """panda's two finger joints are locked: the model has its 7 arm joints."""
    assert load_robot("panda").nv == 7


def test_unknown_robot_lists_valid_names():
    """An unknown robot name raises UnknownOptionError naming the valid robots."""
    with pytest.raises(hk.errors.UnknownOptionError, match="panda.*ur5"):
        load_robot("r2d2")
