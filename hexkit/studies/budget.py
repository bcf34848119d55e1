"""Error budget: what each difference between the SRS-like and the ideal loop costs.

For one SRS-like scenario (``srs-*``, or the ``paper-*`` / ``ndi-*`` / ``pid-*`` name of its ideal
twin) and every :data:`hexkit.sim.loops.FACTORS` entry in which the two loops differ:

- *removed*: the SRS-like loop with that one factor set to its ideal value;
- *alone*: the ideal baseline with only that factor set to its SRS-like value.

The ideal baseline is the ideal twin with every factor ideal, mass included (for ``srs-mass50``
that is ``paper-mass50`` with an exact mass; ``paper-mass50`` itself is reported as
``ideal_max_abs_leg_error_m``, as in the ``hexkit paper`` table). A factor's effect is
``whole - removed`` (what it adds on top of all the others) and ``alone - baseline`` (what it
costs by itself). Max errors do not add up: factors that act on the same error (e.g. the missing
feed-forward and the lower gains) overlap, and errors of different sign or time partly cancel,
so the sums are reported next to the whole rather than forced to match it.

All runs go through :func:`hexkit.studies.sweeps.map_scenarios` (local processes or a Dask executor).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import HexkitError, UnknownOptionError
from ..sim.loops import FACTORS
from ..sim.scenarios import SCENARIOS, SRS_TWIN, get_scenario
from .sweeps import map_scenarios

__all__ = ["BudgetRow", "ErrorBudget", "budget_scenarios", "error_budget"]

_OUTER_LOOP = ("feed-forward", "gains")  # factors of Eq. (17): INDI and NDI only


@dataclass
class BudgetRow:
    """One factor: its description and the summaries of its two runs (SI units)."""

    name: str
    description: str
    removed: dict
    alone: dict


@dataclass
class ErrorBudget:
    """What :func:`error_budget` returns.

    Attributes:
        scenario: The name asked for. srs_scenario, ideal_scenario: the two loops' scenarios.
        whole: Summary of the SRS-like run. ideal: of the ideal twin. baseline: of the ideal
            twin with every factor ideal (equals ``ideal`` unless the twin has a mass mismatch).
        rows: One :class:`BudgetRow` per factor in which the loops differ.
        skipped: Factor name -> why it is not in ``rows``.
        duration: Run length [s].
    """

    scenario: str
    srs_scenario: str
    ideal_scenario: str
    whole: dict
    ideal: dict
    baseline: dict
    rows: list[BudgetRow]
    skipped: dict = field(default_factory=dict)
    duration: float = 10.0

    def effects(self, key: str = "max_abs_leg_error_m") -> list[tuple[str, float, float]]:
        """(factor, whole - removed, alone - baseline) per factor, in [m] for the default key."""
        w, b = self.whole[key], self.baseline[key]
        return [(r.name, w - r.removed[key], r.alone[key] - b) for r in self.rows]

    def to_json(self) -> dict:
        key, rkey = "max_abs_leg_error_m", "rms_leg_error_m"
        eff = self.effects()
        return {
            "scenario": self.scenario, "srs_scenario": self.srs_scenario, "ideal_scenario": self.ideal_scenario,
            "duration_s": self.duration,
            "max_abs_leg_error_m": self.whole[key], "rms_leg_error_m": self.whole[rkey],
            "ideal_max_abs_leg_error_m": self.ideal[key], "ideal_rms_leg_error_m": self.ideal[rkey],
            "baseline_max_abs_leg_error_m": self.baseline[key], "baseline_rms_leg_error_m": self.baseline[rkey],
            "diverged": bool(self.whole["diverged"]),
            "factors": [{"name": r.name, "description": r.description,
                         "removed_max_abs_leg_error_m": r.removed[key], "removed_rms_leg_error_m": r.removed[rkey],
                         "removed_diverged": bool(r.removed["diverged"]),
                         "alone_max_abs_leg_error_m": r.alone[key], "alone_rms_leg_error_m": r.alone[rkey],
                         "alone_diverged": bool(r.alone["diverged"]),
                         "effect_removed_m": e_rm, "effect_alone_m": e_al}
                        for r, (_, e_rm, e_al) in zip(self.rows, eff)],
            "sum_effect_removed_m": sum(e for _, e, _ in eff),
            "sum_effect_alone_m": sum(e for _, _, e in eff),
            "whole_minus_baseline_m": self.whole[key] - self.baseline[key],
            "skipped": self.skipped,
        }

    def table(self) -> str:
        """The budget as text, errors in [mm]."""
        mm = lambda s: f"{1e3 * s['max_abs_leg_error_m']:.4f}" + (" DIV" if s["diverged"] else "")  # noqa: E731
        lines = [f"error budget of {self.srs_scenario} (SRS-like loop) against {self.ideal_scenario} (ideal loop), "
                 f"{self.duration:g} s, max |leg error| [mm]",
                 f"  SRS-like loop (whole): {mm(self.whole)}    ideal baseline: {mm(self.baseline)}"
                 + (f"    {self.ideal_scenario}: {mm(self.ideal)}" if self.ideal is not self.baseline else ""),
                 "",
                 f"{'factor':<20} {'removed [mm]':>13} {'effect [mm]':>12} {'alone [mm]':>12} {'effect [mm]':>12}  what differs",
                 "-" * 110]
        for r, (_, e_rm, e_al) in zip(self.rows, self.effects()):
            lines.append(f"{r.name:<20} {mm(r.removed):>13} {1e3 * e_rm:>+12.4f} {mm(r.alone):>12} {1e3 * e_al:>+12.4f}  "
                         f"{r.description}")
        j = self.to_json()
        lines += ["-" * 110,
                  f"{'sum of effects':<20} {'':>13} {1e3 * j['sum_effect_removed_m']:>+12.4f} {'':>12} "
                  f"{1e3 * j['sum_effect_alone_m']:>+12.4f}  whole - baseline = {1e3 * j['whole_minus_baseline_m']:+.4f} mm",
                  "effect (removed) = whole - removed; effect (alone) = alone - baseline; max errors do not add up "
                  "(overlapping and cancelling factors)"]
        for name, why in self.skipped.items():
            lines.append(f"not a factor here: {name} ({why})")
        return "\n".join(lines)


def _pair(name: str):
    s = get_scenario(name)
    if s.loop == "srs":
        return s, SCENARIOS[s.ideal_twin]
    if name in SRS_TWIN:
        return SCENARIOS[SRS_TWIN[name]], s
    raise UnknownOptionError("budget scenario", name, sorted(set(SRS_TWIN) | set(SRS_TWIN.values())))


def budget_scenarios(name: str):
    """The scenarios of a budget, before anything runs: (srs, ideal twin, baseline,
    [(factor, removed, alone)], skipped)."""
    srs, ideal = _pair(name)
    # Every factor ideal: of the budget's factors only the mass can differ in the ideal twin.
    baseline = ideal.replace(name=f"{ideal.name}:baseline", mass_scale=1.0)
    cases, skipped = [], {}
    for f in FACTORS:
        if f.name in _OUTER_LOOP and srs.controller == "pid":
            skipped[f.name] = "PID does not use the Eq. 17 outer loop"
            continue
        if not f.differs(srs, baseline):
            skipped[f.name] = "the same in both loops"
            continue
        removed = f.copy(srs, baseline).replace(name=f"{srs.name}:-{f.name}")
        alone = f.copy(baseline, srs).replace(name=f"{baseline.name}:+{f.name}")
        cases.append((f, removed, alone))
    return srs, ideal, baseline, cases, skipped


def error_budget(name: str, duration: float | None = None, executor=None, workers: int | None = None,
                 progress: bool = False) -> ErrorBudget:
    """Run the error budget of one scenario (module docstring).

    Args:
        name: An SRS-like scenario, or the ideal scenario of an SRS-like pair.
        duration: Run length of every case [s] (None: the scenario's, 10 s).
        executor, workers: See :func:`hexkit.studies.sweeps.map_scenarios`.
        progress: A progress bar over the runs.

    Raises:
        UnknownOptionError: not a scenario with an SRS-like twin. HexkitError: a case failed.
    """
    srs, ideal, baseline, cases, skipped = budget_scenarios(name)
    duration = duration or srs.duration
    runs = [srs, ideal] + ([baseline] if baseline.mass_scale != ideal.mass_scale else [])
    for _, removed, alone in cases:
        runs += [removed, alone]
    out = map_scenarios(runs, duration, executor=executor, workers=workers,
                        progress=f"budget {srs.name}" if progress else None)
    for s, o in zip(runs, out):
        if isinstance(o, Exception):
            raise HexkitError(f"budget case {s.name}: {o}")
    whole, ideal_s = out[0], out[1]
    k = 3 if baseline.mass_scale != ideal.mass_scale else 2
    base_s = out[2] if k == 3 else ideal_s
    rows = [BudgetRow(f.name, f.description, out[k + 2 * i], out[k + 2 * i + 1]) for i, (f, _, _) in enumerate(cases)]
    return ErrorBudget(name, srs.name, ideal.name, whole, ideal_s, base_s, rows, skipped, float(duration))
