"""The outcome of a sweep (:class:`SweepResult`), as rows, JSON, a text table and a figure."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

__all__ = ["SweepResult", "format_table", "plot_sweep"]


@dataclass
class SweepResult:
    """Outcome of :func:`hexkit.studies.sweeps.run_plan` (and :func:`hexkit.studies.sweeps.run_sweep`).

    Attributes:
        scenario, axis, unit, duration, seed, version: What was swept (a plan of named
            scenarios has axis "" and ``scenario`` "").
        values: Axis values in the order given (scenario names in a plan of named scenarios).
        records: Stored record per value (None where the case failed), same order.
        computed, reused: Keys computed in this call / taken from the store.
        failed: value -> error message of cases that raised (not stored; a restart retries them).
        directory: Where the case files live (None: not stored).
        wall_time: Seconds this call took [s].
        problems: Bad case files found, moved aside and recomputed (one line each).
    """

    scenario: str
    axis: str
    unit: str
    duration: float | None
    seed: int
    version: str
    values: list
    records: list[dict | None]
    computed: list[str]
    reused: list[str]
    failed: dict
    directory: Path | None
    wall_time: float = 0.0
    problems: list[str] = dataclasses.field(default_factory=list)

    def closing_lines(self, where: str) -> list[str]:
        """What a sweep says when it ends: counts (``where`` the cases ran), bad case files,
        failed cases."""
        lines = [f"{len(self.computed)} computed ({where}), {len(self.reused)} reused, {len(self.failed)} failed; "
                 f"cases in {self.directory}"]
        lines += [f"hexkit sweep: warning: {problem}" for problem in self.problems]
        lines += [f"hexkit sweep: case {self.axis} = {value:g} failed: {message}" for value, message in self.failed.items()]
        return lines

    def rows(self) -> list[dict]:
        """One flat row per value: value, key, status ("ok", "diverged", "failed") and the
        simulation summary's numbers (SI units in key names)."""
        out = []
        for v, rec in zip(self.values, self.records):
            if rec is None:
                out.append({"value": v, "status": "failed", "message": self.failed.get(v, "")})
                continue
            s = rec["summary"]
            out.append({"value": v, "key": rec["key"], "status": "diverged" if s["diverged"] else "ok",
                        "source": "computed" if rec["key"] in self.computed else "reused",
                        **{k: s[k] for k in s if k != "scenario"}})
        return out

    def to_json(self) -> dict:
        return {"scenario": self.scenario, "axis": self.axis, "unit": self.unit, "duration_s": self.duration,
                "seed": self.seed, "hexkit_version": self.version, "n_cases": len(self.values),
                "n_computed": len(self.computed), "n_reused": len(self.reused), "n_failed": len(self.failed),
                "wall_time_s": self.wall_time, "store_problems": list(self.problems), "cases": self.rows()}


def _value(v) -> str:
    return f"{v:>24.6g}" if isinstance(v, (int, float)) else f"{v!s:>24}"


def format_table(result: SweepResult) -> str:
    """The sweep as a text table (units in the headers)."""
    unit = f" [{result.unit}]" if result.unit else ""
    head = (f"{(result.axis or 'scenario') + unit:>24} {'max err [mm]':>12} {'rms err [mm]':>12} {'max F [kN]':>10} "
            f"{'steps':>7} {'wall [s]':>8}  status")
    lines = [head, "-" * len(head)]
    for r in result.rows():
        if r["status"] == "failed":
            lines.append(f"{_value(r['value'])} {'-':>12} {'-':>12} {'-':>10} {'-':>7} {'-':>8}  FAILED: {r['message']}")
            continue
        status = ("DIVERGED" if r["status"] == "diverged" else "ok") + (" (reused)" if r["source"] == "reused" else "")
        lines.append(f"{_value(r['value'])} {1e3 * r['max_abs_leg_error_m']:>12.5f} {1e3 * r['rms_leg_error_m']:>12.5f} "
                     f"{1e-3 * r['max_abs_force_N']:>10.2f} {r['steps']:>7d} {r['wall_time_s']:>8.2f}  {status}")
    return "\n".join(lines)


def _plain_ticks(axis, limits) -> None:
    """Tick labels as plain numbers (0.5, 2, 1000), not 2x10^0; a log axis spanning less than two
    decades also labels its 2 and 5 (and, under one decade, 3) minor ticks."""
    import math

    from matplotlib.ticker import FuncFormatter, NullFormatter

    plain = FuncFormatter(lambda v, _: f"{v:g}")
    axis.set_major_formatter(plain)
    lo, hi = sorted(limits)
    if axis.get_scale() != "log" or lo <= 0 or hi / lo >= 100:
        axis.set_minor_formatter(NullFormatter())
        return
    shown = (2, 3, 5) if hi / lo < 10 else (2, 5)

    def minor(v, _):
        m = v / 10 ** math.floor(math.log10(v) + 1e-9)
        return f"{v:g}" if round(m) in shown and abs(m - round(m)) < 1e-6 else ""

    axis.set_minor_formatter(FuncFormatter(minor))


def plot_sweep(result: SweepResult, path: str | Path) -> Path:
    """Max and rms leg error [mm, or um when all are small] against the axis value (log scales
    where the data allow); diverged cases marked with a red cross, their error up to the
    divergence."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from .plan import AXES

    rows = [r for r in result.rows() if r["status"] != "failed"]
    fig, ax = plt.subplots(figsize=(7.5, 4.5), constrained_layout=True)
    # lengths below a millimetre (noise, resolution) read better in um
    xscale, xunit = (1e6, "µm") if result.unit == "m" and max((abs(r["value"]) for r in rows), default=0) < 1e-3 \
        else (1.0, result.unit)
    x = [xscale * r["value"] for r in rows]
    # mm, or um when every error is far below a millimetre (INDI on ideal sensors)
    small = bool(rows) and max(r["max_abs_leg_error_m"] for r in rows) < 1e-5
    scale, eunit = (1e6, "µm") if small else (1e3, "mm")
    ax.plot(x, [scale * r["max_abs_leg_error_m"] for r in rows], "o-", label="max |leg error|")
    ax.plot(x, [scale * r["rms_leg_error_m"] for r in rows], "s--", label="rms leg error")
    bad = [r for r in rows if r["status"] == "diverged"]
    if bad:
        ax.plot([xscale * r["value"] for r in bad], [scale * r["max_abs_leg_error_m"] for r in bad], "rx", ms=12, mew=2,
                label="diverged")
    axis = AXES.get(result.axis)
    if axis is not None and axis.log:
        if x and min(x) > 0:
            ax.set_xscale("log")
        else:
            positive = [v for v in x if v > 0]
            ax.set_xscale("symlog", linthresh=min(positive) if positive else 1.0)
    if rows and min(r["rms_leg_error_m"] for r in rows) > 0:
        ax.set_yscale("log")
    label = axis.label if axis is not None and axis.label else result.axis
    ax.set_xlabel(f"{label} [{xunit}]" if xunit else label)
    ax.set_ylabel(f"leg tracking error [{eunit}]")
    for a, limits in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
        _plain_ticks(a, limits)
    ax.set_title(f"{result.scenario}: {label} sweep, {result.duration:g} s runs, noise seed {result.seed}", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=9)
    from ..io import save_figure

    try:
        return save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)
