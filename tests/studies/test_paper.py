"""Tests of the paper reproduction library (hexkit.studies.paper), its progress and its figures."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor

import pytest

from hexkit.report import figures as plots
from hexkit.report.outputs import write_paper_outputs
from hexkit.report.tables import format_paper_table
from hexkit.studies.executors import InlineExecutor, ReportingExecutor
from hexkit.studies.paper import paper_plan, reproduce_paper

DURATION = 0.02


@pytest.fixture(scope="module")
def pid_rep():
    """pid-nominal on both loops, 0.02 s, in this process, seconds reported to a list."""
    seen: list[float] = []
    rep = reproduce_paper(DURATION, ["pid-nominal"], [], workers=0, progress=seen.append)
    return rep, seen


def test_progress_counts_simulated_seconds_of_every_run(pid_rep):
    """The callback receives simulated seconds: one run's duration per finished run, adding up
    to (number of runs in the plan) x duration (here pid-nominal and srs-pid-nominal)."""
    rep, seen = pid_rep
    assert paper_plan(["pid-nominal"]) == ["pid-nominal", "srs-pid-nominal"]
    assert seen == [DURATION, DURATION] and len(rep.results()) == 2


def test_reporting_executor_reports_each_finished_call_even_a_failed_one():
    """ReportingExecutor calls on_done once per submitted call, also when the call raised; the
    futures keep the results and the exception."""
    calls = []

    def work(x):
        if x == 2:
            raise ValueError("bad case")
        return 10 * x

    for inner in (InlineExecutor(), ThreadPoolExecutor(2)):
        calls.clear()
        ex = ReportingExecutor(inner, lambda: calls.append(1))
        futures = [ex.submit(work, x) for x in (1, 2, 3)]
        inner.shutdown(wait=True)
        assert [f.exception() is None for f in futures] == [True, False, True]
        assert [f.result() for f in (futures[0], futures[2])] == [10, 30] and len(calls) == 3


def test_baseline_only_run_quotes_no_indi_claim(pid_rep):
    """`hexkit paper --scenarios pid-nominal`: the table has no line with the paper's claim, and
    the readings measure PID against 2 mm without calling it the paper's bound."""
    text = format_paper_table(pid_rep[0].to_json()["scenarios"])
    assert "claim" not in text and "paper's" not in text and "Reading:" in text
    assert "(within 2 mm)" in text


def test_indi_run_quotes_the_claim():
    """With a paper-figure scenario among the rows the claim line is printed (rows as
    PaperReproduction.to_json lists them, hand-made)."""
    row = {"scenario": "paper-nominal", "loop": "ideal", "paper_figure": "4-5", "max_abs_leg_error_m": 1e-6,
           "rms_leg_error_m": 5e-7, "diverged": False, "reading": "..."}
    assert "paper claim for INDI: every leg within 2 mm" in format_paper_table([row])


def test_outputs_and_manifest_carry_version_and_parameters(pid_rep, tmp_path):
    """write_paper_outputs writes every listed file and a manifest with hexkit_version and the
    parameters of the reproduction (duration, scenarios run)."""
    import hexkit

    obj = write_paper_outputs(pid_rep[0], tmp_path)
    manifest = json.loads((tmp_path / "summary.json").read_text())
    assert manifest == json.loads(json.dumps(obj))
    assert manifest["hexkit_version"] == hexkit.__version__
    assert manifest["parameters"]["duration_s"] == DURATION
    assert manifest["parameters"]["scenarios"] == ["pid-nominal", "srs-pid-nominal"]
    assert all((tmp_path / f).is_file() for f in manifest["files"]) and "comparison.png" in manifest["files"]


def _capture_figures(monkeypatch) -> list:
    """Replace the writer of hexkit.report.figures: draw each figure and keep its title's and axes'
    extents in figure pixels, with the figure's size."""
    seen = []

    def capture(fig, path, **kwargs):
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        title = fig._suptitle
        seen.append({"size": (fig.bbox.width, fig.bbox.height),
                     "title": None if title is None else (title.get_text(), title.get_window_extent(r)),
                     "labels": [t.get_text() for ax in fig.axes for t in (ax.xaxis.label, ax.yaxis.label)]})
        return path
    monkeypatch.setattr(plots, "save_figure", capture)
    return seen


def test_figure_titles_fit_and_labels_are_not_variable_names(pid_rep, monkeypatch, tmp_path):
    """Every figure of a paper run has a title that lies inside the figure (not clipped on
    either side, a long scenario description wrapped), and no axis label is a bare identifier
    with an underscore (such as mass_scale)."""
    import re

    seen = _capture_figures(monkeypatch)
    long = "realistic-sync: paper-setpoint + 1 um noise/quantisation, 30 Hz actuator lag, 40 Hz filter on L_ddot " \
           "and F_0, F_0 from the actuator model"
    plots.plot_tracking(pid_rep[0].results()[0], tmp_path / "t.png", title=long)
    write_paper_outputs(pid_rep[0], tmp_path / "p")
    assert len(seen) >= 5
    for fig in seen:
        assert fig["title"] is not None and fig["title"][0].strip()
        box, (w, h) = fig["title"][1], fig["size"]
        assert box.x0 >= 0 and box.x1 <= w and box.y1 <= h, fig["title"][0]
        for label in fig["labels"]:
            assert not re.search(r"(?<![$\\{])\b[a-z]+_[a-z]+\b(?![^$]*\$)", label), label
