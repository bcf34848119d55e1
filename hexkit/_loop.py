"""The compiled closed loop (numba): one call runs many control samples of a
:class:`hexkit.simulation.Simulation` (true leg state, sensor, controller, limits, actuator, plant
RK4, divergence checks and logging into preallocated arrays) with no Python in between.

It is the same loop as :meth:`hexkit.simulation.Simulation.step`, component by component, with
the same arithmetic where it matters (the tests compare the two loops sample by sample):

- sensor: :class:`hexkit.sensors.LegSensor` (second difference with bias, noise drawn beforehand
  from the sensor's own generator, quantisation, delay, 2nd-order Butterworth on L_ddot; or the
  "true" mode);
- controllers: :class:`~hexkit.controllers.IndiController` (every G_n option, the F_0 alignment,
  its lag actuator model and F_0 filter), :class:`~hexkit.controllers.NdiController` (forward
  kinematics of the measured lengths) and :class:`~hexkit.controllers.PidController`;
- actuators: ideal, :class:`hexkit.actuators.LagActuator` (closed-form profile) and
  :class:`hexkit.actuators.HydraulicActuator` (coupled RK4);
- plant: the reduced-coordinate kernel of :mod:`hexkit._reduced`, both models (true plant and
  the controller's nominal one) given as its packed arrays.

The state of every component lives in small arrays the Python side (:mod:`hexkit.engine`) copies
in before and back after a call, so a run can go on sample by sample afterwards. A call returns
a status code (:data:`STATUS`) and the number of samples done; the Python side words the message.
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels import _quaternion_xyzw, _rotation, _solve_pivot, fk_newton, njit, spd_solve, tree_map
from ._reduced import (_placements, _reduced_mass, _unpack, closure_gap, effectiveness_of, reduced_derivative,
                       reduced_rk4)

__all__ = ["STATUS", "run_loop"]

# Status codes of run_loop (the Python side turns them into DivergenceError messages).
STATUS = {0: "ok", 1: "stroke", 2: "non-finite state", 3: "leg error", 4: "G_n not positive definite",
          5: "FK singular", 6: "FK not converged", 7: "H singular", 8: "G singular", 9: "non-finite force",
          10: "plant mass matrix", 11: "plant non-finite", 12: "FK stroke", 13: "nominal mass matrix"}

# Indices of the integer configuration ``ci``.
CI_SUBSTEPS, CI_SENSOR_TRUE, CI_DELAY, CI_NOISE, CI_SENSOR_FILTER, CI_CONTROLLER, CI_FEEDFORWARD = range(7)
CI_G_SOURCE, CI_G_MODEL, CI_F0_WINDOW, CI_F0_MODEL, CI_F0_FILTER, CI_F0_END, CI_ACTUATOR = range(7, 14)
CI_FORCE_LIMIT, CI_VELOCITY_LIMIT, CI_PID_FF, CI_HYD_FF, CI_F0_DELAY, CI_SIZE = range(14, 20)
# Indices of the float configuration ``cf``.
(CF_DT, CF_DIVERGENCE, CF_QUANT, CF_KP, CF_KD, CF_KI, CF_CTRL_TAU, CF_CTRL_RATE, CF_CTRL_LIMIT, CF_ACT_TAU,
 CF_ACT_RATE, CF_ACT_LIMIT, CF_HYD_AREA, CF_HYD_PS, CF_HYD_QN, CF_HYD_DPN, CF_HYD_KQ, CF_HYD_CP, CF_HYD_KF,
 CF_HYD_TAUV, CF_HYD_LEAK, CF_FK_TOL, CF_SIZE) = range(23)

# Gauss-Legendre nodes and weights on [0, 1] (as hexkit.actuators).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)
GL_X, GL_W = 0.5 * (_GL_X + 1.0), 0.5 * _GL_W


@njit(cache=True)
def _sizes(iq, iv, jtype):
    """(nq, nv) of a packed joint table (the free-flyer has 7 / 6, the others 1 / 1)."""
    nq = nv = 0
    for j in range(1, iq.shape[0]):
        ff = jtype[j] == 2
        nq = max(nq, iq[j] + (7 if ff else 1))
        nv = max(nv, iv[j] + (6 if ff else 1))
    return nq, nv


@njit(cache=True)
def _biquad(b, a, z, x, y):
    """One sample of the 2nd-order transposed direct form II (hexkit.filters) on 6 channels."""
    for i in range(6):
        yi = b[0] * x[i] + z[0, i]
        z[0, i] = b[1] * x[i] + z[1, i] - a[1] * yi
        z[1, i] = b[2] * x[i] - a[2] * yi
        y[i] = yi


@njit(cache=True)
def _lag_at(F0, u, tau, r, s, out):
    """LagActuator.profile: the force s [s] after F0 (6,) for the clipped command u held."""
    for i in range(6):
        e0 = u[i] - F0[i]
        if tau == 0.0:
            if r == np.inf:
                out[i] = u[i]
            else:
                sgn = 1.0 if e0 > 0.0 else (-1.0 if e0 < 0.0 else 0.0)
                out[i] = F0[i] + sgn * min(abs(e0), r * s)
        elif r == np.inf:
            out[i] = u[i] - e0 * math.exp(-s / tau)
        else:
            sgn = 1.0 if e0 > 0.0 else (-1.0 if e0 < 0.0 else 0.0)
            mag = abs(e0)
            e_star = r * tau
            s1 = max(0.0, (mag - e_star) / r)
            e1 = sgn * min(mag, e_star)
            if s < s1:
                out[i] = F0[i] + sgn * r * s
            else:
                out[i] = u[i] - e1 * math.exp(-max(s - s1, 0.0) / tau)


@njit(cache=True)
def _clip(F, limit, out):
    for i in range(6):
        out[i] = min(max(F[i], -limit), limit)


@njit(cache=True)
def _lag_interval(force, command, tau, r, limit, dt, iv, gl_x, gl_w):
    """LagActuator.advance: the IntervalForces (start, rising, falling, end) of the period into
    ``iv`` (4, 6) and the state ``force`` moved to the end."""
    u = np.empty(6)
    _clip(command, limit, u)
    for i in range(6):
        iv[0, i] = force[i]
    if tau == 0.0 and r == np.inf:
        for i in range(6):
            iv[1, i] = iv[2, i] = iv[3, i] = u[i]
            force[i] = u[i]
        return
    v = np.empty(6)
    rising = np.zeros(6)
    falling = np.zeros(6)
    for n in range(gl_x.shape[0]):
        _lag_at(force, u, tau, r, gl_x[n] * dt, v)
        for i in range(6):
            rising[i] += gl_w[n] * gl_x[n] * v[i]
            falling[i] += gl_w[n] * (1.0 - gl_x[n]) * v[i]
    _lag_at(force, u, tau, r, dt, v)
    for i in range(6):
        iv[1, i], iv[2, i], iv[3, i] = 2.0 * rising[i], 2.0 * falling[i], v[i]
        force[i] = v[i]


@njit(cache=True)
def _flow_gain(cf, P_L, direction):
    sgn = 1.0 if direction > 0.0 else (-1.0 if direction < 0.0 else 0.0)
    dp = max(cf[CF_HYD_PS] - sgn * P_L, 0.0)
    return cf[CF_HYD_QN] * math.sqrt(dp / cf[CF_HYD_DPN])


@njit(cache=True)
def _hydraulic_rate(cf, ff, z, u, Ld, dz):
    """HydraulicActuator.derivative: dz/dt (12,) for the clipped command u and leg rates Ld."""
    A, leak = cf[CF_HYD_AREA], cf[CF_HYD_LEAK]
    for i in range(6):
        x_v, P_L = z[i], z[6 + i]
        c = cf[CF_HYD_KF] * (u[i] - A * P_L)
        if ff:
            need = A * Ld[i] + leak * P_L
            c = c + need / max(_flow_gain(cf, P_L, need), 1e-3 * cf[CF_HYD_KQ])
        c = min(max(c, -1.0), 1.0)
        Q = _flow_gain(cf, P_L, x_v) * x_v
        dz[i] = (c - x_v) / cf[CF_HYD_TAUV]
        dz[6 + i] = cf[CF_HYD_CP] * (Q - A * Ld[i] - leak * P_L)


@njit(cache=True)
def run_loop(p_ints, p_floats, n_ints, n_floats, ci, cf, G_fixed, mp, stroke, f_lim, v_lim,
             sens_b, sens_a, ctrl_b, ctrl_a, gl_x, gl_w,
             ref_L, ref_Ld, ref_Ldd, ref_pos, ref_rot, noise, bias, t0_index,
             x, F, F_cmd, hist, nh, sens_z, c_hist, c_iv, c_force, c_z, pid, fk_c, fk_R, act_f, act_z, counts,
             log_L, log_Ld, log_F, log_x, log_res, log_Fcmd, info):
    """Run ``ref_L.shape[0]`` control samples from the state given; returns (status, samples done).

    Plant / nominal model: the packed arrays of :func:`hexkit._reduced.pack`. ``ci`` / ``cf``:
    the configuration (CI_* / CF_* indices). ``G_fixed``: G_n for INDI's "neutral" source.
    ``mp``: nominal platform mass, CoM (3) and inertia (9) for the "platform" G model.
    ``stroke`` (2, 6), ``f_lim`` / ``v_lim`` (6,): limits. Filters: (b, a) of order 2.
    Reference rows for the samples; ``noise`` (n, 6) the sensor noise per sample; ``t0_index``
    the sample index k of the first one. State (in/out): x (13,), F applied and F_cmd (6,),
    the sensor history ``hist`` (3 + d, 6) with ``nh`` (1,) rows used, its filter ``sens_z``;
    INDI's command history ``c_hist``, interval forces ``c_iv`` (m, 4, 6), model force
    ``c_force`` and F_0 filter ``c_z``; PID [integral (6), last t, has last]; NDI's pose
    (fk_c, fk_R); the plant actuator's force ``act_f`` (lag) or state ``act_z`` (hydraulic);
    ``counts`` [force-saturated, velocity-limited]. Logs: rows per sample; log_x the state
    before the step (13). ``info`` (3,): leg index, value and iterations of a failure.
    """
    (upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v,
     friction, parent, jtype, axis, iq, iv, Rp, pp, mass, lever, inertia, gravity, cj1, cp1, cj2, cp2) = _unpack(
        p_ints, p_floats)
    (n_upper, n_lower, n_leg_frames, n_ff_rot, n_ff_trans, n_ff_q, n_ff_v, n_u1_q, n_u2_q, n_act_q, n_u1_v, n_u2_v,
     n_act_v, n_gimbal_v, n_friction, n_parent, n_jtype, n_axis, n_iq, n_iv, n_Rp, n_pp, n_mass, n_lever, n_inertia,
     n_gravity, n_cj1, n_cp1, n_cj2, n_cp2) = _unpack(n_ints, n_floats)
    nq, nv = _sizes(iq, iv, jtype)
    nnq, nnv = _sizes(n_iq, n_iv, n_jtype)
    nj = parent.shape[0]
    nnj = n_parent.shape[0]
    # work buffers (true plant)
    q = np.empty(nq)
    v = np.empty(nv)
    T = np.empty((nv, 6))
    cb = np.empty(nv)
    ddq = np.empty(nv)
    Mred = np.empty((6, 6))
    xdd = np.empty(6)
    Rm = np.empty((nj, 3, 3))
    pm = np.empty((nj, 3))
    Vb = np.empty((nj, 6))
    Ab = np.empty((nj, 6))
    Fb = np.empty((nj, 6))
    Jc = np.empty((nj, 6, 6))
    # work buffers (nominal model)
    nRm = np.empty((nnj, 3, 3))
    npm = np.empty((nnj, 3))
    nVb = np.empty((nnj, 6))
    nAb = np.empty((nnj, 6))
    nFb = np.empty((nnj, 6))
    nJc = np.empty((nnj, 6, 6))
    nq_ = np.empty(nnq)
    nv_ = np.empty(nnv)
    nT = np.empty((nnv, 6))
    ncb = np.empty(nnv)
    nddq = np.empty(nnv)
    nM = np.empty((6, 6))
    nxdd = np.empty(6)
    out13 = np.empty(13)
    xs = np.empty(13)
    xn = np.empty(13)
    xp = np.zeros(13)
    G = np.empty((6, 6))
    Gs = np.empty((6, 6))
    L = np.empty(6)
    Ld = np.empty(6)
    Ldd = np.empty(6)
    yL = np.empty(6)
    mLd = np.empty(6)
    mLdd = np.empty(6)
    nu = np.empty(6)
    rhs = np.empty(6)
    dF = np.empty(6)
    F0 = np.empty(6)
    Fn = np.empty(6)
    Fa = np.empty(6)
    Fm = np.empty(6)
    Fe = np.empty(6)
    u = np.empty(6)
    applied = np.empty(6)
    R = np.empty((3, 3))
    Mp = np.empty((6, 6))
    col = np.empty(6)
    zk = np.empty((4, 12))
    zs = np.empty(12)
    xk = np.empty((4, 13))
    iv_new = np.empty((4, 6))
    Rn = np.empty((3, 3))
    tmp6 = np.empty(6)

    dt = cf[CF_DT]
    n = ref_L.shape[0]
    substeps = ci[CI_SUBSTEPS]
    d = ci[CI_DELAY]
    kind = ci[CI_CONTROLLER]
    kp, kd, ki = cf[CF_KP], cf[CF_KD], cf[CF_KI]
    m_hist = c_hist.shape[0]
    for i in range(n):
        t = (t0_index + i) * dt
        # -- true leg state at x
        if ci[CI_SENSOR_TRUE]:
            if not reduced_derivative(x, F, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q,
                                      u1_v, u2_v, act_v, gimbal_v, friction, parent, jtype, axis, iq, iv, Rp, pp,
                                      mass, lever, inertia, gravity, q, v, T, cb, ddq, Mred, xdd, Rm, pm, Vb, Ab,
                                      Fb, Jc, out13):
                return 10, i
            for k in range(6):
                Ldd[k] = ddq[act_v[k]]
        else:
            tree_map(x, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v,
                     act_v, q, T, cb, False)
        finite = True
        for k in range(6):
            L[k] = q[act_q[k]]
            s = 0.0
            for j in range(6):
                s += T[act_v[k], j] * x[7 + j]
            Ld[k] = s
            finite = finite and math.isfinite(L[k])
        # -- divergence checks (the order of Simulation.step)
        worst = 0.0
        for k in range(6):
            if L[k] < stroke[0, k] or L[k] > stroke[1, k]:
                info[0], info[1] = k, L[k]
                return 1, i
            worst = max(worst, abs(ref_L[i, k] - L[k]))
        if not finite:
            return 2, i
        if worst > cf[CF_DIVERGENCE]:
            info[1] = worst
            return 3, i
        # -- sensor
        if ci[CI_SENSOR_TRUE]:
            for k in range(6):
                yL[k], mLd[k], mLdd[k] = L[k], Ld[k], Ldd[k]
        else:
            for k in range(6):
                y = L[k] + bias[k]
                if ci[CI_NOISE]:
                    y = y + noise[i, k]
                if cf[CF_QUANT] > 0.0:
                    y = np.rint(y / cf[CF_QUANT]) * cf[CF_QUANT]
                tmp6[k] = y
            rows = hist.shape[0]
            if nh[0] < rows:
                for k in range(6):
                    hist[nh[0], k] = tmp6[k]
                nh[0] += 1
            else:
                for r in range(rows - 1):
                    for k in range(6):
                        hist[r, k] = hist[r + 1, k]
                for k in range(6):
                    hist[rows - 1, k] = tmp6[k]
            h0 = nh[0] - 1 - d
            for k in range(6):
                y0, y1, y2 = hist[h0, k], hist[h0 - 1, k], hist[h0 - 2, k]
                mLdd[k] = (y0 - 2.0 * y1 + y2) / (dt * dt)
                mLd[k] = (y0 - y1) / dt + 0.5 * dt * mLdd[k]
                yL[k] = y0
        if ci[CI_SENSOR_FILTER]:
            _biquad(sens_b, sens_a, sens_z, mLdd, mLdd)
        # -- controller
        if kind == 2:  # PID
            for k in range(6):
                e = ref_L[i, k] - yL[k]
                if pid[7] != 0.0:
                    pid[k] += e * (t - pid[6])
                Fn[k] = kp * e + ki * pid[k] + kd * (ref_Ld[i, k] - mLd[k])
            pid[6], pid[7] = t, 1.0
            if ci[CI_PID_FF]:
                for a in range(3):
                    xp[a] = ref_pos[i, a]
                    xp[7 + a] = xp[10 + a] = 0.0
                _quaternion_xyzw(ref_rot[i], xp, 3)
                for k in range(6):
                    tmp6[k] = 0.0
                if not reduced_derivative(xp, tmp6, n_upper, n_lower, n_leg_frames, n_ff_rot, n_ff_trans, n_ff_q,
                                          n_ff_v, n_u1_q, n_u2_q, n_act_q, n_u1_v, n_u2_v, n_act_v, n_gimbal_v,
                                          n_friction, n_parent, n_jtype, n_axis, n_iq, n_iv, n_Rp, n_pp, n_mass,
                                          n_lever, n_inertia, n_gravity, nq_, nv_, nT, ncb, nddq, nM, nxdd, nRm,
                                          npm, nVb, nAb, nFb, nJc, out13):
                    return 13, i
                effectiveness_of(nT, nM, n_act_v, G)
                for a in range(6):
                    rhs[a] = -nddq[n_act_v[a]]
                    for b in range(6):
                        Gs[a, b] = 0.5 * (G[a, b] + G[b, a])
                if not _solve_pivot(Gs, rhs, dF):
                    return 8, i
                for k in range(6):
                    Fn[k] = Fn[k] + dF[k]
        elif kind == 1:  # NDI
            for k in range(6):
                if yL[k] < stroke[0, k] or yL[k] > stroke[1, k]:
                    info[0], info[1] = k, yL[k]
                    return 12, i
            status, residual, its = fk_newton(yL, fk_c, fk_R, n_upper, n_lower, cf[CF_FK_TOL], 50)
            if status != 0:
                info[1], info[2] = residual, its
                return 5 if status == 1 else 6, i
            for a in range(3):
                xp[a] = fk_c[a]
            _quaternion_xyzw(fk_R, xp, 3)
            for a in range(6):
                xp[7 + a] = 0.0
            tree_map(xp, n_upper, n_lower, n_leg_frames, n_ff_rot, n_ff_trans, n_ff_q, n_ff_v, n_u1_q, n_u2_q,
                     n_act_q, n_u1_v, n_u2_v, n_act_v, nq_, nT, ncb, False)
            for a in range(6):
                for b in range(6):
                    Gs[a, b] = nT[n_act_v[a], b]
            if not _solve_pivot(Gs, mLd, tmp6):
                return 7, i
            for a in range(6):
                xp[7 + a] = tmp6[a]
                Fe[a] = 0.0
            if not reduced_derivative(xp, Fe, n_upper, n_lower, n_leg_frames, n_ff_rot, n_ff_trans, n_ff_q, n_ff_v,
                                      n_u1_q, n_u2_q, n_act_q, n_u1_v, n_u2_v, n_act_v, n_gimbal_v, n_friction,
                                      n_parent, n_jtype, n_axis, n_iq, n_iv, n_Rp, n_pp, n_mass, n_lever, n_inertia,
                                      n_gravity, nq_, nv_, nT, ncb, nddq, nM, nxdd, nRm, npm, nVb, nAb, nFb, nJc,
                                      out13):
                return 13, i
            effectiveness_of(nT, nM, n_act_v, G)
            _virtual_control(ci[CI_FEEDFORWARD], kp, kd, ref_L[i], ref_Ld[i], ref_Ldd[i], yL, mLd, nu)
            for a in range(6):
                rhs[a] = nu[a] - nddq[n_act_v[a]]
                for b in range(6):
                    Gs[a, b] = 0.5 * (G[a, b] + G[b, a])
            if not _solve_pivot(Gs, rhs, Fn):
                return 8, i
        else:  # INDI
            src = ci[CI_G_SOURCE]
            if src == 2:
                for a in range(6):
                    for b in range(6):
                        Gs[a, b] = G_fixed[a, b]
            else:
                if src == 0:
                    for a in range(7):
                        xp[a] = x[a]
                else:
                    for a in range(3):
                        xp[a] = ref_pos[i, a]
                    _quaternion_xyzw(ref_rot[i], xp, 3)
                for a in range(6):
                    xp[7 + a] = 0.0
                tree_map(xp, n_upper, n_lower, n_leg_frames, n_ff_rot, n_ff_trans, n_ff_q, n_ff_v, n_u1_q, n_u2_q,
                         n_act_q, n_u1_v, n_u2_v, n_act_v, nq_, nT, ncb, False)
                if ci[CI_G_MODEL] == 0:
                    _placements(nq_, n_parent, n_jtype, n_axis, n_Rp, n_pp, n_iq, nRm, npm)
                    _reduced_mass(n_parent, n_jtype, n_axis, n_iv, n_mass, n_lever, n_inertia, nRm, npm, nT, nJc, nM)
                else:
                    _rotation(xp, R)
                    _platform_mass(mp, R, nM)
                if not effectiveness_of(nT, nM, n_act_v, G):
                    return 13, i
                for a in range(6):
                    for b in range(6):
                        Gs[a, b] = 0.5 * (G[a, b] + G[b, a])
            _virtual_control(ci[CI_FEEDFORWARD], kp, kd, ref_L[i], ref_Ld[i], ref_Ldd[i], yL, mLd, nu)
            for a in range(6):
                rhs[a] = nu[a] - mLdd[a]
            if not spd_solve(Gs, rhs, dF):
                return 4, i
            m = c_iv.shape[0]
            dc = ci[CI_F0_DELAY]  # the delay the controller aligns F_0 with
            if ci[CI_F0_MODEL]:
                if ci[CI_F0_END]:
                    for a in range(6):
                        F0[a] = c_iv[m - 1, 3, a]
                else:
                    j = 1 + dc
                    for a in range(6):
                        F0[a] = 0.5 * c_iv[m - j - 1, 1, a] + 0.5 * c_iv[m - j, 2, a]
            elif ci[CI_F0_WINDOW]:
                for a in range(6):
                    F0[a] = 0.0 + 0.5 * c_hist[m_hist - 1 - dc, a] + 0.5 * c_hist[m_hist - 2 - dc, a]
            else:
                for a in range(6):
                    F0[a] = 0.0 + 1.0 * c_hist[m_hist - 1, a]
            if ci[CI_F0_FILTER]:
                _biquad(ctrl_b, ctrl_a, c_z, F0, F0)
            for a in range(6):
                Fn[a] = F0[a] + dF[a]
            for r in range(m_hist - 1):
                for a in range(6):
                    c_hist[r, a] = c_hist[r + 1, a]
            for a in range(6):
                c_hist[m_hist - 1, a] = Fn[a]
            if ci[CI_F0_MODEL]:
                _lag_interval(c_force, Fn, cf[CF_CTRL_TAU], cf[CF_CTRL_RATE], cf[CF_CTRL_LIMIT], dt, iv_new, gl_x,
                              gl_w)
                for r in range(m - 1):
                    for b in range(4):
                        for a in range(6):
                            c_iv[r, b, a] = c_iv[r + 1, b, a]
                for b in range(4):
                    for a in range(6):
                        c_iv[m - 1, b, a] = iv_new[b, a]
        ok = True
        for a in range(6):
            ok = ok and math.isfinite(Fn[a])
        if not ok:
            return 9, i
        # -- limits
        if ci[CI_FORCE_LIMIT]:
            sat = False
            for a in range(6):
                if abs(Fn[a]) > f_lim[a]:
                    sat = True
            if sat:
                for a in range(6):
                    Fn[a] = min(max(Fn[a], -f_lim[a]), f_lim[a])
                counts[0] += 1
        if ci[CI_VELOCITY_LIMIT]:
            for a in range(6):
                if abs(Ld[a]) > v_lim[a]:
                    counts[1] += 1
                    break
        # -- log the state before the step
        for a in range(13):
            log_x[i, a] = x[a]
        qn = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
        for a in range(3, 7):
            log_x[i, a] = x[a] / qn
        # -- actuator and plant
        h = dt / substeps
        act = ci[CI_ACTUATOR]
        for a in range(13):
            xs[a] = x[a]
        if act == 2:  # hydraulic: coupled RK4 of plant and actuator
            _clip(Fn, cf[CF_ACT_LIMIT], u)
            for a in range(6):
                applied[a] = 0.0
            for _ in range(substeps):
                code = _coupled_rk4(xs, act_z, u, h, cf, ci[CI_HYD_FF], xk, zk, zs, xn, Fm, upper, lower,
                                    leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v,
                                    gimbal_v, friction, parent, jtype, axis, iq, iv, Rp, pp, mass, lever, inertia,
                                    gravity, q, v, T, cb, ddq, Mred, xdd, Rm, pm, Vb, Ab, Fb, Jc)
                if code == 1:
                    return 10, i
                for a in range(6):
                    applied[a] += Fm[a] / substeps
            ok = True
            for a in range(13):
                ok = ok and math.isfinite(xs[a])
            for a in range(12):
                ok = ok and math.isfinite(act_z[a])
            if not ok:
                return 11, i
        else:
            for s_ in range(substeps):
                if act == 1:
                    _clip(Fn, cf[CF_ACT_LIMIT], u)
                    s0 = s_ * h
                    _lag_at(act_f, u, cf[CF_ACT_TAU], cf[CF_ACT_RATE], s0, Fa)
                    _lag_at(act_f, u, cf[CF_ACT_TAU], cf[CF_ACT_RATE], s0 + 0.5 * h, Fm)
                    _lag_at(act_f, u, cf[CF_ACT_TAU], cf[CF_ACT_RATE], s0 + h, Fe)
                    code = reduced_rk4(xs, Fa, Fm, Fe, h, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v,
                                       u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v, friction, parent, jtype, axis,
                                       iq, iv, Rp, pp, mass, lever, inertia, gravity, q, v, T, cb, ddq, Mred, xdd,
                                       Rm, pm, Vb, Ab, Fb, Jc, xn)
                else:
                    code = reduced_rk4(xs, Fn, Fn, Fn, h, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v,
                                       u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v, friction, parent, jtype, axis,
                                       iq, iv, Rp, pp, mass, lever, inertia, gravity, q, v, T, cb, ddq, Mred, xdd,
                                       Rm, pm, Vb, Ab, Fb, Jc, xn)
                if code == 1:
                    return 10, i
                if code == 2:
                    return 11, i
                for a in range(13):
                    xs[a] = xn[a]
            if act == 1:
                _lag_interval(act_f, Fn, cf[CF_ACT_TAU], cf[CF_ACT_RATE], cf[CF_ACT_LIMIT], dt, iv_new, gl_x, gl_w)
                for a in range(6):
                    applied[a] = 0.5 * (iv_new[1, a] + iv_new[2, a])
            else:
                for a in range(6):
                    applied[a] = Fn[a]
        # -- closure gap at the new state (the kernel's own tree configuration)
        tree_map(xs, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v,
                 q, T, cb, False)
        _placements(q, parent, jtype, axis, Rp, pp, iq, Rm, pm)
        log_res[i] = closure_gap(parent, Rm, pm, cj1, cp1, cj2, cp2)
        for a in range(6):
            log_L[i, a], log_Ld[i, a], log_F[i, a], log_Fcmd[i, a] = L[a], Ld[a], applied[a], Fn[a]
            F_cmd[a] = Fn[a]
            if act == 2:
                F[a] = cf[CF_HYD_AREA] * act_z[6 + a]
            elif act == 1:
                F[a] = act_f[a]
            else:
                F[a] = Fn[a]
        for a in range(13):
            x[a] = xs[a]
    return 0, n


@njit(cache=True)
def _virtual_control(ff, kp, kd, rL, rLd, rLdd, L, Ld, nu):
    """LoopGains.virtual_control: nu of Eq. (17) (ff 0: acceleration, 1: none, 2: printed)."""
    for a in range(6):
        if ff == 0:
            nu[a] = rLdd[a] + kp * (rL[a] - L[a]) + kd * (rLd[a] - Ld[a])
        elif ff == 1:
            nu[a] = kp * (rL[a] - L[a]) + kd * (rLd[a] - Ld[a])
        else:
            nu[a] = rLd[a] + (kp * (rL[a] - L[a]) + kd * (rLd[a] - Ld[a]))


@njit(cache=True)
def _platform_mass(mp, R, M):
    """hexkit.effectiveness.platform_mass_matrix: the platform-only Cartesian mass (6, 6) about
    its origin, base frame; mp = [mass, CoM (3, platform frame), inertia (9, about the CoM)]."""
    m = mp[0]
    r = np.empty(3)
    for a in range(3):
        r[a] = R[a, 0] * mp[1] + R[a, 1] * mp[2] + R[a, 2] * mp[3]
    rx = np.zeros((3, 3))
    rx[0, 1], rx[0, 2], rx[1, 0], rx[1, 2], rx[2, 0], rx[2, 1] = -r[2], r[1], r[2], -r[0], -r[1], r[0]
    Ic = mp[4:13].reshape((3, 3))
    for a in range(3):
        for b in range(3):
            M[a, b] = m if a == b else 0.0
            M[a, 3 + b] = -m * rx[a, b]
            M[3 + a, b] = m * rx[a, b]
            s = 0.0
            for c in range(3):
                for e in range(3):
                    s += R[a, c] * Ic[c, e] * R[b, e]
            rr = 0.0
            for c in range(3):
                rr += rx[a, c] * rx[c, b]
            M[3 + a, 3 + b] = s - m * rr


@njit(cache=True)
def _coupled_rk4(x, z, u, h, cf, ff, xk, zk, zs, xn, mean, upper, lower, leg_frames, ff_rot, ff_trans,
                 ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v, friction, parent, jtype, axis, iq, iv,
                 Rp, pp, mass, lever, inertia, gravity, q, v, T, cb, ddq, Mred, xdd, Rm, pm, Vb, Ab, Fb, Jc):
    """hexkit.actuators.rk4_coupled for plant and hydraulic actuator: x (13,) and z (12,) in
    place one step of ``h``; ``mean`` (6,) the RK4 quadrature of the applied force A P_L over
    the step. Returns 0, or 1 when T^T M T is not positive definite."""
    A = cf[CF_HYD_AREA]
    force = np.empty(6)
    Ld = np.empty(6)
    for a in range(6):
        mean[a] = 0.0
    for stage in range(4):
        if stage == 0:
            for a in range(13):
                xn[a] = x[a]
            for a in range(12):
                zs[a] = z[a]
        else:
            w = h if stage == 3 else 0.5 * h
            for a in range(13):
                xn[a] = x[a] + w * xk[stage - 1, a]
            for a in range(12):
                zs[a] = z[a] + w * zk[stage - 1, a]
        for a in range(6):
            force[a] = A * zs[6 + a]
            mean[a] += (1.0 if stage == 0 or stage == 3 else 2.0) * force[a]
        if not reduced_derivative(xn, force, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q,
                                  act_q, u1_v, u2_v, act_v, gimbal_v, friction, parent, jtype, axis, iq, iv, Rp, pp,
                                  mass, lever, inertia, gravity, q, v, T, cb, ddq, Mred, xdd, Rm, pm, Vb, Ab, Fb, Jc,
                                  xk[stage]):
            return 1
        for k in range(6):
            Ld[k] = v[act_v[k]]  # v = T x_dot of this stage, as hexkit._kernels.tree_state
        _hydraulic_rate(cf, ff, zs, u, Ld, zk[stage])
    for a in range(13):
        x[a] = x[a] + h / 6.0 * (xk[0, a] + 2.0 * xk[1, a] + 2.0 * xk[2, a] + xk[3, a])
    for a in range(12):
        z[a] = z[a] + h / 6.0 * (zk[0, a] + 2.0 * zk[1, a] + 2.0 * zk[2, a] + zk[3, a])
    nrm = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
    for a in range(3, 7):
        x[a] /= nrm
    for a in range(6):
        mean[a] /= 6.0
    return 0
