"""Tests of hexkit.studies.motion_tests (describing function, noise, bump, threshold) and ``hexkit certify``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

import hexkit as hk
from hexkit.cli import main
from hexkit.motion.trajectories import FadeIn, Sine
from hexkit.studies.motion_tests import DOFS, DescribingFunction, dynamic_threshold, measure_sine


def _second_order_velocity(t, f, A, wn, zeta, delay_samples):
    """Velocity of x = H(s) x_ref, H = wn^2 / (s^2 + 2 zeta wn s + wn^2), x_ref a faded-in sine,
    delayed by whole samples; simulated with scipy.signal.lsim (s H(s) gives the velocity)."""
    traj = FadeIn(Sine("x", A, f), 1.0)
    # lsim interpolates the input linearly, which alone costs sinc^2(w dt / 2) of gain (0.13 % at
    # 10 Hz and 2 ms): simulate 10x finer, keep every 10th sample.
    fine = np.linspace(t[0], t[-1], 10 * (t.size - 1) + 1)
    x_ref = np.array([traj.offset(float(tk))[0][0] for tk in fine])
    _, v, _ = signal.lsim(([wn * wn, 0.0], [1.0, 2 * zeta * wn, wn * wn]), x_ref, fine)
    v = v[::10]
    return np.concatenate([np.zeros(delay_samples), v[:-delay_samples]]) if delay_samples else v


@pytest.mark.parametrize("f", [0.5, 3.0, 10.0])
def test_describing_function_of_a_known_second_order_system(f):
    """measure_sine recovers gain and phase of a delayed second-order system, against the exact
    H(jw) e^{-jw tau} written out by hand (wn = 2 pi 3 Hz, zeta = 0.5, tau = 10 ms), including the
    central difference's gain correction (dt = 2 ms makes it 0.26 % at 10 Hz)."""
    dt, wn, zeta, d = 0.002, 2 * math.pi * 3.0, 0.5, 5
    t = np.arange(0.0, 3.0 + 4 / f, dt)
    A = 0.01
    v = _second_order_velocity(t, f, A, wn, zeta, d)
    p = measure_sine(t, v, f, A, t_start=2.5)
    w = 2 * math.pi * f
    H = wn**2 / (wn**2 - w**2 + 2j * zeta * wn * w) * np.exp(-1j * w * d * dt)
    assert_allclose(p.gain, abs(H), rtol=2e-4)
    assert abs(p.phase_deg - math.degrees(np.angle(H))) < 0.02
    assert p.noise_ratio < 1e-3


def test_noise_ratio_of_a_known_harmonic():
    """A third harmonic of known size in the motion shows as noise ratio = its acceleration rms
    over the fundamental's acceleration amplitude: (B (3w)^2 / sqrt 2) / (A w^2)."""
    dt, f, A, B = 0.001, 1.0, 0.01, 0.0002
    t = np.arange(0.0, 4.0, dt)
    w = 2 * math.pi * f
    v = A * w * np.cos(w * t) + B * 3 * w * np.cos(3 * w * t)
    p = measure_sine(t, v, f, A, t_start=0.0)
    assert_allclose(p.gain, 1.0, rtol=1e-6)  # the window holds one sample more than whole periods
    assert_allclose(p.noise_ratio, (B * 9 / math.sqrt(2)) / A, rtol=1e-3)


@pytest.mark.parametrize("cutoff, tol", [(1e6, 1.5e-3), (20.0, 6e-3)])
def test_dynamic_threshold_of_a_first_order_lag_is_its_time_constant(cutoff, tol):
    """The acceleration of a first-order lag (tau = 50 ms) after an acceleration step reaches 63 %
    at t = tau (1 - e^-1 = 0.632); unfiltered to a sample, through the 20 Hz zero-phase filter to
    a few ms (that filter is the measure's resolution)."""
    dt, tau, a, ts = 0.001, 0.05, 0.1, 0.5
    t = np.arange(0.0, 1.5, dt)
    s = np.clip(t - ts, 0.0, None)
    v = a * (s - tau * (1 - np.exp(-s / tau)))  # integral of a (1 - e^{-s/tau})
    assert abs(dynamic_threshold(t, v, a, ts, cutoff_hz=cutoff) - tau * math.log(1 / (1 - 0.63))) < tol


def test_bandwidth_and_phase_interpolation():
    """A first-order lag with a 2.5 Hz corner sampled at FREQUENCIES_HZ: the -3 dB bandwidth is
    found within 3 % of 2.5 Hz (linear in dB over log f between 2 and 3 Hz: 2.44 Hz), the phase at
    1 Hz (a measured point) is -atan(1 / 2.5)."""
    from hexkit.studies.motion_tests import FREQUENCIES_HZ

    f = np.array(FREQUENCIES_HZ)
    H = 1 / (1 + 1j * f / 2.5)
    df = DescribingFunction("surge", f, f, np.abs(H), np.degrees(np.angle(H)), f * 0, f * 0)
    assert abs(df.bandwidth_hz() - 2.5) < 0.03 * 2.5
    assert_allclose(df.phase_at(1.0), -math.degrees(math.atan(1 / 2.5)), rtol=1e-12)
    assert DescribingFunction("surge", f, f, f * 0 + 1, f * 0, f * 0, f * 0).bandwidth_hz() is None


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("certify")
    js = out / "report.json"
    code = main(["certify", "--scenario", "paper-nominal", "--quick", "--workers", "0", "--no-progress",
                 "--json", str(js), "--outdir", str(out / "report")])
    return code, json.loads(js.read_text()), out


def test_certify_quick_json_contract_and_ideal_loop_is_near_perfect(quick_report):
    """`hexkit certify --quick` on paper-nominal writes the documented keys for every DOF; on the
    ideal loop (exact feed-forward and sensing, micrometre tracking) gain is 1 and phase 0 to
    within 0.1 % and 0.1 deg."""
    code, obj, out = quick_report
    assert code == 0
    assert obj["scenario"] == "paper-nominal"
    for key in ("describing_function", "acceleration_noise", "turn_around_bump", "excursion_limits"):
        assert set(obj[key]) == set(DOFS), key
    for dof in DOFS:
        d = obj["describing_function"][dof]
        assert d["frequency_hz"] == [0.5, 2.0] and len(d["gain"]) == len(d["phase_deg"]) == 2
        assert_allclose(d["gain"], 1.0, rtol=1e-3)
        assert np.abs(d["phase_deg"]).max() < 0.1
    assert (out / "report" / "certify_paper-nominal.png").is_file()
    assert (out / "report" / "certify_paper-nominal.pdf").is_file()


def test_certify_excursion_limits_are_reach_limits(quick_report):
    """The excursion limits reported are hexkit.studies.workspace.reach_limits (single DOF from neutral)."""
    _, obj, _ = quick_report
    ref = hk.studies.reach_limits(hk.load(), tol=1e-6)
    for dof, name in zip(DOFS, ("x", "y", "z", "roll", "pitch", "yaw")):
        assert_allclose([obj["excursion_limits"][dof]["min"], obj["excursion_limits"][dof]["max"]], ref[name],
                        atol=1e-12)


@pytest.mark.parametrize("argv, message", [
    (["certify", "--scenario", "no-such"], "unknown scenario 'no-such'"),
    (["certify", "--scenario", "paper-nominal", "--json", "/nonexistent_dir_13/r.json"], "does not exist"),
    (["certify", "--scenario", "paper-nominal", "--workers", "-1"], "--workers: must be >= 0"),
])
def test_certify_bad_input_exits_2(capsys, argv, message):
    """Bad input to `hexkit certify` is one line on stderr and exit 2, before any run."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_srs_indi_surge_matches_a_linear_model_of_its_loop():
    """srs-nominal's surge describing function at 1 and 3 Hz against an independent linear model
    of that loop: the leg acceleration follows the PD virtual control nu = Kp e + Kd e_dot
    (Kp = w^2, Kd = 2 zeta w, 4 Hz, zeta 0.9, no feed-forward: hexkit.sim.loops.SRS_LOOP.gains)
    through the loop's delay, 7 ms by the budget in hexkit/sim/loops.py (1 ms transport, 0.5 ms
    hold, 5.3 ms actuator lag), so X/X_d = C / (s^2 + C), C = (Kp + Kd s) e^{-s tau}. Gain within
    3 %, phase within 2 deg (the model ignores the legs' coupling and the hydraulics' shape)."""
    from hexkit.sim.loops import SRS_LOOP
    from hexkit.studies.motion_tests import certify

    rep = certify("srs-nominal", quick=True, frequencies=(1.0, 3.0), workers=0, dofs=("surge",))
    assert not rep.failures and set(rep.describing_function) == {"surge"}
    df = rep.describing_function["surge"]
    kp, kd, tau = SRS_LOOP.gains.kp, SRS_LOOP.gains.kd, 0.007
    for f, g, ph in zip(df.frequency_hz, df.gain, df.phase_deg):
        s = 2j * math.pi * f
        C = (kp + kd * s) * np.exp(-s * tau)
        H = C / (s * s + C)
        assert_allclose(g, abs(H), rtol=0.03)
        assert abs(ph - math.degrees(np.angle(H))) < 2.0


@pytest.mark.slow
def test_srs_loop_indi_tracks_low_frequencies_and_lags_at_high():
    """Full plan on srs-nominal (minutes): low-frequency gain within 5 % of 1 in every DOF, and a
    phase lag (negative phase) at 1 Hz: the SRS-like loop has no acceleration feed-forward."""
    from hexkit.studies.motion_tests import certify

    rep = certify("srs-nominal")
    assert not rep.failures
    for dof in DOFS:
        df = rep.describing_function[dof]
        assert abs(df.gain[0] - 1) < 0.05
        assert df.phase_at(1.0) < 0
