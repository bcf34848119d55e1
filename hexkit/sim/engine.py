"""The compiled engine of :meth:`hexkit.sim.simulation.Simulation.run`: it hands the whole loop to
:func:`hexkit._kernel.loop.run_loop` in segments, with Pinocchio's cross-check between them.

The engine composes the components through their public kernel interfaces only (declared in
:mod:`hexkit._kernel.layout`; no private attributes, no switches on their classes):

- the controller's ``kernel_kind`` selects its branch of the kernel, ``kernel_params(plant)``
  gives its configuration (by the names of the ``ci`` / ``cf`` layouts), its nominal model and
  fixed arrays, ``kernel_state()`` / ``load_kernel_state()`` move its state in and out of a
  :class:`~hexkit._kernel.layout.ControllerArrays`, and ``filter`` is its F_0 filter;
- the sensor's ``kernel_kind`` (None: the kernel cannot run it), ``kernel_config()``,
  ``kernel_state()`` / ``load_kernel_state()``
  (:class:`~hexkit._kernel.layout.SensorArrays`) and ``kernel_noise(n)``;
- each filter's ``kernel_kind``, ``kernel_arrays()`` (state and coefficients) and ``load_kernel_state()``;
- the actuator's ``kernel_kind``, ``kernel_config()`` and ``kernel_state()`` /
  ``load_kernel_state()`` (:class:`~hexkit._kernel.layout.ActuatorArrays`);
- the plant's ``packed`` arrays (:class:`hexkit.model.dynamics.ReducedDynamics`).

:func:`unsupported` says why a simulation cannot run on it (then ``run`` uses the Python loop,
:meth:`~hexkit.sim.simulation.Simulation.step` per sample): a plant other than the compiled kernel
(``plant="pinocchio"`` is the plain Pinocchio route, on purpose), a controller or actuator
without a kernel kind (every class but the built-in ones; the built-in controllers' subclasses
too, since they may override ``step``), a sensor with an IMU, or a filter the kernel does not
run (order other than 2). A new component joins the compiled loop by declaring those methods and
its kind, fields and branch in the kernel (:mod:`hexkit._kernel.layout`).

A segment ends where the next cross-check against ``pin.constraintDynamics`` is due
(``verify_every`` samples, at the same samples as the Python loop checks) or after
:data:`SEGMENT` samples (the progress bar's granularity). Between segments every component's
state is in the arrays of :class:`CompiledLoop`; after the run they are written back into the
Python objects, so the run can go on sample by sample. The sensor noise of a run is drawn
beforehand from the sensor's own generator, the same numbers in the same order as
sample-by-sample draws. A call's :class:`~hexkit._kernel.layout.Status` becomes the message
:meth:`~hexkit.sim.simulation.Simulation.step` would give.
"""

from __future__ import annotations

import numpy as np

from .._kernel.layout import (
    CONFIG_FLOAT,
    CONFIG_INT,
    COUNT,
    COUNTS,
    INFO,
    STATUS_INFO,
    ActuatorArrays,
    ControllerArrays,
    ReferenceArrays,
    SensorArrays,
    Status,
    configure,
)
from .._kernel.loop import run_loop
from .._kernel.packed import same_geometry
from ..errors import ConvergenceError, DivergenceError, StrokeError
from ..model.dynamics import announce_compilation
from ..model.state import OMEGA, POSITION, QUATERNION, SIZE, VELOCITY

__all__ = ["CompiledLoop", "ENGINES", "SEGMENT", "unsupported"]

ENGINES = ("auto", "compiled", "python")
SEGMENT = 1000  # samples per compiled call at most (progress updates)


def unsupported(sim) -> str | None:
    """Why ``sim`` cannot run on the compiled loop (None: it can)."""
    c, act = sim.controller, sim.actuator
    if sim.plant_name != "kernel":
        return f"the {sim.plant_name!r} plant runs in Python"
    if getattr(c, "kernel_kind", None) is None:
        return f"controller {type(c).__name__} is not one of the compiled ones"
    if getattr(act, "kernel_kind", None) is None:
        return f"actuator {type(act).__name__} is not one of the compiled ones"
    if getattr(sim.sensor, "kernel_kind", None) is None:
        return "a sensor with an IMU"
    for flt in (sim.sensor.filter, c.filter):
        if flt is not None and flt.kernel_kind is None:
            return "a filter of order other than 2"
    return None


class CompiledLoop:
    """The arrays of one simulation for :func:`hexkit._kernel.loop.run_loop` (configuration and state)."""

    def __init__(self, sim):
        announce_compilation("loop")

        self.sim = sim
        c, act = sim.controller, sim.actuator
        ci = np.zeros(CONFIG_INT.size, dtype=np.int64)
        cf = np.zeros(CONFIG_FLOAT.size)
        params = c.kernel_params(sim.plant)
        configure(ci, cf, {"substeps": sim.substeps, "dt": sim.dt, "divergence": sim.divergence_limit,
                           "controller": c.kernel_kind, "actuator": act.kernel_kind,
                           "force_limit": sim.force_limit is not None,
                           "velocity_limit": sim.velocity_limit is not None})
        configure(ci, cf, sim.sensor.kernel_config())
        configure(ci, cf, params.config)
        configure(ci, cf, act.kernel_config())
        self.nominal = params.nominal
        configure(ci, cf, {"same_geometry": same_geometry(sim.plant.packed, self.nominal.packed)})
        self.ci, self.cf = ci, cf
        self.G_fixed, self.mass_properties = params.G_fixed, params.mass_properties
        g = sim.hexapod.geometry
        self.stroke = np.ascontiguousarray(np.stack([g.min_length, g.max_length]), dtype=float)
        self.f_lim = np.full(6, np.inf) if sim.force_limit is None else np.broadcast_to(sim.force_limit, (6,)).astype(float)
        self.v_lim = np.full(6, np.inf) if sim.velocity_limit is None else np.broadcast_to(sim.velocity_limit, (6,)).astype(float)

    # ------------------------------------------------------------------ state in / out
    def load(self, noise: np.ndarray) -> None:
        """Copy every component's state into arrays (the plant state x is shared in place);
        ``noise``: the sensor's draws for the samples to run."""
        sim = self.sim
        sim.x = np.ascontiguousarray(sim.x, dtype=float).copy()
        sim.F = np.asarray(sim.F, dtype=float).copy()
        sim.F_cmd = np.asarray(sim.F_cmd, dtype=float).copy()
        self.sensor = SensorArrays(**sim.sensor.kernel_state(), noise=noise)
        self.ctrl = ControllerArrays.blank()._replace(**sim.controller.kernel_state(), G_fixed=self.G_fixed,
                                                      mass_properties=self.mass_properties)
        self.act = ActuatorArrays.blank()._replace(**sim.actuator.kernel_state())
        self.counts = COUNTS.pack({"force_saturated": sim.n_force_saturated,
                                   "velocity_limited": sim.n_velocity_limited}, np.int64)

    def store(self) -> None:
        """Write the arrays back into the Python objects."""
        sim = self.sim
        sim.sensor.load_kernel_state(self.sensor)
        sim.controller.load_kernel_state(self.ctrl)
        sim.actuator.load_kernel_state(self.act, sim.F)
        sim.n_force_saturated = int(self.counts[COUNT.force_saturated])
        sim.n_velocity_limited = int(self.counts[COUNT.velocity_limited])

    # ------------------------------------------------------------------ running
    def run(self, ref, log: dict, n: int, bar=None) -> tuple[int, str]:
        """Run ``n`` samples of reference ``ref`` (rows from the current sample), logging into
        ``log``; returns (samples done, divergence message or "")."""
        sim = self.sim
        noise = sim.sensor.kernel_noise(n)
        self.load(noise)
        arrays = ReferenceArrays(*(np.ascontiguousarray(getattr(ref, f), dtype=float) for f in ReferenceArrays._fields))
        log_x = np.zeros((n, SIZE))
        info = np.zeros(STATUS_INFO.size)
        (p_ints, p_floats), (n_ints, n_floats) = sim.plant.packed, self.nominal.packed
        limits = (self.stroke, self.f_lim, self.v_lim)
        i, message = 0, ""
        try:
            while i < n:
                k = sim.k
                every = sim.verify_every
                if every and k % every == 0:
                    sim.verify_plant(k * sim.dt)
                end = min(n, i + SEGMENT, i + (every - k % every) if every else n)
                sl = slice(i, end)
                status, done = run_loop(
                    p_ints, p_floats, n_ints, n_floats, self.ci, self.cf, limits,
                    ReferenceArrays(*(a[sl] for a in arrays)), self.sensor._replace(noise=noise[sl]),
                    self.ctrl, self.act, sim.x, sim.F, sim.F_cmd, self.counts,
                    (log["L"][sl], log["Ldot"][sl], log["F"][sl], log_x[sl], log["closure_residual"][sl],
                     log["F_cmd"][sl]), info, k)
                sim.k += done
                i += done
                if bar is not None:
                    bar.update(done)
                if status != Status.OK:
                    message = self._message(Status(status), sim.k * sim.dt, info)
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

    def _message(self, status: Status, t: float, info: np.ndarray) -> str:
        """The words of :meth:`hexkit.sim.simulation.Simulation.step` for a compiled status."""
        sim = self.sim
        at = f"t = {t:.4f} s"
        leg, value, iterations = int(info[INFO.leg]), float(info[INFO.value]), int(info[INFO.iterations])
        g = sim.hexapod.geometry
        failed = f"stopped at {at}: controller failed: "
        if status == Status.STROKE:
            return f"diverged at {at}: leg {leg} length {value:.4f} m left the stroke"
        if status == Status.NONFINITE_STATE:
            return f"diverged at {at}: non-finite state"
        if status == Status.LEG_ERROR:
            return f"diverged at {at}: leg error {value * 1e3:.1f} mm above the {sim.divergence_limit * 1e3:.0f} mm limit"
        if status == Status.INDI_G_NOT_PD:
            return failed + f"nominal G is not positive definite at {at}"
        if status == Status.FK_SINGULAR:
            return failed + f"forward kinematics hit a singular leg Jacobian at iteration {iterations + 1}"
        if status == Status.FK_NOT_CONVERGED:
            return failed + str(ConvergenceError("forward kinematics did not converge", value, iterations))
        if status == Status.H_SINGULAR:
            return failed + f"leg Jacobian singular at {at}"
        if status == Status.G_SINGULAR:
            return failed + f"nominal G is singular at {at}"
        if status == Status.PID_G_SINGULAR:
            return failed + f"G is singular at the reference pose, t = {t:.4f} s"
        if status == Status.NONFINITE_FORCE:
            return f"diverged at {at}: controller returned non-finite forces"
        if status == Status.PLANT_MASS_MATRIX:
            return f"diverged at {at}: reduced mass matrix T^T M T is not positive definite at {at} (singular pose?)"
        if status == Status.PLANT_NONFINITE:
            return f"diverged at {at}: plant state became non-finite at t = {t + sim.dt:.4f} s"
        if status == Status.PLANT_ACTUATOR_NONFINITE:
            return f"diverged at {at}: plant or actuator state became non-finite at t = {t + sim.dt:.4f} s"
        if status == Status.FK_STROKE:
            return failed + str(StrokeError(leg, value, (float(g.min_length[leg]), float(g.max_length[leg]))))
        if status == Status.NOMINAL_MASS_MATRIX:
            return failed + f"the nominal model's reduced mass matrix is not positive definite at {at} (singular pose?)"
        return f"stopped at {at}: compiled loop status {status.name}"  # pragma: no cover - all statuses above
