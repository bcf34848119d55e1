"""Prediction vs simulation of the INDI mass-scale stability boundaries (:mod:`hexkit.studies.robustness`).

Prediction: the frozen-pose margins of :func:`hexkit.studies.robustness.margin_map` at every reference
pose of a scenario run, for the scenario's G_n, outer-loop gains and rate; the predicted
boundary of the run is the worst pose's (largest k_lower, smallest k_upper).

Simulation: the closed loop of the scenario (its plant, friction and trajectory) at a mass scale
k, run twice: once as is and once with a small smooth pulse added to the reference on all six
DOFs (0.1 mm / 0.1 mrad, 20 ms, at t = 20 ms). The difference of the two force histories is
the loop's free response to the pulse: the forced response to the trajectory and the start-up
transient cancel, so its envelope decays (converged) or grows (diverged) at the loop's spectral
radius, which is measured by a log-linear fit over the second half of the run and compared with
the predicted one. A run stopped by the simulator's divergence check counts as diverged. The
runs of each step (the pair of one k; the four of the two k around a predicted boundary) are a
plan of named scenarios on the study engine (:func:`hexkit.studies.sweeps.map_scenarios`), so they run
at once on local processes.
The acceleration scheme follows the margin: "true" runs with ``SensorParams(acceleration="true")``
(F_0 = F_{k-1}), "sync" with the default second-difference sensor and synchronised F_0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..control.nominal import NominalG
from ..devices.sensors import SensorParams
from ..errors import ParameterError, UnknownOptionError
from ..model.loader import HexapodModel
from ..sim.scenarios import Scenario, get_scenario
from .robustness import _check_scheme, margin_map
from .workspace import sample_workspace

__all__ = [
    "BoundaryCheck",
    "MarginRun",
    "PredictedBounds",
    "Pulse",
    "SIDES",
    "bisect_boundary",
    "check_boundary",
    "nominal_of",
    "predict_bounds",
    "simulate_margin",
    "simulate_margins",
]

SIDES = ("lower", "upper")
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
    the module docstring), all runs at once on the study engine (:func:`hexkit.studies.sweeps.map_scenarios`),
    and classify each loop as converged or diverged.

    Raises:
        ParameterError: a mass scale not finite and > 0. HexkitError: a run failed.
    """
    from ..errors import HexkitError
    from .sweeps import map_scenarios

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

