"""When does synchronised INDI stop working? A linear, per-mode model of the sampled loop with
actuator dynamics, the acceleration filter and the F_0 synchronisation.

:mod:`hexkit.studies.robustness` covers the ideal loop (true or second-difference acceleration, ideal
actuators; :func:`hexkit.studies.robustness.loop_radius` is hexkit's sampled-loop model, vectorised over
poses). This module is its extension to the realistic loop: without actuators, filter and delay
it is the same "sync" loop (a separate derivation; the tests check the two agree to 1e-12). It adds what the realistic scenarios have: a first-order actuator in the
plant (bandwidth ``plant_hz``), the controller's own first-order model of it (``model_hz``, or
none), a 2nd-order Butterworth on L_ddot (and, ``f0_filter``, on F_0), a transport delay of
``delay`` samples, and the F_0 timing ("aligned" with the second difference's window, or the
"last" force). Per eigen-direction of G G_n^-1 (eigenvalue ``lam``) the closed loop is scalar:

    plant:      L'' = lam F_a,   F_a' = (u - F_a) / tau_p,   u held over each period (exact ZOH)
    sensor:     y_k = L_{k-d};   a_k = (y_k - 2 y_{k-1} + y_{k-2}) / dt^2;
                L_dot est = (y_k - y_{k-1}) / dt + dt a_k / 2;   a_f = Butterworth(a)
    outer loop: nu = -Kp y_k - Kd L_dot est   (zero reference: stability only)
    F_0:        aligned: 0.5 (rising mean of model force over [t_{k-2-d}, t_{k-1-d}]) + 0.5 (falling
                mean over [t_{k-1-d}, t_{k-d}]), or 0.5 (u_{k-1-d} + u_{k-2-d}) without a model;
                last: the model force at t_k, or u_{k-1}; optionally through the same Butterworth
    command:    u_k = F_0 + nu - a_f

(G_n normalised to 1; forces in acceleration units.) The loop is linear, so its one-step map is
a matrix, found here by stepping unit states through :func:`_step` (written from the
equations above, independently of :mod:`hexkit.control.indi`); the loop is stable when the
matrix's spectral radius is below 1. Friction, noise, quantisation, saturation and the pose
dependence of G are left out; the simulation has them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..control import LoopGains
from ..errors import ParameterError

__all__ = ["SyncLoop", "plant_bandwidth_limit", "scenario_lambdas", "scenario_radius", "sync_loop_radius"]


@dataclass(frozen=True)
class SyncLoop:
    """The loop's parameters (see the module docstring).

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

    def __post_init__(self):
        if self.f0_timing not in ("aligned", "last"):
            raise ParameterError("f0_timing", f"must be 'aligned' or 'last', got {self.f0_timing!r}")
        if not (isinstance(self.delay, int) and self.delay >= 0):
            raise ParameterError("delay", f"must be an int >= 0, got {self.delay!r}")

    @classmethod
    def of_scenario(cls, scenario) -> "SyncLoop":
        """The linear loop of an INDI :class:`hexkit.sim.scenarios.Scenario` with lag actuators
        (exact G_n; the hydraulic model enters through its nominal 30 Hz lag)."""
        act = scenario.actuator
        plant_hz = None if act is None else act.nominal_lag().bandwidth_hz
        model = (scenario.indi_actuator or act) if scenario.indi_actuator_model else None
        from ..control.indi import resolve_f0

        timing, f0_filter, use_model = resolve_f0(scenario.synchronised, scenario.f0_timing, scenario.f0_filter)
        model_hz = model.nominal_lag().bandwidth_hz if (model is not None and use_model) else None
        s = scenario.sensor
        return cls(plant_hz, model_hz, s.accel_filter_hz, bool(f0_filter), timing, s.delay_samples,
                   scenario.rate_hz, scenario.gains)


class _Layout:
    def __init__(self, loop: SyncLoop):
        n = 2 + loop.delay
        self.names = ["L", "Ld", "Fa"] + [f"Lh{j}" for j in range(1, n + 1)] + ["za0", "za1", "zf0", "zf1", "Fm"]
        self.names += [f"ur{j}" for j in range(1, n + 1)] + [f"uf{j}" for j in range(1, n + 1)]
        self.names += [f"u{j}" for j in range(1, n + 1)]
        self.index = {k: i for i, k in enumerate(self.names)}
        self.n = n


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
    from scipy.signal import butter

    b, a = butter(2, hz, fs=rate)
    return b / a[0], a / a[0]


def _filt(coef, z0, z1, x):
    """Transposed direct form II, order 2: (y, z0', z1')."""
    b, a = coef
    y = b[0] * x + z0
    return y, b[1] * x + z1 - a[1] * y, b[2] * x - a[2] * y


def _step(loop: SyncLoop, lay: _Layout, s: np.ndarray, plant: tuple, fa_coef, ff_coef) -> np.ndarray:
    I = lay.index
    dt = 1.0 / loop.rate_hz
    d = loop.delay
    hist = [s[I["L"]]] + [s[I[f"Lh{j}"]] for j in range(1, lay.n + 1)]  # L_k, L_{k-1}, ...
    y0, y1, y2 = hist[d], hist[d + 1], hist[d + 2]
    acc = (y0 - 2 * y1 + y2) / dt**2
    ld = (y0 - y1) / dt + 0.5 * dt * acc
    za0, za1, zf0, zf1 = s[I["za0"]], s[I["za1"]], s[I["zf0"]], s[I["zf1"]]
    af = acc
    if fa_coef is not None:
        af, za0, za1 = _filt(fa_coef, za0, za1, acc)
    g = loop.gains
    nu = -g.kp * y0 - g.kd * ld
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
        F0, zf0, zf1 = _filt(ff_coef, zf0, zf1, F0)
    u = F0 + nu - af
    rising, falling, end = _lag_interval(s[I["Fm"]], u, tau_m, dt)
    Ad, Bd = plant
    x = Ad @ np.array([s[I["L"]], s[I["Ld"]], s[I["Fa"]]]) + Bd * u
    out = np.zeros_like(s)
    out[I["L"]], out[I["Ld"]], out[I["Fa"]] = x
    for j in range(1, lay.n + 1):
        out[I[f"Lh{j}"]] = hist[j - 1]
    # States a configuration does not use are zeroed, so they add eigenvalues 0, not 1.
    if fa_coef is not None:
        out[I["za0"]], out[I["za1"]] = za0, za1
    if ff_coef is not None:
        out[I["zf0"]], out[I["zf1"]] = zf0, zf1
    if loop.model_hz is not None:
        out[I["Fm"]] = end
    if loop.plant_hz is None:
        out[I["Fa"]] = 0.0  # the force is the command itself
    for key, new in (("ur", rising), ("uf", falling), ("u", u)):
        for j in range(lay.n, 1, -1):
            out[I[f"{key}{j}"]] = s[I[f"{key}{j - 1}"]]
        out[I[f"{key}1"]] = new
    return out


def _plant(loop: SyncLoop) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of L'' = lam F_a, F_a' = (u - F_a) / tau_p."""
    from scipy.linalg import expm

    dt = 1.0 / loop.rate_hz
    if loop.plant_hz is None:  # F_a = u: a double integrator, F_a state unused (kept at u)
        A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, loop.lam], [0.0] * 4, [0.0] * 4])
        E = expm(A * dt)
        Ad = np.zeros((3, 3))
        Ad[:2, :2] = E[:2, :2]
        Bd = np.array([E[0, 3], E[1, 3], 1.0])
        return Ad, Bd
    a = 2 * math.pi * loop.plant_hz
    A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, loop.lam, 0.0], [0.0, 0.0, -a, a], [0.0] * 4])
    E = expm(A * dt)
    return E[:3, :3], E[:3, 3]


def sync_loop_radius(loop: SyncLoop) -> float:
    """Spectral radius of the loop's one-step map (< 1: stable)."""
    lay = _Layout(loop)
    plant = _plant(loop)
    fa = _butter(loop.filter_hz, loop.rate_hz)
    ff = fa if loop.f0_filter else None
    n = len(lay.names)
    M = np.empty((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        M[:, i] = _step(loop, lay, e, plant, fa, ff)
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def plant_bandwidth_limit(loop: SyncLoop, lo: float = 1.0, hi: float | None = None, rtol: float = 1e-4,
                          lambdas=None) -> float:
    """The lowest plant actuator bandwidth [Hz] at which ``loop`` (its ``model_hz`` fixed) is
    still stable, by bisection between ``lo`` (unstable) and ``hi`` (stable, default the
    model's bandwidth).

    Args:
        lambdas: Eigenvalues of G G_n^-1 to check together (default: ``loop.lam`` alone).

    Raises:
        ParameterError: ``lo`` is stable or ``hi`` unstable (no crossing bracketed).
    """
    import dataclasses

    hi = hi if hi is not None else (loop.model_hz or 30.0)
    lams = [loop.lam] if lambdas is None else [float(x) for x in lambdas]

    def r(f):
        return max(sync_loop_radius(dataclasses.replace(loop, plant_hz=f, lam=lam)) for lam in lams)

    if r(lo) < 1 or r(hi) >= 1:
        raise ParameterError("plant_hz", f"no stability boundary between {lo:g} and {hi:g} Hz")
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if r(mid) < 1 else (mid, hi)
    return hi


def scenario_lambdas(scenario, hexapod) -> np.ndarray:
    """Eigenvalues of G G_n^-1 at the neutral pose for an INDI scenario's G_n (its g_model and
    mass_scale; G from the true model), sorted, shape (6,)."""
    from ..control import IndiController
    from ..model.dynamics import ConstrainedDynamics
    from ..model.effectiveness import effectiveness_pinocchio
    from ..model.kinematics import Pose

    g = hexapod.geometry
    neutral = Pose(g.neutral_position, g.neutral_rotation)
    G = effectiveness_pinocchio(ConstrainedDynamics(hexapod), neutral)
    Gn = IndiController(hexapod, scenario.gains, "neutral", scenario.g_model, scenario.mass_scale).nominal_effectiveness(neutral)
    return np.sort(np.linalg.eigvals(G @ np.linalg.inv(Gn)).real)


def scenario_radius(scenario, hexapod) -> float:
    """The largest :func:`sync_loop_radius` over the scenario's modes (:func:`scenario_lambdas`):
    the linear prediction of whether the scenario's loop is stable at neutral (< 1)."""
    import dataclasses

    loop = SyncLoop.of_scenario(scenario)
    return max(sync_loop_radius(dataclasses.replace(loop, lam=float(l))) for l in scenario_lambdas(scenario, hexapod))
