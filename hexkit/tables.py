"""The text tables the commands print, built from library results (units in the headers).

:func:`run_table` (``hexkit simulate``: one row per run summary), :func:`certify_table`
(``hexkit certify``: one row per scenario and DOF) and :func:`stroke_table` (``hexkit cue``: leg
lengths and stroke use of a cue). The paper's and the conditioning report's tables live with
their reports (:func:`hexkit.paper.format_paper_table`,
:meth:`hexkit.condition_report.ConditionReport.format_text`).
"""

from __future__ import annotations

__all__ = ["certify_table", "run_table", "stroke_table"]


def _rule(head: str) -> list[str]:
    return [head, "-" * len(head)]


def run_table(summaries: list[dict]) -> str:
    """Of :meth:`hexkit.simulation.SimResult.summary` dicts, with any saturation notes."""
    from .simulation import saturation_notes

    lines = _rule(f"{'scenario':<20} {'max err [mm]':>12} {'rms err [mm]':>12} {'max F [kN]':>10} {'closure [m]':>11} "
                  f"{'wall [s]':>8}  status")
    for s in summaries:
        lines.append(f"{s['scenario']:<20} {1e3 * s['max_abs_leg_error_m']:>12.4f} {1e3 * s['rms_leg_error_m']:>12.4f} "
                     f"{1e-3 * s['max_abs_force_N']:>10.2f} {s['max_closure_residual_m']:>11.1e} "
                     f"{s['wall_time_s']:>8.2f}  {'DIVERGED' if s['diverged'] else 'ok'}")
    lines += [f"note: {note}" for s in summaries for note in saturation_notes(s)]
    return "\n".join(lines)


def certify_table(reports) -> str:
    """Of :class:`hexkit.motion_tests.MotionTestReport` objects ("-": not measured; failed
    cases listed after the table)."""
    from .motion_tests import DOFS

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
    :class:`hexkit.cueing.CueResult`."""
    lines = [f"{'leg':>3} {'min L [m]':>9} {'max L [m]':>9} {'stroke use [%]':>14}"]
    for i in range(6):
        lines.append(f"{i:>3} {cue.lengths[:, i].min():>9.4f} {cue.lengths[:, i].max():>9.4f} "
                     f"{100 * cue.stroke_use[i]:>14.1f}")
    return "\n".join(lines)
