"""Actuator models between the controller's force command and the force the legs get.

The paper runs ideal force generators (the command is the leg force). Two models replace that:

- ``"lag"``: a first-order lag, tau = 1 / (2 pi ``bandwidth_hz``), with optional force and
  rate saturation, per leg; with the command held over a period its solution is closed-form
  (:meth:`LagActuator.profile`), which the plant's RK4 stages evaluate at their own times;
- ``"hydraulic"``: a force-controlled servo-hydraulic actuator (spool lag, valve flow with its
  sqrt pressure law, oil compressibility, leakage, its own force loop with velocity
  feed-forward; the load-pressure model of Merritt 1967), integrated jointly with the plant
  (:func:`rk4_coupled`). Its default parameters (:class:`HydraulicParams`) are assumed values
  for a SIMONA-class actuator, not SRS data.

The equations, the symbols and the approximations each model makes are in ``docs/actuators.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, NamedTuple, Protocol

import numpy as np

from .errors import ParameterError, UnknownOptionError
from .hydraulics import HydraulicActuator, HydraulicParams, rk4_coupled

__all__ = [
    "ACTUATOR_MODELS",
    "Actuator",
    "ActuatorParams",
    "HydraulicActuator",
    "HydraulicParams",
    "IdealActuator",
    "IntervalForces",
    "LagActuator",
    "make_actuator",
    "rk4_coupled",
]

ACTUATOR_MODELS = ("lag", "hydraulic")

# Gauss-Legendre nodes and weights on [0, 1] (4 points: exact for polynomials of degree <= 7),
# for the interval forces of the lag (also the compiled loop's, hexkit._loop_parts).
GL_NODES, GL_WEIGHTS = np.polynomial.legendre.leggauss(4)
GL_NODES, GL_WEIGHTS = 0.5 * (GL_NODES + 1.0), 0.5 * GL_WEIGHTS


def _positive_or_none(obj, name: str) -> None:
    """None or a finite number > 0 (numpy scalars accepted, stored as float); a bandwidth at most
    the bound of :data:`hexkit.validate.LIMITS` (its lag time constant must not underflow)."""
    from .validate import limited, number

    v = getattr(obj, name)
    if v is None:
        return
    v = limited(v, name, "filter_hz") if name.endswith("_hz") else number(v, name, minimum=0.0)
    object.__setattr__(obj, name, v)


@dataclass(frozen=True)
class ActuatorParams:
    """Leg actuator model (the same for the six legs).

    Attributes:
        bandwidth_hz: First-order lag corner frequency in [Hz]; None: ideal force generator.
            For ``model="hydraulic"``: the design bandwidth of the actuator's force loop
            (required).
        force_limit_N: Saturation of the force command at +-this value in [N] (None: none).
        rate_limit_N_per_s: Saturation of dF/dt in [N/s] (None: none; "lag" model only, the
            hydraulic model's rate limit comes from the valve flow).
        model: "lag" or "hydraulic".
        hydraulic: Parameters of the hydraulic model (ignored by "lag").
    """

    bandwidth_hz: float | None = None
    force_limit_N: float | None = None
    rate_limit_N_per_s: float | None = None
    model: str = "lag"
    hydraulic: HydraulicParams = field(default_factory=HydraulicParams)

    def __post_init__(self):
        if self.model not in ACTUATOR_MODELS:
            raise UnknownOptionError("actuator model", self.model, ACTUATOR_MODELS)
        for name in ("bandwidth_hz", "force_limit_N", "rate_limit_N_per_s"):
            _positive_or_none(self, name)
        if self.model == "hydraulic":
            if self.bandwidth_hz is None:
                raise ParameterError("bandwidth_hz", "the hydraulic model needs its force-loop bandwidth")
            if self.rate_limit_N_per_s is not None:
                raise ParameterError("rate_limit_N_per_s",
                                     "not used by the hydraulic model (the valve flow limits the force rate)")
        if not isinstance(self.hydraulic, HydraulicParams):
            raise ParameterError("hydraulic", f"must be a HydraulicParams, got {type(self.hydraulic).__name__}")

    @property
    def is_ideal(self) -> bool:
        """True when the applied force is the (possibly clipped) command, without dynamics."""
        return self.model == "lag" and self.bandwidth_hz is None and self.rate_limit_N_per_s is None

    @property
    def time_constant(self) -> float:
        """tau = 1 / (2 pi bandwidth_hz) in [s] (0 for an ideal generator)."""
        return 0.0 if self.bandwidth_hz is None else 1.0 / (2.0 * math.pi * self.bandwidth_hz)

    def nominal_lag(self) -> "ActuatorParams":
        """The first-order-lag model a controller can run of this actuator: itself for "lag",
        the force-loop bandwidth and force limit (capped at A P_s) for "hydraulic"."""
        if self.model == "lag":
            return self
        cap = self.hydraulic.force_capacity_N
        limit = cap if self.force_limit_N is None else min(cap, self.force_limit_N)
        return ActuatorParams(bandwidth_hz=self.bandwidth_hz, force_limit_N=limit)


class IntervalForces(NamedTuple):
    """The actuator force over one control period [t_k, t_k + dt), per leg, (6,) each [N].

    Attributes:
        start: F(t_k). end: F(t_k + dt).
        rising: mean of F weighted by (s / dt) over the period, s = t - t_k (weights sum to 1).
        falling: mean of F weighted by (1 - s / dt).
    The second difference (L_k+1 - 2 L_k + L_k-1) / dt^2 is exactly the mean of L_ddot under
    the triangle weight centred on t_k, so with L_ddot = G F + b the force it measures is
    0.5 rising[k-1] + 0.5 falling[k] (for a held force: 0.5 F_k-1 + 0.5 F_k).
    """

    start: np.ndarray
    rising: np.ndarray
    falling: np.ndarray
    end: np.ndarray


class LagActuator:
    """First-order lag with force and rate saturation, propagated in closed form.

    Args:
        params: The model (``model == "lag"``).
        n: Number of actuators.
    """

    def __init__(self, params: ActuatorParams, n: int = 6):
        if params.model != "lag":
            raise UnknownOptionError("lag actuator model", params.model, ("lag",))
        self.params = params
        self.tau = params.time_constant
        self.rate = math.inf if params.rate_limit_N_per_s is None else float(params.rate_limit_N_per_s)
        self.limit = math.inf if params.force_limit_N is None else float(params.force_limit_N)
        self.force = np.zeros(n)

    def reset(self, force: np.ndarray, leg_rates: np.ndarray | None = None) -> None:
        """Start at ``force`` (6,) [N], clipped to the force limit (``leg_rates`` is unused)."""
        self.force = np.clip(np.asarray(force, dtype=float), -self.limit, self.limit)

    def clip_command(self, command: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(command, dtype=float), -self.limit, self.limit)

    def profile(self, command: np.ndarray) -> Callable[[float], np.ndarray]:
        """F(s), s in [0, dt] [s] after the current state, for ``command`` held (6,) [N].

        Closed form of dF/ds = sat_r((u - F) / tau), u = sat_F(command), F(0) = current force.
        """
        u = self.clip_command(command)
        F0 = self.force.copy()
        e0 = u - F0
        sgn = np.sign(e0)
        mag = np.abs(e0)
        tau, r = self.tau, self.rate
        if tau == 0.0:
            if r == math.inf:
                return lambda s: u
            return lambda s: F0 + sgn * np.minimum(mag, r * s)
        if r == math.inf:
            return lambda s: u - e0 * math.exp(-s / tau)
        e_star = r * tau  # error below which the exponential is within the rate limit
        s1 = np.maximum(0.0, (mag - e_star) / r)  # end of the ramp
        e1 = sgn * np.minimum(mag, e_star)

        def f(s: float) -> np.ndarray:
            ramp = F0 + sgn * r * s
            expo = u - e1 * np.exp(-np.maximum(s - s1, 0.0) / tau)
            return np.where(s < s1, ramp, expo)

        return f

    def interval(self, command: np.ndarray, dt: float) -> IntervalForces:
        """The force over the next period for ``command`` held, without advancing the state."""
        f = self.profile(command)
        start = self.force.copy()
        if self.tau == 0.0 and self.rate == math.inf:
            u = f(0.0)
            return IntervalForces(start, u, u, u)
        vals = [f(x * dt) for x in GL_NODES]
        rising = 2.0 * sum(w * x * v for w, x, v in zip(GL_WEIGHTS, GL_NODES, vals))
        falling = 2.0 * sum(w * (1.0 - x) * v for w, x, v in zip(GL_WEIGHTS, GL_NODES, vals))
        return IntervalForces(start, rising, falling, f(dt))

    def hold(self, command: np.ndarray, dt: float) -> np.ndarray:
        """Hold ``command`` for ``dt`` [s]: moves the state and returns the new force (6,) [N]."""
        self.force = np.asarray(self.profile(command)(dt), dtype=float).copy()
        return self.force

    def advance(self, command: np.ndarray, dt: float) -> IntervalForces:
        """Hold ``command`` for ``dt`` [s]: returns the period's forces and moves the state."""
        out = self.interval(command, dt)
        self.force = np.asarray(out.end, dtype=float).copy()
        return out

    def drive(self, plant, x: np.ndarray, command: np.ndarray, t: float, dt: float,
              substeps: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The :class:`Actuator` step: the lag's force depends on time only, so each RK4 step
        of the plant gets its stage values (``plant.step_profile`` when the plant has it)."""
        profile = self.profile(command)
        fast = getattr(plant, "step_profile", None)
        h = dt / substeps
        for i in range(substeps):
            s0 = i * h
            if fast is not None:
                x = fast(x, profile(s0), profile(s0 + 0.5 * h), profile(s0 + h), h, t + s0)
            else:
                x = plant.step(x, lambda ts, _x: profile(ts - t), h, t + s0)
        iv = self.advance(command, dt)
        return x, 0.5 * (iv.rising + iv.falling)


class Actuator(Protocol):
    """What the simulation needs of an actuator: ``reset``, the applied ``force`` and ``drive``."""

    force: np.ndarray

    def reset(self, force: np.ndarray, leg_rates: np.ndarray | None = None) -> None:
        """Start holding ``force`` (6,) [N] with the legs moving at ``leg_rates`` [m/s]."""
        ...

    def drive(self, plant, x: np.ndarray, command: np.ndarray, t: float, dt: float,
              substeps: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Hold ``command`` (6,) [N] from time ``t`` for ``dt`` [s] on ``plant`` from state
        ``x`` (``substeps`` RK4 steps); moves the actuator's state and returns the plant state
        after it and the mean applied force over the period (6,) [N]."""
        ...


class IdealActuator:
    """Ideal force generators (the paper): the applied force is the command."""

    def __init__(self, n: int = 6):
        self.force = np.zeros(n)

    def reset(self, force: np.ndarray, leg_rates: np.ndarray | None = None) -> None:
        self.force = np.asarray(force, dtype=float).copy()

    def drive(self, plant, x: np.ndarray, command: np.ndarray, t: float, dt: float,
              substeps: int = 1) -> tuple[np.ndarray, np.ndarray]:
        h = dt / substeps
        for i in range(substeps):
            x = plant.step(x, command, h, t + i * h)
        self.force = np.asarray(command, dtype=float).copy()
        return x, command


def make_actuator(params: ActuatorParams | None, n: int = 6) -> Actuator:
    """The propagator of ``params`` (None: :class:`IdealActuator`)."""
    if params is None:
        return IdealActuator(n)
    if params.model == "hydraulic":
        return HydraulicActuator(params, n)
    return LagActuator(params, n)
