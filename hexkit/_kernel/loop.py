"""The compiled closed loop (numba): one call runs many control samples of a
:class:`hexkit.sim.simulation.Simulation` (true leg state, sensor, controller, limits, actuator, plant
RK4, divergence checks and logging into preallocated arrays) with no Python in between.

It is the loop of :meth:`hexkit.sim.simulation.Simulation.step`, component by component, with the
same arithmetic where it matters (``tests/sim/test_engine.py`` compares the two loops sample by
sample):

- sensor: :class:`hexkit.devices.sensors.LegSensor` (second difference with bias, noise drawn beforehand
  from the sensor's own generator, quantisation, delay, 2nd-order Butterworth on L_ddot; or the
  "true" mode), :func:`_sense`;
- controllers: :class:`~hexkit.control.IndiController` (every G_n option, the F_0 alignment,
  its lag actuator model and F_0 filter), :class:`~hexkit.control.NdiController` (forward
  kinematics of the measured lengths) and :class:`~hexkit.control.PidController`;
- actuators: ideal, :class:`hexkit.devices.actuators.LagActuator` (closed-form profile) and
  :class:`hexkit.devices.actuators.HydraulicActuator` (coupled RK4), :func:`_drive`;
- plant: the reduced-coordinate kernel of :mod:`hexkit._kernel.reduced` for the true plant and the
  controller's nominal model, each given as its packed arrays.

The state of every component lives in small arrays that :mod:`hexkit.sim.engine` copies in before
and back after a call, so a run can go on sample by sample afterwards. A call returns a status
code (:data:`hexkit._kernel.loop_parts.STATUS`) and the number of samples done; the engine words the
message. Layout, model tuples and the filter and actuator kernels: :mod:`hexkit._kernel.loop_parts`.
"""

from __future__ import annotations

import math

import numpy as np

from .loop_parts import (
    CF_ACT_LIMIT,
    CF_ACT_RATE,
    CF_ACT_TAU,
    CF_CTRL_LIMIT,
    CF_CTRL_RATE,
    CF_CTRL_TAU,
    CF_DIVERGENCE,
    CF_DT,
    CF_FK_TOL,
    CF_HYD_AREA,
    CF_KD,
    CF_KI,
    CF_KP,
    CF_QUANT,
    CI_ACTUATOR,
    CI_CONTROLLER,
    CI_DELAY,
    CI_F0_DELAY,
    CI_F0_END,
    CI_F0_FILTER,
    CI_F0_MODEL,
    CI_F0_WINDOW,
    CI_FEEDFORWARD,
    CI_FORCE_LIMIT,
    CI_G_MODEL,
    CI_G_SOURCE,
    CI_HYD_FF,
    CI_NOISE,
    CI_PID_FF,
    CI_SAME_GEOMETRY,
    CI_SENSOR_FILTER,
    CI_SENSOR_TRUE,
    CI_SUBSTEPS,
    CI_VELOCITY_LIMIT,
    biquad,
    clip,
    coupled_rk4,
    derivative,
    gap,
    lag_at,
    lag_interval,
    place,
    placed_gap,
    platform_mass,
    rk4,
    tree,
    virtual_control,
    work,
)
from .packed import _unpack, effectiveness_of
from .reduced import _reduced_mass
from .tree import _quaternion_xyzw, _rotation, _solve_pivot, fk_newton, njit, spd_solve

__all__ = ["run_loop"]


@njit(cache=True)
def _sense(ci, cf, sensor, i, L, Ld, Ldd, yL, mLd, mLdd):
    """:meth:`hexkit.devices.sensors.LegSensor.measure` from the true L, Ld (and Ldd in "true" mode)
    into the measured yL, mLd, mLdd. ``sensor`` = (history, rows used, filter state, b, a,
    bias, noise rows)."""
    hist, nh, z, b, a, bias, noise = sensor
    if ci[CI_SENSOR_TRUE]:
        for k in range(6):
            yL[k], mLd[k], mLdd[k] = L[k], Ld[k], Ldd[k]
    else:
        dt, d, q = cf[CF_DT], ci[CI_DELAY], cf[CF_QUANT]
        rows = hist.shape[0]
        if nh[0] < rows:
            r = nh[0]
            nh[0] += 1
        else:
            for j in range(rows - 1):
                hist[j] = hist[j + 1]
            r = rows - 1
        for k in range(6):
            y = L[k] + bias[k]
            if ci[CI_NOISE]:
                y = y + noise[i, k]
            if q > 0.0:
                y = np.rint(y / q) * q
            hist[r, k] = y
        h0 = nh[0] - 1 - d
        for k in range(6):
            y0, y1, y2 = hist[h0, k], hist[h0 - 1, k], hist[h0 - 2, k]
            mLdd[k] = (y0 - 2.0 * y1 + y2) / (dt * dt)
            mLd[k] = (y0 - y1) / dt + 0.5 * dt * mLdd[k]
            yL[k] = y0
    if ci[CI_SENSOR_FILTER]:
        biquad(b, a, z, mLdd, mLdd)


@njit(cache=True)
def _pose_state(position, R, xp):
    """xp (13,) at rest at the pose (position, R)."""
    for a in range(3):
        xp[a] = position[a]
    _quaternion_xyzw(R, xp, 3)
    xp[7:] = 0.0


@njit(cache=True)
def _indi(ci, cf, N, Wn, W, ctrl, gl, x, i, ref, yL, mLd, mLdd, Fn, Gs):
    """:meth:`hexkit.control.IndiController.step` into Fn; returns a status code. With the
    "state" source on a nominal model of the plant's geometry, the velocity map and joint
    placements of the plant at x (``W``, the sample's true leg state) serve G_n as they are."""
    c_hist, c_iv, c_force, c_z, b, a, G_fixed, mp = ctrl[:8]
    src = ci[CI_G_SOURCE]
    if src == 2:
        Gs[:, :] = G_fixed
    else:
        xp = np.zeros(13)
        if src == 0:
            xp[:7] = x[:7]
        else:
            _pose_state(ref[3][i], ref[4][i], xp)
        reuse = src == 0 and ci[CI_SAME_GEOMETRY]
        if reuse:
            T, Rm, pm = W[2], W[7], W[8]
        else:
            tree(N, Wn, xp)
            T, Rm, pm = Wn[2], Wn[7], Wn[8]
        nM = Wn[5]
        if ci[CI_G_MODEL] == 0:
            if not reuse:
                place(N, Wn)
            _reduced_mass(N[15], N[16], N[17], N[19], N[22], N[23], N[24], Rm, pm, T, Wn[12], nM)
        else:
            R = np.empty((3, 3))
            _rotation(xp, R)
            platform_mass(mp, R, nM)
        G = np.empty((6, 6))
        if not effectiveness_of(T, nM, N[12], G):
            return 13
        for r in range(6):
            for s in range(6):
                Gs[r, s] = 0.5 * (G[r, s] + G[s, r])
    nu = np.empty(6)
    virtual_control(ci[CI_FEEDFORWARD], cf[CF_KP], cf[CF_KD], ref[0][i], ref[1][i], ref[2][i], yL, mLd, nu)
    rhs = nu - mLdd
    dF = np.empty(6)
    if not spd_solve(Gs, rhs, dF):
        return 4
    F0 = np.empty(6)
    m, dc = c_hist.shape[0], ci[CI_F0_DELAY]  # the delay the controller aligns F_0 with
    if ci[CI_F0_MODEL]:
        for k in range(6):
            if ci[CI_F0_END]:
                F0[k] = c_iv[m - 1, 3, k]
            else:
                F0[k] = 0.5 * c_iv[m - 2 - dc, 1, k] + 0.5 * c_iv[m - 1 - dc, 2, k]
    elif ci[CI_F0_WINDOW]:
        for k in range(6):
            F0[k] = 0.0 + 0.5 * c_hist[m - 1 - dc, k] + 0.5 * c_hist[m - 2 - dc, k]
    else:
        for k in range(6):
            F0[k] = 0.0 + 1.0 * c_hist[m - 1, k]
    if ci[CI_F0_FILTER]:
        biquad(b, a, c_z, F0, F0)
    for k in range(6):
        Fn[k] = F0[k] + dF[k]
    for r in range(m - 1):
        c_hist[r] = c_hist[r + 1]
    c_hist[m - 1] = Fn
    if ci[CI_F0_MODEL]:
        for r in range(m - 1):
            c_iv[r] = c_iv[r + 1]
        lag_interval(c_force, Fn, cf[CF_CTRL_TAU], cf[CF_CTRL_RATE], cf[CF_CTRL_LIMIT], cf[CF_DT], c_iv[m - 1],
                     gl[0], gl[1])
    return 0


@njit(cache=True)
def _ndi(ci, cf, N, Wn, ctrl, stroke, info, i, ref, yL, mLd, Fn, Gs):
    """:meth:`hexkit.control.NdiController.step` into Fn; returns a status code."""
    fk_c, fk_R = ctrl[9], ctrl[10]
    for k in range(6):
        if yL[k] < stroke[0, k] or yL[k] > stroke[1, k]:
            info[0], info[1] = k, yL[k]
            return 12
    status, residual, its = fk_newton(yL, fk_c, fk_R, N[0], N[1], cf[CF_FK_TOL], 50)
    if status != 0:
        info[1], info[2] = residual, its
        return 5 if status == 1 else 6
    xp = np.empty(13)
    _pose_state(fk_c, fk_R, xp)
    tree(N, Wn, xp)
    Ht = np.empty((6, 6))
    for r in range(6):
        Ht[r] = Wn[2][N[12][r]]
    if not _solve_pivot(Ht, mLd, xp[7:]):  # the twist from H^-T L_dot
        return 7
    if not derivative(N, Wn, xp, np.zeros(6), np.empty(13)):
        return 13
    G = np.empty((6, 6))
    effectiveness_of(Wn[2], Wn[5], N[12], G)
    nu = np.empty(6)
    virtual_control(ci[CI_FEEDFORWARD], cf[CF_KP], cf[CF_KD], ref[0][i], ref[1][i], ref[2][i], yL, mLd, nu)
    rhs = np.empty(6)
    for r in range(6):
        rhs[r] = nu[r] - Wn[4][N[12][r]]
        for s in range(6):
            Gs[r, s] = 0.5 * (G[r, s] + G[s, r])
    return 0 if _solve_pivot(Gs, rhs, Fn) else 8


@njit(cache=True)
def _pid(ci, cf, N, Wn, ctrl, t, i, ref, yL, mLd, Fn, Gs):
    """:meth:`hexkit.control.PidController.step` into Fn; returns a status code."""
    pid = ctrl[8]
    kp, kd, ki = cf[CF_KP], cf[CF_KD], cf[CF_KI]
    for k in range(6):
        e = ref[0][i, k] - yL[k]
        if pid[7] != 0.0:
            pid[k] += e * (t - pid[6])
        Fn[k] = kp * e + ki * pid[k] + kd * (ref[1][i, k] - mLd[k])
    pid[6], pid[7] = t, 1.0
    if not ci[CI_PID_FF]:
        return 0
    xp = np.empty(13)
    _pose_state(ref[3][i], ref[4][i], xp)
    if not derivative(N, Wn, xp, np.zeros(6), np.empty(13)):
        return 13
    G = np.empty((6, 6))
    effectiveness_of(Wn[2], Wn[5], N[12], G)
    rhs = np.empty(6)
    for r in range(6):
        rhs[r] = -Wn[4][N[12][r]]
        for s in range(6):
            Gs[r, s] = 0.5 * (G[r, s] + G[s, r])
    dF = np.empty(6)
    if not _solve_pivot(Gs, rhs, dF):
        return 8
    for k in range(6):
        Fn[k] = Fn[k] + dF[k]
    return 0


@njit(cache=True)
def _drive(ci, cf, P, W, act, gl, x, Fn, applied, buf):
    """:meth:`hexkit.devices.actuators.Actuator.drive`: x (13,) one control period on with the command
    Fn held, the mean applied force into ``applied``; returns a status code."""
    act_f, act_z = act
    dt, n = cf[CF_DT], ci[CI_SUBSTEPS]
    h = dt / n
    xn, xk, zk, zs, u, Fa, Fm, Fe = buf
    kind = ci[CI_ACTUATOR]
    if kind == 2:  # hydraulic: plant and actuator in one RK4
        clip(Fn, cf[CF_ACT_LIMIT], u)
        applied[:] = 0.0
        for _ in range(n):
            if coupled_rk4(P, W, x, act_z, u, h, cf, ci[CI_HYD_FF], xk, zk, zs, xn, Fm) == 1:
                return 10
            for a in range(6):
                applied[a] += Fm[a] / n
        ok = True
        for a in range(13):
            ok = ok and math.isfinite(x[a])
        for a in range(12):
            ok = ok and math.isfinite(act_z[a])
        return 0 if ok else 11
    for s in range(n):
        if kind == 1:  # lag: its force depends on time only, RK4 gets the stage values
            clip(Fn, cf[CF_ACT_LIMIT], u)
            lag_at(act_f, u, cf[CF_ACT_TAU], cf[CF_ACT_RATE], s * h, Fa)
            lag_at(act_f, u, cf[CF_ACT_TAU], cf[CF_ACT_RATE], s * h + 0.5 * h, Fm)
            lag_at(act_f, u, cf[CF_ACT_TAU], cf[CF_ACT_RATE], s * h + h, Fe)
            code = rk4(P, W, x, Fa, Fm, Fe, h, xn)
        else:
            code = rk4(P, W, x, Fn, Fn, Fn, h, xn)
        if code != 0:
            return 10 if code == 1 else 11
        x[:] = xn
    if kind == 1:
        iv = np.empty((4, 6))
        lag_interval(act_f, Fn, cf[CF_ACT_TAU], cf[CF_ACT_RATE], cf[CF_ACT_LIMIT], dt, iv, gl[0], gl[1])
        for a in range(6):
            applied[a] = 0.5 * (iv[1, a] + iv[2, a])
    else:
        applied[:] = Fn
    return 0


@njit(cache=True, nogil=True)  # other threads (the viewer's GUI, viser) run during a call
def run_loop(p_ints, p_floats, n_ints, n_floats, ci, cf, limits, gl, ref, sensor, ctrl, act, x, F, F_cmd,
             counts, logs, info, t0_index):
    """Run ``ref[0].shape[0]`` control samples from the state given; returns (status, samples
    done).

    Args:
        p_ints, p_floats / n_ints, n_floats: the true plant / the controller's nominal model,
            packed (:func:`hexkit._kernel.packed.pack`).
        ci, cf: the configuration (``CI_*`` / ``CF_*`` of :mod:`hexkit._kernel.loop_parts`).
        limits: (stroke (2, 6), force limit (6,), velocity limit (6,)).
        gl: Gauss-Legendre nodes and weights of the lag's interval forces.
        ref: reference rows (L, L_dot, L_ddot (n, 6), position (n, 3), rotation (n, 3, 3)).
        sensor: (history (3 + d, 6), rows used (1,), filter state (2, 6), b, a, bias (6,),
            noise (n, 6)).
        ctrl: (INDI's command history (m, 6), interval forces (m, 4, 6), model force (6,),
            F_0 filter state, b, a, G_n of the "neutral" source (6, 6), nominal platform
            mass, CoM and inertia (13,), PID [integral (6), last t, has last], NDI's pose
            (position (3,), rotation (3, 3)), the last G_n (6, 6) out).
        act: (lag force (6,), hydraulic state (12,)).
        x, F, F_cmd: plant state (13,), applied force and command (6,), in and out.
        counts: [force-saturated, velocity-limited] samples, in and out.
        logs: (L, L_dot, F, state before the step (n, 13), closure gap (n,), F_cmd) rows.
        info: (3,) leg index, value and iterations of a failure.
        t0_index: sample index k of the first row.
    """
    P, N = _unpack(p_ints, p_floats), _unpack(n_ints, n_floats)
    W, Wn = work(P), work(N)
    stroke, f_lim, v_lim = limits
    log_L, log_Ld, log_F, log_x, log_res, log_Fcmd = logs
    G_last = ctrl[11]
    q, T, ddq, act_q, act_v = W[0], W[2], W[4], P[9], P[12]
    L, Ld, Ldd, yL, mLd, mLdd = np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    Fn, applied, Gs, xs, out13 = np.empty(6), np.empty(6), np.empty((6, 6)), np.empty(13), np.empty(13)
    buf = (np.empty(13), np.empty((4, 13)), np.empty((4, 12)), np.empty(12), np.empty(6), np.empty(6), np.empty(6),
           np.empty(6))
    kind = ci[CI_CONTROLLER]
    n = ref[0].shape[0]
    for i in range(n):
        t = (t0_index + i) * cf[CF_DT]
        # -- true leg state at x
        if ci[CI_SENSOR_TRUE]:
            if not derivative(P, W, x, F, out13):  # also the tree and its placements at x
                if i > 0:
                    log_res[i - 1] = gap(P, W, x)
                return 10, i
            for k in range(6):
                Ldd[k] = ddq[act_v[k]]
        else:
            tree(P, W, x)
            place(P, W)
        if i > 0:  # the closure gap of the state the previous sample's step ended at, x
            log_res[i - 1] = placed_gap(P, W)
        finite, worst = True, 0.0
        for k in range(6):
            L[k] = q[act_q[k]]
            s = 0.0
            for j in range(6):
                s += T[act_v[k], j] * x[7 + j]
            Ld[k] = s
            finite = finite and math.isfinite(L[k])
        # -- divergence checks, in the order of Simulation.step
        for k in range(6):
            if L[k] < stroke[0, k] or L[k] > stroke[1, k]:
                info[0], info[1] = k, L[k]
                return 1, i
            worst = max(worst, abs(ref[0][i, k] - L[k]))
        if not finite:
            return 2, i
        if worst > cf[CF_DIVERGENCE]:
            info[1] = worst
            return 3, i
        _sense(ci, cf, sensor, i, L, Ld, Ldd, yL, mLd, mLdd)
        if kind == 0:
            code = _indi(ci, cf, N, Wn, W, ctrl, gl, x, i, ref, yL, mLd, mLdd, Fn, Gs)
        elif kind == 1:
            code = _ndi(ci, cf, N, Wn, ctrl, stroke, info, i, ref, yL, mLd, Fn, Gs)
        else:
            code = _pid(ci, cf, N, Wn, ctrl, t, i, ref, yL, mLd, Fn, Gs)
        if code != 0:
            return code, i
        for a in range(6):
            if not math.isfinite(Fn[a]):
                return 9, i
        # -- limits
        if ci[CI_FORCE_LIMIT]:
            sat = False
            for a in range(6):
                sat = sat or abs(Fn[a]) > f_lim[a]
            if sat:
                for a in range(6):
                    Fn[a] = min(max(Fn[a], -f_lim[a]), f_lim[a])
                counts[0] += 1
        if ci[CI_VELOCITY_LIMIT]:
            for a in range(6):
                if abs(Ld[a]) > v_lim[a]:
                    counts[1] += 1
                    break
        # -- log the state before the step, then drive the plant
        log_x[i] = x
        qn = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
        for a in range(3, 7):
            log_x[i, a] = x[a] / qn
        xs[:] = x
        code = _drive(ci, cf, P, W, act, gl, xs, Fn, applied, buf)
        if code != 0:
            return code, i
        log_L[i], log_Ld[i], log_F[i], log_Fcmd[i] = L, Ld, applied, Fn
        F_cmd[:] = Fn
        for a in range(6):
            if ci[CI_ACTUATOR] == 2:
                F[a] = cf[CF_HYD_AREA] * act[1][6 + a]
            elif ci[CI_ACTUATOR] == 1:
                F[a] = act[0][a]
            else:
                F[a] = Fn[a]
        x[:] = xs
        if kind != 2:
            G_last[:, :] = Gs
    if n > 0:  # the last sample's closure gap (the others at the start of the next sample)
        log_res[n - 1] = gap(P, W, x)
    return 0, n
