r"""INDI robustness margins: when does the discrete incremental loop converge with a nominal G_n?
Predicted per pose from a linear model of the sampled loop, and checked by closed-loop simulation.

Per eigenvalue lambda of P = G G_n^-1 (G the true effectiveness, G_n the controller's):

- the inner force recursion (Eqs. 19-23 made discrete) multiplies the acceleration error by
  1 - lambda each sample in the "true" scheme (ideal acceleration sensor, F_0 = F_{k-1}: stable
  for lambda in (0, 2)), and follows z^2 = (1 - lambda)(z + 1) / 2 in the "sync" scheme (the
  SRS's second-difference acceleration and synchronised F_0: stable for lambda in (0, 3))
  (:func:`inner_radius`);
- the sampled loop (:class:`SampledLoop`, hexkit's one model of it) closes the outer PD loop of
  Eq. 17 around the inner one, per eigen-direction of P, with what the realistic scenarios add:
  actuator dynamics, the acceleration filter, the F_0 synchronisation and a sensor delay. With
  ideal actuators and sensors it is the frozen-pose loop of the two schemes
  (:meth:`SampledLoop.ideal`), whose spectral radius is the ``loop_*`` margin (:func:`loop_radius`,
  vectorised over poses, :func:`stable_lambda_interval`); :func:`sampled_loop_radius` is its
  dimensionless form and :func:`predicted_rate_limit` the control rate at which it loses stability;
- with G_n^-1 = k X + Y (k the platform mass scale) the stable k at a pose follow in closed form
  from a symmetric-definite generalised eigenproblem (:func:`margin_map`'s ``k_bounds``);
- :func:`check_boundary` runs a scenario just inside and just outside each predicted boundary of
  k and bisects the simulated one; :func:`verify_margins` does so for both schemes and sides
  (``hexkit condition --verify-margin``).

The sampled loop, per eigen-direction of G G_n^-1 (eigenvalue ``lam``; G_n normalised to 1, forces
in acceleration units):

    plant:      L'' = lam F_a,   F_a' = (u - F_a) / tau_p,   u held over each period (exact ZOH)
    sensor:     y_k = L_{k-d};   a_k = (y_k - 2 y_{k-1} + y_{k-2}) / dt^2;
                L_dot est = (y_k - y_{k-1}) / dt + dt a_k / 2;   a_f = Butterworth(a)
                ("true" acceleration: a_k = L''(t_k), L_dot est = L_dot, no delay)
    outer loop: nu = -Kp y_k - Kd L_dot est   (zero reference: stability only)
    F_0:        aligned: 0.5 (rising mean of model force over [t_{k-2-d}, t_{k-1-d}]) + 0.5 (falling
                mean over [t_{k-1-d}, t_{k-d}]), or 0.5 (u_{k-1-d} + u_{k-2-d}) without a model;
                last: the model force at t_k, or u_{k-1}; optionally through the same Butterworth
    command:    u_k = F_0 + nu - a_f

The loop is linear, so its one-step map is a matrix, found by stepping unit states through
:func:`_step` (written from the equations above, independently of :mod:`hexkit.control.indi`);
the loop is stable when the matrix's spectral radius is below 1. Friction, noise, quantisation,
saturation and the pose dependence of G are left out; the simulation has them.

The simulated check: the closed loop of the scenario (its plant, friction and trajectory) at a
mass scale k, run twice: once as is and once with a small smooth pulse added to the reference on
all six DOFs (0.1 mm / 0.1 mrad, 20 ms, at t = 20 ms). The difference of the two force histories
is the loop's free response to the pulse: the forced response to the trajectory and the start-up
transient cancel, so its envelope decays (converged) or grows (diverged) at the loop's spectral
radius, which is measured by a log-linear fit over the second half of the run and compared with
the predicted one. A run stopped by the simulator's divergence check counts as diverged. The
runs of each step (the pair of one k; the four of the two k around a predicted boundary) are a
plan of named scenarios on the sweep engine (:func:`hexkit.studies.sweeps.map_scenarios`), so
they run at once on local processes. The acceleration scheme follows the margin: "true" runs
with ``SensorParams(acceleration="true")`` (F_0 = F_{k-1}), "sync" with the default
second-difference sensor and synchronised F_0. The predicted boundary of a run is the worst
reference pose's (largest k_lower, smallest k_upper).

The derivation, with the equations, is in docs/robustness.md.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np
from scipy.linalg import expm
from scipy.signal import butter

from ..control import IndiController
from ..control.indi import resolve_f0
from ..control.nominal import STATIC_NOMINALS, NominalG
from ..control.protocol import LoopGains
from ..devices.sensors import SensorParams
from ..errors import HexkitError, ParameterError, SingularPoseError, UnknownOptionError
from ..model.batch import BatchKinematics, batch_kinematics, cartesian_mass_batch, effectiveness_batch
from ..model.dynamics import ConstrainedDynamics
from ..model.effectiveness import effectiveness_pinocchio
from ..model.kinematics import Pose
from ..model.loader import HexapodModel, load
from ..model.newton_euler import MassProperties
from ..sim.scenarios import Scenario, get_scenario
from ..validate import number
from .sweeps import map_scenarios
from .workspace import Workspace, reachable_mass_batch, sample_workspace

__all__ = [
    "BoundaryCheck",
    "MarginMap",
    "MarginRun",
    "MarginVerification",
    "NOMINALS",
    "PredictedBounds",
    "Pulse",
    "SCHEMES",
    "SIDES",
    "SampledLoop",
    "bisect_boundary",
    "check_boundary",
    "inner_radius",
    "loop_radius",
    "margin_map",
    "nominal_of",
    "plant_bandwidth_limit",
    "predict_bounds",
    "predicted_rate_limit",
    "sampled_loop_radius",
    "scenario_lambdas",
    "scenario_radius",
    "simulate_margin",
    "simulate_margins",
    "stable_lambda_interval",
    "verification_plan",
    "verify_margins",
]

SCHEMES = ("true", "sync")
SIDES = ("lower", "upper")
# The G_n specification is hexkit.control.nominal's (one place); a static map at a pose sees "state" as
# "setpoint" (NominalG.static_source), so its names are the static ones.
NOMINALS = STATIC_NOMINALS
SCENARIO = "paper-setpoint"  # the scenario the verification simulates
_MODES_PER_BLOCK = 4096  # eigenvalues per one-step-map evaluation of SampledLoop.radius


# --- per-eigenvalue margins -------------------------------------------------------------------

def _check_scheme(scheme: str) -> None:
    if scheme not in SCHEMES:
        raise UnknownOptionError("INDI scheme", scheme, SCHEMES)


def inner_radius(lam: np.ndarray, scheme: str) -> np.ndarray:
    """Spectral radius of the inner (force) recursion per eigenvalue lambda of G G_n^-1 (any
    shape): |1 - lambda| ("true"), or the largest root modulus of z^2 = mu (z + 1) / 2 ("sync")."""
    _check_scheme(scheme)
    mu = 1.0 - np.asarray(lam, dtype=float)
    if scheme == "true":
        return np.abs(mu)
    disc = np.sqrt((mu * mu / 16 + mu / 2).astype(complex))
    return np.maximum(np.abs(mu / 4 + disc), np.abs(mu / 4 - disc))


# --- the sampled loop ------------------------------------------------------------------------

@dataclass(frozen=True)
class SampledLoop:
    """The sampled loop of one eigen-direction of G G_n^-1 (see the module docstring).

    Attributes:
        plant_hz: Plant actuator bandwidth [Hz] (None: ideal force generator).
        model_hz: The controller's actuator model bandwidth [Hz] (None: no model, F_0 from the
            commands).
        filter_hz: Butterworth cut-off on L_ddot [Hz] (None: unfiltered).
        f0_filter: F_0 through the same filter.
        f0_timing: "aligned" or "last".
        delay: Sensor transport delay [samples].
        rate_hz: Control rate [Hz].
        gains: Outer loop.
        lam: Eigenvalue of G G_n^-1 (1: exact G_n).
        acceleration: "difference" (second difference of the sampled lengths, and the rate
            from them) or "true" (the plant's acceleration and rate at the sample; no delay).
    """

    plant_hz: float | None = 30.0
    model_hz: float | None = 30.0
    filter_hz: float | None = 40.0
    f0_filter: bool = True
    f0_timing: str = "aligned"
    delay: int = 0
    rate_hz: float = 1000.0
    gains: LoopGains = LoopGains()
    lam: float = 1.0
    acceleration: str = "difference"

    def __post_init__(self):
        if self.f0_timing not in ("aligned", "last"):
            raise ParameterError("f0_timing", f"must be 'aligned' or 'last', got {self.f0_timing!r}")
        if not (isinstance(self.delay, int) and self.delay >= 0):
            raise ParameterError("delay", f"must be an int >= 0, got {self.delay!r}")
        if self.acceleration not in ("difference", "true"):
            raise UnknownOptionError("acceleration mode", self.acceleration, ("difference", "true"))
        if self.acceleration == "true" and self.delay:
            raise ParameterError("delay", "the 'true' acceleration is of an ideal, undelayed sensor")

    @classmethod
    def ideal(cls, scheme: str, gains: LoopGains = LoopGains(), dt: float = 1e-3, lam: float = 1.0) -> "SampledLoop":
        """The frozen-pose loop of a margin scheme: ideal force generators, no filter, no delay;
        "true": the plant's acceleration and rate, F_0 = F_{k-1}; "sync": second-difference
        acceleration and rate estimate, F_0 = (F_{k-1} + F_{k-2}) / 2. ``dt``: control period [s]."""
        _check_scheme(scheme)
        true = scheme == "true"
        return cls(None, None, None, False, "last" if true else "aligned", 0, 1.0 / dt, gains, lam,
                   "true" if true else "difference")

    @classmethod
    def of_scenario(cls, scenario) -> "SampledLoop":
        """The linear loop of an INDI :class:`hexkit.sim.scenarios.Scenario` with lag actuators
        (exact G_n; the hydraulic model enters through its nominal 30 Hz lag)."""
        act = scenario.actuator
        plant_hz = None if act is None else act.nominal_lag().bandwidth_hz
        model = (scenario.indi_actuator or act) if scenario.indi_actuator_model else None

        timing, f0_filter, use_model = resolve_f0(scenario.synchronised, scenario.f0_timing, scenario.f0_filter)
        model_hz = model.nominal_lag().bandwidth_hz if (model is not None and use_model) else None
        s = scenario.sensor
        return cls(plant_hz, model_hz, s.accel_filter_hz, bool(f0_filter), timing, s.delay_samples,
                   scenario.rate_hz, scenario.gains)

    def transition(self, lam=None) -> np.ndarray:
        """The one-step map of the loop's state (:class:`_Layout`: only the states this
        configuration uses), per eigenvalue of ``lam`` (array-like, default :attr:`lam`), shape
        (lam.size, n, n)."""
        lam = np.asarray(self.lam if lam is None else lam, dtype=float).ravel()
        lay = _Layout(self)
        n = len(lay.names)
        fa = _butter(self.filter_hz, self.rate_hz)
        unit = np.broadcast_to(np.eye(n)[:, None, :], (n, lam.size, n))  # unit[:, j, i]: state e_i, mode j
        out = _step(self, lay, unit, lam[:, None], _plant(self), fa, fa if self.f0_filter else None)
        return np.transpose(out, (1, 0, 2))

    def radius(self, lam=None):
        """Spectral radius of the one-step map (< 1: stable): a float for the loop's own
        :attr:`lam`, else an array of the shape of ``lam``."""
        if lam is None:
            return float(np.abs(np.linalg.eigvals(self.transition())).max())
        flat = np.asarray(lam, dtype=float).ravel()
        out = np.empty(flat.size)
        for a in range(0, flat.size, _MODES_PER_BLOCK):  # bounds the memory of the (n, modes, n) states
            block = flat[a:a + _MODES_PER_BLOCK]
            out[a:a + block.size] = np.abs(np.linalg.eigvals(self.transition(block))).max(axis=-1)
        return out.reshape(np.shape(lam))


class _Layout:
    """The named state of a :class:`SampledLoop`, holding only what its configuration uses:

    ``L``, ``Ld`` (length and rate); ``Fa`` (the actuator force) with a plant lag; ``Lh1`` ...
    (past lengths, as deep as the second difference of a delayed sensor reaches) with a plant
    lag and the "difference" sensor; ``u1`` ... (past commands) as deep as the sensor of an
    ideal plant or the F_0 from the commands reaches; ``za*`` / ``zf*`` (filter states) with
    the acceleration / F_0 filter; ``Fm``, ``ur*``, ``uf*`` (model force and its interval means)
    with an actuator model. With ideal devices this is (L, Ld, u1) for the "true" scheme and
    (L, Ld, u1, u2) for "sync", the error loops of docs/robustness.md.
    """

    def __init__(self, loop: SampledLoop):
        d = loop.delay
        ideal = loop.plant_hz is None
        model = loop.model_hz is not None
        names = ["L", "Ld"]
        if not ideal:
            names.append("Fa")
            if loop.acceleration == "difference":
                names += [f"Lh{j}" for j in range(1, d + 3)]
        depth = 0  # of the command history
        if ideal:  # the sensor reads the commands: the force is the command held
            depth = 1 if loop.acceleration == "true" else d + 2
        if not model:
            depth = max(depth, 1 if loop.f0_timing == "last" else d + 2)
        names += [f"u{j}" for j in range(1, depth + 1)]
        if loop.filter_hz is not None:
            names += ["za0", "za1"] + (["zf0", "zf1"] if loop.f0_filter else [])
        self.n_rising = self.n_falling = 0
        if model:
            names.append("Fm")
            if loop.f0_timing == "aligned":
                self.n_rising, self.n_falling = d + 2, d + 1
                names += [f"ur{j}" for j in range(1, d + 3)] + [f"uf{j}" for j in range(1, d + 2)]
        self.names = names
        self.index = {k: i for i, k in enumerate(names)}
        self.n_lengths = d + 2 if "Lh1" in self.index else 0
        self.n_commands = depth


def _lag_interval(F0: float, u: float, tau: float | None, dt: float):
    """(rising mean, falling mean, end) of F(s) = u - (u - F0) exp(-s / tau) over [0, dt], with
    weights s / dt and 1 - s / dt (each normalised to 1); tau None: F = u."""
    if tau is None:
        return u, u, u
    r = dt / tau
    e = math.exp(-r)
    # integral_0^1 x exp(-r x) dx and integral_0^1 (1 - x) exp(-r x) dx, times 2 (weight norm).
    i_x = (1 - e * (1 + r)) / (r * r)
    i_1 = (1 - e) / r
    rising = u - (u - F0) * 2 * i_x
    falling = u - (u - F0) * 2 * (i_1 - i_x)
    return rising, falling, u - (u - F0) * e


def _butter(hz: float | None, rate: float):
    if hz is None:
        return None

    b, a = butter(2, hz, fs=rate)
    return b / a[0], a / a[0]


def _filt(coef, z0, z1, x):
    """Transposed direct form II, order 2: (y, z0', z1')."""
    b, a = coef
    y = b[0] * x + z0
    return y, b[1] * x + z1 - a[1] * y, b[2] * x - a[2] * y


def _step(loop: SampledLoop, lay: _Layout, s: np.ndarray, lam: np.ndarray, plant: tuple | None, fa_coef,
          ff_coef) -> np.ndarray:
    """One sample of the loop from states ``s`` (state first, any trailing shape); ``lam``
    broadcasts over the first trailing axis (the mode).

    Forces are held in the plant's acceleration units (lam times the controller's, a change of
    state basis that leaves the spectrum as it is), so the plant does not depend on lam; the
    sums are ordered as in the error loops of docs/robustness.md, so the ideal loops' matrices
    are those entries exactly.
    """
    I = lay.index
    dt = 1.0 / loop.rate_hz
    d = loop.delay
    if loop.plant_hz is None:  # the force is the command held: lengths and rates follow from the commands
        def cmd(j):
            return s[I[f"u{j}"]]

        y0, ld_at = s[I["L"]], s[I["Ld"]]
        for j in range(1, d + 1):  # back to the sample the delayed sensor reads
            ld_at = ld_at - dt * cmd(j)
            y0 = y0 - dt * ld_at - 0.5 * dt * dt * cmd(j)
        if loop.acceleration == "true":
            acc, ld = cmd(1), s[I["Ld"]]
        else:  # the second difference and rate estimate of a held-force double integrator, exactly
            acc = 0.5 * (cmd(d + 1) + cmd(d + 2))
            ld = ld_at - (cmd(d + 1) - cmd(d + 2)) * dt / 4
    else:
        hist = [s[I["L"]]] + [s[I[f"Lh{j}"]] for j in range(1, lay.n_lengths + 1)]  # L_k, L_{k-1}, ...
        if loop.acceleration == "true":
            y0, acc, ld = hist[0], s[I["Fa"]], s[I["Ld"]]
        else:
            y0, y1, y2 = hist[d], hist[d + 1], hist[d + 2]
            acc = (y0 - 2 * y1 + y2) / dt**2
            ld = (y0 - y1) / dt + 0.5 * dt * acc
    af = acc
    if fa_coef is not None:
        af, za0, za1 = _filt(fa_coef, s[I["za0"]], s[I["za1"]], acc)
    g = loop.gains
    nu = -(lam * g.kp) * y0 - (lam * g.kd) * ld
    tau_m = None if loop.model_hz is None else 1.0 / (2 * math.pi * loop.model_hz)
    if loop.model_hz is not None:
        if loop.f0_timing == "last":
            F0 = s[I["Fm"]]
        else:
            j = 1 + d
            F0 = 0.5 * s[I[f"ur{j + 1}"]] + 0.5 * s[I[f"uf{j}"]]
    else:
        F0 = s[I["u1"]] if loop.f0_timing == "last" else 0.5 * (s[I[f"u{1 + d}"]] + s[I[f"u{2 + d}"]])
    if ff_coef is not None:
        F0, zf0, zf1 = _filt(ff_coef, s[I["zf0"]], s[I["zf1"]], F0)
    u = (F0 - lam * af) + nu
    out = np.zeros(s.shape)
    if plant is None:
        out[I["L"]] = s[I["L"]] + dt * s[I["Ld"]] + 0.5 * dt * dt * u
        out[I["Ld"]] = s[I["Ld"]] + dt * u
    else:
        Ad, Bd = plant
        x = np.einsum("ab,b...->a...", Ad, s[[I["L"], I["Ld"], I["Fa"]]]) + Bd[:, None, None] * u
        out[I["L"]], out[I["Ld"]], out[I["Fa"]] = x
        for j in range(1, lay.n_lengths + 1):
            out[I[f"Lh{j}"]] = hist[j - 1]
    if fa_coef is not None:
        out[I["za0"]], out[I["za1"]] = za0, za1
    if ff_coef is not None:
        out[I["zf0"]], out[I["zf1"]] = zf0, zf1
    if loop.model_hz is not None:
        rising, falling, out[I["Fm"]] = _lag_interval(s[I["Fm"]], u, tau_m, dt)
    for key, depth, new in (("u", lay.n_commands, u), ("ur", lay.n_rising, rising if lay.n_rising else None),
                            ("uf", lay.n_falling, falling if lay.n_falling else None)):
        for j in range(depth, 1, -1):
            out[I[f"{key}{j}"]] = s[I[f"{key}{j - 1}"]]
        if depth:
            out[I[f"{key}1"]] = new
    return out


def _plant(loop: SampledLoop) -> tuple[np.ndarray, np.ndarray] | None:
    """Exact zero-order-hold discretisation of L'' = F_a, F_a' = (u - F_a) / tau_p (forces in
    the plant's acceleration units): (Ad (3, 3), Bd (3,)) on the state (L, L_dot, F_a); None for
    an ideal force generator (F_a = u: a double integrator, written out in :func:`_step`)."""
    if loop.plant_hz is None:
        return None

    a = 2 * math.pi * loop.plant_hz
    A = np.zeros((4, 4))
    A[0, 1], A[1, 2], A[2, 2], A[2, 3] = 1.0, 1.0, -a, a
    E = expm(A * (1.0 / loop.rate_hz))
    return E[:3, :3], E[:3, 3]


def loop_radius(lam: np.ndarray, scheme: str, gains: LoopGains = LoopGains(), dt: float = 1e-3) -> np.ndarray:
    """Spectral radius of the frozen-pose closed loop of ``scheme`` (:meth:`SampledLoop.ideal`:
    outer PD loop of Eq. 17, sampling ``dt`` [s]) per eigenvalue lambda of G G_n^-1
    (docs/robustness.md); same shape as ``lam``."""
    lam = np.asarray(lam, dtype=float)
    return SampledLoop.ideal(scheme, gains, dt).radius(lam)


@functools.lru_cache(maxsize=64)
def stable_lambda_interval(scheme: str, gains: LoopGains | None = None, dt: float = 1e-3,
                           tol: float = 1e-10) -> tuple[float, float]:
    """Open interval of eigenvalues lambda of G G_n^-1 for which the loop converges.

    Without ``gains``: the inner recursion alone, exactly (0, 2) ("true") or (0, 3) ("sync").
    With ``gains``: the frozen-pose loop with the outer PD loop, by a scan from lambda = 1 and
    bisection to ``tol``.
    """
    _check_scheme(scheme)
    if gains is None:
        return (0.0, 2.0) if scheme == "true" else (0.0, 3.0)

    def stable(x):
        return loop_radius(np.atleast_1d(x), scheme, gains, dt) < 1.0

    if not stable(1.0)[0]:
        raise ParameterError("gains", f"the outer loop is unstable even with an exact G_n ({gains}, dt {dt} s)")
    ends = []
    for grid in (1.0 / np.geomspace(1.0, 1e6, 600), np.linspace(1.0, 10.0, 901)):
        ok = stable(grid)
        first_bad = np.flatnonzero(~ok)
        if first_bad.size == 0:
            ends.append(float(grid[-1]) if grid[-1] < 1 else math.inf)
            continue
        good, bad = float(grid[first_bad[0] - 1]), float(grid[first_bad[0]])
        while abs(bad - good) > tol:
            mid = 0.5 * (good + bad)
            good, bad = (mid, bad) if stable(mid)[0] else (good, mid)
        ends.append(good)
    return ends[0], ends[1]


@functools.lru_cache(maxsize=64)
def _loop_unimodal_from(scheme: str, gains: LoopGains, dt: float) -> float:
    # The smallest lambda from which the loop radius decreases and then increases (checked on
    # a fine grid up to lambda = 10; math.inf if it does not). Over such a range its maximum
    # over a pose's six eigenvalues is at the smallest or the largest one, which saves
    # evaluating the other four. (Near lambda = 0 the radius rises from 1 first.)
    lam = np.concatenate([np.geomspace(1e-5, 1.0, 3000, endpoint=False), np.linspace(1.0, 10.0, 4000)])
    d = np.diff(loop_radius(lam, scheme, gains, dt))
    turn = int(np.argmin(np.cumsum(d)))  # global minimum of the radius on the grid
    if np.any(d[turn + 1:] < -1e-15):
        return math.inf
    rising = np.flatnonzero(d[:turn] > 1e-15)
    return float(lam[rising[-1] + 1]) if rising.size else float(lam[0])


def sampled_loop_radius(omega_dt: float, damping: float = 0.9, ratio: float = 1.0) -> float:
    """Spectral radius of the INDI-linearised loop of one leg-space mode, per sample: the
    synchronised ("sync") frozen-pose loop of :func:`loop_radius`, in the dimensionless form of
    the rate limit.

    Args:
        omega_dt: Outer-loop natural frequency times the control period, 2 pi f_bw / f_s [-].
        damping: Outer-loop damping ratio [-].
        ratio: An eigenvalue lambda of G G_n^-1 [-] (1: exact model).

    Returns:
        The largest |eigenvalue| of the one-sample transition matrix (> 1: unstable).
    """
    # The radius depends on Kp dt^2 and Kd dt only: take dt = 1 s, f_bw = omega_dt / (2 pi).
    gains = LoopGains(bandwidth_hz=float(omega_dt) / (2.0 * math.pi), damping=float(damping))
    return float(loop_radius(np.array([float(ratio)]), "sync", gains, 1.0)[0])


def predicted_rate_limit(bandwidth_hz: float, damping: float = 0.9, ratios=(1.0,)) -> float:
    """Lowest control rate [Hz] at which :func:`sampled_loop_radius` stays below 1 for every
    ratio in ``ratios`` (the eigenvalues of G G_n^-1), by bisection on omega dt."""
    def stable(wdt: float) -> bool:
        return all(sampled_loop_radius(wdt, damping, lam) < 1.0 for lam in ratios)

    lo, hi = 1e-3, 1e-3
    while stable(hi):
        lo, hi = hi, 2.0 * hi
        if hi > 10.0:
            raise ParameterError("ratios", "the sampled loop is stable at every rate tried")
    if not stable(lo):
        raise ParameterError("ratios", "the sampled loop is unstable even at a very high rate")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(2.0 * math.pi * bandwidth_hz / lo)


def plant_bandwidth_limit(loop: SampledLoop, lo: float = 1.0, hi: float | None = None, rtol: float = 1e-4,
                          lambdas=None) -> float:
    """The lowest plant actuator bandwidth [Hz] at which ``loop`` (its ``model_hz`` fixed) is
    still stable, by bisection between ``lo`` (unstable) and ``hi`` (stable, default the
    model's bandwidth).

    Args:
        lambdas: Eigenvalues of G G_n^-1 to check together (default: ``loop.lam`` alone).

    Raises:
        ParameterError: ``lo`` is stable or ``hi`` unstable (no crossing bracketed).
    """
    hi = hi if hi is not None else (loop.model_hz or 30.0)
    lams = [loop.lam] if lambdas is None else [float(x) for x in lambdas]

    def r(f):
        return max(dataclasses.replace(loop, plant_hz=f, lam=lam).radius() for lam in lams)

    if r(lo) < 1 or r(hi) >= 1:
        raise ParameterError("plant_hz", f"no stability boundary between {lo:g} and {hi:g} Hz")
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if r(mid) < 1 else (mid, hi)
    return hi


def scenario_lambdas(scenario, hexapod) -> np.ndarray:
    """Eigenvalues of G G_n^-1 at the neutral pose for an INDI scenario's G_n (its g_model and
    mass_scale; G from the true model), sorted, shape (6,)."""
    g = hexapod.geometry
    neutral = Pose(g.neutral_position, g.neutral_rotation)
    G = effectiveness_pinocchio(ConstrainedDynamics(hexapod), neutral)
    Gn = IndiController(hexapod, scenario.gains, "neutral", scenario.g_model, scenario.mass_scale).nominal_effectiveness(neutral)
    return np.sort(np.linalg.eigvals(G @ np.linalg.inv(Gn)).real)


def scenario_radius(scenario, hexapod) -> float:
    """The largest :meth:`SampledLoop.radius` over the scenario's modes (:func:`scenario_lambdas`):
    the linear prediction of whether the scenario's loop is stable at neutral (< 1)."""
    loop = SampledLoop.of_scenario(scenario)
    return max(dataclasses.replace(loop, lam=float(l)).radius() for l in scenario_lambdas(scenario, hexapod))


# --- maps over the workspace ------------------------------------------------------------------

def _nominal_parts(hexapod: HexapodModel, kin: BatchKinematics, mp: MassProperties,
                   nominal: NominalG) -> tuple[np.ndarray, np.ndarray | None]:
    # G_n(k)^-1 = k X + Y, X = H^-1 M_p H^-T, Y = H^-1 M_legs H^-T (at the nominal's pose).
    if nominal.static_source == "neutral":
        kin = batch_kinematics(hexapod, np.zeros((1, 6)))
    Mp, Ml = cartesian_mass_batch(kin, mp)
    Hinv = np.linalg.inv(kin.H)
    HinvT = Hinv.transpose(0, 2, 1)
    X = Hinv @ Mp @ HinvT
    Y = Hinv @ Ml @ HinvT if nominal.model == "full" else None
    return X, Y


def _sym(A):
    return 0.5 * (A + np.swapaxes(A, -1, -2))


def _crossings(C, X, Y):
    # The six k at which an eigenvalue of G (k X + Y) crosses a level c, ascending, (N, 6): the
    # eigenvalues of the symmetric-definite pencil (C^T X C, c I - C^T Y C), G = C C^T.
    # eig(A^-1 B) = eig(D^-1 B D^-T) with A = C^T X C = D D^T and B = c I - C^T Y C.
    Ct = np.swapaxes(C, -1, -2)
    Dinv = np.linalg.inv(np.linalg.cholesky(_sym(Ct @ X @ C)))
    DinvT = np.swapaxes(Dinv, -1, -2)
    P1 = _sym(Dinv @ DinvT)
    if Y is None:
        base = np.linalg.eigvalsh(P1)
        return lambda c: c * base if c >= 0 else c * base[:, ::-1]
    P2 = _sym(Dinv @ Ct @ Y @ C @ DinvT)
    return lambda c: np.linalg.eigvalsh(c * P1 - P2)


def _k_interval(C, X, Y, interval):
    lo, hi = interval
    roots = _crossings(C, X, Y)
    n = len(C)
    k_lo = np.maximum(roots(lo)[:, -1], 0.0) if (lo > 0 or Y is not None) else np.zeros(n)
    k_hi = roots(hi)[:, 0] if math.isfinite(hi) else np.full(n, np.inf)
    empty = k_hi <= k_lo
    return np.where(empty, np.nan, k_lo), np.where(empty, np.nan, k_hi)


class MarginMap(NamedTuple):
    """INDI margins over a workspace; one row per pose, NaN where unreachable.

    Attributes:
        nominal: The controller's G_n.
        eigenvalues: lambda of G G_n^-1, ascending, shape (N, 6) (all 1 when G_n = G).
        rho: scheme -> inner-loop spectral radius, shape (N,): "true" is rho(I - G G_n^-1).
        rho_loop: scheme -> frozen-pose closed-loop spectral radius with the outer loop, (N,).
        k_bounds: "<scheme>" (inner loop) or "loop_<scheme>" -> (k_lower, k_upper), each (N,):
            the open interval of platform-mass scales k for which that margin is below 1 at
            the pose (k_lower = 0: any lighter model converges; NaN: no stable k).
        lambda_intervals: the same keys -> the stable interval of lambda used.
    """

    nominal: NominalG
    eigenvalues: np.ndarray
    rho: dict
    rho_loop: dict
    k_bounds: dict
    lambda_intervals: dict

    @classmethod
    def concatenate(cls, parts: list["MarginMap"]) -> "MarginMap":
        """The maps of consecutive pose sets (one G_n) as one map."""
        first = parts[0]

        def cat(get):
            return np.concatenate([get(p) for p in parts])

        return cls(first.nominal, cat(lambda p: p.eigenvalues), {s: cat(lambda p: p.rho[s]) for s in first.rho},
                   {s: cat(lambda p: p.rho_loop[s]) for s in first.rho_loop},
                   {k: (cat(lambda p: p.k_bounds[k][0]), cat(lambda p: p.k_bounds[k][1])) for k in first.k_bounds},
                   first.lambda_intervals)

    def scatter(self, rows: np.ndarray, n: int) -> "MarginMap":
        """This map's poses placed at ``rows`` of an ``n``-pose set, NaN at the others."""
        def full(a):
            out = np.full((n,) + a.shape[1:], np.nan)
            out[rows] = a
            return out

        return self._replace(eigenvalues=full(self.eigenvalues), rho={s: full(a) for s, a in self.rho.items()},
                             rho_loop={s: full(a) for s, a in self.rho_loop.items()},
                             k_bounds={k: (full(lo), full(hi)) for k, (lo, hi) in self.k_bounds.items()})

    def at(self, i: int) -> dict:
        """The four spectral radii at pose ``i`` (JSON keys ``rho_true`` ... ``rho_loop_sync``)."""
        return {**{f"rho_{s}": float(self.rho[s][i]) for s in SCHEMES},
                **{f"rho_loop_{s}": float(self.rho_loop[s][i]) for s in SCHEMES}}

    def summary(self) -> dict:
        """Median and max of each radius over the finite values (NaN without any); the k
        interval stable at every pose (max of the lower ends, min of the upper ends)."""
        out = {}
        for s in SCHEMES:
            for kind, values in (("rho", self.rho[s]), ("rho_loop", self.rho_loop[s])):
                finite = values[np.isfinite(values)]
                out[f"{kind}_{s}_median"], out[f"{kind}_{s}_max"] = ((float(np.median(finite)), float(finite.max()))
                                                                    if finite.size else (math.nan, math.nan))
            for k in (s, f"loop_{s}"):
                out[f"k_lower_{k}"] = float(np.nanmax(self.k_bounds[k][0]))
                out[f"k_upper_{k}"] = float(np.nanmin(self.k_bounds[k][1]))
        return out


def margin_map(hexapod: HexapodModel, workspace: Workspace, nominal: NominalG = NominalG("setpoint", "platform"),
               gains: LoopGains = LoopGains(), dt: float = 1e-3, mp: MassProperties | None = None) -> MarginMap:
    """The INDI margins (docs/robustness.md) at every reachable pose of ``workspace``, for the
    true plant G (platform and legs, :func:`hexkit.model.batch.cartesian_mass_batch`) and the
    nominal G_n with its mass scale.

    Raises:
        WorkspaceError: no pose of the set is reachable. SingularPoseError: G is singular.
    """
    ok, kin, mp, Mp, Ml = reachable_mass_batch(hexapod, workspace, mp)
    G = effectiveness_batch(kin, Mp + Ml)
    try:
        C = np.linalg.cholesky(G)
    except np.linalg.LinAlgError:
        raise SingularPoseError("G is not positive definite at some pose (singular pose)") from None
    X, Y = _nominal_parts(hexapod, kin, mp, nominal)
    X = np.broadcast_to(X, G.shape)
    Y = None if Y is None else np.broadcast_to(Y, G.shape)
    Gn_inv = nominal.mass_scale * X + (0 if Y is None else Y)
    lam = np.linalg.eigvalsh(_sym(np.swapaxes(C, -1, -2) @ Gn_inv @ C))  # spectrum of G G_n^-1

    n = len(ok)

    def full(a):
        out = np.full((n,) + a.shape[1:], np.nan)
        out[ok] = a
        return out

    rho, rho_loop, bounds, intervals = {}, {}, {}, {}
    for scheme in SCHEMES:
        rho[scheme] = full(inner_radius(lam, scheme).max(axis=1))
        ends = lam[:, [0, -1]] if lam.min() >= _loop_unimodal_from(scheme, gains, dt) else lam
        rho_loop[scheme] = full(loop_radius(ends, scheme, gains, dt).max(axis=1))
        for key, interval in ((scheme, stable_lambda_interval(scheme)),
                              (f"loop_{scheme}", stable_lambda_interval(scheme, gains, dt))):
            lo, hi = _k_interval(C, X, Y, interval)
            bounds[key] = (full(lo), full(hi))
            intervals[key] = interval
    return MarginMap(nominal, full(lam), rho, rho_loop, bounds, intervals)


# --- checked by simulation ------------------------------------------------------------------

_PULSE = np.array([1.0e-4, 0.7e-4, 1.3e-4, 1.0e-4, 0.8e-4, 1.2e-4])  # [m, rad], distinct per DOF


@dataclass(frozen=True)
class Pulse:
    """A trajectory plus a raised-cosine pulse A (1 - cos(2 pi (t - t0) / width)) / 2 on
    [t0, t0 + width] (zero elsewhere), which excites every loop mode and then leaves the
    reference unchanged.

    Attributes:
        base: The underlying trajectory. amplitude: (6,) [m, rad]. t0, width: [s].
    """

    base: object
    amplitude: tuple = tuple(_PULSE)
    t0: float = 0.02
    width: float = 0.02

    def offset(self, t):
        p, v, a = self.base.offset(t)
        tau = t - self.t0
        if 0.0 < tau < self.width:
            w = 2 * math.pi / self.width
            A = np.asarray(self.amplitude)
            p = p + A * 0.5 * (1 - math.cos(w * tau))
            v = v + A * 0.5 * w * math.sin(w * tau)
            a = a + A * 0.5 * w * w * math.cos(w * tau)
        return p, v, a


def _scenario(scenario: str | Scenario, k: float, scheme: str) -> Scenario:
    sc = get_scenario(scenario) if isinstance(scenario, str) else scenario
    if sc.controller != "indi":
        raise ParameterError("scenario", f"{sc.name!r} uses {sc.controller!r}; the margin is for INDI")
    if getattr(sc, "actuator", None) is not None:
        raise ParameterError("scenario", f"{sc.name!r} has actuator dynamics; the margin assumes ideal force generators")
    sensor = SensorParams(acceleration="true") if scheme == "true" else SensorParams()
    return sc.replace(mass_scale=float(k), sensor=sensor, synchronised=True)


def nominal_of(sc: Scenario, k: float = 1.0) -> NominalG:
    """The analysis' G_n for a scenario's INDI settings at mass scale ``k`` ("state" G_n is
    taken at the set-point: the two coincide under tracking; :meth:`NominalG.static`)."""
    return NominalG(sc.g_source, sc.g_model, k).static()


class PredictedBounds(NamedTuple):
    """Predicted mass-scale boundaries of a scenario run.

    Attributes:
        scheme: "true" or "sync".
        inner: (k_lower, k_upper) from the inner-loop margin alone (Eq. 23, exact per pose).
        loop: (k_lower, k_upper) from the frozen-pose loop with the outer PD loop.
        worst_upper_offset, worst_lower_offset: reference offsets [m, rad] that set ``loop``.
    """

    scheme: str
    inner: tuple[float, float]
    loop: tuple[float, float]
    worst_upper_offset: list
    worst_lower_offset: list


def _reference_margin(hexapod, sc: Scenario, duration: float):
    dt = 1.0 / sc.rate_hz
    t = np.arange(0.0, duration, dt)
    offsets = np.array([sc.trajectory.offset(float(tk))[0] for tk in t])
    return offsets, margin_map(hexapod, sample_workspace(hexapod, offsets), nominal_of(sc, sc.mass_scale), sc.gains, dt)


def predict_bounds(hexapod: HexapodModel, scheme: str, scenario: str | Scenario = "paper-setpoint",
                   duration: float = 0.6) -> PredictedBounds:
    """Predicted k boundaries over the reference poses of a ``duration`` [s] run."""
    _check_scheme(scheme)
    offsets, mm = _reference_margin(hexapod, _scenario(scenario, 1.0, scheme), duration)
    lo_i, hi_i = mm.k_bounds[scheme]
    lo, hi = mm.k_bounds[f"loop_{scheme}"]
    return PredictedBounds(scheme, (float(np.nanmax(lo_i)), float(np.nanmin(hi_i))),
                           (float(np.nanmax(lo)), float(np.nanmin(hi))),
                           [float(v) for v in offsets[int(np.nanargmin(hi))]],
                           [float(v) for v in offsets[int(np.nanargmax(lo))]])


@dataclass
class MarginRun:
    """One simulated mass scale.

    Attributes:
        k: mass scale. scheme: "true" / "sync". converged: the pulse response decayed.
        growth_per_sample: fitted spectral radius of the pulse response (inf if a run diverged).
        predicted_rho: the frozen-pose loop radius at k, worst reference pose of the run.
        diverged: the simulator stopped a run. message: its reason.
        max_abs_leg_error_m: of the run without the pulse.
    """

    k: float
    scheme: str
    converged: bool
    growth_per_sample: float
    predicted_rho: float = float("nan")
    diverged: bool = False
    message: str = ""
    max_abs_leg_error_m: float = float("nan")


def _growth(d: np.ndarray, window: int = 20) -> float:
    n = len(d) // window
    env = np.abs(d[: n * window]).reshape(n, window, -1).max(axis=(1, 2))
    half = env[n // 2:]
    ok = half > 0
    if ok.sum() < 3:
        return 0.0
    x = (np.arange(n)[n // 2:][ok] + 0.5) * window
    slope = np.polyfit(x, np.log(half[ok]), 1)[0]
    return float(math.exp(slope))


def simulate_margins(hexapod: HexapodModel, ks, scheme: str, scenario: str | Scenario = "paper-setpoint",
                     duration: float = 0.6, workers: int | None = None, executor=None) -> list[MarginRun]:
    """Run the scenario at each mass scale of ``ks`` with and without the reference pulse (see
    the module docstring), all runs at once on the sweep engine (:func:`hexkit.studies.sweeps.map_scenarios`),
    and classify each loop as converged or diverged.

    Raises:
        ParameterError: a mass scale not finite and > 0. HexkitError: a run failed.
    """
    _check_scheme(scheme)
    scenarios = []
    for k in ks:
        if not (math.isfinite(k) and k > 0):
            raise ParameterError("mass_scale", f"must be finite and > 0, got {k!r}")
        sc = _scenario(scenario, k, scheme)
        scenarios += [sc, sc.replace(trajectory=Pulse(sc.trajectory))]
    outs = map_scenarios(scenarios, duration, executor=executor, workers=workers, full=True, hexapod=hexapod)
    for out in outs:
        if isinstance(out, HexkitError):
            raise out
    runs = []
    for i, k in enumerate(ks):
        base, pulsed = outs[2 * i], outs[2 * i + 1]
        predicted = float(np.nanmax(_reference_margin(hexapod, scenarios[2 * i], duration)[1].rho_loop[scheme]))
        err = float(np.abs(base.error).max()) if base.steps else float("nan")
        if base.diverged or pulsed.diverged:
            runs.append(MarginRun(k, scheme, False, math.inf, predicted, True, base.message or pulsed.message, err))
            continue
        rate = _growth(pulsed.F - base.F)
        runs.append(MarginRun(k, scheme, rate < 1.0, rate, predicted, False, "", err))
    return runs


def simulate_margin(hexapod: HexapodModel, k: float, scheme: str, scenario: str | Scenario = "paper-setpoint",
                    duration: float = 0.6, workers: int | None = None, executor=None) -> MarginRun:
    """:func:`simulate_margins` at one mass scale ``k`` (its two runs at once)."""
    return simulate_margins(hexapod, [k], scheme, scenario, duration, workers, executor)[0]


def _recorder(hexapod, scheme: str, scenario, duration: float, progress, runs: list, workers, executor):
    """A function ks -> [MarginRun] that simulates, appends to ``runs`` and reports progress."""

    def run(*ks):
        new = simulate_margins(hexapod, ks, scheme, scenario, duration, workers, executor)
        for r in new:
            runs.append(r)
            if progress is not None:
                progress(r)
        return new

    return run


def bisect_boundary(hexapod: HexapodModel, scheme: str, k_stable: float, k_unstable: float,
                    rel_tol: float = 0.01, scenario: str | Scenario = "paper-setpoint",
                    duration: float = 0.6, progress=None, known: tuple[bool, bool] | None = None,
                    workers: int | None = None, executor=None) -> tuple[float, float, list[MarginRun]]:
    """Bisect (geometrically) between a converging and a diverging mass scale until they are
    within ``rel_tol`` of each other; returns (k_stable, k_unstable, runs). ``known`` skips
    re-running the end points when their outcome is known already.

    Raises:
        ParameterError: the end points do not bracket the boundary.
    """
    runs = []
    simulate = _recorder(hexapod, scheme, scenario, duration, progress, runs, workers, executor)
    if known is None:
        lo, hi = simulate(k_stable, k_unstable)
        if not lo.converged:
            raise ParameterError("k_stable", f"k = {k_stable:.4g} does not converge ({scheme} scheme)")
        if hi.converged:
            raise ParameterError("k_unstable", f"k = {k_unstable:.4g} converges ({scheme} scheme)")
    while abs(k_unstable / k_stable - 1) > rel_tol:
        mid = math.sqrt(k_stable * k_unstable)
        if simulate(mid)[0].converged:
            k_stable = mid
        else:
            k_unstable = mid
    return k_stable, k_unstable, runs


class BoundaryCheck(NamedTuple):
    """Prediction vs simulation of one mass-scale boundary.

    Attributes:
        scheme: "true" / "sync". side: "lower" / "upper".
        predicted_inner: the inner-loop (Eq. 23) prediction (0 for a lower side: none).
        predicted_loop: the frozen-pose closed-loop prediction the runs are placed around.
        inside, outside: the runs at (1 -+ margin) x predicted_loop, on the stable and the
            unstable side; ``confirmed`` when the first converged and the second did not.
        simulated: (k_stable, k_unstable) bracket after bisection (None without it).
        runs: every run made.
    """

    scheme: str
    side: str
    predicted_inner: float
    predicted_loop: float
    inside: MarginRun
    outside: MarginRun
    confirmed: bool
    simulated: tuple[float, float] | None
    runs: list

    @property
    def simulated_boundary(self) -> float:
        """Geometric mean of the simulated bracket (NaN without one)."""
        return math.sqrt(self.simulated[0] * self.simulated[1]) if self.simulated else float("nan")


def check_boundary(hexapod: HexapodModel, scheme: str, side: str, margin: float = 0.05,
                   bisect_tol: float | None = None, scenario: str | Scenario = "paper-setpoint",
                   duration: float = 0.6, progress=None, workers: int | None = None,
                   executor=None) -> BoundaryCheck:
    """Simulate just inside and just outside the predicted ``side`` boundary (relative
    ``margin``) and, with ``bisect_tol``, bisect the simulated boundary between them.

    Raises:
        UnknownOptionError: unknown scheme or side. ParameterError: margin not in (0, 1).
    """
    _check_scheme(scheme)
    if side not in SIDES:
        raise UnknownOptionError("boundary side", side, SIDES)
    if not 0 < margin < 1:
        raise ParameterError("margin", f"must be in (0, 1), got {margin!r}")
    pred = predict_bounds(hexapod, scheme, scenario, duration)
    i = 0 if side == "lower" else 1
    k_pred = pred.loop[i]
    if not (math.isfinite(k_pred) and k_pred > 0):
        raise ParameterError("side", f"no finite predicted {side} boundary for the {scheme} scheme")
    sign = 1.0 if side == "lower" else -1.0
    runs = []
    run = _recorder(hexapod, scheme, scenario, duration, progress, runs, workers, executor)
    inside, outside = run(k_pred * (1 + sign * margin), k_pred * (1 - sign * margin))
    confirmed = inside.converged and not outside.converged
    simulated = None
    if confirmed and bisect_tol:
        ks, ku, more = bisect_boundary(hexapod, scheme, inside.k, outside.k, bisect_tol, scenario, duration,
                                       progress, known=(True, False), workers=workers, executor=executor)
        runs += more
        simulated = (ks, ku)
    return BoundaryCheck(scheme, side, pred.inner[i], k_pred, inside, outside, confirmed, simulated, runs)


# --- the verification (hexkit condition --verify-margin) -------------------------------------

@dataclass(frozen=True)
class MarginVerification:
    """The boundary checks of :func:`verify_margins`.

    Attributes:
        checks: :class:`BoundaryCheck` per (scheme, side), in run order.
        duration: Length of each run [s]. bisect_tol: Relative bisection tolerance in k.
    """

    checks: tuple
    duration: float
    bisect_tol: float

    @property
    def confirmed(self) -> bool:
        """Every predicted boundary separated a converging run from a diverging one."""
        return all(c.confirmed for c in self.checks)

    def rows(self) -> list[dict]:
        out = []
        for c in self.checks:
            sim = c.simulated_boundary
            out.append({"scheme": c.scheme, "side": c.side, "predicted_inner_k": c.predicted_inner,
                        "predicted_loop_k": c.predicted_loop, "inside_k": c.inside.k,
                        "inside_converged": c.inside.converged, "outside_k": c.outside.k,
                        "outside_converged": c.outside.converged, "confirmed": c.confirmed,
                        "simulated_bracket_k": list(c.simulated) if c.simulated else None, "simulated_k": sim,
                        "relative_difference_loop": sim / c.predicted_loop - 1 if c.simulated else math.nan,
                        "relative_difference_inner": (sim / c.predicted_inner - 1)
                        if c.predicted_inner > 0 and c.simulated else None,
                        "runs": [{"k": r.k, "converged": r.converged, "growth_per_sample": r.growth_per_sample,
                                  "predicted_rho_loop": r.predicted_rho, "diverged": r.diverged} for r in c.runs]})
        return out

    def to_json(self) -> dict:
        return {"scenario": SCENARIO, "duration_s": self.duration, "bisect_tol": self.bisect_tol,
                "boundaries": self.rows()}



def verification_plan(scheme: str = "both", side: str = "both", bisect_tol: float | None = None,
                      duration: float | None = None, names: tuple = ("scheme", "side", "bisect_tol", "duration")) -> dict:
    """The checked arguments of :func:`verify_margins` (defaults: both schemes and sides, tolerance
    0.01, 0.6 s runs), to validate them before any work; ``names`` are the four arguments' names
    in the errors (a command line passes its options').

    Raises:
        UnknownOptionError: an unknown scheme or side. ParameterError: a bad tolerance or duration.
    """
    chosen = []
    for given, valid, what in ((scheme, SCHEMES, names[0]), (side, SIDES, names[1])):
        if given != "both" and given not in valid:
            raise UnknownOptionError(what, given, tuple(valid) + ("both",))
        chosen.append(tuple(valid) if given == "both" else (given,))
    bisect_tol = number(0.01 if bisect_tol is None else bisect_tol, names[2], minimum=0, maximum=0.5,
                        inclusive_max=False)
    duration = number(0.6 if duration is None else duration, names[3], minimum=0, maximum=10, unit="s")
    return {"schemes": chosen[0], "sides": chosen[1], "bisect_tol": bisect_tol, "duration": duration}


def verify_margins(hexapod=None, scheme: str = "both", side: str = "both", bisect_tol: float | None = None,
                   duration: float | None = None, progress: Callable | None = None) -> MarginVerification:
    """Check each predicted boundary by simulation (:func:`check_boundary` on ``paper-setpoint``),
    5 % inside and outside, then bisect.

    Args:
        hexapod: The model (default :func:`hexkit.load`).
        scheme: One of :data:`SCHEMES` or "both". side: "lower", "upper" or "both".
        bisect_tol: Relative tolerance in k, in [0, 0.5) (default 0.01). duration: Each run [s],
            in (0, 10] (default 0.6).
        progress: Called with each :class:`MarginRun` as it finishes.

    Raises:
        UnknownOptionError, ParameterError: as :func:`verification_plan`.
    """
    o = verification_plan(scheme, side, bisect_tol, duration)
    if hexapod is None:
        hexapod = load()
    checks = tuple(check_boundary(hexapod, sc, sd, 0.05, o["bisect_tol"], duration=o["duration"], progress=progress)
                   for sc in o["schemes"] for sd in o["sides"])
    return MarginVerification(checks, o["duration"], o["bisect_tol"])
