"""The study engine (:mod:`hexkit.studies.sweeps`, ``hexkit sweep``): axes map to scenario overrides,
plans of named scenarios run as they are, results are the same as a direct simulation whatever
the executor (in-process, the reused local pool, Dask), each case is stored as it finishes and a
restart computes only the missing cases, the figure has readable labels, and bad input is a
clear HexkitError / exit code 2."""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import signal
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import hexkit as hk
from hexkit.cli import main
from hexkit.errors import HexkitError, ParameterError, UnknownOptionError
from hexkit.report.figures import plot_sweep
from hexkit.sim.scenarios import get_scenario
from hexkit.studies.executors import IN_PROCESS, SchedulerError, dask_executor, model_spec, run_case, shared_pool
from hexkit.studies.plan import AXES, SweepCase, plan_scenarios, plan_sweep
from hexkit.studies.sweeps import map_scenarios, run_plan, run_sweep

BASE = "paper-setpoint"
NUMBERS = ("max_abs_leg_error_m", "rms_leg_error_m", "max_abs_force_N", "steps")


class CountingExecutor(ThreadPoolExecutor):
    """A thread pool that records the cases submitted to it (the calls a sweep makes)."""

    def __init__(self):
        super().__init__(max_workers=2)
        self.submitted: list[float] = []

    def submit(self, fn, scenario, *args):
        self.submitted.append(scenario)
        return super().submit(fn, scenario, *args)


@pytest.fixture(scope="module")
def direct():
    """Summaries of cases computed directly (Scenario.replace + Simulation.run), no sweep code."""
    h = hk.load()
    base = get_scenario(BASE)

    def run(duration, seed=0, **changes):
        s = base.replace(sensor=dataclasses.replace(base.sensor, seed=seed))
        sensor_changes = {k: changes.pop(k) for k in list(changes) if k in ("noise_std", "quantisation")}
        if sensor_changes:
            s = s.replace(sensor=dataclasses.replace(s.sensor, **sensor_changes))
        return s.replace(**changes).simulation(h).run(duration).summary()

    return run


# ------------------------------------------------------------------------------ axes and keys


@pytest.mark.parametrize("axis, value, path", [
    ("rate_hz", 250.0, ("rate_hz",)),
    ("mass_scale", 1.3, ("mass_scale",)),
    ("noise_std_m", 2e-6, ("sensor", "noise_std")),
    ("quantisation_m", 1e-6, ("sensor", "quantisation")),
    ("loop_bandwidth_hz", 5.0, ("gains", "bandwidth_hz")),
    ("actuator_bandwidth_hz", 30.0, ("actuator", "bandwidth_hz")),
    ("accel_filter_hz", 40.0, ("sensor", "accel_filter_hz")),
])
def test_axis_changes_exactly_its_field(axis, value, path):
    """Each axis sets the one scenario field it names to the value and leaves every other field
    of the (seeded) base scenario unchanged."""
    plan = plan_sweep(BASE, axis, [value], 0.1, seed=3)
    base, case = get_scenario(BASE), plan.scenarios[0]
    got = case
    for name in path:
        got = getattr(got, name)
    assert got == value
    assert case.sensor.seed == 3
    for f in dataclasses.fields(base):
        if f.name not in (path[0], "sensor"):
            assert getattr(case, f.name) == getattr(base, f.name), f.name
    changed = {f.name for f in dataclasses.fields(base.sensor)
               if getattr(case.sensor, f.name) != getattr(base.sensor, f.name)}
    assert changed == ({"seed", path[1]} if path[0] == "sensor" else {"seed"})


def test_every_axis_has_valid_default_values():
    """Every axis' default study values pass its own validation (so `--values` is optional)."""
    for ax in AXES.values():
        assert ax.default_values, ax.name
        assert [ax.check(v) for v in ax.default_values] == [float(v) for v in ax.default_values]


def _key_in_fresh_interpreter(identity):
    return SweepCase(**identity).key


def test_case_key_is_stable_and_sensitive():
    """The case key is the same in another interpreter (spawned, different hash seed) and for
    1000 vs 1000.0, and changes when any identity field changes."""
    case = SweepCase("paper-setpoint", "abc", "rate_hz", 1000, 2.0, 0, "0.1.0")
    ident = dict(scenario=case.scenario, fingerprint=case.fingerprint, axis=case.axis, value=case.value,
                 duration=case.duration, seed=case.seed, version=case.version)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as ex:
        assert ex.submit(_key_in_fresh_interpreter, ident).result() == case.key
    assert dataclasses.replace(case, value=1000.0).key == case.key
    changes = dict(scenario="paper-nominal", fingerprint="abd", axis="mass_scale", value=1000.5,
                   duration=2.5, seed=1, version="0.1.1")
    keys = {dataclasses.replace(case, **{k: v}).key for k, v in changes.items()}
    assert len(keys) == len(changes) and case.key not in keys


@pytest.mark.parametrize("kwargs, error, message", [
    (dict(scenario="nope", axis="rate_hz", values=[1.0]), UnknownOptionError, "unknown scenario"),
    (dict(scenario=BASE, axis="bogus", values=[1.0]), UnknownOptionError, "rate_hz"),
    (dict(scenario=BASE, axis="rate_hz", values=[]), ParameterError, "at least one"),
    (dict(scenario=BASE, axis="rate_hz", values=[100.0, float("nan")]), ParameterError, "finite"),
    (dict(scenario=BASE, axis="mass_scale", values=[float("inf")]), ParameterError, "finite"),
    (dict(scenario=BASE, axis="rate_hz", values=[0.0]), ParameterError, "> 0"),
    (dict(scenario=BASE, axis="noise_std_m", values=[-1e-6]), ParameterError, ">= 0"),
    (dict(scenario=BASE, axis="rate_hz", values=["fast"]), ParameterError, "must be a number"),
    (dict(scenario=BASE, axis="rate_hz", values=[100.0], duration=float("nan")), ParameterError, "duration"),
    (dict(scenario=BASE, axis="rate_hz", values=[100.0], seed=-1), ParameterError, "seed"),
])
def test_bad_sweep_raises_clear_error(kwargs, error, message):
    """Bad sweeps raise the specific HexkitError naming the problem, before anything runs."""
    with pytest.raises(error, match=message):
        plan_sweep(**kwargs)


# ------------------------------------------------------------------------------ results


def test_process_pool_sweep_equals_direct_simulation(tmp_path, direct):
    """A rate sweep on 2 local worker processes gives, per value, the numbers of a direct
    in-process simulation of that scenario, and stores one case file per value."""
    values = [200.0, 500.0, 1000.0]
    r = run_sweep(BASE, "rate_hz", values, 0.1, out=tmp_path, workers=2)
    assert r.values == values and not r.failed and len(r.computed) == 3 and not r.reused
    assert len(list((tmp_path / "cases").glob("*.json"))) == 3
    for v, row in zip(values, r.rows()):
        ref = direct(0.1, rate_hz=v)
        assert row["value"] == v and row["status"] == "ok"
        for k in NUMBERS:
            np.testing.assert_allclose(row[k], ref[k], rtol=1e-12, atol=0, err_msg=f"{k} at {v} Hz")


def test_interrupted_sweep_resumes_with_only_missing_cases(tmp_path):
    """A sweep stopped after 2 of 5 cases (an exception from the per-case callback) keeps those 2
    on disk; the restart submits exactly the 3 missing cases and returns the stored 2 unchanged."""
    values = [100.0, 200.0, 300.0, 400.0, 500.0]
    seen = []

    def stop_after_two(record):
        seen.append(record["value"])
        if len(seen) == 2:
            raise KeyboardInterrupt("simulated interruption")

    with pytest.raises(KeyboardInterrupt):
        run_sweep(BASE, "rate_hz", values, 0.05, out=tmp_path, workers=0, on_result=stop_after_two)
    files = sorted((tmp_path / "cases").glob("*.json"))
    assert len(files) == 2
    before = {f.name: f.read_bytes() for f in files}

    ex = CountingExecutor()
    with ex:
        r = run_sweep(BASE, "rate_hz", values, 0.05, out=tmp_path, executor=ex)
    assert sorted(s.rate_hz for s in ex.submitted) == sorted(set(values) - set(seen))
    assert len(r.computed) == 3 and len(r.reused) == 2 and not r.failed
    assert all(rec is not None for rec in r.records)
    assert {f.name: f.read_bytes() for f in files} == before

    ex2 = CountingExecutor()
    with ex2:
        r2 = run_sweep(BASE, "rate_hz", values, 0.05, out=tmp_path, executor=ex2)
    assert ex2.submitted == [] and len(r2.reused) == 5


def test_corrupt_or_foreign_case_file_is_recomputed(tmp_path):
    """A truncated case file (a non-atomic writer killed mid-write) or one holding another
    case's record is not trusted: the case is recomputed and the file rewritten whole."""
    plan = plan_sweep(BASE, "rate_hz", [100.0, 200.0], 0.05)
    cases = tmp_path / "cases"
    cases.mkdir()
    (cases / f"{plan.cases[0].key}.json").write_text('{"key": "' + plan.cases[0].key + '", "summ')
    (cases / f"{plan.cases[1].key}.json").write_text(json.dumps(
        {"key": plan.cases[1].key, **plan.cases[0].identity(), "summary": {}}))
    ex = CountingExecutor()
    with ex:
        r = run_sweep(BASE, "rate_hz", [100.0, 200.0], 0.05, out=tmp_path, executor=ex)
    assert len(ex.submitted) == 2 and len(r.computed) == 2
    for c in plan.cases:
        rec = json.loads((cases / f"{c.key}.json").read_text())
        assert rec["value"] == c.value and rec["summary"]["steps"] > 0


def test_failed_case_is_reported_not_stored(tmp_path):
    """A case whose simulation raises is listed in ``failed`` (the others still complete) and is
    not stored, so a restart retries it."""
    from hexkit.motion.trajectories import Circle

    huge = get_scenario(BASE).replace(name="huge-circle", trajectory=Circle(radius=5.0))
    r = run_sweep(huge, "rate_hz", [100.0], 0.05, out=tmp_path, workers=0)
    assert list(r.failed) == [100.0] and "StrokeError" in r.failed[100.0]
    assert r.records == [None] and not list((tmp_path / "cases").glob("*.json"))


def test_worker_with_another_hexkit_version_fails_the_case(tmp_path, monkeypatch):
    """A process whose hexkit version differs from the one that planned the case refuses to run
    it (its result would be stored under the planner's version key)."""
    import hexkit._version

    plan = plan_sweep(BASE, "rate_hz", [100.0], 0.05)
    monkeypatch.setattr(hexkit._version, "__version__", plan.cases[0].version + ".other")
    with pytest.raises(HexkitError, match="worker runs hexkit"):
        run_case(plan.scenarios[0], 0.05, plan.cases[0].version)


def test_seed_reaches_the_sensor_noise(tmp_path, direct):
    """With sensor noise the sweep's numbers equal a direct run with the same seed and differ
    for another seed (the seed is really used)."""
    a = run_sweep(BASE, "noise_std_m", [1e-6], 0.05, out=tmp_path, seed=1, workers=0).rows()[0]
    b = run_sweep(BASE, "noise_std_m", [1e-6], 0.05, out=tmp_path, seed=2, workers=0).rows()[0]
    assert a["max_abs_leg_error_m"] == direct(0.05, seed=1, noise_std=1e-6)["max_abs_leg_error_m"]
    assert a["max_abs_leg_error_m"] != b["max_abs_leg_error_m"]


def test_actuator_bandwidth_sweep_runs(tmp_path, direct):
    """An actuator-bandwidth case gives the numbers of a direct run with that actuator."""
    from hexkit.devices.actuators import ActuatorParams

    row = run_sweep(BASE, "actuator_bandwidth_hz", [50.0], 0.05, out=tmp_path, workers=0).rows()[0]
    ref = direct(0.05, actuator=ActuatorParams(bandwidth_hz=50.0))
    assert row["status"] != "failed"
    np.testing.assert_allclose(row["max_abs_leg_error_m"], ref["max_abs_leg_error_m"], rtol=1e-12, atol=0)


def test_plan_of_named_scenarios_runs_each_as_it_is(tmp_path, direct):
    """A plan of two named scenarios on 2 local processes gives each one's direct-run numbers;
    with a store, a second run reuses both cases instead of computing them."""
    base = get_scenario(BASE)
    plan = plan_scenarios([base, base.replace(name="heavier", mass_scale=1.3)], 0.05)
    r = run_plan(plan, workers=2)
    assert r.values == [BASE, "heavier"] and r.directory is None and len(r.computed) == 2
    for row, ref in zip(r.rows(), (direct(0.05), direct(0.05, mass_scale=1.3))):
        for k in NUMBERS:
            assert row[k] == ref[k], k
    run_plan(plan, out=tmp_path, workers=2)
    again = run_plan(plan, out=tmp_path, workers=2)
    assert len(again.reused) == 2 and not again.computed
    assert [a["max_abs_leg_error_m"] for a in again.rows()] == [a["max_abs_leg_error_m"] for a in r.rows()]


def test_local_pool_is_reused_across_calls():
    """Two calls on 2 local workers run in the same two worker processes (no new spawns, no
    model reloads), and the results come back in the order given."""
    base = get_scenario(BASE)
    scenarios = [base.replace(rate_hz=f) for f in (500.0, 1000.0)]
    first = map_scenarios(scenarios, 0.02, workers=2)
    pids = set(shared_pool(2)._processes)
    second = map_scenarios(scenarios, 0.02, workers=2)
    assert set(shared_pool(2)._processes) == pids and 1 <= len(pids) <= 2
    assert [s["steps"] for s in first] == [10, 20] and first == [{**b, "wall_time_s": a["wall_time_s"]}
                                                                  for a, b in zip(first, second)]


def test_small_plan_runs_here_by_default():
    """With the default workers and no warm pool, a plan of a few short cases runs in this
    process (starting workers would cost more); an explicit worker count starts the pool."""
    from hexkit.studies import executors

    executors._drop_pool()
    base = get_scenario(BASE)
    here = map_scenarios([base, base.replace(mass_scale=1.2)], 0.02)
    assert "pool" not in executors._POOL
    pooled = map_scenarios([base, base.replace(mass_scale=1.2)], 0.02, workers=2)
    assert "pool" in executors._POOL
    assert [s["max_abs_leg_error_m"] for s in here] == [s["max_abs_leg_error_m"] for s in pooled]


def test_model_spec_names_only_models_a_worker_can_load(small_hexapod):
    """The shipped model is named None, a model from another URDF by (path, gravity); a model
    changed in memory after loading cannot be rebuilt by a worker and runs in this process."""
    assert model_spec(hk.load()) is None
    assert model_spec(small_hexapod) == (str(small_hexapod.urdf_path), 9.81)
    assert model_spec(hk.load().with_platform_scale(1.1)) == IN_PROCESS


def test_sweep_figure_has_readable_labels_and_plain_ticks(tmp_path, monkeypatch):
    """The figure's x label is the axis in words with its unit, and no tick label is in
    scientific notation (2x10^0)."""
    import hexkit.report.figures

    figures = []
    real = hexkit.report.figures.save_figure
    monkeypatch.setattr(hexkit.report.figures, "save_figure", lambda fig, path, **kw: (figures.append(fig), real(fig, path, **kw))[1])
    r = run_sweep(BASE, "mass_scale", [0.8, 1.0, 1.25], 0.05, out=tmp_path, workers=0)
    plot_sweep(r, tmp_path / "m.png")
    ax, = figures[0].axes
    assert ax.get_xlabel() == "model platform mass / true mass"
    assert ax.get_ylabel() in ("leg tracking error [µm]", "leg tracking error [mm]")
    figures[0].canvas.draw()
    ticks = [t.get_text() for a in (ax.xaxis, ax.yaxis) for t in a.get_ticklabels(which="both") if t.get_text()]
    assert ticks and not [t for t in ticks if "times" in t or "^" in t or "e" in t.lower()], ticks


# ------------------------------------------------------------------------------ Dask


@pytest.fixture(scope="module")
def cluster():
    """A one-worker Dask cluster in a separate process, bound to loopback, closed afterwards."""
    distributed = pytest.importorskip("distributed")
    c = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                 dashboard_address=None)
    yield c
    c.close()


def test_dask_sweep_equals_local_sweep(tmp_path, cluster):
    """A seeded noise sweep on a Dask worker process gives bit-identical numbers to the same
    sweep on local processes."""
    values = [0.0, 1e-6]
    with dask_executor(cluster.scheduler_address, timeout=10) as ex:
        on_dask = run_sweep(BASE, "noise_std_m", values, 0.1, out=tmp_path / "dask", seed=7, executor=ex)
    local = run_sweep(BASE, "noise_std_m", values, 0.1, out=tmp_path / "local", seed=7, workers=2)
    assert len(on_dask.computed) == len(local.computed) == 2
    for a, b in zip(on_dask.rows(), local.rows()):
        assert a["key"] == b["key"]
        for k in NUMBERS + ("max_abs_leg_error_per_leg_m",):
            assert a[k] == b[k], k


def test_cli_on_dask_scheduler(tmp_path, cluster, capsys):
    """`hexkit sweep --scheduler ADDRESS` exits 0 and writes the summary JSON."""
    j = tmp_path / "s.json"
    rc = main(["sweep", "--scenario", BASE, "--axis", "mass_scale", "--values", "1.5", "--duration", "0.05",
               "--out", str(tmp_path), "--scheduler", cluster.scheduler_address, "--json", str(j), "--no-progress"])
    assert rc == 0
    obj = json.loads(j.read_text())
    assert obj["n_computed"] == 1 and obj["cases"][0]["value"] == 1.5 and obj["cases"][0]["status"] == "ok"
    assert "Dask scheduler" in capsys.readouterr().err


def test_unreachable_scheduler_is_a_clear_error():
    """Nothing listening at the address: SchedulerError naming the address."""
    pytest.importorskip("distributed")
    with pytest.raises(SchedulerError, match="127.0.0.1:9"):
        with dask_executor("tcp://127.0.0.1:9", timeout=1.0):
            pass


def test_scheduler_without_distributed_is_a_clear_error(monkeypatch):
    """Without dask distributed installed, --scheduler is a HexkitError that says what to install."""
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(HexkitError, match="needs dask distributed"):
        with dask_executor("tcp://127.0.0.1:9", timeout=1.0):
            pass


# ------------------------------------------------------------------------------ CLI


def test_cli_writes_table_json_plot_and_case_files(tmp_path, capsys):
    """`hexkit sweep` exits 0, prints the table with units, writes the summary JSON (cases in
    value order), the PNG figure and one case file per value."""
    j, p = tmp_path / "s.json", tmp_path / "s.png"
    rc = main(["sweep", "--scenario", BASE, "--axis", "rate_hz", "--values", "500", "200", "--duration", "0.05",
               "--out", str(tmp_path / "out"), "--workers", "0", "--json", str(j), "--plot", str(p), "--no-progress"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "rate_hz [Hz]" in out and "max err [mm]" in out
    obj = json.loads(j.read_text())
    assert [c["value"] for c in obj["cases"]] == [500.0, 200.0]
    assert obj["axis"] == "rate_hz" and obj["unit"] == "Hz" and obj["duration_s"] == 0.05
    assert obj == json.loads((tmp_path / "out" / f"sweep_{BASE}_rate_hz.json").read_text())
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    assert len(list((tmp_path / "out" / "cases").glob("*.json"))) == 2


@pytest.mark.parametrize("argv, message", [
    (["--scenario", "nope", "--axis", "rate_hz", "--values", "100"], "unknown scenario"),
    (["--scenario", BASE, "--axis", "bogus", "--values", "100"], "unknown sweep axis"),
    (["--scenario", BASE, "--axis", "rate_hz", "--values"], "expected at least one"),
    (["--scenario", BASE, "--axis", "rate_hz", "--values", "100", "nan"], "finite"),
    (["--scenario", BASE, "--axis", "rate_hz", "--values", "inf"], "finite"),
    (["--scenario", BASE, "--axis", "rate_hz", "--values", "100", "--duration", "-1"], "duration"),
    (["--scenario", BASE, "--axis", "rate_hz", "--values", "100", "--workers", "2", "--scheduler", "x"],
     "--workers"),
    (["--scenario", BASE, "--axis", "rate_hz", "--values", "100", "--plot", "/nonexistent/dir/p.png"], "--plot"),
    (["--scenario", BASE, "--axis", "rate_hz", "--values", "100", "--scheduler", "tcp://127.0.0.1:9",
      "--connect-timeout", "1"], "cannot reach the Dask scheduler"),
])
def test_cli_bad_input_exits_2(argv, message, tmp_path, capsys):
    """Bad input exits 2 with a one-line message on stderr and no traceback, and writes nothing."""
    if "Dask" in message:
        pytest.importorskip("distributed")
    assert main(["sweep", *argv, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_cli_interrupted_by_sigint_resumes(tmp_path):
    """A real `hexkit sweep` process interrupted with SIGINT after its first stored case exits
    130 keeping only complete case files; re-running the command reuses exactly those and
    computes only the others."""
    out = tmp_path / "out"
    values = ["1000", "1001", "1002", "1003", "1004", "1005"]
    argv = [sys.executable, "-m", "hexkit", "sweep", "--scenario", BASE, "--axis", "rate_hz", "--values",
            *values, "--duration", "0.6", "--out", str(out), "--workers", "1", "--no-progress"]
    # SIGINT at its default in the command, whatever the test runner inherited: a runner started in
    # the background of a shell without job control ignores SIGINT, its children inherit that,
    # and Python then installs no KeyboardInterrupt handler (the sweep ran to the end, exit 0).
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not list(out.glob("cases/*.json")) and proc.poll() is None:
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep ended before its first case file was seen; nothing to interrupt"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    kept = {f.name: json.loads(f.read_text()) for f in out.glob("cases/*.json")}  # each one complete
    assert proc.returncode == 130, err
    assert 1 <= len(kept) < len(values)
    j = tmp_path / "s.json"
    rc = subprocess.run(argv + ["--json", str(j)], capture_output=True, text=True, timeout=60).returncode
    assert rc == 0
    obj = json.loads(j.read_text())
    assert obj["n_reused"] == len(kept) and obj["n_computed"] == len(values) - len(kept)
    assert {f"{c['key']}.json" for c in obj["cases"] if c["source"] == "reused"} == set(kept)
