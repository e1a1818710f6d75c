"""Each SEIKO QP assembled by one compiled (numba) kernel (issue #24).

:func:`retargeting_qp` writes QP (9) and :func:`controller_qp` writes QP (11) straight
from the model arrays and the state, in one call: the same rows, in the same order and
with the same arithmetic as the term objects of seiko_drake.terms (which stay the
readable definition and the test reference, tests/test_qp_assembly_kernels.py). They
fill the cost rows, targets and weights of the QP's LeastSquaresStack (whose one
``MᵀWM`` product then sets H, g and c, as on the terms path), and the constraint arrays
of the DenseQp (equalities, inequalities, variable bounds) in place.

Rounding: the 3x3 products, dot products and the cone rows' matrix-vector products are
summed here in loop order, by numpy in BLAS order; the two paths agree to rounding
(~1e-15 relative), not bit for bit.

The layout of the per-effector constants (``eff_i``, ``eff_f``) and of the scalar
parameters (``par``) is :class:`seiko_drake.terms.kernel.RetargetingKernel`'s /
``ControllerKernel``'s. Written flat for numba, hence exempt from the function-size rule
(tests/test_code_size.py) like seiko_drake/compiled.py.
"""
import math

import numpy as np
from numba import njit

__all__ = ["retargeting_qp", "controller_qp", "so3_log_rt", "clamp3"]

# Per-effector integer columns of ``eff_i``.
IS_PLANE, OFFSET, SIZE, CONE_ROWS = 0, 1, 2, 3
#: se3.LOG_FIRST_ORDER_BELOW and se3.LOG_SYMMETRIC_AXIS_BELOW_COS.
_FIRST_ORDER_BELOW = 1e-6
_SYMMETRIC_AXIS_BELOW_COS = -0.9


@njit(cache=True)
def so3_log_rt(R_t, R, zero_below, out):
    """out = log(R_t Rᵀ)^v: se3.so3_log_unchecked(R_t @ R.T, zero_below), the same rule
    and branches."""
    P = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            P[i, j] = R_t[i, 0] * R[j, 0] + R_t[i, 1] * R[j, 1] + R_t[i, 2] * R[j, 2]
    vx = 0.5 * (P[2, 1] - P[1, 2])
    vy = 0.5 * (P[0, 2] - P[2, 0])
    vz = 0.5 * (P[1, 0] - P[0, 1])
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = max(-1.0, min(1.0, 0.5 * (P[0, 0] + P[1, 1] + P[2, 2] - 1.0)))
    th = math.atan2(s, c)
    if th < zero_below:
        out[0] = out[1] = out[2] = 0.0
        return
    if th < _FIRST_ORDER_BELOW:
        out[0], out[1], out[2] = vx, vy, vz
        return
    if c > _SYMMETRIC_AXIS_BELOW_COS:
        k = th / s
        out[0], out[1], out[2] = k * vx, k * vy, k * vz
        return
    B = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            B[i, j] = 0.5 * (P[i, j] + P[j, i]) - (c if i == j else 0.0)
    i = 0
    if B[1, 1] > B[i, i]:
        i = 1
    if B[2, 2] > B[i, i]:
        i = 2
    den = math.sqrt(max(B[i, i], 1e-300) * (1.0 - c))
    a0, a1, a2 = B[0, i] / den, B[1, i] / den, B[2, i] / den
    nrm = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    a0, a1, a2 = a0 / nrm, a1 / nrm, a2 / nrm
    if a0 * vx + a1 * vy + a2 * vz < 0.0:
        a0, a1, a2 = -a0, -a1, -a2
    out[0], out[1], out[2] = th * a0, th * a1, th * a2


@njit(cache=True)
def clamp3(e, start, max_norm):
    """e[start:start+3] scaled down to norm max_norm if longer (se3.clamp_norm_unchecked)."""
    x, y, z = e[start], e[start + 1], e[start + 2]
    nrm = math.sqrt(x * x + y * y + z * z)
    if nrm > max_norm:
        k = max_norm / nrm
        e[start], e[start + 1], e[start + 2] = x * k, y * k, z * k


@njit(cache=True)
def _begin(d, dtv, A_eq, b_eq, A_in, lb, ub, x_lb, x_ub):
    """QpAssembly.begin: no cost, every row neutral, every variable unbounded."""
    d[:] = 0.0
    dtv[:] = 0.0
    A_eq[:, :] = 0.0
    b_eq[:] = 0.0
    A_in[:, :] = 0.0
    lb[:] = -np.inf
    ub[:] = np.inf
    x_lb[:] = -np.inf
    x_ub[:] = np.inf


@njit(cache=True)
def _dense_rows(M, lsb, lsw, row, J, j0, nrows, nv, err, e0, dt, wvec, w0, wscalar):
    """LeastSquaresStack.Add(J[j0:j0+nrows], err[e0:...] / dt, weight, cols=u): rows
    over the nv velocity columns; the weight per row ``wvec[w0 + i]`` (wvec non-empty)
    or the scalar ``wscalar``."""
    for i in range(nrows):
        r = row + i
        M[r, :] = 0.0
        for j in range(nv):
            M[r, j] = J[j0 + i, j]
        lsb[r] = err[e0 + i] / dt
        lsw[r] = wvec[w0 + i] if wvec.shape[0] > 0 else wscalar
    return row + nrows


@njit(cache=True)
def _diag_target(d, dtv, col, weight, target):
    """LeastSquaresStack.AddDiagonal at one variable with a target; returns ½ w t²'s
    summand w t · t (the caller halves the sum)."""
    d[col] += weight
    wt = weight * target
    dtv[col] += wt
    return wt * target


@njit(cache=True)
def _pose_err(R_t, p_t, R, p, zero_below, err):
    """se3.pose_error_unchecked: [log(R_t Rᵀ); p_t - p]."""
    so3_log_rt(R_t, R, zero_below, err[:3])
    for i in range(3):
        err[3 + i] = p_t[i] - p[i]


@njit(cache=True)
def _fixed_rows(A_eq, b_eq, row, eff_i, enabled, contact_target, J_W, R_E, p_E, nv, dt,
                zero_below):
    """FixedContacts (9h)/(11g): each enabled contact's fixed rows; returns the next row."""
    err = np.empty(6)
    R_t = np.empty((3, 3))
    for k in range(eff_i.shape[0]):
        if not enabled[k]:
            continue
        for i in range(3):
            for j in range(3):
                R_t[i, j] = contact_target[k, 3 * i + j]
        _pose_err(R_t, contact_target[k, 9:], R_E[k], p_E[k], zero_below, err)
        f0 = 0 if eff_i[k, IS_PLANE] else 3
        for i in range(f0, 6):
            for j in range(nv):
                A_eq[row, j] = J_W[k, i, j]
            b_eq[row] = err[i] / dt
            row += 1
    return row


@njit(cache=True)
def _wrench_bounds(x_lb, x_ub, eff_i, enabled, nv, rate, use_rate):
    """WrenchRateBounds: a disabled contact's w fixed at zero, an enabled one's within
    the rate limit (if ``use_rate``)."""
    for k in range(eff_i.shape[0]):
        o, sz = eff_i[k, OFFSET], eff_i[k, SIZE]
        for i in range(sz):
            col = nv + o + i
            if not enabled[k]:
                x_lb[col] = 0.0
                x_ub[col] = 0.0
            elif use_rate:
                x_lb[col] = -rate[o + i]
                x_ub[col] = rate[o + i]


# ------------------------------------------------------------------ QP (9), Retargeting
@njit(cache=True)
def _rt_costs(M, lsb, lsw, d, dtv, vJ, A_G, J_W, R_E, p_E, A, b, theta, posture_target,
              targets, enabled, disabling, pushing, lam, push_target, eff_i, eff_f,
              w_tau, par):
    """The costs of QP (9) in the terms' order; returns (rows, c of the diagonal terms)."""
    nv = A_G.shape[1]
    dt = par[0]
    empty = np.empty(0)
    c2 = 0.0
    row = 0
    # MomentumRegularization (9f)
    for i in range(6):
        M[row, :] = 0.0
        for j in range(nv):
            M[row, j] = A_G[i, j]
        lsb[row] = 0.0
        lsw[row] = par[1]
        row += 1
    # JointRateRegularization (9f)
    for i in range(vJ.shape[0]):
        d[vJ[i]] += par[2]
    # PostureTask (9c)
    for i in range(vJ.shape[0]):
        e = min(max(posture_target[i] - theta[i], -par[4]), par[4])
        c2 += _diag_target(d, dtv, vJ[i], par[3], e / dt)
    # EffectorPoseTask (9b)
    err = np.empty(6)
    for k in range(eff_i.shape[0]):
        if not enabled[k]:
            _pose_err(targets[k, :3, :3], targets[k, :3, 3], R_E[k], p_E[k], par[8], err)
            clamp3(err, 0, par[5])
            clamp3(err, 3, par[6])
            row = _dense_rows(M, lsb, lsw, row, J_W[k], 0, 6, nv, err, 0, dt,
                              eff_f[k, 0:6], 0, 0.0)
        elif not eff_i[k, IS_PLANE]:
            so3_log_rt(targets[k, :3, :3], R_E[k], par[8], err[:3])
            clamp3(err, 0, par[5])
            row = _dense_rows(M, lsb, lsw, row, J_W[k], 0, 3, nv, err, 0, dt, empty, 0,
                              par[7])
    # JointTorqueTask (9d)
    for i in range(vJ.shape[0]):
        M[row, :] = A[vJ[i], :]
        lsb[row] = -b[vJ[i]] / dt
        lsw[row] = w_tau[i]
        row += 1
    # WrenchTask (9e)
    for k in range(eff_i.shape[0]):
        o, sz = eff_i[k, OFFSET], eff_i[k, SIZE]
        for i in range(sz):
            col = nv + o + i
            if not enabled[k]:
                d[col] += 1.0
                continue
            if disabling[k]:
                wk = par[9] * eff_f[k, 6 + i]
            elif pushing[k]:
                wk = par[10]
            else:
                wk = eff_f[k, 12] * eff_f[k, 6 + i]
            target = push_target[o + i] if pushing[k] else 0.0
            c2 += _diag_target(d, dtv, col, wk, (target - lam[o + i]) / dt)
    return row, 0.5 * c2


@njit(cache=True)
def _rt_bounds(x_lb, x_ub, vJ, theta, theta_min, theta_max, u_max, rate_limit, enabled,
               disabling, f_min, lam, w, eff_i, eff_f, switch_accel, nv, dt):
    """JointStepBounds (9l)/(9i), WrenchRateBounds (9m), SwitchingRateBounds."""
    for i in range(vJ.shape[0]):
        lo = max(-u_max[i], (theta_min[i] - theta[i]) / dt)
        hi = min(u_max[i], (theta_max[i] - theta[i]) / dt)
        x_lb[vJ[i]] = min(lo, hi)
        x_ub[vJ[i]] = hi
    _wrench_bounds(x_lb, x_ub, eff_i, enabled, nv, rate_limit, True)
    for k in range(eff_i.shape[0]):
        if not enabled[k]:
            continue
        o, sz = eff_i[k, OFFSET], eff_i[k, SIZE]
        for j in range(o, o + sz):
            a = switch_accel[j]
            if a <= 0:
                continue
            col = nv + j
            if disabling[k]:
                brake = math.sqrt(2.0 * a * abs(lam[j]))
                if lam[j] >= 0.0:
                    x_lb[col] = min(0.0, max(max(x_lb[col], w[j] - a * dt), -brake))
                else:
                    x_ub[col] = max(0.0, min(min(x_ub[col], w[j] + a * dt), brake))
            elif f_min[k] < eff_f[k, 13]:
                x_ub[col] = max(0.0, min(x_ub[col], w[j] + a * dt))
                if j != o + sz - 1:   # (the normal only grows)
                    x_lb[col] = min(0.0, max(x_lb[col], w[j] - a * dt))


@njit(cache=True)
def _rt_inequalities(A_in, lb, ub, vJ, A, b, tau_max, enabled, f_min, lam, eff_i,
                     cone_C, cone_c, dt_C, nv, dt):
    """JointTorqueLimits (9j) then ContactStability (9k); returns the next row."""
    row = 0
    for i in range(vJ.shape[0]):
        A_in[row, :] = A[vJ[i], :]
        lb[row] = (-tau_max[i] - b[vJ[i]]) / dt
        ub[row] = (tau_max[i] - b[vJ[i]]) / dt
        row += 1
    for k in range(eff_i.shape[0]):
        if not enabled[k]:
            continue
        o, sz = eff_i[k, OFFSET], eff_i[k, SIZE]
        for r in range(eff_i[k, CONE_ROWS]):
            acc = 0.0
            for j in range(sz):
                A_in[row, nv + o + j] = dt_C[k, r, j]
                acc += cone_C[k, r, j] * lam[o + j]
            c = -f_min[k] if r == 0 else cone_c[k, r]
            lb[row] = -(acc + c)
            row += 1
    return row


@njit(cache=True)
def retargeting_qp(M, lsb, lsw, d, dtv, A_eq, b_eq, A_in, lb, ub, x_lb, x_ub,
                   vJ, A_G, J_W, R_E, p_E, A, b, theta, posture_target, targets,
                   enabled, disabling, pushing, f_min, lam, w, push_target, contact_target,
                   eff_i, eff_f, cone_C, cone_c, dt_C, w_tau, u_max, theta_min, theta_max,
                   rate_limit, tau_max, switch_accel, par):
    """QP (9) of one tick, in place (the terms of SeikoRetargetingCore._make_terms).

    Returns (cost rows, c of the diagonal cost terms, equality rows, inequality rows).
    """
    nv, dt = A_G.shape[1], par[0]
    _begin(d, dtv, A_eq, b_eq, A_in, lb, ub, x_lb, x_ub)
    rows, c_diag = _rt_costs(M, lsb, lsw, d, dtv, vJ, A_G, J_W, R_E, p_E, A, b, theta,
                             posture_target, targets, enabled, disabling, pushing, lam,
                             push_target, eff_i, eff_f, w_tau, par)
    # BaseEquilibrium (9g), FixedContacts (9h)
    for i in range(6):
        A_eq[i, :] = A[i, :]
        b_eq[i] = -b[i] / dt
    eq_rows = _fixed_rows(A_eq, b_eq, 6, eff_i, enabled, contact_target, J_W, R_E, p_E,
                          nv, dt, par[8])
    _rt_bounds(x_lb, x_ub, vJ, theta, theta_min, theta_max, u_max, rate_limit, enabled,
               disabling, f_min, lam, w, eff_i, eff_f, switch_accel, nv, dt)
    in_rows = _rt_inequalities(A_in, lb, ub, vJ, A, b, tau_max, enabled, f_min, lam,
                               eff_i, cone_C, cone_c, dt_C, nv, dt)
    return rows, c_diag, eq_rows, in_rows


# ------------------------------------------------------------------ QP (11), Controller
@njit(cache=True)
def _ctrl_costs(M, lsb, lsw, d, dtv, vJ, T, t, J_W, R_E, p_E, R_d, p_d, effort, o,
                K_inv, enabled, eff_i, effort_weights, foot_pose_weights, par):
    """The costs of QP (11) in the terms' order; returns (rows, c of the diagonal terms)."""
    nv, nx = J_W.shape[2], T.shape[1]
    dt = par[0]
    empty = np.empty(0)
    c2 = 0.0
    # BaseRegularization
    for i in range(6):
        d[i] += par[1]
    # EffortTracking (11b)
    for k in range(eff_i.shape[0]):
        o_k, sz = eff_i[k, OFFSET], eff_i[k, SIZE]
        for i in range(sz):
            col = nv + o_k + i
            if enabled[k]:
                c2 += _diag_target(d, dtv, col, effort_weights[o_k + i], effort[o_k + i])
            else:
                d[col] += 1.0
    n = vJ.shape[0]
    row = 0
    # CommandRate (11e): O = K^-1 T_J, o0 = K^-1 t_J / dt
    for i in range(n):
        for j in range(nx):
            M[row, j] = K_inv[i] * T[vJ[i], j]
        lsb[row] = -(K_inv[i] * t[vJ[i]] / dt)
        lsw[row] = par[2]
        row += 1
    # CommandOffset (11d)
    for i in range(n):
        for j in range(nx):
            M[row, j] = dt * (K_inv[i] * T[vJ[i], j])
        lsb[row] = -(o[i] + dt * (K_inv[i] * t[vJ[i]] / dt))
        lsw[row] = par[3]
        row += 1
    # FreeEffectorTracking (11c)
    err = np.empty(6)
    for k in range(eff_i.shape[0]):
        if not enabled[k]:
            _pose_err(R_d[k], p_d[k], R_E[k], p_E[k], par[6], err)
            if eff_i[k, IS_PLANE]:
                row = _dense_rows(M, lsb, lsw, row, J_W[k], 0, 6, nv, err, 0, dt,
                                  foot_pose_weights, 0, 0.0)
            else:
                row = _dense_rows(M, lsb, lsw, row, J_W[k], 3, 3, nv, err, 3, dt, empty,
                                  0, par[4])
        elif not eff_i[k, IS_PLANE]:
            so3_log_rt(R_d[k], R_E[k], par[6], err[:3])
            row = _dense_rows(M, lsb, lsw, row, J_W[k], 0, 3, nv, err, 0, dt, empty, 0,
                              par[5])
    return row, 0.5 * c2


@njit(cache=True)
def _ctrl_inequalities(A_in, lb, ub, vJ, T, t, theta_cmd, theta_flex, o, tau_max, K,
                       K_inv, theta_min, theta_max, par, torque_limits):
    """CommandLimits (11h), then FlexTorqueLimits (11i) if ``torque_limits``."""
    dt, offset_max = par[0], par[7]
    n, nx = vJ.shape[0], T.shape[1]
    for i in range(n):
        for j in range(nx):
            A_in[i, j] = dt * (K_inv[i] * T[vJ[i], j])
        base = dt * (K_inv[i] * t[vJ[i]] / dt)
        lo = max(theta_min[i] - theta_cmd[i], -offset_max - o[i]) - base
        hi = min(theta_max[i] - theta_cmd[i], offset_max - o[i]) - base
        lb[i] = min(lo, hi)
        ub[i] = hi
    if not torque_limits:
        return n
    for i in range(n):
        r = n + i
        for j in range(nx):
            A_in[r, j] = dt * (T[vJ[i], j] - (K[i] if j == vJ[i] else 0.0))
        off = K[i] * (theta_cmd[i] - theta_flex[i]) + t[vJ[i]]
        lo = -tau_max[i] - off
        hi = tau_max[i] - off
        lb[r] = min(lo, hi)
        ub[r] = hi
    return 2 * n


@njit(cache=True)
def controller_qp(M, lsb, lsw, d, dtv, A_eq, b_eq, A_in, lb, ub, x_lb, x_ub,
                  vJ, T, t, J_W, R_E, p_E, R_d, p_d, effort, theta_cmd, theta_flex, o,
                  tau_max, enabled, contact_target, eff_i, effort_weights,
                  foot_pose_weights, K, K_inv, theta_min, theta_max, par, torque_limits):
    """QP (11) of one tick, in place (the terms of SeikoControllerCore._make_terms).

    Returns (cost rows, c of the diagonal cost terms, equality rows, inequality rows).
    """
    nv, dt = J_W.shape[2], par[0]
    _begin(d, dtv, A_eq, b_eq, A_in, lb, ub, x_lb, x_ub)
    rows, c_diag = _ctrl_costs(M, lsb, lsw, d, dtv, vJ, T, t, J_W, R_E, p_E, R_d, p_d,
                               effort, o, K_inv, enabled, eff_i, effort_weights,
                               foot_pose_weights, par)
    # BaseEquilibrium (11f), FixedContacts (11g)
    for i in range(6):
        A_eq[i, :] = T[i, :]
        b_eq[i] = -t[i] / dt
    eq_rows = _fixed_rows(A_eq, b_eq, 6, eff_i, enabled, contact_target, J_W, R_E, p_E,
                          nv, dt, par[6])
    # WrenchRateBounds(None): only the disabled contacts' w fixed at zero
    _wrench_bounds(x_lb, x_ub, eff_i, enabled, nv, x_lb, False)
    in_rows = _ctrl_inequalities(A_in, lb, ub, vJ, T, t, theta_cmd, theta_flex, o, tau_max,
                                 K, K_inv, theta_min, theta_max, par, torque_limits)
    return rows, c_diag, eq_rows, in_rows
