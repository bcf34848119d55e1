"""The text tables the commands print, built from library results (units in the headers).

:func:`run_table` (``hexkit simulate``: one row per run summary), :func:`certify_table`
(``hexkit certify``: one row per scenario and DOF) and :func:`stroke_table` (``hexkit cue``: leg
lengths and stroke use of a cue), :func:`format_paper_table` (``hexkit paper``: both loops side by
side, then one reading per run). The conditioning report's table lives with its report
(:meth:`hexkit.studies.conditioning.ConditionReport.format_text`).
"""

from __future__ import annotations

from ..sim.results import saturation_notes
from ..studies.motion_tests import DOFS
from ..studies.paper import pair_rows

__all__ = ["certify_table", "format_paper_table", "run_table", "stroke_table"]


def _rule(head: str) -> list[str]:
    return [head, "-" * len(head)]


def run_table(summaries: list[dict]) -> str:
    """Of :meth:`hexkit.sim.results.SimResult.summary` dicts, with any saturation notes."""
    lines = _rule(f"{'scenario':<20} {'max err [mm]':>12} {'rms err [mm]':>12} {'max F [kN]':>10} {'closure [m]':>11} "
                  f"{'wall [s]':>8}  status")
    for s in summaries:
        lines.append(f"{s['scenario']:<20} {1e3 * s['max_abs_leg_error_m']:>12.4f} {1e3 * s['rms_leg_error_m']:>12.4f} "
                     f"{1e-3 * s['max_abs_force_N']:>10.2f} {s['max_closure_residual_m']:>11.1e} "
                     f"{s['wall_time_s']:>8.2f}  {'DIVERGED' if s['diverged'] else 'ok'}")
    lines += [f"note: {note}" for s in summaries for note in saturation_notes(s)]
    return "\n".join(lines)


def certify_table(reports) -> str:
    """Of :class:`hexkit.studies.motion_tests.MotionTestReport` objects ("-": not measured; failed
    cases listed after the table)."""
    def f(v, spec):
        return "-" if v is None else format(v, spec)

    lines = _rule(f"{'scenario':<18} {'DOF':<6} {'BW -3dB [Hz]':>12} {'phase@1Hz [deg]':>15} {'noise [%]':>9} "
                  f"{'bump [%]':>8} {'threshold [ms]':>14}")
    for rep in reports:
        for d in DOFS:
            s = rep.dof_summary(d)
            bw, thr = s["bandwidth_hz"], s["dynamic_threshold_s"]
            lines.append(f"{rep.scenario:<18} {d:<6} {f(bw, '.2f') if bw is not None else '> max f':>12} "
                         f"{f(s['phase_at_1hz_deg'], '.1f'):>15} {f(100 * s['noise_ratio'], '.2f'):>9} "
                         f"{f(100 * s['bump_ratio'], '.1f'):>8} {f(1e3 * thr if thr is not None else None, '.0f'):>14}")
    lines += [f"hexkit certify: {rep.scenario}: failed case {fail}" for rep in reports for fail in rep.failures]
    return "\n".join(lines)


def stroke_table(cue) -> str:
    """Per leg, the min and max length [m] and the stroke used [%] of a
    :class:`hexkit.motion.cueing.CueResult`."""
    lines = [f"{'leg':>3} {'min L [m]':>9} {'max L [m]':>9} {'stroke use [%]':>14}"]
    for i in range(6):
        lines.append(f"{i:>3} {cue.lengths[:, i].min():>9.4f} {cue.lengths[:, i].max():>9.4f} "
                     f"{100 * cue.stroke_use[i]:>14.1f}")
    return "\n".join(lines)


def format_paper_table(rows: list[dict]) -> str:
    """Both loops side by side, then one reading per run; the paper's claim is quoted only when
    a scenario it makes the claim for (a paper figure) ran."""
    def cell(r):
        if r is None:
            return f"{'-':>14}"
        v = f"{1e3 * r['max_abs_leg_error_m']:.4f}"
        return f"{v + (' DIV' if r['diverged'] else ''):>14}"

    head = f"{'scenario':<20} {'paper':<10} {'ideal max [mm]':>14} {'SRS-like [mm]':>14} {'SRS-like rms':>12}  SRS-like run"
    lines = [head, "-" * len(head)]
    for g in pair_rows(rows):
        ideal = next((r for r in g if r["loop"] == "ideal"), None)
        srs = next((r for r in g if r["loop"] == "srs"), None)
        first = ideal or srs
        fig = f"Fig. {first['paper_figure']}" if first.get("paper_figure") else ""
        rms = f"{1e3 * srs['rms_leg_error_m']:12.4f}" if srs else f"{'-':>12}"
        lines.append(f"{first['scenario']:<20} {fig:<10} {cell(ideal)} {cell(srs)} {rms}  {srs['scenario'] if srs else ''}")
    claim = any(r.get("paper_figure") for r in rows)
    lines.append("\nReading (paper claim for INDI: every leg within 2 mm, Figs. 5-7):" if claim else "\nReading:")
    lines += [f"  {r['scenario']:<20} [{r['loop']:>5}] {r['reading']}" for r in rows]
    return "\n".join(lines)
