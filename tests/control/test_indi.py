"""Synchronised INDI: F_0 through the same filter as the measured acceleration, F_0 from the
controller's actuator model, the realistic scenarios, the unchanged paper runs, and the
control-rate limit against its linear prediction."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import lfilter, lfilter_zi

from hexkit.control import IndiController, LoopGains, ReferenceSample
from hexkit.devices.actuators import ActuatorParams, LagActuator
from hexkit.devices.filters import butterworth_coefficients
from hexkit.devices.sensors import LegSensor, Measurement, SensorParams
from hexkit.model.dynamics import ConstrainedDynamics
from hexkit.model.effectiveness import effectiveness_pinocchio, effectiveness_platform_only
from hexkit.model.kinematics import Pose
from hexkit.model.newton_euler import MassProperties
from hexkit.sim.scenarios import SCENARIOS, get_scenario
from hexkit.studies.margins import predicted_rate_limit, sampled_loop_radius
from hexkit.studies.paper import PAPER_BOUND_M
from hexkit.studies.sensitivity import rate_study

DT = 1e-3


def test_ideal_indi_step_is_the_papers_law(hexapod):
    """With no actuator model and no filter, IndiController computes exactly Eqs. (14)-(15) with
    the synchronised base: F_k = (F_{k-1} + F_{k-2}) / 2 + G_n^-1 (nu - L_ddot_0), nu of Eq.
    (17) (the formula evaluated here by hand, independently of the controller's code)."""
    g = hexapod.geometry
    neutral = Pose(g.neutral_position, g.neutral_rotation)
    ctl = IndiController(hexapod, LoopGains(), g_source="neutral")
    assert ctl._actuator is None and ctl._filter is None
    G = ctl.nominal_effectiveness(neutral)
    rng = np.random.default_rng(3)
    F_hist = [rng.uniform(5e3, 1.5e4, 6)]
    ctl.reset(F_hist[0])
    F_hist.append(F_hist[0])
    gains = LoopGains()
    for k in range(4):
        L = 2.706 + rng.uniform(-1e-3, 1e-3, 6)
        Ld, Ldd = rng.uniform(-0.1, 0.1, 6), rng.uniform(-1, 1, 6)
        ref = ReferenceSample(k * DT, 2.706 + rng.uniform(-1e-3, 1e-3, 6), rng.uniform(-0.1, 0.1, 6),
                              rng.uniform(-1, 1, 6), neutral)
        meas = Measurement(k * DT, L, Ld, Ldd, neutral)
        nu = ref.Ldd + gains.kp * (ref.L - L) + gains.kd * (ref.Ld - Ld)
        expected = 0.5 * (F_hist[-1] + F_hist[-2]) + np.linalg.solve(G, nu - Ldd)
        F = ctl.step(meas, ref)
        assert_allclose(F, expected, rtol=1e-12, atol=1e-9)
        F_hist.append(F)


def test_paper_nominal_tracks_at_the_one_sample_delay_level(hexapod):
    """paper-nominal (no actuator model, no filter, no IMU) tracks the circle to the micrometre
    level over 0.5 s: INDI's error with ideal actuators and sensors is its one-sample delay,
    of order dt x (rate of change of the unmodelled dynamics) / Kp."""
    r = get_scenario("paper-nominal").simulation(hexapod).run(0.5)
    assert r.F_cmd is None
    assert 8.79e-7 / 1.5 < np.abs(r.error).max() < 1.5 * 8.79e-7  # measured 8.79e-7 m, deterministic


class _LinearLegPlant:
    """L'' = G F_a + b with G, b constant, integrated exactly over each period (zero-order-hold
    command, applied force from a LagActuator or held)."""

    def __init__(self, G, b, L0, actuator: ActuatorParams | None):
        self.G, self.b = G, b
        self.L, self.V = L0.copy(), np.zeros(6)
        self.act = LagActuator(actuator or ActuatorParams())

    def reset(self, F):
        self.act.reset(F)

    def step(self, command):
        iv = self.act.advance(command, DT)
        mean = 0.5 * (iv.rising + iv.falling)  # (1/dt) int F ds
        # int_0^dt (dt - s) F ds = dt^2 falling / 2
        self.L = self.L + DT * self.V + 0.5 * DT * DT * (self.G @ iv.falling + self.b)
        self.V = self.V + DT * (self.G @ mean + self.b)


def _linear_loop(hexapod, synchronised, sensor, actuator, n=300):
    """Synchronised or not, INDI with the exact G on the linear plant, reference step of 1 mm."""
    g = hexapod.geometry
    neutral = Pose(g.neutral_position, g.neutral_rotation)
    ctl = IndiController(hexapod, LoopGains(), g_source="neutral", sensor=sensor, synchronised=synchronised,
                         actuator=actuator)
    G = ctl.nominal_effectiveness(neutral)
    b = np.array([-9.0, -9.5, -8.0, -9.2, -9.9, -8.5])  # gravity-like, constant
    L0 = np.full(6, 2.706)
    plant = _LinearLegPlant(G, b, L0, actuator)
    F0 = np.linalg.solve(G, -b)
    plant.reset(F0)
    ctl.reset(F0)
    sens = LegSensor(sensor, DT)
    sens.reset(L0, np.zeros(6), np.zeros(6))
    out = []
    for k in range(n):
        m = sens.measure(k * DT, plant.L, plant.V, None, neutral)
        ref = ReferenceSample(k * DT, L0 + 1e-3, np.zeros(6), np.zeros(6), neutral)
        nu = ctl.gains.virtual_control(m, ref)
        F = ctl.step(m, ref)
        out.append((F, nu, plant.L.copy()))
        plant.step(F)
        if not np.all(np.abs(plant.L - L0) < 1.0):
            break
    return G, b, out


@pytest.mark.parametrize("actuator", [None, ActuatorParams(bandwidth_hz=30.0)])
def test_synchronised_inversion_is_exact_on_a_linear_plant(hexapod, actuator):
    """With the exact G, constant b and filtered acceleration, synchronised INDI commands exactly
    F = G^-1 (nu - b) at every sample (the filtered disturbance estimate is b), with ideal or
    lagged actuators (the controller's actuator model equals the plant's)."""
    sensor = SensorParams(accel_filter_hz=40.0)
    G, b, out = _linear_loop(hexapod, True, sensor, actuator)
    assert len(out) == 300
    for F, nu, _ in out:
        assert_allclose(F, np.linalg.solve(G, nu - b), rtol=1e-7, atol=1e-5)


@pytest.mark.parametrize("actuator", [None, ActuatorParams(bandwidth_hz=30.0)])
def test_unsynchronised_filtering_diverges_on_the_same_plant(hexapod, actuator):
    """The same loop with F_0 = last command and the filter on the acceleration only grows
    without bound (the leg leaves +-1 m within 300 samples), while the synchronised one settles
    on the 1 mm step."""
    sensor = SensorParams(accel_filter_hz=40.0)
    _, _, bad = _linear_loop(hexapod, False, sensor, actuator)
    assert len(bad) < 300 or np.abs(bad[-1][2] - 2.706).max() > 0.1
    _, _, good = _linear_loop(hexapod, True, sensor, actuator, n=600)
    assert abs(np.abs(good[-1][2] - 2.706).max() - 1e-3) < 5e-5


def test_filtered_force_base_is_lfilter_of_the_aligned_commands(hexapod):
    """With accel_filter_hz, the F_0 the controller adds is the aligned command mean
    0.5 (F_k-1 + F_k-2) passed through scipy's lfilter with the same Butterworth, started at
    steady state on the reset force (F_0 recovered as F - G^-1 (nu - L_ddot))."""
    g = hexapod.geometry
    neutral = Pose(g.neutral_position, g.neutral_rotation)
    sp = SensorParams(accel_filter_hz=25.0)
    ctl = IndiController(hexapod, g_source="neutral", sensor=sp)
    G = ctl.nominal_effectiveness(neutral)
    rng = np.random.default_rng(0)
    F_reset = np.full(6, 7000.0)
    ctl.reset(F_reset)
    cmds, bases = [F_reset, F_reset], []
    from hexkit.devices.sensors import Measurement

    for k in range(80):
        m = Measurement(k * DT, 2.7 + rng.normal(0, 1e-4, 6), rng.normal(0, 1e-2, 6), rng.normal(0, 1.0, 6), neutral)
        ref = ReferenceSample(k * DT, np.full(6, 2.7), np.zeros(6), np.zeros(6), neutral)
        F = ctl.step(m, ref)
        bases.append(F - np.linalg.solve(G, ctl.gains.virtual_control(m, ref) - m.Ldd))
        cmds.append(F)
    aligned = np.array([0.5 * (cmds[k + 1] + cmds[k]) for k in range(80)])
    b, a = butterworth_coefficients(25.0, 1000.0)
    ref_out, _ = lfilter(b, a, aligned, axis=0, zi=lfilter_zi(b, a)[:, None] * F_reset[None, :])
    assert_allclose(np.array(bases), ref_out, rtol=1e-9, atol=1e-6)


def test_actuator_model_saturates_the_force_base(hexapod):
    """With a force-limited actuator model, F_0 never exceeds the limit even when the commands
    do (the model is the anti-windup)."""
    g = hexapod.geometry
    neutral = Pose(g.neutral_position, g.neutral_rotation)
    ctl = IndiController(hexapod, g_source="neutral", actuator=ActuatorParams(bandwidth_hz=30.0, force_limit_N=8e3))
    ctl.reset(np.full(6, 7000.0))
    from hexkit.devices.sensors import Measurement

    for k in range(50):
        m = Measurement(k * DT, np.full(6, 2.6), np.zeros(6), np.zeros(6), neutral)  # far below a 2.7 m reference
        ref = ReferenceSample(k * DT, np.full(6, 2.7), np.zeros(6), np.zeros(6), neutral)
        F = ctl.step(m, ref)
        assert np.abs(ctl.force_base()).max() <= 8e3 * (1 + 1e-12)
    assert np.abs(F).max() > 8e3  # the commands themselves did exceed it


def test_realistic_scenarios_are_listed_with_descriptions():
    """realistic-sync, realistic-unsync and realistic-hydraulic are named scenarios with a
    one-line description, sharing sensors (1 um noise and quantisation, 40 Hz filter) and a
    30 Hz actuator bandwidth, and differing in the synchronisation."""
    s, u, h = SCENARIOS["realistic-sync"], SCENARIOS["realistic-unsync"], SCENARIOS["realistic-hydraulic"]
    for sc in (s, u, h):
        assert sc.description and "\n" not in sc.description
        assert sc.sensor.noise_std == 1e-6 and sc.sensor.quantisation == 1e-6 and sc.sensor.accel_filter_hz == 40.0
        assert sc.actuator.bandwidth_hz == 30.0
    assert s.synchronised and not u.synchronised and h.actuator.model == "hydraulic"


def test_realistic_sync_meets_and_unsync_breaks_the_bound_short(hexapod):
    """Over 1.5 s of the paper circle (past the loop's settling and the first friction
    reversals), realistic-sync stays within the paper's 2 mm (in fact under 0.1 mm) while
    realistic-unsync diverges (the short version of the 10 s slow test)."""
    rs = get_scenario("realistic-sync").simulation(hexapod).run(1.5)
    ru = get_scenario("realistic-unsync").simulation(hexapod).run(1.5)
    # Measured 2.27e-5 m (bound 1.5x either way, deterministic) and a divergence at 0.087 s.
    assert not rs.diverged and 2.27e-5 / 1.5 < np.abs(rs.error).max() < 1.5 * 2.27e-5
    assert ru.diverged and 0.06 < ru.t[-1] < 0.12


@pytest.mark.slow
@pytest.mark.parametrize("name, measured", [("realistic-model-15hz", 2.89e-5), ("realistic-hydraulic", None)])
def test_realistic_with_a_wrong_actuator_model_over_10s(hexapod, name, measured):
    """Full 10 s paper circle with a controller whose actuator model is not the plant's (a 15 Hz
    lag plant, or the hydraulic plant, against INDI's 30 Hz lag model): no divergence, closure
    under 1e-8 m, and the max error within 1.5x of its measured value (2.89e-5 m for 15 Hz;
    the hydraulic one within the paper's bound, its value is in the closing note)."""
    s = get_scenario(name).simulation(hexapod).run(10.0).summary()
    assert not s["diverged"], s["message"]
    if measured is not None:
        assert measured / 1.5 < s["max_abs_leg_error_m"] < 1.5 * measured
    else:
        assert s["max_abs_leg_error_m"] < PAPER_BOUND_M
    assert s["max_closure_residual_m"] < 1e-8


def test_sampled_loop_model_limits():
    """The per-mode sampled-loop model is stable at a high rate (omega dt = 0.05: radius < 1),
    unstable at a low one (omega dt = 2), and with lambda = 1 loses stability between
    omega dt 0.70 and 0.76 (a fine scan of sampled_loop_radius brackets the bisection)."""
    assert sampled_loop_radius(0.05) < 1 < sampled_loop_radius(2.0)
    f = predicted_rate_limit(8.0, 0.9, (1.0,))
    wdt = 2 * np.pi * 8.0 / f
    assert 0.70 < wdt < 0.76
    assert sampled_loop_radius(wdt * 0.99) < 1 < sampled_loop_radius(wdt * 1.01)


def test_rate_limit_matches_the_sampled_loop_prediction(hexapod):
    """paper-setpoint's control-rate limit, measured: the linear prediction from the eigenvalues
    of G G_n^-1 (platform-only G_n at neutral) is 61 Hz; 10 % above it (67 Hz) the circle stays
    within 2 mm over 6 s, 10 % below (55 Hz) INDI diverges."""
    g = hexapod.geometry
    neutral = Pose(g.neutral_position, g.neutral_rotation)
    G = effectiveness_pinocchio(ConstrainedDynamics(hexapod), neutral)
    Gn = effectiveness_platform_only(hexapod, MassProperties.from_model(hexapod), neutral)
    lam = np.linalg.eigvals(G @ np.linalg.inv(Gn)).real
    f = predicted_rate_limit(8.0, 0.9, lam)
    assert 58.0 < f < 64.0
    hi, lo = rate_study(get_scenario("paper-setpoint"), [round(1.1 * f), round(0.9 * f)], duration=6.0, hexapod=hexapod)
    assert hi["meets_2mm"] and not hi["diverged"]
    assert lo["diverged"] and not lo["meets_2mm"]


def test_rate_study_reports_invalid_filter_rates_and_caps_them(hexapod):
    """A 40 Hz filter cannot run at 60 Hz (Nyquist 30 Hz): rate_study records an error entry
    instead of failing; with filter_cap=0.3 it runs with an 18 Hz cut-off."""
    sc = get_scenario("realistic-sync")
    bad, = rate_study(sc, [60.0], duration=0.05, hexapod=hexapod)
    assert "error" in bad and "accel_filter_hz" in bad["error"]
    ok, = rate_study(sc, [60.0], duration=0.05, hexapod=hexapod, filter_cap=0.3)
    assert "error" not in ok and ok["accel_filter_hz"] == pytest.approx(18.0) and ok["steps"] == 3


def test_indi_without_actuator_model_is_selectable(hexapod):
    """Scenario.indi_actuator_model=False builds an INDI without its own actuator model (F_0
    from the filtered commands): realistic-sync-cmd differs from realistic-sync only there and
    also meets the paper's bound on a short run."""
    a, b = SCENARIOS["realistic-sync"], SCENARIOS["realistic-sync-cmd"]
    assert a.replace(name=b.name, description=b.description, indi_actuator_model=False) == b
    assert b.simulation(hexapod).controller._actuator is None
    assert a.simulation(hexapod).controller._actuator is not None
    r = b.simulation(hexapod).run(1.0)
    assert not r.diverged and 2.47e-5 / 1.5 < np.abs(r.error).max() < 1.5 * 2.47e-5  # measured 2.47e-5 m
    assert not np.array_equal(r.F, a.simulation(hexapod).run(1.0).F)
