"""hexkit against MuJoCo on the same hexapod: run on demand, ``python benchmarks/bench_mujoco.py``.

MuJoCo is an optional benchmark dependency: ``pip install 'hexkit[bench]'`` (or
``pip install 'mujoco>=3'``). Without it the script says so and exits 0.

What it does, in one run:
1. Builds an MJCF model of the hexapod from the *loaded Pinocchio model* (``hexkit.load()``),
   not from SRSParams: per Pinocchio joint one MuJoCo joint of the same type and axis, body poses
   from ``model.jointPlacements``, masses, CoMs and full inertia tensors from ``model.inertias``,
   gravity from ``model.gravity``, one ``connect`` equality per closure between two sites placed
   at the closure's ``joint1_placement`` / ``joint2_placement``, no contacts, one ``motor`` per
   prismatic joint (force = ctrl), RK4 at 1 ms. The massless cross link of each universal joint
   (``leg{i}_u1``) is *merged*: its hinge goes into the cylinder body ahead of the second hinge
   (MuJoCo composes the joints of a body in order, R = R_body Rx(q1) Ry(q2), which is
   Pinocchio's placement * Rx(q1) * I * Ry(q2) when the second placement is the identity, as
   checked). ``--u1-mass M`` instead keeps a separate cross body of mass M (MuJoCo refuses a
   massless moving body) to show that merging does not change the answer.
2. Maps a closed configuration from hexkit (``hexkit.model.kinematics.configuration``) to MuJoCo's
   qpos/qvel and compares MuJoCo's leg accelerations (qacc at the slides after ``mj_forward``)
   with Pinocchio's constrained solve (``ConstrainedDynamics.accelerations``), for several
   solref/solimp settings; reports the connect gap at the state and after 1 s of a PD loop
   under gravity on the circle, and the leg-length difference to the same PD loop on hexkit's
   plant.
3. Times per 1 kHz control step (best of 3): hexkit's paper-nominal closed loop, hexkit's RK4
   plant step (kernel and Pinocchio), four bare ``pin.constraintDynamics`` calls, MuJoCo's
   ``mj_step`` alone and MuJoCo with a Python PD loop on the leg lengths tracking the circle, and
   that same PD loop around hexkit's kernel plant (the like-for-like loop: (a) also runs the
   INDI controller, the sensor model, friction and logging).

Coordinates: hexkit's prismatic coordinate is the absolute leg length; the slide gets
``ref`` = neutral leg length and its body sits at that length, so MuJoCo's slide qpos is the leg
length too. MuJoCo's free joint qpos is [position, quaternion wxyz] of the body in the world,
qvel is [linear velocity of the body origin in the world frame, angular velocity in the body
frame]. Pinocchio's free-flyer is expressed relative to its joint placement (the neutral pose);
hexkit's Pose/Twist are already world (base) quantities, so they are used directly.
"""

from __future__ import annotations

import argparse
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

import hexkit as hk
from hexkit.model.dynamics import ConstrainedDynamics, ReducedDynamics

INSTALL_HINT = ("MuJoCo is not installed; this benchmark needs it: pip install 'hexkit[bench]' "
                "(or pip install 'mujoco>=3').")

# The constraint settings tried (name, solref, solimp). MuJoCo's connect is soft: its
# constraint-space acceleration is d * a_ref + (1 - d) * a_free with impedance d from solimp
# (at most 0.9999) and a_ref = -b v_c - k r from solref (time constant, damping ratio; or
# -stiffness, -damping, the "direct" form). Time constants under 2 timesteps need refsafe off.
SETTINGS = [
    ("default", "0.02 1", "0.9 0.95 0.001 0.5 2"),
    ("d .999", "0.002 1", "0.999 0.999 0.001 0.5 2"),
    ("tc 5 ms", "0.005 1", "0.9999 0.9999 0.001 0.5 2"),
    ("tc 2 ms", "0.002 1", "0.9999 0.9999 0.001 0.5 2"),
    ("tc 1 ms", "0.001 1", "0.9999 0.9999 0.001 0.5 2"),
    ("tc .5 ms", "0.0005 1", "0.9999 0.9999 0.001 0.5 2"),
    ("direct", "-1e6 -2e3", "0.9999 0.9999 0.001 0.5 2"),
]
BEST = "tc 2 ms"  # used for timing and the 1 s run (see the agreement table for why)


def _fmt(a) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(a))


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(np.asfortranarray(R)).coeffs()
    return np.array([w, x, y, z])


_AXES = {"RX": (0, "hinge"), "RY": (1, "hinge"), "RZ": (2, "hinge"),
         "PX": (0, "slide"), "PY": (1, "slide"), "PZ": (2, "slide")}


def _joint_kind(jm) -> tuple[str, np.ndarray | None]:
    """('hinge' | 'slide' | 'free', unit axis in the joint frame or None)."""
    name = jm.shortname()
    if name == "JointModelFreeFlyer":
        return "free", None
    key = name.replace("JointModel", "")
    if key in _AXES:
        i, kind = _AXES[key]
        axis = np.zeros(3)
        axis[i] = 1.0
        return kind, axis
    if key in ("RevoluteUnaligned", "PrismaticUnaligned"):
        return ("hinge" if key[0] == "R" else "slide"), np.asarray(jm.axis, dtype=float)
    raise ValueError(f"joint type {name} has no MuJoCo counterpart here")


def build_mjcf(hexapod, solref: str = "0.002 1", solimp: str = "0.9999 0.9999 0.001 0.5 2",
               timestep: float = 1e-3, u1_mass: float | None = None, geoms: bool = True) -> str:
    """MJCF text of ``hexapod`` (a :class:`hexkit.HexapodModel`), read from its Pinocchio model.

    Args:
        solref, solimp: of the six ``connect`` equalities.
        u1_mass: None merges each massless body into its only child (both joints in one MuJoCo
            body); a number keeps it as a body of that mass (and inertia u1_mass * 1e-2 I).
        geoms: add visual geoms (no contacts, no mass) so the model can be looked at.
    """
    model = hexapod.model
    q0, _ = hk.model.configuration(hexapod, hk.model.pose_from_offset(hexapod, np.zeros(6)))
    children = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        children[model.parents[j]].append(j)
    sites = {}  # joint id -> list of (name, position in the joint frame)
    for i, cm in enumerate(hexapod.constraint_models):
        if cm.type != pin.ContactType.CONTACT_3D:
            raise ValueError("only CONTACT_3D closures map to MuJoCo connect equalities")
        sites.setdefault(cm.joint1_id, []).append((f"sph{i}_1", cm.joint1_placement.translation))
        sites.setdefault(cm.joint2_id, []).append((f"sph{i}_2", cm.joint2_placement.translation))
    g = model.gravity.linear

    root = ET.Element("mujoco", model="hexkit_hexapod")
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", balanceinertia="false")
    opt = ET.SubElement(root, "option", integrator="RK4", timestep=f"{timestep:g}", gravity=_fmt(g),
                        solver="Newton", iterations="50", tolerance="1e-12")
    ET.SubElement(opt, "flag", contact="disable", refsafe="disable")
    world = ET.SubElement(root, "worldbody")

    def inertial(body, j):
        I = model.inertias[j]
        Ic = I.inertia
        ET.SubElement(body, "inertial", pos=_fmt(I.lever), mass=f"{I.mass:.17g}",
                      fullinertia=_fmt([Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 1], Ic[0, 2], Ic[1, 2]]))

    def joint(body, j, kind, axis):
        name = model.names[j]
        if kind == "free":
            ET.SubElement(body, "freejoint", name=name)
            return
        attrs = dict(name=name, type=kind, axis=_fmt(axis), limited="false")
        if kind == "slide":
            attrs["ref"] = f"{q0[model.joints[j].idx_q]:.17g}"
        ET.SubElement(body, "joint", **attrs)

    def add(parent_el, j, M: pin.SE3):
        """Body for joint j whose frame (at the joint's zero / ref) is M relative to parent_el."""
        jm = model.joints[j]
        kind, axis = _joint_kind(jm)
        joints = [(j, kind, axis)]
        body_joint = j
        I = model.inertias[j]
        if (I.mass == 0.0 and u1_mass is None and kind == "hinge" and len(children[j]) == 1 and j not in sites):
            c = children[j][0]
            ck, cax = _joint_kind(model.joints[c])
            Pc = model.jointPlacements[c]
            if ck != "hinge" or not Pc.isIdentity(1e-12):
                raise ValueError(f"cannot merge massless body of {model.names[j]} into {model.names[c]}")
            joints.append((c, ck, cax))
            body_joint = c
        if kind == "slide":  # the body sits at the joint's ref along the axis
            M = M * pin.SE3(np.eye(3), axis * q0[jm.idx_q])
        name = model.names[body_joint].replace("_u2", "_cylinder").replace("_act", "_piston").replace("_free", "")
        body = ET.SubElement(parent_el, "body", name=name, pos=_fmt(M.translation), quat=_fmt(_quat_wxyz(M.rotation)))
        for jj, k, ax in joints:
            joint(body, jj, k, ax)
        if model.inertias[body_joint].mass == 0.0:
            m = 1e-9 if u1_mass is None else u1_mass
            ET.SubElement(body, "inertial", pos="0 0 0", mass=f"{m:g}", diaginertia=_fmt([m * 1e-2] * 3))
        else:
            inertial(body, body_joint)
        # a slide's body frame is its joint frame at q (the body sits at ref, the joint moves it
        # by q - ref), so the closure placements apply unchanged
        for sname, p in sites.get(body_joint, []):
            ET.SubElement(body, "site", name=sname, pos=_fmt(p), size="0.03")
        if geoms:
            ga = dict(contype="0", conaffinity="0", mass="0", group="1")
            if "cylinder" in name:
                ET.SubElement(body, "geom", type="capsule", fromto="0 0 0 0 0 1.2", size="0.09", **ga)
            elif "piston" in name:
                ET.SubElement(body, "geom", type="capsule", fromto="0 0 -1.4 0 0 0", size="0.05", **ga)
            elif kind == "free":
                ET.SubElement(body, "geom", type="cylinder", size="1.7 0.05", **ga)
        for c in children[body_joint]:
            add(body, c, model.jointPlacements[c])

    for j in children[0]:
        add(world, j, model.jointPlacements[j])
    eq = ET.SubElement(root, "equality")
    for i in range(len(hexapod.constraint_models)):
        ET.SubElement(eq, "connect", name=f"sph{i}", site1=f"sph{i}_1", site2=f"sph{i}_2", solref=solref, solimp=solimp)
    act = ET.SubElement(root, "actuator")
    for j in hexapod.act_joint_ids:
        ET.SubElement(act, "motor", name=model.names[j], joint=model.names[j], gear="1", ctrllimited="false")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


class MjHexapod:
    """A compiled MuJoCo model of ``hexapod`` with the index maps to hexkit's."""

    def __init__(self, hexapod, **kw):
        import mujoco

        self.mujoco = mujoco
        self.hexapod = hexapod
        self.xml = build_mjcf(hexapod, **kw)
        self.m = mujoco.MjModel.from_xml_string(self.xml)
        self.d = mujoco.MjData(self.m)
        pm = hexapod.model
        # per Pinocchio joint (hinge/slide): (pin idx_q, pin idx_v, mj qposadr, mj dofadr)
        self.scalar = []
        for j in range(1, pm.njoints):
            mj = self.m.joint(pm.names[j])
            if _joint_kind(pm.joints[j])[0] == "free":
                self.free = (int(mj.qposadr[0]), int(mj.dofadr[0]))
            else:
                self.scalar.append((pm.joints[j].idx_q, pm.joints[j].idx_v, int(mj.qposadr[0]), int(mj.dofadr[0])))
        self.slide_q = np.array([self.m.joint(pm.names[j]).qposadr[0] for j in hexapod.act_joint_ids])
        self.slide_v = np.array([self.m.joint(pm.names[j]).dofadr[0] for j in hexapod.act_joint_ids])
        # views of the leg lengths and rates in qpos / qvel (strided when evenly spaced): after
        # mj_step, sensordata (if any) still holds the values of the state *before* the step (MuJoCo
        # evaluates sensors in the mj_forward that starts the step), a one-step-old measurement
        self.L = self._view(self.d.qpos, self.slide_q)
        self.Ld = self._view(self.d.qvel, self.slide_v)
        n = len(hexapod.constraint_models)
        self.site_pairs = [(self.m.site(f"sph{i}_1").id, self.m.site(f"sph{i}_2").id) for i in range(n)]

    @staticmethod
    def _view(a, idx):
        step = np.diff(idx)
        if step.size and (step == step[0]).all() and step[0] > 0:
            return a[idx[0]:idx[-1] + 1:step[0]]
        return None

    def legs(self):
        """Current leg lengths and rates (6,), (6,) from qpos / qvel."""
        if self.L is not None and self.Ld is not None:
            return self.L, self.Ld
        return self.d.qpos[self.slide_q], self.d.qvel[self.slide_v]

    def set_state(self, pose, twist) -> None:
        """qpos, qvel from hexkit's closed configuration at ``pose``, ``twist`` (base frame)."""
        q, v = hk.model.configuration(self.hexapod, pose, twist, check_stroke=False)
        d = self.d
        for iq, iv, aq, av in self.scalar:
            d.qpos[aq] = q[iq]
            d.qvel[av] = v[iv]
        a, b = self.free
        d.qpos[a:a + 3] = pose.position
        d.qpos[a + 3:a + 7] = _quat_wxyz(pose.rotation)
        d.qvel[b:b + 3] = twist.velocity
        d.qvel[b + 3:b + 6] = pose.rotation.T @ twist.omega

    def pose_twist(self):
        """The platform's hk.Pose and hk.Twist (base frame) from MuJoCo's free joint."""
        a, b = self.free
        w, x, y, z = self.d.qpos[a + 3:a + 7]
        R = pin.Quaternion(np.array([x, y, z, w])).normalized().matrix()
        return (hk.Pose(self.d.qpos[a:a + 3].copy(), R),
                hk.Twist(self.d.qvel[b:b + 3].copy(), R @ self.d.qvel[b + 3:b + 6]))

    def leg_acc(self, F) -> np.ndarray:
        self.d.ctrl[:] = F
        self.mujoco.mj_forward(self.m, self.d)
        return self.d.qacc[self.slide_v].copy()

    def gap(self) -> float:
        """Largest connect gap [m] at the current qpos (after kinematics)."""
        self.mujoco.mj_kinematics(self.m, self.d)
        x = self.d.site_xpos
        return float(max(np.linalg.norm(x[i] - x[j]) for i, j in self.site_pairs))


def test_state(hexapod):
    pose = hk.model.pose_from_offset(hexapod, [0.15, -0.1, 0.08, 0.05, -0.04, 0.1])
    twist = hk.Twist(np.array([0.3, -0.2, 0.1]), np.array([0.1, 0.15, -0.2]))
    F = np.array([9e3, 1.1e4, 8e3, 1.2e4, 1e4, 7e3])
    return pose, twist, F


def rel(a, b) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def gains(hexapod, bandwidth_hz: float = 8.0, zeta: float = 0.9):
    """Leg-space PD gains (6, 6) from the effectiveness at neutral and the static forces there."""
    cd = ConstrainedDynamics(hexapod)
    pose = hk.model.pose_from_offset(hexapod, np.zeros(6))
    a0 = cd.accelerations(pose, hk.Twist(np.zeros(3), np.zeros(3)), np.zeros(6)).leg
    G = cd.effectiveness()
    Minv = np.linalg.inv(G)
    w = 2 * np.pi * bandwidth_hz
    return Minv * w * w, Minv * 2 * zeta * w, Minv, -Minv @ a0


def reference(hexapod, duration: float, dt: float = 1e-3):
    from hexkit.motion.trajectories import Circle, sample_leg_reference

    t = np.arange(int(round(duration / dt)) + 1) * dt
    return sample_leg_reference(hexapod, Circle(), t)


def start_pose(hexapod, ref):
    return hk.Pose(ref.position[0].copy(), ref.rotation[0].copy())


def start_twist(hexapod):
    from hexkit.motion.trajectories import Circle, platform_reference

    return platform_reference(hexapod, Circle(), 0.0)[1]


def mj_pd_run(mh: MjHexapod, ref, n: int, Kp, Kd, Minv, Fs) -> None:
    """n control steps of the PD loop on MuJoCo, reading the slide qpos / qvel, writing ctrl."""
    mujoco, m, d = mh.mujoco, mh.m, mh.d
    L_ref, Ld_ref, Ldd_ref = ref.L, ref.Ld, ref.Ldd
    ctrl = d.ctrl
    for k in range(n):
        L, Ld = mh.legs()
        ctrl[:] = Fs + Minv @ Ldd_ref[k] + Kp @ (L_ref[k] - L) + Kd @ (Ld_ref[k] - Ld)
        mujoco.mj_step(m, d)


def hk_pd_run(hexapod, ref, n: int, Kp, Kd, Minv, Fs, plant=None):
    """The same PD loop on hexkit's (frictionless) kernel plant; returns the leg lengths (n+1, 6)."""
    p = plant or ReducedDynamics(hexapod)
    x = hk.model.state_from_pose(start_pose(hexapod, ref), start_twist(hexapod))
    out = np.empty((n + 1, 6))
    for k in range(n):
        L, Ld = p.leg_state(x)
        out[k] = L
        F = Fs + Minv @ ref.Ldd[k] + Kp @ (ref.L[k] - L) + Kd @ (ref.Ld[k] - Ld)
        x = p.step(x, F, 1e-3)
    out[n] = p.leg_state(x)[0]
    return out, x


def agreement(hexapod, verbose: bool = True) -> dict:
    """Leg accelerations against Pinocchio at the test state, for each setting, and 1 s of the PD
    loop on the circle under gravity (connect gap, accelerations at 1 s, leg-length difference to
    the same loop on hexkit's frictionless plant)."""
    pose, twist, F = test_state(hexapod)
    cd = ConstrainedDynamics(hexapod)
    ref_moving = cd.accelerations(pose, twist, F).leg
    zero = hk.Twist(np.zeros(3), np.zeros(3))
    ref_still = cd.accelerations(pose, zero, F).leg
    traj = reference(hexapod, 1.0)
    Kp, Kd, Minv, Fs = gains(hexapod)
    n = 1000
    Lhk, _ = hk_pd_run(hexapod, traj, n, Kp, Kd, Minv, Fs)
    rows = {}
    for name, solref, solimp in SETTINGS:
        mh = MjHexapod(hexapod, solref=solref, solimp=solimp)
        mh.set_state(pose, twist)
        gap = mh.gap()
        moving = rel(mh.leg_acc(F), ref_moving)
        mh.set_state(pose, zero)
        still = rel(mh.leg_acc(F), ref_still)
        # 1 s PD loop
        mujoco, m, d = mh.mujoco, mh.m, mh.d
        mh.set_state(start_pose(hexapod, traj), start_twist(hexapod))
        Lmj, gaps = np.empty((n + 1, 6)), []
        for k in range(n):
            L, Ld = mh.legs()
            Lmj[k] = L
            d.ctrl[:] = Fs + Minv @ traj.Ldd[k] + Kp @ (traj.L[k] - L) + Kd @ (traj.Ld[k] - Ld)
            mujoco.mj_step(m, d)
            gaps.append(mh.gap())
        Lmj[n] = mh.legs()[0]
        p1, t1 = mh.pose_twist()
        Fc = d.ctrl.copy()
        acc1 = rel(mh.leg_acc(Fc), cd.accelerations(p1, t1, Fc).leg)
        rows[name] = dict(solref=solref, solimp=solimp, moving=moving, still=still, gap=gap, gap_1s=max(gaps),
                          acc_1s=acc1, dL_1s=float(np.abs(Lmj - Lhk).max()),
                          track_1s=float(np.abs(Lmj - traj.L).max()))
    # the merge of the massless cross link against a separate body of 1e-6 kg
    _, solref, solimp = next(s for s in SETTINGS if s[0] == BEST)
    mh = MjHexapod(hexapod, solref=solref, solimp=solimp)
    mt = MjHexapod(hexapod, solref=solref, solimp=solimp, u1_mass=1e-6)
    mh.set_state(pose, twist)
    mt.set_state(pose, twist)
    merge = rel(mt.leg_acc(F), mh.leg_acc(F))
    if verbose:
        print("Leg accelerations, MuJoCo (qacc at the slides after mj_forward) vs Pinocchio's constrained solve,")
        print("max |a_mj - a_pin| / max |a_pin|, at pose offset [0.15, -0.1, 0.08, 0.05, -0.04, 0.1] with a twist")
        print("(and at rest), F 7-12 kN; then 1 s of a PD loop on the circle (gravity, 1 ms RK4, frictionless):")
        print(f"  {'setting':<9} {'solref':<10} {'solimp':<26} {'twist':>8} {'rest':>8} {'gap [m]':>8}"
              f" | {'gap 1s':>8} {'acc 1s':>8} {'dL 1s':>8}")
        for name, r in rows.items():
            print(f"  {name:<9} {r['solref']:<10} {r['solimp']:<26} {r['moving']:8.1e} {r['still']:8.1e} {r['gap']:8.1e}"
                  f" | {r['gap_1s']:8.1e} {r['acc_1s']:8.1e} {r['dL_1s']:8.1e}")
        print("  gap: largest connect gap [m] (at the mapped state; 'gap 1s': max over the run); acc 1s: leg")
        print("  accelerations at 1 s, MuJoCo's platform state given to Pinocchio; dL 1s: max |L_mujoco - L_hexkit| [m]")
        print(f"  over the run, the same PD loop on hexkit's plant (tracking error {rows[BEST]['track_1s'] * 1e3:.3f} mm)")
        print(f"  merged u1 cross link vs a 1e-6 kg cross body ('{BEST}'): {merge:.1e} relative")
    return dict(rows=rows, merge=merge)


def timings(hexapod, duration: float = 10.0) -> dict:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_simulation import _best, bare_calls, plant_steps

    from hexkit.sim.scenarios import get_scenario

    n_ctrl = int(round(duration * 1000))
    sc = get_scenario("paper-nominal")
    sc.simulation(hexapod).run(0.05)  # compile / warm up
    loop_hk = min(sc.simulation(hexapod).run(duration).wall_time for _ in range(3)) / n_ctrl  # compiled loop

    def python_loop():
        sim = sc.simulation(hexapod)
        sim.engine = "python"
        return sim.run(duration).wall_time
    loop_py = min(python_loop() for _ in range(3)) / n_ctrl
    n = 2000
    step_k, step_p = plant_steps(hexapod, "kernel", n), plant_steps(hexapod, "pinocchio", n)
    bare4 = _best(lambda: bare_calls(hexapod, 4 * n)) / n

    _, solref, solimp = next(s for s in SETTINGS if s[0] == BEST)
    mh = MjHexapod(hexapod, solref=solref, solimp=solimp, geoms=False)  # visual geoms cost ~3 %
    mujoco, m, d = mh.mujoco, mh.m, mh.d
    ref = reference(hexapod, duration)
    Kp, Kd, Minv, Fs = gains(hexapod)

    def reset():
        mujoco.mj_resetData(m, d)
        mh.set_state(start_pose(hexapod, ref), start_twist(hexapod))
        d.ctrl[:] = Fs
        mujoco.mj_forward(m, d)

    def bare():
        reset()
        t0 = time.perf_counter()
        for _ in range(n_ctrl):
            mujoco.mj_step(m, d)
        return time.perf_counter() - t0

    def pd():
        reset()
        t0 = time.perf_counter()
        mj_pd_run(mh, ref, n_ctrl, Kp, Kd, Minv, Fs)
        return time.perf_counter() - t0

    def hk_pd():
        t0 = time.perf_counter()
        hk_pd_run(hexapod, ref, n_ctrl, Kp, Kd, Minv, Fs, plant)
        return time.perf_counter() - t0

    plant = ReducedDynamics(hexapod)  # frictionless, as the MuJoCo model
    hk_pd_run(hexapod, ref, 10, Kp, Kd, Minv, Fs, plant)
    loop_hk_pd = min(hk_pd() for _ in range(3)) / n_ctrl
    step_mj = min(bare() for _ in range(3)) / n_ctrl
    loop_mj = min(pd() for _ in range(3)) / n_ctrl
    pd_err = float(np.abs(mh.legs()[0] - ref.L[n_ctrl]).max())
    return dict(loop_hk=loop_hk, loop_py=loop_py, loop_hk_pd=loop_hk_pd, step_k=step_k, step_p=step_p, bare4=bare4, step_mj=step_mj, loop_mj=loop_mj,
                pd_err=pd_err, duration=duration, gap=mh.gap())


def print_timings(t: dict) -> None:
    us = lambda x: f"{x * 1e6:8.1f} us"  # noqa: E731
    rt = lambda x: f"{1e-3 / x:7.2f}x"  # noqa: E731
    print(f"Per 1 kHz control step, {t['duration']:g} s simulated, best of 3 (same run):")
    print(f"  {'':<44} {'time':>11} {'real-time':>9}")
    print(f"  (a) hexkit closed loop, paper-nominal, compiled {us(t['loop_hk'])} {rt(t['loop_hk'])}")
    print(f"  (a') the same, Python loop (kernel plant)       {us(t['loop_py'])} {rt(t['loop_py'])}")
    print(f"  (b) hexkit RK4 plant step, kernel              {us(t['step_k'])} {rt(t['step_k'])}")
    print(f"  (c) hexkit RK4 plant step, Pinocchio           {us(t['step_p'])} {rt(t['step_p'])}")
    print(f"  (d) 4 bare pin.constraintDynamics              {us(t['bare4'])} {rt(t['bare4'])}")
    print(f"  (e) MuJoCo mj_step (RK4)                       {us(t['step_mj'])} {rt(t['step_mj'])}")
    print(f"  (f) MuJoCo + Python PD loop on the circle      {us(t['loop_mj'])} {rt(t['loop_mj'])}")
    print(f"  (g) hexkit kernel plant + the same PD loop     {us(t['loop_hk_pd'])} {rt(t['loop_hk_pd'])}")
    print("  ratios:")
    print(f"    hexkit loop / MuJoCo loop            (a)/(f) {t['loop_hk'] / t['loop_mj']:6.2f}")
    print(f"    hexkit loop / MuJoCo step alone      (a)/(e) {t['loop_hk'] / t['step_mj']:6.2f}")
    print(f"    Python loop / compiled loop         (a')/(a) {t['loop_py'] / t['loop_hk']:6.2f}")
    print(f"    same PD loop, hexkit / MuJoCo        (g)/(f) {t['loop_hk_pd'] / t['loop_mj']:6.2f}")
    print(f"    hexkit kernel step / MuJoCo step     (b)/(e) {t['step_k'] / t['step_mj']:6.2f}")
    print(f"    Pinocchio RK4 step / MuJoCo step     (c)/(e) {t['step_p'] / t['step_mj']:6.2f}")
    print(f"    4 bare constraintDynamics / MuJoCo   (d)/(e) {t['bare4'] / t['step_mj']:6.2f}")
    print(f"  (MuJoCo PD loop: leg error at the end {t['pd_err'] * 1e3:.3f} mm, connect gap {t['gap']:.1e} m)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per timing run")
    ap.add_argument("--xml", type=Path, help="also write the generated MJCF here")
    ap.add_argument("--no-timing", action="store_true")
    args = ap.parse_args(argv)
    try:
        import mujoco
    except ImportError:
        print(INSTALL_HINT)
        return 0
    hexapod = hk.load()
    print(f"MuJoCo {mujoco.__version__}, Pinocchio {pin.__version__}")
    if args.xml:
        args.xml.write_text(build_mjcf(hexapod))
        print(f"MJCF written to {args.xml}")
    agreement(hexapod)
    if not args.no_timing:
        print_timings(timings(hexapod, args.duration))
    return 0


if __name__ == "__main__":
    sys.exit(main())
