"""Simulated checks of the predicted mass-scale boundaries (``hexkit condition --verify-margin``).

:func:`verify_margins` runs :func:`hexkit.studies.margin_study.check_boundary` for each scheme and side:
closed-loop runs of ``paper-setpoint`` just inside and just outside each predicted boundary of
the mass scale k, then a bisection of the simulated boundary. The result,
:class:`MarginVerification`, holds the checks, their JSON and their table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

__all__ = ["MarginVerification", "describe", "format_run", "verify_margins", "verify_options"]

SCENARIO = "paper-setpoint"


@dataclass(frozen=True)
class MarginVerification:
    """The boundary checks of :func:`verify_margins`.

    Attributes:
        checks: :class:`hexkit.studies.margin_study.BoundaryCheck` per (scheme, side), in run order.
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

    def format_table(self) -> str:
        head = (f"{'scheme':<7}{'side':<7}{'pred. inner k':>14}{'sim/inner-1':>12}{'pred. loop k':>14}"
                f"{'sim/loop-1':>12}{'simulated k':>13}{'confirmed':>11}")
        lines = [head + "   [k: -]", "-" * len(head)]
        for o in self.rows():
            inner = "none (0)" if o["predicted_inner_k"] <= 0 else f"{o['predicted_inner_k']:.4f}"
            rel_inner = "-" if o["relative_difference_inner"] is None else f"{o['relative_difference_inner']:+.2%}"
            lines.append(f"{o['scheme']:<7}{o['side']:<7}{inner:>14}{rel_inner:>12}{o['predicted_loop_k']:>14.4f}"
                         f"{o['relative_difference_loop']:>+12.2%}{o['simulated_k']:>13.4f}{str(o['confirmed']):>11}")
        return "\n".join(lines)


def format_run(r) -> str:
    """One line per simulated run (a :class:`hexkit.studies.margin_study.MarginRun`), for progress."""
    state = "converged" if r.converged else "DIVERGED"
    g = "inf" if not math.isfinite(r.growth_per_sample) else f"{r.growth_per_sample:.5f}"
    return f"  {r.scheme:<5} k = {r.k:<8.5g} growth per sample {g:>8} (predicted {r.predicted_rho:.5f})  {state}"


def describe(duration: float) -> str:
    """The line that introduces the runs of a verification."""
    return (f"margin verification: scenario {SCENARIO} (circle, set-point G_n, platform-only M_s, friction), "
            f"{duration:g} s runs, pulse response growth per sample")


def check_requested(verify_margin: bool, **options) -> None:
    """The ``--verify-*`` options (name -> value, None when not given) apply only with
    ``--verify-margin``.

    Raises:
        ParameterError: one given without it.
    """
    from ..errors import ParameterError

    given = [option for option, value in options.items() if value is not None]
    if given and not verify_margin:
        raise ParameterError(given[0], "only applies together with --verify-margin")


def verify_options(scheme: str = "both", side: str = "both", bisect_tol: float | None = None,
                   duration: float | None = None) -> dict:
    """The checked options of :func:`verify_margins` (defaults: both schemes and sides, tolerance
    0.01, 0.6 s runs), to validate them before any work.

    Raises:
        UnknownOptionError: an unknown scheme or side. ParameterError: a bad tolerance or duration.
    """
    from ..errors import UnknownOptionError
    from ..validate import number
    from .margin_study import SIDES
    from .robustness import SCHEMES

    chosen = []
    for given, valid, what in ((scheme, SCHEMES, "--verify-scheme"), (side, SIDES, "--verify-side")):
        if given != "both" and given not in valid:
            raise UnknownOptionError(what, given, tuple(valid) + ("both",))
        chosen.append(tuple(valid) if given == "both" else (given,))
    bisect_tol = number(0.01 if bisect_tol is None else bisect_tol, "--verify-tol", minimum=0, maximum=0.5,
                        inclusive_max=False)
    duration = number(0.6 if duration is None else duration, "--verify-duration", minimum=0, maximum=10, unit="s")
    return {"schemes": chosen[0], "sides": chosen[1], "bisect_tol": bisect_tol, "duration": duration}


def verify_margins(hexapod=None, scheme: str = "both", side: str = "both", bisect_tol: float | None = None,
                   duration: float | None = None, progress: Callable | None = None) -> MarginVerification:
    """Check each predicted boundary by simulation, 5 % inside and outside, then bisect.

    Args:
        hexapod: The model (default :func:`hexkit.load`).
        scheme: One of :data:`hexkit.studies.robustness.SCHEMES` or "both". side: "lower", "upper" or "both".
        bisect_tol: Relative tolerance in k, in [0, 0.5) (default 0.01). duration: Each run [s],
            in (0, 10] (default 0.6).
        progress: Called with each :class:`hexkit.studies.margin_study.MarginRun` as it finishes.

    Raises:
        UnknownOptionError, ParameterError: as :func:`verify_options`.
    """
    from .margin_study import check_boundary

    o = verify_options(scheme, side, bisect_tol, duration)
    if hexapod is None:
        from ..model.loader import load

        hexapod = load()
    checks = tuple(check_boundary(hexapod, sc, sd, 0.05, o["bisect_tol"], duration=o["duration"], progress=progress)
                   for sc in o["schemes"] for sd in o["sides"])
    return MarginVerification(checks, o["duration"], o["bisect_tol"])
