"""The compiled reduced-coordinate plant against Pinocchio's constrained solve, its use in the
simulation (plant option, cross-check that stops a run), and saved runs checked independently."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SMALL_OFFSET_RANGE, sample_poses

import hexkit as hk
from hexkit.errors import UnknownOptionError
from hexkit.model.dynamics import ConstrainedDynamics, ReducedDynamics, make_plant, state_from_pose
from hexkit.model.kinematics import Twist
from hexkit.model.params import FrictionParams
from hexkit.sim.scenarios import get_scenario


def _states(hexapod, rng, n, offset_range=None, speed=1.0):
    poses = sample_poses(hexapod, rng, n) if offset_range is None else sample_poses(hexapod, rng, n, offset_range)
    for pose in poses:
        yield state_from_pose(pose, Twist(rng.normal(0, speed, 3), rng.normal(0, speed, 3)))


def _compare(hexapod, states, rng, friction):
    ref, fast = ConstrainedDynamics(hexapod, friction), ReducedDynamics(hexapod, friction)
    worst_x = worst_G = worst_gap = 0.0
    g = float(np.linalg.norm(hexapod.model.gravity.linear))
    for x in states:
        F = rng.uniform(-1e5, 1e5, 6)
        a, b = ref.derivative(x, F), fast.derivative(x, F)
        worst_x = max(worst_x, np.abs(a - b).max() / max(np.abs(a).max(), g))
        Ga, Gb = ref.effectiveness(), fast.effectiveness()
        worst_G = max(worst_G, np.abs(Ga - Gb).max() / np.abs(Ga).max())
        worst_gap = max(worst_gap, fast.closure_residual())
    return worst_x, worst_G, worst_gap


def test_kernel_matches_pinocchio_on_1000_random_states(hexapod):
    """1000 random SRS states (poses over the workspace, twists of 1 m/s and 1 rad/s rms,
    forces up to 100 kN, friction on): the kernel's state derivative and G equal
    pin.constraintDynamics' to 1e-10 relative (measured ~3e-15 and ~1e-14), and its tree
    configuration closes every loop to 1e-12 m."""
    rng = np.random.default_rng(7)
    wx, wG, gap = _compare(hexapod, _states(hexapod, rng, 1000), rng, FrictionParams())
    assert wx < 1e-10 and wG < 1e-10 and gap < 1e-12, (wx, wG, gap)


def test_kernel_matches_at_the_stroke_ends_and_at_high_speed(hexapod):
    """Heave to within 1 mm of both stroke ends (all legs near 2.131 / 3.281 m), with 3 m/s and
    3 rad/s rms twists and strong friction: still 1e-10."""
    rng = np.random.default_rng(8)
    from hexkit.studies.workspace import reach_limits

    lo, hi = reach_limits(hexapod)["z"]
    g = hexapod.geometry
    states = []
    for z in (lo + 1e-3, hi - 1e-3):
        pose = hk.model.pose_from_offset(hexapod, [0, 0, z, 0, 0, 0])
        for _ in range(50):
            states.append(state_from_pose(pose, Twist(rng.normal(0, 3, 3), rng.normal(0, 3, 3))))
    L = hk.inverse_kinematics(hexapod, hk.model.pose_from_offset(hexapod, [0, 0, lo + 1e-3, 0, 0, 0])).lengths
    assert np.all(L - g.min_length < 2e-3)
    friction = FrictionParams(prismatic_viscous=5e3, prismatic_coulomb=500.0, gimbal_viscous=50.0, gimbal_coulomb=20.0)
    wx, wG, _ = _compare(hexapod, states, rng, friction)
    assert wx < 1e-10 and wG < 1e-10, (wx, wG)


def test_kernel_reads_another_model(small_hexapod):
    """A second, differently sized platform with an offset CoG (numbers only from its URDF):
    the same 1e-10 agreement over 200 states."""
    rng = np.random.default_rng(9)
    wx, wG, gap = _compare(small_hexapod, _states(small_hexapod, rng, 200, SMALL_OFFSET_RANGE), rng, FrictionParams())
    assert wx < 1e-10 and wG < 1e-10 and gap < 1e-12, (wx, wG, gap)


def test_plant_option_gives_the_same_run(hexapod):
    """paper-setpoint for 0.5 s on the kernel and on the Pinocchio plant: the same leg lengths to
    1e-12 m (the same physics, rounding apart), and the run's summary names its plant and counts
    the cross-checks (0.5 s, every 100 samples: 5)."""
    sc = get_scenario("paper-setpoint")
    a = sc.replace(verify_every=100).simulation(hexapod).run(0.5)
    b = sc.replace(plant="pinocchio").simulation(hexapod).run(0.5)
    assert np.abs(a.L - b.L).max() < 1e-12
    sa, sb = a.summary(), b.summary()
    assert (sa["plant"], sa["plant_checks"], sb["plant"], sb["plant_checks"]) == ("kernel", 5, "pinocchio", 0)
    assert sa["max_plant_mismatch"] < 1e-12
    with pytest.raises(UnknownOptionError, match="plant"):
        make_plant(hexapod, None, "mujoco")


def test_a_wrong_kernel_stops_the_run(hexapod):
    """A kernel built from a model whose platform is 1 % heavier than the reference plant's
    disagrees with pin.constraintDynamics by ~1e-2 (relative to g): the first cross-check, at
    t = 0, stops the run with a message naming both plants, keeping the state it stopped at."""
    sc = get_scenario("paper-nominal").replace(verify_every=50)
    sim = sc.simulation(hexapod)
    sim.plant = ReducedDynamics(hexapod.with_platform_scale(1.01), sc.friction)
    r = sim.run(0.2)
    assert r.diverged and "compiled plant disagrees with pin.constraintDynamics" in r.message
    assert r.steps == 1 and 1e-3 < r.summary()["max_plant_mismatch"] < 1e-1


def test_saved_run_satisfies_the_constrained_dynamics(hexapod, tmp_path):
    """A kernel-plant run of paper-nominal, saved and reloaded: stepping Pinocchio's constrained
    plant from each logged state with the logged force reproduces the next logged state to
    1e-12 (both are RK4 of the same equations; an independent check of the file)."""
    r = get_scenario("paper-nominal").simulation(hexapod).run(0.2)
    back = hk.SimResult.load(r.save(tmp_path / "run.npz"))
    ref = ConstrainedDynamics(hexapod, get_scenario("paper-nominal").friction)
    X = np.column_stack([back.platform_position, back.platform_quat_xyzw, back.platform_velocity, back.platform_omega])
    worst = 0.0
    for k in range(0, back.steps - 1, 10):
        nxt = ref.step(X[k], back.F[k], back.dt)
        worst = max(worst, np.abs(nxt - X[k + 1]).max() / np.abs(X[k + 1]).max())
    assert worst < 1e-12, worst
