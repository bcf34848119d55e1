"""The MuJoCo model of ``benchmarks/bench_mujoco.py`` is the same hexapod as Pinocchio's
(skipped without mujoco, an optional benchmark dependency: ``pip install 'hexkit[bench]'``).

Tolerance of the leg accelerations: MuJoCo's connect constraints are soft. At a closed state
(gap 0, constraint velocity 0) solref has no effect and the error comes from the impedance d of
solimp: the constraint force is solved with a regulariser (1 - d) / d times the constraint-space
inertia, so the leg accelerations are off by about (1 - d) times the constraint load. With d at
MuJoCo's maximum 0.9999 this is 2.0e-3 relative at the test state (measured; 2.0e-2 at 0.999,
0.2 at 0.99, linear in 1 - d), so 3e-3 is the measured floor with a margin. A wrong axis,
placement, inertia or state map gives errors of order 1.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import hexkit as hk
from hexkit.model.dynamics import ConstrainedDynamics

mujoco = pytest.importorskip("mujoco")

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_mujoco.py"
_spec = importlib.util.spec_from_file_location("bench_mujoco", _PATH)
bm = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bm)

LEG_ACC_RTOL = 3e-3


@pytest.fixture(scope="module", params=["srs", "small"])
def model(request, hexapod, small_hexapod):
    h = hexapod if request.param == "srs" else small_hexapod
    return h, bm.MjHexapod(h)


def test_structure_and_mass(model):
    h, mh = model
    m = mh.m
    assert m.neq == 6
    assert all(t == mujoco.mjtEq.mjEQ_CONNECT for t in m.eq_type)
    assert m.nu == 6 and m.nv == h.nv and m.nq == h.nq
    total = sum(I.mass for I in h.model.inertias)
    assert m.body_mass.sum() == pytest.approx(total, rel=1e-12)
    assert np.allclose(m.opt.gravity, h.model.gravity.linear)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4


def test_leg_accelerations_agree_with_pinocchio(model):
    h, mh = model
    pose, twist, F = bm.test_state(h)
    cd = ConstrainedDynamics(h)
    for tw in (twist, hk.Twist(np.zeros(3), np.zeros(3))):
        mh.set_state(pose, tw)
        assert mh.gap() < 1e-12  # the state map closes every loop
        ref = cd.accelerations(pose, tw, F).leg
        err = bm.rel(mh.leg_acc(F), ref)
        assert err < LEG_ACC_RTOL, err
        assert err > 1e-5  # the soft-constraint floor is real: a much smaller error means the model changed


def test_merged_cross_link_changes_nothing(hexapod):
    """Merging the massless u1 cross link into the cylinder body against keeping it as a body of
    1e-6 kg: the same leg accelerations to ~1e-12 (measured 4e-13)."""
    pose, twist, F = bm.test_state(hexapod)
    a, b = bm.MjHexapod(hexapod), bm.MjHexapod(hexapod, u1_mass=1e-6)
    assert a.m.nbody + 6 == b.m.nbody
    a.set_state(pose, twist)
    b.set_state(pose, twist)
    assert bm.rel(b.leg_acc(F), a.leg_acc(F)) < 1e-9


def test_short_pd_run_tracks_hexkit_plant(hexapod):
    """0.2 s of the benchmark's PD loop: MuJoCo's leg lengths follow hexkit's frictionless plant
    within 1e-7 m (measured 2e-8 m over 1 s) and the connect gap stays under 1e-6 m."""
    n = 200
    ref = bm.reference(hexapod, n * 1e-3)
    Kp, Kd, Minv, Fs = bm.gains(hexapod)
    Lhk, _ = bm.hk_pd_run(hexapod, ref, n, Kp, Kd, Minv, Fs)
    mh = bm.MjHexapod(hexapod)
    mh.set_state(bm.start_pose(hexapod, ref), bm.start_twist(hexapod))
    bm.mj_pd_run(mh, ref, n, Kp, Kd, Minv, Fs)
    assert np.abs(mh.legs()[0] - Lhk[n]).max() < 1e-7
    assert mh.gap() < 1e-6
