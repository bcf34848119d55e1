"""Incremental Nonlinear Dynamic Inversion in leg space (Eqs. 13-17, 20, 24).

F = F_0 + G_n^-1 (nu - L_ddot_0). G_n is the controller's nominal effectiveness matrix, from
the true state ("state"), the reference set-point (Eq. 24, "setpoint") or the neutral pose
("neutral"), with the full model (legs included, the nominal Pinocchio model) or the platform
only (the simplified M_s). ``mass_scale`` multiplies the nominal platform mass and inertia.

F_0 is the force that produced the measured acceleration L_ddot_0. With the second-difference
estimate of :mod:`hexkit.devices.sensors` that is the mean of F_{k-1-d} and F_{k-2-d} (d: sensor delay);
with the true acceleration, F_{k-1}. ``synchronised=False`` uses F_{k-1} whatever the sensor (the
naive choice, kept to show why alignment matters). With G_n = G the loop then has the companion
eigenvalues of z^2 - mu (z + 1) / 2 (synchronised) or z - mu (naive) per eigenvalue mu of
I - G_n^-1 G; see :mod:`hexkit.studies.margins` for the margin.

Beyond the paper (synchronised filtering, Smeur, de Croon and Chu, "Adaptive incremental
nonlinear dynamic inversion for attitude control of micro air vehicles", JGCD 39(3), 2016):

- Actuator dynamics (``actuator``, an :class:`hexkit.devices.actuators.ActuatorParams`): the applied
  force is not the command, and it is not measured. The controller runs its own copy of the
  nominal actuator model (a first-order lag with the same saturations;
  :meth:`~hexkit.devices.actuators.ActuatorParams.nominal_lag` for the hydraulic model) on its commands
  and takes F_0 from the modelled force, weighted over the two periods exactly as the second
  difference weights the acceleration (:class:`hexkit.devices.actuators.IntervalForces`). With
  saturation this is also the anti-windup: F_0 never runs ahead of what the actuator can give.
- Acceleration filter (the sensor's ``accel_filter_hz``): the aligned F_0 sequence passes through
  an identical Butterworth filter, so that L_ddot_0 and F_0 carry the same lag and their
  difference, the disturbance estimate, stays consistent.

The three parts of the synchronisation can be switched one at a time (``f0_timing``,
``f0_filter``, ``actuator``), to see which one matters:

- ``f0_timing="aligned"``: F_0 weighted over the window the acceleration estimate measured
  (above); ``"last"``: the newest force, not aligned with that window (the last command
  F_{k-1}, or with an actuator model its modelled force at t_k);
- ``f0_filter``: F_0 passes through the acceleration filter (when the sensor has one);
- ``actuator``: F_0 from the controller's actuator model rather than from the commands.

``synchronised=True`` (default) means aligned, filtered and with the actuator model when one is
given; ``synchronised=False`` means F_0 = the last command, unfiltered, whatever the sensor and
actuator (only the acceleration is filtered); ``f0_timing`` / ``f0_filter`` override either.
"""

from __future__ import annotations

import numpy as np

from .._kernel.layout import (
    MASS_PROPERTIES,
    ControllerKind,
    ControllerParams,
    Feedforward,
    GModel,
    GSource,
    option_code,
)
from .._kernel.tree import spd_solve
from ..devices.actuators import ActuatorParams, IntervalForces, LagActuator
from ..devices.filters import ButterworthLowPass
from ..devices.sensors import SensorParams
from ..errors import ParameterError, SingularPoseError, UnknownOptionError
from ..model.dynamics import ReducedDynamics
from ..model.kinematics import Pose
from ..model.loader import HexapodModel
from ..validate import limited
from .nominal import NominalG  # the G_n options live in hexkit.control.nominal
from .protocol import LoopGains

__all__ = ["F0_TIMINGS", "IndiController", "resolve_f0"]

F0_TIMINGS = ("aligned", "last")



def resolve_f0(synchronised: bool, f0_timing: str | None = None, f0_filter: bool | None = None):
    """The F_0 synchronisation actually used, (timing, filtered, uses the actuator model), from
    ``synchronised`` and the optional per-part overrides (module docstring).

    Raises:
        UnknownOptionError: an unknown ``f0_timing``.
    """
    if f0_timing is None:
        f0_timing = "aligned" if synchronised else "last"
    if f0_timing not in F0_TIMINGS:
        raise UnknownOptionError("F_0 timing", f0_timing, F0_TIMINGS)
    f0_filter = synchronised if f0_filter is None else bool(f0_filter)
    return f0_timing, f0_filter, bool(synchronised or f0_timing == "aligned")


class IndiController:
    """INDI leg-force controller.

    Args:
        hexapod: The (true-geometry) model; its inertias are the nominal ones.
        gains: Outer loop, Eq. (17).
        g_source, g_model, mass_scale: Shorthand for ``nominal`` (where G_n is evaluated, with
            which model, nominal / true platform mass; :class:`hexkit.control.nominal.NominalG`).
        sensor: The sensor the measured acceleration comes from (for the F_0 alignment).
        synchronised: Align F_0 with the acceleration estimate (default) or use F_{k-1}.
        rate_hz: Control rate in [Hz] (for the acceleration filter and the actuator model).
        actuator: Nominal actuator model (None: ideal force generators, the paper).
        f0_timing: "aligned" or "last" (None: from ``synchronised``).
        f0_filter: Filter F_0 like the acceleration (None: from ``synchronised``).
        nominal: The G_n specification (instead of the three shorthands).
    """

    def __init__(self, hexapod: HexapodModel, gains: LoopGains = LoopGains(), g_source: str = "state",
                 g_model: str = "full", mass_scale: float = 1.0, sensor: SensorParams = SensorParams(),
                 synchronised: bool = True, rate_hz: float = 1000.0, actuator: ActuatorParams | None = None,
                 f0_timing: str | None = None, f0_filter: bool | None = None, nominal: NominalG | None = None):
        if nominal is None:
            nominal = NominalG(g_source, g_model, mass_scale)
        elif (g_source, g_model, mass_scale) != ("state", "full", 1.0):
            raise ParameterError("nominal", "give either nominal or g_source / g_model / mass_scale, not both")
        rate_hz = limited(rate_hz, "rate_hz", "rate_hz")
        self.hexapod, self.gains, self.nominal = hexapod, gains, nominal
        self.synchronised, self.dt = synchronised, 1.0 / rate_hz
        self.name = f"INDI ({nominal.label})"
        self._G = nominal.evaluator(hexapod)
        self._true_acc = sensor.acceleration == "true"
        f0_timing, f0_filter, use_model = resolve_f0(synchronised, f0_timing, f0_filter)
        self.f0_timing, self.f0_filter = f0_timing, f0_filter
        if self._true_acc or f0_timing == "last":
            self._weights = {1: 1.0}
        else:
            d = sensor.delay_samples
            self._weights = {1 + d: 0.5, 2 + d: 0.5}
        self._history = [np.zeros(6)] * (max(self._weights) + 1)
        # The controller's copy of the actuator (only when it has dynamics or saturation).
        self._actuator = None
        if use_model and actuator is not None and not (actuator.is_ideal and actuator.force_limit_N is None):
            self._actuator = LagActuator(actuator.nominal_lag())
            self._intervals = []
        self._filter = None
        if f0_filter and sensor.accel_filter_hz is not None:
            self._filter = ButterworthLowPass(sensor.accel_filter_hz, rate_hz)
        self.actuator_model = None if self._actuator is None else actuator.nominal_lag()
        extras = []
        if self._actuator is not None:
            bw = self.actuator_model.bandwidth_hz
            extras.append("actuator model" + (f" {bw:g} Hz" if bw else ""))
        if self._filter is not None:
            extras.append("filtered F_0")
        if sensor.delay_samples and f0_timing == "aligned" and not self._true_acc:
            extras.append(f"F_0 delayed {sensor.delay_samples}")
        if not synchronised and (sensor.accel_filter_hz is not None or actuator is not None):
            extras.append("unsynchronised")
        elif f0_timing == "last" and not self._true_acc:
            extras.append("F_0 = last")
        elif sensor.accel_filter_hz is not None and not f0_filter:
            extras.append("unfiltered F_0")
        if extras:
            self.name = self.name[:-1] + ", " + ", ".join(extras) + ")"
        g = hexapod.geometry
        self._neutral = Pose(g.neutral_position, g.neutral_rotation)
        self._G_neutral = None
        self.last_G = None

    @property
    def g_source(self) -> str:
        return self.nominal.source

    @property
    def g_model(self) -> str:
        return self.nominal.model

    @property
    def mass_scale(self) -> float:
        return self.nominal.mass_scale

    def nominal_effectiveness(self, pose: Pose) -> np.ndarray:
        """G_n at ``pose`` (6, 6) [1/kg]."""
        return self._G(pose)

    def reset(self, forces: np.ndarray) -> None:
        forces = np.asarray(forces, dtype=float)
        self._history = [forces.copy() for _ in self._history]
        if self._actuator is not None:
            self._actuator.reset(forces)
            F = self._actuator.force
            n = max(self._weights) + 1
            self._intervals = [self._actuator.interval(F, self.dt) for _ in range(n)]
        if self._filter is not None:
            self._filter.reset(self._aligned_force() if self._actuator is not None else forces)

    def _aligned_force(self) -> np.ndarray:
        """F_0 before filtering: the force the acceleration estimate measured."""
        if self._actuator is None:
            h = self._history
            return sum(w * h[-j] for j, w in self._weights.items())
        iv = self._intervals
        if self._true_acc or self.f0_timing == "last":
            return iv[-1].end  # the modelled force at t_k
        # Second difference at k: triangle over [t_{k-2-d}, t_{k-d}] (IntervalForces).
        j = min(self._weights)  # 1 + d
        return 0.5 * iv[-j - 1].rising + 0.5 * iv[-j].falling

    def force_base(self) -> np.ndarray:
        """F_0 (6,) [N], aligned with the acceleration measurement (before filtering)."""
        return self._aligned_force()

    def step(self, measurement, reference) -> np.ndarray:
        if self.g_source == "neutral":
            G = self._neutral_G()
        else:
            pose = measurement.pose if self.g_source == "state" else reference.pose
            G = self.nominal_effectiveness(pose)
        self.last_G = G
        nu = self.gains.virtual_control(measurement, reference)
        dF = np.empty(6)
        if not spd_solve(G, nu - measurement.Ldd, dF):  # G_n is symmetric positive definite
            raise SingularPoseError(f"nominal G is not positive definite at t = {measurement.t:.4f} s")
        F0 = self._aligned_force()
        if self._filter is not None:
            F0 = self._filter.step(F0)
        F = F0 + dF
        self._history.append(F)
        del self._history[0]
        if self._actuator is not None:
            self._intervals.append(self._actuator.advance(F, self.dt))
            del self._intervals[0]
        return F

    # -- the compiled loop's interface (hexkit._kernel.layout)
    @property
    def kernel_kind(self) -> ControllerKind | None:
        """:attr:`~hexkit._kernel.layout.ControllerKind.INDI` for this class; None for a subclass,
        which may change ``step`` (the compiled loop would not run the change)."""
        return ControllerKind.INDI if type(self) is IndiController else None

    @property
    def filter(self) -> ButterworthLowPass | None:
        """The F_0 filter (None: unfiltered F_0)."""
        return self._filter

    def _neutral_G(self) -> np.ndarray:
        if self._G_neutral is None:
            self._G_neutral = self.nominal_effectiveness(self._neutral)
        return self._G_neutral

    def kernel_params(self, plant) -> ControllerParams:
        """Configuration, nominal model and fixed arrays for the compiled loop. ``plant`` is the
        simulation's (a :class:`hexkit.model.dynamics.ReducedDynamics`); with the platform-only
        G_n only the geometry of the nominal model counts, and ``plant`` serves when it is of
        this controller's hexapod."""
        window = sorted(self._weights)
        config = {"feedforward": option_code(Feedforward, self.gains.feedforward),
                  "g_source": option_code(GSource, self.g_source), "g_model": option_code(GModel, self.g_model),
                  "kp": self.gains.kp, "kd": self.gains.kd,
                  "f0_window": window != [1], "f0_delay": window[0] - 1, "f0_model": self._actuator is not None,
                  "f0_filter": self._filter is not None, "f0_end": self._true_acc or self.f0_timing == "last"}
        if self._actuator is not None:
            a = self._actuator
            config.update(ctrl_tau=a.tau, ctrl_rate=a.rate, ctrl_limit=a.limit)
        G_fixed, mass = np.zeros((6, 6)), np.zeros(MASS_PROPERTIES.size)
        if self.g_source == "neutral":
            G_fixed = np.ascontiguousarray(self._neutral_G(), dtype=float)
        if self._G.plant is not None:
            nominal = self._G.plant
        else:  # the platform model needs the controller's geometry only (H)
            nominal = plant if self.hexapod is plant.hexapod else ReducedDynamics(self.hexapod)
            mp = self._G.mass_properties
            mass = MASS_PROPERTIES.pack({"mass": mp.platform_mass, "com": mp.platform_cog, "inertia": mp.platform_inertia},
                                        float)
        return ControllerParams(config, nominal, G_fixed, mass)

    def kernel_state(self) -> dict:
        """The state for the compiled loop, keyed by :class:`hexkit._kernel.layout.ControllerArrays`
        fields (copies): the command history, the actuator model's interval forces and force,
        the F_0 filter's state and coefficients."""
        state = {"history": np.array(self._history, dtype=float)}
        if self._actuator is not None:
            state["intervals"] = np.array([[iv.start, iv.rising, iv.falling, iv.end] for iv in self._intervals],
                                          dtype=float)
            state["model_force"] = np.asarray(self._actuator.force, dtype=float).copy()
        if self._filter is not None:
            state.update(zip(("filter_z", "b", "a"), self._filter.kernel_arrays()))
        return state

    def load_kernel_state(self, arrays) -> None:
        """Take the state back from the compiled loop's :class:`hexkit._kernel.layout.ControllerArrays`
        (and its last G_n, when a sample set it)."""
        if np.isfinite(arrays.G_last).all():
            self.last_G = arrays.G_last.copy()
        self._history = [row.copy() for row in arrays.history]
        if self._actuator is not None:
            self._intervals = [IntervalForces(*(r.copy() for r in iv)) for iv in arrays.intervals]
            self._actuator.force = arrays.model_force.copy()
        if self._filter is not None:
            self._filter.load_kernel_state(arrays.filter_z)
