"""The compiled engine of :meth:`hexkit.sim.simulation.Simulation.run`: it hands the whole loop to
:func:`hexkit._kernel.loop.run_loop` in segments, with Pinocchio's cross-check between them.

:func:`unsupported` says why a simulation cannot run on it (then ``run`` uses the Python loop,
:meth:`~hexkit.sim.simulation.Simulation.step` per sample): a plant other than the compiled kernel
(``plant="pinocchio"`` is the plain Pinocchio route, on purpose), a controller other than the
three built-in ones (a subclass may override ``step``), or a sensor with an IMU.

A segment ends where the next cross-check against ``pin.constraintDynamics`` is due
(``verify_every`` samples, at the same samples as the Python loop checks) or after
:data:`SEGMENT` samples (the progress bar's granularity). Between segments every component's
state is in the arrays of :class:`CompiledLoop`; after the run they are written back into the
Python objects (sensor history and filter, controller history, actuator state), so the run can
go on sample by sample. The sensor noise of a run is drawn beforehand from the sensor's own
generator, the same numbers in the same order as sample-by-sample draws.
"""

from __future__ import annotations

import numpy as np

from ..control import IndiController, NdiController, PidController
from ..control.nominal import G_SOURCES
from ..control.protocol import FEEDFORWARDS
from ..devices.actuators import GL_NODES, GL_WEIGHTS, HydraulicActuator, IdealActuator, IntervalForces, LagActuator
from ..errors import ConvergenceError, DivergenceError, StrokeError
from ..model.state import OMEGA, POSITION, QUATERNION, SIZE, VELOCITY

__all__ = ["ENGINES", "SEGMENT", "CompiledLoop", "unsupported"]

ENGINES = ("auto", "compiled", "python")
SEGMENT = 1000  # samples per compiled call at most (progress updates)


def unsupported(sim) -> str | None:
    """Why ``sim`` cannot run on the compiled loop (None: it can)."""
    if sim.plant_name != "kernel":
        return f"the {sim.plant_name!r} plant runs in Python"
    if type(sim.controller) not in (IndiController, NdiController, PidController):
        return f"controller {type(sim.controller).__name__} is not one of the compiled ones"
    if sim.sensor_params.imu is not None:
        return "a sensor with an IMU"
    for flt in (sim.sensor.filter, getattr(sim.controller, "_filter", None)):
        if flt is not None and flt.order != 2:
            return "a filter of order other than 2"
    return None


def _filter_args(flt):
    if flt is None:
        return np.zeros(3), np.zeros(3), np.zeros((2, 6))
    return flt.b.copy(), flt.a.copy(), flt._z.copy()


class CompiledLoop:
    """The arrays of one simulation for :func:`hexkit._kernel.loop.run_loop` (configuration and state)."""

    def __init__(self, sim):
        from .._kernel import loop_parts as L
        from .._kernel.packed import same_geometry
        from ..model.dynamics import ReducedDynamics, _announce_compilation

        _announce_compilation("loop")

        self.sim = sim
        c, sp, act = sim.controller, sim.sensor_params, sim.actuator
        ci = np.zeros(L.CI_SIZE, dtype=np.int64)
        cf = np.zeros(L.CF_SIZE)
        ci[L.CI_SUBSTEPS] = sim.substeps
        ci[L.CI_SENSOR_TRUE] = sp.acceleration == "true"
        ci[L.CI_DELAY] = sp.delay_samples
        ci[L.CI_NOISE] = sp.noise_std > 0
        ci[L.CI_SENSOR_FILTER] = sim.sensor.filter is not None
        cf[L.CF_DT], cf[L.CF_DIVERGENCE], cf[L.CF_QUANT] = sim.dt, sim.divergence_limit, sp.quantisation
        cf[L.CF_FK_TOL] = 1e-10
        self.G_fixed = np.zeros((6, 6))
        self.mp = np.zeros(13)
        nominal = sim.plant
        if isinstance(c, IndiController):
            ci[L.CI_CONTROLLER] = 0
            ci[L.CI_FEEDFORWARD] = FEEDFORWARDS.index(c.gains.feedforward)
            ci[L.CI_G_SOURCE] = G_SOURCES.index(c.g_source)
            ci[L.CI_G_MODEL] = 0 if c.g_model == "full" else 1
            cf[L.CF_KP], cf[L.CF_KD] = c.gains.kp, c.gains.kd
            window = sorted(c._weights)
            ci[L.CI_F0_WINDOW] = window != [1]
            ci[L.CI_F0_DELAY] = window[0] - 1
            ci[L.CI_F0_MODEL] = c._actuator is not None
            ci[L.CI_F0_FILTER] = c._filter is not None
            ci[L.CI_F0_END] = c._true_acc or c.f0_timing == "last"
            if c._actuator is not None:
                a = c._actuator
                cf[L.CF_CTRL_TAU], cf[L.CF_CTRL_RATE], cf[L.CF_CTRL_LIMIT] = a.tau, a.rate, a.limit
            if c.g_source == "neutral":
                if c._G_neutral is None:
                    c._G_neutral = c.nominal_effectiveness(c._neutral)
                self.G_fixed = np.ascontiguousarray(c._G_neutral, dtype=float)
            if c._G.plant is not None:
                nominal = c._G.plant
            else:  # the platform model needs the controller's geometry only (H)
                nominal = sim.plant if c.hexapod is sim.hexapod else ReducedDynamics(c.hexapod)
                mp = c._G.mass_properties
                self.mp = np.concatenate([[mp.platform_mass], mp.platform_cog, np.ravel(mp.platform_inertia)])
        elif isinstance(c, NdiController):
            ci[L.CI_CONTROLLER] = 1
            ci[L.CI_FEEDFORWARD] = FEEDFORWARDS.index(c.gains.feedforward)
            cf[L.CF_KP], cf[L.CF_KD] = c.gains.kp, c.gains.kd
            nominal = c._plant
        else:
            ci[L.CI_CONTROLLER] = 2
            ci[L.CI_PID_FF] = c.gains.gravity_feedforward
            cf[L.CF_KP], cf[L.CF_KD], cf[L.CF_KI] = c.kp, c.kd, c.ki
            nominal = c._plant
        if isinstance(act, LagActuator):
            ci[L.CI_ACTUATOR] = 1
            cf[L.CF_ACT_TAU], cf[L.CF_ACT_RATE], cf[L.CF_ACT_LIMIT] = act.tau, act.rate, act.limit
        elif isinstance(act, HydraulicActuator):
            h = act.h
            ci[L.CI_ACTUATOR] = 2
            ci[L.CI_HYD_FF] = h.velocity_feedforward
            cf[L.CF_ACT_LIMIT] = act.limit
            cf[L.CF_HYD_AREA], cf[L.CF_HYD_PS] = h.piston_area_m2, h.supply_pressure_Pa
            cf[L.CF_HYD_QN], cf[L.CF_HYD_DPN] = h.rated_flow_m3_per_s, h.rated_pressure_drop_Pa
            cf[L.CF_HYD_KQ], cf[L.CF_HYD_CP], cf[L.CF_HYD_KF] = act.k_q, act.c_p, act.K_F
            cf[L.CF_HYD_TAUV], cf[L.CF_HYD_LEAK] = act.tau_v, h.leakage_m3_per_s_Pa
        ci[L.CI_FORCE_LIMIT] = sim.force_limit is not None
        ci[L.CI_VELOCITY_LIMIT] = sim.velocity_limit is not None
        ci[L.CI_SAME_GEOMETRY] = same_geometry((sim.plant._ints, sim.plant._floats), (nominal._ints, nominal._floats))
        self.ci, self.cf, self.nominal = ci, cf, nominal
        g = sim.hexapod.geometry
        self.stroke = np.ascontiguousarray(np.stack([g.min_length, g.max_length]), dtype=float)
        self.f_lim = np.full(6, np.inf) if sim.force_limit is None else np.broadcast_to(sim.force_limit, (6,)).astype(float)
        self.v_lim = np.full(6, np.inf) if sim.velocity_limit is None else np.broadcast_to(sim.velocity_limit, (6,)).astype(float)
        self.bias = np.broadcast_to(np.asarray(sp.bias, dtype=float), (6,)).copy()
        self.gl = (GL_NODES.copy(), GL_WEIGHTS.copy())  # the lag interval forces' quadrature

    # ------------------------------------------------------------------ state in / out
    def load(self) -> None:
        """Copy every component's state into arrays (the plant state x is shared in place)."""
        sim, c = self.sim, self.sim.controller
        sim.x = np.ascontiguousarray(sim.x, dtype=float).copy()
        sim.F = np.asarray(sim.F, dtype=float).copy()
        sim.F_cmd = np.asarray(sim.F_cmd, dtype=float).copy()
        s = sim.sensor
        rows = 3 + sim.sensor_params.delay_samples
        self.hist = np.zeros((rows, 6))
        self.nh = np.array([len(s._hist)], dtype=np.int64)
        if s._hist:
            self.hist[:len(s._hist)] = np.array(s._hist)
        self.sens_b, self.sens_a, self.sens_z = _filter_args(s.filter)
        self.c_hist = np.zeros((2, 6))
        self.c_iv = np.zeros((2, 4, 6))
        self.c_force = np.zeros(6)
        self.ctrl_b, self.ctrl_a, self.c_z = _filter_args(getattr(c, "_filter", None))
        self.pid = np.zeros(8)
        self.fk_c, self.fk_R = np.zeros(3), np.eye(3)
        if isinstance(c, IndiController):
            self.c_hist = np.array(c._history, dtype=float)
            if c._actuator is not None:
                self.c_iv = np.array([[iv.start, iv.rising, iv.falling, iv.end] for iv in c._intervals], dtype=float)
                self.c_force = np.asarray(c._actuator.force, dtype=float).copy()
        elif isinstance(c, NdiController):
            self.fk_c = np.array(c._pose.position, dtype=float)
            self.fk_R = np.array(c._pose.rotation, dtype=float)
        else:
            self.pid[:6] = c._integral
            if c._last_t is not None:
                self.pid[6], self.pid[7] = c._last_t, 1.0
        act = sim.actuator
        self.act_f = np.asarray(act.force, dtype=float).copy() if isinstance(act, LagActuator) else np.zeros(6)
        self.act_z = np.asarray(act.z, dtype=float).copy() if isinstance(act, HydraulicActuator) else np.zeros(12)
        self.counts = np.array([sim.n_force_saturated, sim.n_velocity_limited], dtype=np.int64)

    def store(self) -> None:
        """Write the arrays back into the Python objects."""
        sim, c = self.sim, self.sim.controller
        s = sim.sensor
        s._hist = [row.copy() for row in self.hist[:int(self.nh[0])]]
        if s.filter is not None:
            s.filter._z = self.sens_z.copy()
        if not isinstance(c, PidController) and np.isfinite(self.G_last).all():
            c.last_G = self.G_last.copy()
        if isinstance(c, IndiController):
            c._history = [row.copy() for row in self.c_hist]
            if c._actuator is not None:
                c._intervals = [IntervalForces(*(r.copy() for r in iv)) for iv in self.c_iv]
                c._actuator.force = self.c_force.copy()
            if c._filter is not None:
                c._filter._z = self.c_z.copy()
        elif isinstance(c, NdiController):
            from ..model.kinematics import Pose

            c._pose = Pose(self.fk_c.copy(), self.fk_R.copy())
        else:
            c._integral = self.pid[:6].copy()
            c._last_t = float(self.pid[6]) if self.pid[7] else None
        if isinstance(sim.actuator, LagActuator):
            sim.actuator.force = self.act_f.copy()
        elif isinstance(sim.actuator, HydraulicActuator):
            sim.actuator.z = self.act_z.copy()
        elif isinstance(sim.actuator, IdealActuator):
            sim.actuator.force = sim.F.copy()
        sim.n_force_saturated, sim.n_velocity_limited = int(self.counts[0]), int(self.counts[1])

    # ------------------------------------------------------------------ running
    def run(self, ref, log: dict, n: int, bar=None) -> tuple[int, str]:
        """Run ``n`` samples of reference ``ref`` (rows from the current sample), logging into
        ``log``; returns (samples done, divergence message or "")."""
        from .._kernel.loop import run_loop

        sim = self.sim
        self.load()
        noise = np.zeros((0, 6))
        sp = sim.sensor_params
        if sp.noise_std and sp.acceleration != "true":
            noise = sim.sensor._rng.normal(0.0, sp.noise_std, size=(n, 6))
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (ref.L, ref.Ld, ref.Ldd, ref.position, ref.rotation)]
        log_x = np.zeros((n, SIZE))
        info = np.zeros(3)
        self.G_last = np.full((6, 6), np.nan)
        p, nom = sim.plant, self.nominal
        limits = (self.stroke, self.f_lim, self.v_lim)
        i, message = 0, ""
        try:
            while i < n:
                k = sim.k
                every = sim.verify_every
                if every and k % every == 0:
                    sim._verify(k * sim.dt)
                end = min(n, i + SEGMENT, i + (every - k % every) if every else n)
                sl = slice(i, end)
                status, done = run_loop(
                    p._ints, p._floats, nom._ints, nom._floats, self.ci, self.cf, limits, self.gl,
                    tuple(a[sl] for a in arrays),
                    (self.hist, self.nh, self.sens_z, self.sens_b, self.sens_a, self.bias,
                     noise[sl] if noise.shape[0] else noise),
                    (self.c_hist, self.c_iv, self.c_force, self.c_z, self.ctrl_b, self.ctrl_a, self.G_fixed, self.mp,
                     self.pid, self.fk_c, self.fk_R, self.G_last),
                    (self.act_f, self.act_z), sim.x, sim.F, sim.F_cmd, self.counts,
                    (log["L"][sl], log["Ldot"][sl], log["F"][sl], log_x[sl], log["closure_residual"][sl],
                     log["F_cmd"][sl]), info, k)
                sim.k += done
                i += done
                if bar is not None:
                    bar.update(done)
                if status != 0:
                    message = self._message(status, sim.k * sim.dt, info)
                    break
        except DivergenceError as exc:  # the cross-check with Pinocchio failed
            message = str(exc)
        finally:
            self.store()
        for key, part in (("platform_position", POSITION), ("platform_quat_xyzw", QUATERNION),
                          ("platform_velocity", VELOCITY), ("platform_omega", OMEGA)):
            log[key][:i] = log_x[:i, part]  # the kernel logged the quaternion normalised
        log["L_ref"][:i], log["Ldot_ref"][:i] = ref.L[:i], ref.Ld[:i]
        return i, message

    def _message(self, status: int, t: float, info: np.ndarray) -> str:
        """The words of :meth:`hexkit.sim.simulation.Simulation.step` for a compiled status code."""
        sim = self.sim
        at = f"t = {t:.4f} s"
        leg, value = int(info[0]), float(info[1])
        g = sim.hexapod.geometry
        failed = f"stopped at {at}: controller failed: "
        if status == 1:
            return f"diverged at {at}: leg {leg} length {value:.4f} m left the stroke"
        if status == 2:
            return f"diverged at {at}: non-finite state"
        if status == 3:
            return f"diverged at {at}: leg error {value * 1e3:.1f} mm above the {sim.divergence_limit * 1e3:.0f} mm limit"
        if status == 4:
            return failed + f"nominal G is not positive definite at {at}"
        if status == 5:
            return failed + f"forward kinematics hit a singular leg Jacobian at iteration {int(info[2]) + 1}"
        if status == 6:
            return failed + str(ConvergenceError("forward kinematics did not converge", value, int(info[2])))
        if status == 7:
            return failed + f"leg Jacobian singular at {at}"
        if status == 8:
            if isinstance(sim.controller, PidController):
                return failed + f"G is singular at the reference pose, t = {t:.4f} s"
            return failed + f"nominal G is singular at {at}"
        if status == 9:
            return f"diverged at {at}: controller returned non-finite forces"
        if status == 10:
            return f"diverged at {at}: reduced mass matrix T^T M T is not positive definite at {at} (singular pose?)"
        if status == 11:
            what = "plant or actuator state" if isinstance(sim.actuator, HydraulicActuator) else "plant state"
            return f"diverged at {at}: {what} became non-finite at t = {t + sim.dt:.4f} s"
        if status == 12:
            return failed + str(StrokeError(leg, value, (float(g.min_length[leg]), float(g.max_length[leg]))))
        if status == 13:
            return failed + f"the nominal model's reduced mass matrix is not positive definite at {at} (singular pose?)"
        return f"stopped at {at}: compiled loop status {status}"  # pragma: no cover - all codes above

