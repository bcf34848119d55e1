"""GUI pieces shared by the live and the replay viewer: the two rolling uPlot windows (leg
errors [mm], actuator forces [kN]), the readout table, and notifications to every browser.

viser replaces a uPlot's whole data window on each update (DESIGN.md section 6), so the plots
get a few hundred points at about 10 Hz, never every sample.
"""

from __future__ import annotations

import math

import numpy as np

from .._lazy import optional
from ..model.kinematics import Pose
from ..model.rotations import rotation_to_euler

__all__ = ["CUE_KEYS", "LEG_COLOURS", "CuePlotPanel", "PlotPanel", "fmt", "legs_markdown", "notify_all", "pose_markdown", "readouts_markdown"]

LEG_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")


def _uplot(gui, title: str, unit_label: str):
    up = optional("viser.uplot", "the viewer's plots")

    series = (up.Series(label="t [s]"),) + tuple(
        up.Series(label=f"leg {i}", stroke=c, width=1.5) for i, c in enumerate(LEG_COLOURS))
    empty = (np.zeros(1),) + tuple(np.zeros(1) for _ in range(6))
    return gui.add_uplot(
        empty, series, title=title,
        scales={"x": up.Scale(time=False, auto=True), "y": up.Scale(auto=True)},
        axes=(up.Axis(label="t [s]"), up.Axis(label=unit_label)),
        legend=up.Legend(show=True), aspect=1.5)


class PlotPanel:
    """Two uPlot windows in a GUI folder: leg-length errors L_ref - L in [mm] and actuator
    forces in [kN], one series per leg."""

    def __init__(self, gui, folder_label: str = "Plots"):
        with gui.add_folder(folder_label):
            self.errors = _uplot(gui, "leg-length error L_ref - L [mm]", "error [mm]")
            self.forces = _uplot(gui, "actuator force [kN]", "force [kN]")

    def update(self, t: np.ndarray, error: np.ndarray, forces: np.ndarray) -> int:
        """Replace both windows: t (n,) [s], error (n, 6) [m], forces (n, 6) [N]. Returns the
        number of handle writes (0 for an empty window)."""
        if t.size == 0:
            return 0
        mm, kn = 1e3 * error, 1e-3 * forces
        self.errors.data = (t,) + tuple(mm[:, i] for i in range(6))
        self.forces.data = (t,) + tuple(kn[:, i] for i in range(6))
        return 2


CUE_KEYS = ("cue_aircraft_specific_force", "cue_platform_specific_force", "cue_aircraft_rate", "cue_platform_rate")
_AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")


def _cue_uplot(gui, title: str, unit_label: str):
    up = optional("viser.uplot", "the viewer's plots")

    series = [up.Series(label="t [s]")]
    for who, dash in (("aircraft", (6.0, 4.0)), ("platform", None)):
        for axis, c in zip("xyz", _AXIS_COLOURS):
            kw = {} if dash is None else {"dash": dash}
            series.append(up.Series(label=f"{who} {axis}", stroke=c, width=1.5, **kw))
    empty = tuple(np.zeros(1) for _ in range(7))
    return gui.add_uplot(
        empty, tuple(series), title=title,
        scales={"x": up.Scale(time=False, auto=True), "y": up.Scale(auto=True)},
        axes=(up.Axis(label="t [s]"), up.Axis(label=unit_label)),
        legend=up.Legend(show=True), aspect=1.5)


class CuePlotPanel:
    """For a cueing run (a result whose extras hold :data:`CUE_KEYS`, ``hexkit cue --simulate
    --run-out``): the aircraft's (dashed) and the simulated platform's (solid) specific force
    [m/s^2] and angular rate [deg/s] at the pilot's head, body axes z-down."""

    def __init__(self, gui, folder_label: str = "Cues at the pilot's head"):
        with gui.add_folder(folder_label):
            self.force = _cue_uplot(gui, "specific force: aircraft (dashed) vs platform [m/s^2]", "f [m/s^2]")
            self.rate = _cue_uplot(gui, "angular rate: aircraft (dashed) vs platform [deg/s]", "rate [deg/s]")

    @staticmethod
    def available(extras: dict) -> bool:
        return all(k in extras for k in CUE_KEYS)

    def update(self, t: np.ndarray, extras: dict, idx: np.ndarray) -> int:
        """Replace both windows with rows ``idx`` of the cue arrays; returns the handle writes."""
        if t.size == 0:
            return 0
        fa, fp = extras["cue_aircraft_specific_force"][idx], extras["cue_platform_specific_force"][idx]
        wa, wp = np.degrees(extras["cue_aircraft_rate"][idx]), np.degrees(extras["cue_platform_rate"][idx])
        self.force.data = (t,) + tuple(fa[:, i] for i in range(3)) + tuple(fp[:, i] for i in range(3))
        self.rate.data = (t,) + tuple(wa[:, i] for i in range(3)) + tuple(wp[:, i] for i in range(3))
        return 2


def fmt(x, spec: str, unit: str = "") -> str:
    """``x`` formatted with ``spec`` and ``unit``; "n/a" for None, nan or inf."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:{spec}}{(' ' + unit) if unit else ''}"


def readouts_markdown(rows: list[tuple[str, str]], status: str = "") -> str:
    """A two-column markdown table of (quantity, value) rows with a status line under it."""
    lines = ["| quantity | value |", "|---|---|"]
    lines += [f"| {name} | {value} |" for name, value in rows]
    if status:
        lines += ["", status]
    return "\n".join(lines)


def notify_all(server, title: str, body: str, color: str = "red", auto_close_seconds: float | None = None) -> list:
    """Show a notification in every connected browser (a browser gone mid-loop is skipped);
    returns the notification handles (``handle.remove()`` closes one)."""
    handles = []
    for client in list(server.get_clients().values()):
        try:
            handles.append(client.add_notification(title, body, with_close_button=True, color=color,
                                                    auto_close_seconds=auto_close_seconds))
        except Exception:  # the client disconnected meanwhile
            pass
    return handles


def legs_markdown(L: np.ndarray, L_ref: np.ndarray, F: np.ndarray, min_length: float, max_length: float) -> str:
    """Per-leg table: length L [m], stroke use (L - L_min) / (L_max - L_min) [%], error L_ref - L
    [mm] and force [kN]; L, L_ref, F of shape (6,) in [m] and [N]."""
    use = 100.0 * (np.asarray(L) - min_length) / (max_length - min_length)
    lines = ["| leg | L [m] | stroke [%] | error [mm] | F [kN] |", "|---|---|---|---|---|"]
    for i in range(6):
        lines.append(f"| {i} | {fmt(float(L[i]), '.4f')} | {fmt(float(use[i]), '.1f')} | "
                     f"{fmt(1e3 * float(L_ref[i] - L[i]), '+.4f')} | {fmt(1e-3 * float(F[i]), '+.2f')} |")
    return "\n".join(lines)


def pose_markdown(pose: Pose, reference: Pose | None, neutral: Pose) -> str:
    """Platform pose and reference as offsets from the neutral pose: x, y, z [mm] in the base
    frame and roll, pitch, yaw [deg] of R_neutral^T R, with the difference actual - reference."""

    def offsets(p: Pose) -> np.ndarray:
        rpy = rotation_to_euler(np.asarray(neutral.rotation).T @ np.asarray(p.rotation))
        return np.concatenate([1e3 * (np.asarray(p.position) - neutral.position), np.degrees(rpy)])

    a = offsets(pose)
    r = offsets(reference) if reference is not None else np.full(6, np.nan)
    lines = ["| | actual | reference | actual - ref |", "|---|---|---|---|"]
    for i, name in enumerate(("x [mm]", "y [mm]", "z [mm]", "roll [deg]", "pitch [deg]", "yaw [deg]")):
        lines.append(f"| {name} | {fmt(float(a[i]), '+.3f')} | {fmt(float(r[i]), '+.3f')} | "
                     f"{fmt(float(a[i] - r[i]), '+.2e')} |")
    return "\n".join(lines)
