"""Compiled (numba) kernels of the 500 Hz hot paths (pure math, no pydrake).

Why compiled: after the closed-form derivative and daqp, what is left of a SEIKO tick in
Python is per-call overhead spread over hundreds of small numpy calls on 3-vectors and
3x3 matrices (~1 us each). The kernels here do the same arithmetic in one call each.
Every kernel has a numpy counterpart that stays the readable definition and its test
reference (tests/test_compiled.py): the kernels must agree with it to rounding.

Compilation: each kernel is compiled on its first call, or loaded from numba's on-disk
cache (``cache=True``): ~10 s once per checkout and numba version, then ~0.3 s per
process. The classes that use a kernel call it once when they are constructed
(:func:`warm_up` for the command chain; WholeBodyModel for the model kernels), so that
this never happens inside a simulation tick. Set ``NUMBA_DISABLE_JIT=1`` to run them as
plain Python (slow; for debugging). ``NUMBA_CACHE_DIR`` moves the cache if the package
directory is read-only (numba otherwise falls back to a user cache directory itself).

3x3 products are written out (numba's ``@`` needs SciPy's BLAS, and for 3x3 the loops
are faster anyway).
"""
import math

import numpy as np
from numba import njit


# --------------------------------------------------------------------------- SO(3)
@njit(cache=True)
def _exp(x, y, z, out):
    """out = exp([w]x), w = (x, y, z) (se3.so3_exp_unchecked, same rule and branches)."""
    th2 = x * x + y * y + z * z
    if th2 < 1e-12:
        a, b = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    bxy, bxz, byz = b * x * y, b * x * z, b * y * z
    out[0, 0] = 1.0 - b * (y * y + z * z)
    out[0, 1] = bxy - a * z
    out[0, 2] = bxz + a * y
    out[1, 0] = bxy + a * z
    out[1, 1] = 1.0 - b * (x * x + z * z)
    out[1, 2] = byz - a * x
    out[2, 0] = bxz - a * y
    out[2, 1] = byz + a * x
    out[2, 2] = 1.0 - b * (x * x + y * y)


@njit(cache=True)
def _log(R, out):
    """out = log(R)^v, angle in [0, pi] (se3.so3_log_unchecked with zero_below=0, same
    rule and branches)."""
    vx = 0.5 * (R[2, 1] - R[1, 2])
    vy = 0.5 * (R[0, 2] - R[2, 0])
    vz = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = max(-1.0, min(1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    th = math.atan2(s, c)
    if th < 1e-6:
        out[0], out[1], out[2] = vx, vy, vz
        return
    if c > -0.9:
        k = th / s
        out[0], out[1], out[2] = k * vx, k * vy, k * vz
        return
    # Near pi: (R + R^T)/2 = cos(th) I + (1 - cos(th)) k k^T.
    B = 0.5 * (R + R.T) - c * np.eye(3)
    i = 0
    for j in range(1, 3):
        if B[j, j] > B[i, i]:
            i = j
    k = B[:, i] / math.sqrt(max(B[i, i], 1e-300) * (1.0 - c))
    k = k / math.sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2])
    if k[0] * vx + k[1] * vy + k[2] * vz < 0.0:
        k = -k
    out[0], out[1], out[2] = th * k[0], th * k[1], th * k[2]


@njit(cache=True)
def _mm(A, B):
    """A B (3x3)."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@njit(cache=True)
def _mmt(A, B):
    """A B^T (3x3)."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2]
    return C


@njit(cache=True)
def _renorm(R):
    """R (3 I - R^T R) / 2, one Newton step of the polar decomposition
    (filters._renormalize)."""
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
    return 1.5 * R - 0.5 * _mm(R, M)


# --------------------------------------------------------------------------- filters
@njit(cache=True)
def bangbang_plan(p0, v0, target, v_max, a_max):
    """Minimum-time plan from (p0, v0) to (target, 0), |v| <= v_max, |a| <= a_max
    (scalar; docs/algorithm.md#command-processing step 4): (s, D, u0, vc, t1, t2, t3, x1).

    Works in "s-oriented" coordinates: s = +-1 is the direction of the cruise phase,
    chosen as the side of the target relative to the immediate-stop point
    p0 + v0|v0|/(2a). This is equivalent to the reference's "retry with the
    acceleration sign flipped if a phase time is negative" (overshoot-and-return).
    Phases: +a (t1) up to vc, cruise at vc (t2, only if vc = v_max), -a (t3) to rest.
    Peak speed of the 2-phase plan v_p = sqrt((v0^2 + v1^2)/2 + a d), v1 = 0.
    Also called from Python through filters._bangbang_plan (floats).
    """
    v0 = min(max(v0, -v_max), v_max)  # section 5: clamp the velocity first
    d = target - p0
    s = 1.0 if d - v0 * abs(v0) / (2.0 * a_max) >= 0.0 else -1.0
    D, u0 = s * d, s * v0
    vc = math.sqrt(max(0.5 * u0 * u0 + a_max * D, 0.0))
    t2 = 0.0
    x3 = vc * vc / (2.0 * a_max)
    x1 = x3 - 0.5 * u0 * u0 / a_max
    if vc > v_max:  # 3 phases
        vc = v_max
        x3 = vc * vc / (2.0 * a_max)
        x1 = x3 - 0.5 * u0 * u0 / a_max
        t2 = max(D - x1 - x3, 0.0) / v_max
    t1 = max((vc - u0) / a_max, 0.0)
    t3 = vc / a_max
    return s, D, u0, vc, t1, t2, t3, x1


@njit(cache=True)
def bangbang_scalar(p0, v0, target, v_max, a_max, dt):
    """(position, velocity) after dt of :func:`bangbang_plan`; re-planning every tick
    from the returned state follows the same optimal trajectory."""
    s, D, u0, vc, t1, t2, t3, x1 = bangbang_plan(p0, v0, target, v_max, a_max)
    T = t1 + t2 + t3
    tau = dt
    if tau >= T - 1e-9 * dt:  # ends within this tick (tolerant to rounding)
        return target, 0.0
    if tau <= t1:  # accelerate
        x, u = u0 * tau + 0.5 * a_max * tau * tau, u0 + a_max * tau
    elif tau <= t1 + t2:  # cruise
        x, u = x1 + vc * (tau - t1), vc
    else:  # decelerate, written from the end: r = time left
        r = T - tau
        x, u = D - 0.5 * a_max * r * r, a_max * r
    return p0 + s * x, s * u


@njit(cache=True)
def _ball(ex, ey, ez, dx, dy, dz, radius):
    """(moves, step, u): the clamp-ball step along delta (filters._ball_step_lists);
    the step may be negative (an anchor outside the ball is pulled back)."""
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    if n <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0
    ux, uy, uz = dx / n, dy / n, dz / n
    b = ux * ex + uy * ey + uz * ez
    disc = b * b - ((ex * ex + ey * ey + ez * ez) - radius * radius)
    if disc < 0.0:
        return False, 0.0, 0.0, 0.0, 0.0
    return True, min(n, -b + math.sqrt(disc)), ux, uy, uz


@njit(cache=True)
def command_at_rest(x, tol):
    """filters.CommandProcessor.at_rest on a 42-entry state."""
    for i in range(27, 30):
        if x[i] != 0.0:
            return False
    for i in range(39, 42):
        if x[i] != 0.0:
            return False
    for i in range(12):
        if not abs(x[12 + i] - x[i]) <= tol:   # (NaN: not at rest)
            return False
    for i in range(3):
        if not abs(x[24 + i] - x[12 + i]) <= tol:
            return False
    for i in range(9):
        if not abs(x[30 + i] - x[15 + i]) <= tol:
            return False
    return True


@njit(cache=True)
def command_step(x, X_d, nu, dt, alpha, r_pos, r_rot, v_max, a_max, w_max, dw_max,
                 rest_tol):
    """One tick of the section-5 command chain (filters.CommandProcessor.step_reference):
    anchor in the clamp ball about X_d -> low-pass -> bang-bang. Returns (new state
    (42,), X_target (4, 4)). Layout of x: see filters.CommandState."""
    X = np.eye(4)
    moving = False
    for i in range(6):
        if nu[i] != 0.0:
            moving = True
    if not moving and command_at_rest(x, rest_tol):
        # Settled and no command: the state stays (see CommandProcessor.step).
        X[:3, :3] = _renorm(x[30:39].copy().reshape(3, 3))
        X[0, 3], X[1, 3], X[2, 3] = x[24], x[25], x[26]
        return x.copy(), X
    new = np.empty(42)
    R_d = np.ascontiguousarray(X_d[:3, :3])
    aR = _renorm(x[3:12].copy().reshape(3, 3))
    lR = _renorm(x[15:24].copy().reshape(3, 3))
    bR = _renorm(x[30:39].copy().reshape(3, 3))
    E = np.empty((3, 3))
    e = np.empty(3)
    # step 2: anchor position and rotation in their clamp balls
    ok, step, ux, uy, uz = _ball(x[0] - X_d[0, 3], x[1] - X_d[1, 3], x[2] - X_d[2, 3],
                                 dt * nu[3], dt * nu[4], dt * nu[5], r_pos)
    if ok:
        new[0] = x[0] + step * ux
        new[1] = x[1] + step * uy
        new[2] = x[2] + step * uz
    else:
        new[0:3] = x[0:3]
    _log(_mmt(aR, R_d), e)
    ok, step, ux, uy, uz = _ball(e[0], e[1], e[2], dt * nu[0], dt * nu[1], dt * nu[2],
                                 r_rot)
    if ok:
        _exp(step * ux, step * uy, step * uz, E)
        R_new = _mm(E, aR)
        if math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) <= r_rot:
            # started inside: never leave the ball (exp(a)exp(e) != exp(a + e))
            _log(_mmt(R_new, R_d), e)
            n_new = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            if n_new > r_rot:
                f = r_rot / n_new
                _exp(e[0] * f, e[1] * f, e[2] * f, E)
                R_new = _mm(E, R_d)
        aR = R_new
    new[3:12] = aR.ravel()
    # step 4: low-pass (position; rotation by slerp with fraction 1 - alpha)
    for i in range(3):
        new[12 + i] = alpha * x[12 + i] + (1.0 - alpha) * new[i]
    _log(_mmt(aR, lR), e)
    f = 1.0 - alpha
    _exp(f * e[0], f * e[1], f * e[2], E)
    lR = _mm(E, lR)
    new[15:24] = lR.ravel()
    # step 5: bang-bang (position; rotation on the log components from 0)
    for i in range(3):
        new[24 + i], new[27 + i] = bangbang_scalar(x[24 + i], x[27 + i], new[12 + i],
                                                   v_max, a_max, dt)
    _log(_mmt(lR, bR), e)
    d = np.empty(3)
    for i in range(3):
        d[i], new[39 + i] = bangbang_scalar(0.0, x[39 + i], e[i], w_max, dw_max, dt)
    _exp(d[0], d[1], d[2], E)
    bR = _mm(E, bR)
    new[30:39] = bR.ravel()
    X[:3, :3] = bR
    X[0, 3], X[1, 3], X[2, 3] = new[24], new[25], new[26]
    return new, X


@njit(cache=True, inline="always")
def _cross3(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


# ---------------------------------------------------------------- whole-body model
@njit(cache=True)
def post_fk(X, Y_ext, eff_root, mem, m_r):
    """WholeBodyModel.set_configuration after the body poses X (nb, 3, 4): R, p, com,
    R_E, p_E, A, B and the subtree first moments mc_sub. Y_ext: per body its axis, joint
    origin and CoM columns, then per effector [R_RE | p_RE] (WholeBodyModel._Y_ext)."""
    nb = X.shape[0]
    nv = mem.shape[0]
    R = np.empty((nb, 3, 3))
    p = np.empty((nb, 3))
    for r in range(nb):
        for i in range(3):
            p[r, i] = X[r, i, 3]
            for j in range(3):
                R[r, i, j] = X[r, i, j]
    A = np.zeros((nv, 3))
    B = np.zeros((nv, 3))
    com = np.empty((nb, 3))
    for i in range(3):
        A[i, i] = 1.0
        B[3 + i, i] = 1.0
    # base w-DOFs: b = p_WB x e_i
    p0, p1, p2 = p[0, 0], p[0, 1], p[0, 2]
    B[0, 1] = p2
    B[0, 2] = -p1
    B[1, 0] = -p2
    B[1, 2] = p0
    B[2, 0] = p1
    B[2, 1] = -p0
    for r in range(nb):
        # R @ Y columns 0 (axis), 1 (joint origin), 2 (CoM); scalars, no temporaries
        R00, R01, R02 = R[r, 0, 0], R[r, 0, 1], R[r, 0, 2]
        R10, R11, R12 = R[r, 1, 0], R[r, 1, 1], R[r, 1, 2]
        R20, R21, R22 = R[r, 2, 0], R[r, 2, 1], R[r, 2, 2]
        y0, y1, y2 = Y_ext[r, 0, 2], Y_ext[r, 1, 2], Y_ext[r, 2, 2]
        com[r, 0] = p[r, 0] + (R00 * y0 + R01 * y1 + R02 * y2)
        com[r, 1] = p[r, 1] + (R10 * y0 + R11 * y1 + R12 * y2)
        com[r, 2] = p[r, 2] + (R20 * y0 + R21 * y1 + R22 * y2)
        if r >= 1:
            y0, y1, y2 = Y_ext[r, 0, 0], Y_ext[r, 1, 0], Y_ext[r, 2, 0]
            ax0 = R00 * y0 + R01 * y1 + R02 * y2
            ax1 = R10 * y0 + R11 * y1 + R12 * y2
            ax2 = R20 * y0 + R21 * y1 + R22 * y2
            y0, y1, y2 = Y_ext[r, 0, 1], Y_ext[r, 1, 1], Y_ext[r, 2, 1]
            o0 = p[r, 0] + (R00 * y0 + R01 * y1 + R02 * y2)
            o1 = p[r, 1] + (R10 * y0 + R11 * y1 + R12 * y2)
            o2 = p[r, 2] + (R20 * y0 + R21 * y1 + R22 * y2)
            k = r + 5
            A[k, 0] = ax0
            A[k, 1] = ax1
            A[k, 2] = ax2
            c0, c1, c2 = _cross3(o0, o1, o2, ax0, ax1, ax2)
            B[k, 0] = c0
            B[k, 1] = c1
            B[k, 2] = c2
    R_E, p_E = effector_poses(X, Y_ext[nb:], eff_root)
    mc_sub = np.zeros((nv, 3))
    for k in range(nv):
        for r in range(nb):
            w = mem[k, r] * m_r[r]
            if w != 0.0:
                mc_sub[k, 0] += w * com[r, 0]
                mc_sub[k, 1] += w * com[r, 1]
                mc_sub[k, 2] += w * com[r, 2]
    return R, p, com, R_E, p_E, A, B, mc_sub


@njit(cache=True)
def gravity(A, B, mc, gv, m_sub):
    """WholeBodyModel.gravity_vector: g_k = -S_k . W_k (paper sign)."""
    nv = A.shape[0]
    g = np.empty(nv)
    for k in range(nv):
        n0, n1, n2 = _cross3(mc[k, 0], mc[k, 1], mc[k, 2], gv[0], gv[1], gv[2])
        g[k] = -((A[k, 0] * n0 + A[k, 1] * n1 + A[k, 2] * n2)
                 + (B[k, 0] * gv[0] + B[k, 1] * gv[1] + B[k, 2] * gv[2]) * m_sub[k])
    return g


@njit(cache=True)
def frame_jac(A, B, p_E, eff_mem_T):
    """WholeBodyModel._frame_jacobians: J (ne, 6, nv); eff_mem_T (ne, nv) is 1 where the
    effector moves with the DOF."""
    ne = p_E.shape[0]
    nv = A.shape[0]
    J = np.empty((ne, 6, nv))
    for e in range(ne):
        px, py, pz = p_E[e, 0], p_E[e, 1], p_E[e, 2]
        for k in range(nv):
            w = eff_mem_T[e, k]
            a0, a1, a2 = A[k, 0], A[k, 1], A[k, 2]
            c0, c1, c2 = _cross3(px, py, pz, a0, a1, a2)
            J[e, 0, k] = a0 * w
            J[e, 1, k] = a1 * w
            J[e, 2, k] = a2 * w
            J[e, 3, k] = (B[k, 0] - c0) * w
            J[e, 4, k] = (B[k, 1] - c1) * w
            J[e, 5, k] = (B[k, 2] - c2) * w
    return J


@njit(cache=True)
def contact_jac(JW, R_E, R_WC, is_plane, contact_rows):
    """WholeBodyModel._contact_jacobians: rows [R_C^T J_ang; R_C^T J_lin] of each effector
    (R_C = R_WE for a plane contact, the fixed R_WC for a point), picked by
    contact_rows."""
    nv = JW.shape[2]
    m = contact_rows.shape[0]
    JC = np.empty((m, nv))
    for o in range(m):
        rw = contact_rows[o]
        e = rw // 6
        blk = (rw % 6) // 3
        i = rw % 3
        if is_plane[e]:
            Rc = R_E
        else:
            Rc = R_WC
        r0 = Rc[e, 0, i]
        r1 = Rc[e, 1, i]
        r2 = Rc[e, 2, i]
        b = 3 * blk
        for k in range(nv):
            JC[o, k] = r0 * JW[e, b, k] + r1 * JW[e, b + 1, k] + r2 * JW[e, b + 2, k]
    return JC


@njit(cache=True)
def cmm(R, com, m_r, I_r, mem, A, B, mc, m_sub, total_mass):
    """WholeBodyModel.centroidal_momentum_matrix: A_G (6, nv), rows [angular; linear]."""
    nb = R.shape[0]
    nv = A.shape[0]
    J_O = np.empty((nb, 3, 3))
    for r in range(nb):
        # T = R I_r, then T R^T
        T = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                s = 0.0
                for l in range(3):
                    s += R[r, i, l] * I_r[r, l, j]
                T[i, j] = s
        c0, c1, c2 = com[r, 0], com[r, 1], com[r, 2]
        tr = c0 * c0 + c1 * c1 + c2 * c2
        m = m_r[r]
        for i in range(3):
            for j in range(3):
                s = 0.0
                for l in range(3):
                    s += T[i, l] * R[r, j, l]
                cij = com[r, i] * com[r, j]
                d = tr - cij if i == j else -cij
                J_O[r, i, j] = s + m * d
    out = np.empty((6, nv))
    pG0 = mc[3, 0] / total_mass
    pG1 = mc[3, 1] / total_mass
    pG2 = mc[3, 2] / total_mass
    Js = np.empty((3, 3))
    for k in range(nv):
        for i in range(3):
            for j in range(3):
                Js[i, j] = 0.0
        for r in range(nb):
            w = mem[k, r]
            if w != 0.0:
                for i in range(3):
                    for j in range(3):
                        Js[i, j] += w * J_O[r, i, j]
        a0, a1, a2 = A[k, 0], A[k, 1], A[k, 2]
        b0, b1, b2 = B[k, 0], B[k, 1], B[k, 2]
        m0, m1, m2 = mc[k, 0], mc[k, 1], mc[k, 2]
        ms = m_sub[k]
        x0, x1, x2 = _cross3(a0, a1, a2, m0, m1, m2)
        L0 = ms * b0 + x0
        L1 = ms * b1 + x1
        L2 = ms * b2 + x2
        y0, y1, y2 = _cross3(m0, m1, m2, b0, b1, b2)
        H0 = Js[0, 0] * a0 + Js[0, 1] * a1 + Js[0, 2] * a2 + y0
        H1 = Js[1, 0] * a0 + Js[1, 1] * a1 + Js[1, 2] * a2 + y1
        H2 = Js[2, 0] * a0 + Js[2, 1] * a1 + Js[2, 2] * a2 + y2
        z0, z1, z2 = _cross3(pG0, pG1, pG2, L0, L1, L2)
        out[0, k] = H0 - z0
        out[1, k] = H1 - z1
        out[2, k] = H2 - z2
        out[3, k] = L0
        out[4, k] = L1
        out[5, k] = L2
    return out


@njit(cache=True)
def derivative(A, B, gv, mc, F_grav, p_E, R_E, lam,
               point_map, point_eff, point_mem,
               plane_eff, plane_idx, plane_mem, anc, strict):
    """WholeBodyModel._derivative: D = d/dv [g - J^T lambda] (nv, nv), closed form (the
    derivation is in WholeBodyModel.equilibrium_derivative); anc / strict are the
    boolean "j at or below k" / "j strictly above k" DOF masks."""
    nv = A.shape[0]
    F = F_grav.copy()
    Ma = np.empty((nv, 3))
    trM = np.empty(nv)
    for k in range(nv):
        ag = A[k, 0] * gv[0] + A[k, 1] * gv[1] + A[k, 2] * gv[2]
        for i in range(3):
            Ma[k, i] = mc[k, i] * ag
        trM[k] = mc[k, 0] * gv[0] + mc[k, 1] * gv[1] + mc[k, 2] * gv[2]
    # point contacts: world-fixed forces at p_H
    kp = point_eff.shape[0]
    if kp > 0:
        mlam = lam.shape[0]
        f_W = np.zeros((kp, 3))
        for h in range(kp):
            for i in range(3):
                s = 0.0
                row = 3 * h + i
                for c in range(mlam):
                    s += point_map[row, c] * lam[c]
                f_W[h, i] = s
        for h in range(kp):
            e = point_eff[h]
            ph0, ph1, ph2 = p_E[e, 0], p_E[e, 1], p_E[e, 2]
            f0, f1, f2 = f_W[h, 0], f_W[h, 1], f_W[h, 2]
            pf = ph0 * f0 + ph1 * f1 + ph2 * f2
            for k in range(nv):
                w = point_mem[k, h]
                if w != 0.0:
                    F[k, 0] += w * f0
                    F[k, 1] += w * f1
                    F[k, 2] += w * f2
                    af = (A[k, 0] * f0 + A[k, 1] * f1 + A[k, 2] * f2) * w
                    Ma[k, 0] += af * ph0
                    Ma[k, 1] += af * ph1
                    Ma[k, 2] += af * ph2
                    trM[k] += w * pf
    P = np.empty((nv, 3))
    X = np.empty((nv, 3))   # SD = A X^T + B Y^T
    Y = np.zeros((nv, 3))
    for k in range(nv):
        c0, c1, c2 = _cross3(B[k, 0], B[k, 1], B[k, 2], F[k, 0], F[k, 1], F[k, 2])
        P[k, 0] = Ma[k, 0] - trM[k] * A[k, 0] + c0
        P[k, 1] = Ma[k, 1] - trM[k] * A[k, 1] + c1
        P[k, 2] = Ma[k, 2] - trM[k] * A[k, 2] + c2
        X[k, 0] = P[k, 0]
        X[k, 1] = P[k, 1]
        X[k, 2] = P[k, 2]
    kq = plane_eff.shape[0]
    if kq > 0:
        n_W = np.empty((kq, 3))
        f_W2 = np.empty((kq, 3))
        for h in range(kq):
            e = plane_eff[h]
            for i in range(3):
                st = 0.0
                sf = 0.0
                for l in range(3):
                    st += R_E[e, i, l] * lam[plane_idx[h, l, 0]]
                    sf += R_E[e, i, l] * lam[plane_idx[h, l, 1]]
                n_W[h, i] = st
                f_W2[h, i] = sf
            c0, c1, c2 = _cross3(p_E[e, 0], p_E[e, 1], p_E[e, 2],
                                 f_W2[h, 0], f_W2[h, 1], f_W2[h, 2])
            n_W[h, 0] += c0
            n_W[h, 1] += c1
            n_W[h, 2] += c2
        for k in range(nv):
            nb0 = 0.0
            nb1 = 0.0
            nb2 = 0.0
            fb0 = 0.0
            fb1 = 0.0
            fb2 = 0.0
            for h in range(kq):
                w = plane_mem[k, h]
                if w != 0.0:
                    nb0 += w * n_W[h, 0]
                    nb1 += w * n_W[h, 1]
                    nb2 += w * n_W[h, 2]
                    fb0 += w * f_W2[h, 0]
                    fb1 += w * f_W2[h, 1]
                    fb2 += w * f_W2[h, 2]
            a0, a1, a2 = A[k, 0], A[k, 1], A[k, 2]
            b0, b1, b2 = B[k, 0], B[k, 1], B[k, 2]
            u0, u1, u2 = _cross3(a0, a1, a2, nb0, nb1, nb2)
            v0, v1, v2 = _cross3(b0, b1, b2, fb0, fb1, fb2)
            y0, y1, y2 = _cross3(a0, a1, a2, fb0, fb1, fb2)
            X[k, 0] += u0 + v0
            X[k, 1] += u1 + v1
            X[k, 2] += u2 + v2
            Y[k, 0] = y0
            Y[k, 1] = y1
            Y[k, 2] = y2
    D = np.zeros((nv, nv))
    for k in range(nv):
        a0, a1, a2 = A[k, 0], A[k, 1], A[k, 2]
        b0, b1, b2 = B[k, 0], B[k, 1], B[k, 2]
        q0, q1, q2 = P[k, 0], P[k, 1], P[k, 2]
        for j in range(nv):
            if anc[k, j]:
                D[k, j] = -(a0 * X[j, 0] + a1 * X[j, 1] + a2 * X[j, 2]
                            + b0 * Y[j, 0] + b1 * Y[j, 1] + b2 * Y[j, 2])
            elif strict[k, j]:
                D[k, j] = -(q0 * A[j, 0] + q1 * A[j, 1] + q2 * A[j, 2])
    return D


@njit(cache=True)
def forward_kinematics(q, q_joint, parent, T, U, axis):
    """X_WB (nb, 3, 4) of the mobilized bodies (WholeBodyModel._mob_bodies), the values
    of Drake's EvalBodyPoseInWorld to rounding, without its per-body Python calls.

    Body 0: the quaternion floating base, q[0:4] = (w, x, y, z) unit, q[4:7] = p_WB.
    Body r >= 1: child of a revolute joint (angle q[q_joint[r]], unit axis[r] in its
    frames F and M), X_WC = X_WP T_r R_FM(angle) U_r with the constant T_r = X_PF (the
    parent's composite frame to F) and U_r = X_MC; parent[r] < r.
    """
    nb = parent.shape[0]
    X = np.empty((nb, 3, 4))
    w, x, y, z = q[0], q[1], q[2], q[3]
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    X[0, 0, 0] = 1.0 - (tyy + tzz)
    X[0, 0, 1] = txy - twz
    X[0, 0, 2] = txz + twy
    X[0, 1, 0] = txy + twz
    X[0, 1, 1] = 1.0 - (txx + tzz)
    X[0, 1, 2] = tyz - twx
    X[0, 2, 0] = txz - twy
    X[0, 2, 1] = tyz + twx
    X[0, 2, 2] = 1.0 - (txx + tyy)
    X[0, 0, 3], X[0, 1, 3], X[0, 2, 3] = q[4], q[5], q[6]
    J = np.empty((3, 3))     # R_FM
    M = np.empty((3, 4))     # T_r R_FM U_r (parent composite -> child)
    for r in range(1, nb):
        th = q[q_joint[r]]
        c, s_ = math.cos(th), math.sin(th)
        c1 = 1.0 - c
        ax, ay, az = axis[r, 0], axis[r, 1], axis[r, 2]
        J[0, 0] = c + ax * ax * c1
        J[0, 1] = ax * ay * c1 - az * s_
        J[0, 2] = ax * az * c1 + ay * s_
        J[1, 0] = ay * ax * c1 + az * s_
        J[1, 1] = c + ay * ay * c1
        J[1, 2] = ay * az * c1 - ax * s_
        J[2, 0] = az * ax * c1 - ay * s_
        J[2, 1] = az * ay * c1 + ax * s_
        J[2, 2] = c + az * az * c1
        # K = T_R J;  M = [K U_R, T_p + K U_p]
        for i in range(3):
            k0 = T[r, i, 0] * J[0, 0] + T[r, i, 1] * J[1, 0] + T[r, i, 2] * J[2, 0]
            k1 = T[r, i, 0] * J[0, 1] + T[r, i, 1] * J[1, 1] + T[r, i, 2] * J[2, 1]
            k2 = T[r, i, 0] * J[0, 2] + T[r, i, 1] * J[1, 2] + T[r, i, 2] * J[2, 2]
            for j in range(4):
                M[i, j] = k0 * U[r, 0, j] + k1 * U[r, 1, j] + k2 * U[r, 2, j]
            M[i, 3] += T[r, i, 3]
        P = parent[r]
        for i in range(3):
            for j in range(4):
                X[r, i, j] = (X[P, i, 0] * M[0, j] + X[P, i, 1] * M[1, j]
                              + X[P, i, 2] * M[2, j])
            X[r, i, 3] += X[P, i, 3]
    return X


@njit(cache=True)
def effector_poses(X, Y_eff, eff_root):
    """(R_WE (ne, 3, 3), p_WE (ne, 3)) from the body poses X: X_WE = X_WR [R_RE | p_RE]
    (WholeBodyModel.effector_poses_at)."""
    ne = eff_root.shape[0]
    R_E = np.empty((ne, 3, 3))
    p_E = np.empty((ne, 3))
    for e in range(ne):
        r = eff_root[e]
        for i in range(3):
            for j in range(4):
                v = (X[r, i, 0] * Y_eff[e, 0, j] + X[r, i, 1] * Y_eff[e, 1, j]
                     + X[r, i, 2] * Y_eff[e, 2, j])
                if j < 3:
                    R_E[e, i, j] = v
                else:
                    p_E[e, i] = v + X[r, i, 3]
    return R_E, p_E



# ------------------------------------------------------- packed (one returned array)
# numba boxes every array a kernel returns into a new Python object (~2-3 us each:
# post_fk's 8 arrays cost ~20 us of a ~25 us call, measured); these variants run the
# same kernel and return ONE flat array, which WholeBodyModel slices into views
# (bit-identical values: the same arithmetic, copied).
@njit(cache=True)
def _pack(out, k, a):
    f = a.ravel()
    for i in range(f.size):
        out[k + i] = f[i]
    return k + f.size


@njit(cache=True)
def post_fk_packed(X, Y_ext, eff_root, mem, m_r):
    """:func:`post_fk` as one flat array: [R, p, com, R_E, p_E, A, B, mc_sub], each
    C-order (WholeBodyModel.set_configuration unpacks it)."""
    R, p, com, R_E, p_E, A, B, mc_sub = post_fk(X, Y_ext, eff_root, mem, m_r)
    out = np.empty(R.size + p.size + com.size + R_E.size + p_E.size + A.size + B.size
                   + mc_sub.size)
    k = _pack(out, 0, R)
    k = _pack(out, k, p)
    k = _pack(out, k, com)
    k = _pack(out, k, R_E)
    k = _pack(out, k, p_E)
    k = _pack(out, k, A)
    k = _pack(out, k, B)
    _pack(out, k, mc_sub)
    return out


@njit(cache=True)
def effector_poses_packed(X, Y_eff, eff_root):
    """:func:`effector_poses` as one flat array [R_WE (ne*9), p_WE (ne*3)]."""
    R_E, p_E = effector_poses(X, Y_eff, eff_root)
    out = np.empty(R_E.size + p_E.size)
    _pack(out, _pack(out, 0, R_E), p_E)
    return out


def unpack(flat: np.ndarray, shapes) -> list:
    """Views of ``flat`` with the given shapes, in order (the packed kernels' layout)."""
    out, k = [], 0
    for shape in shapes:
        size = math.prod(shape)
        out.append(flat[k:k + size].reshape(shape))
        k += size
    return out


_warm = False


def warm_up() -> None:
    """Compiles (or loads from the cache) the command-chain kernels once, on dummy data
    (WholeBodyModel's constructor does the same for the model kernels)."""
    global _warm
    if _warm:
        return
    x = np.zeros(42)
    x[3:12] = x[15:24] = x[30:39] = np.eye(3).ravel()
    command_step(x, np.eye(4), np.ones(6), 0.002, 0.9, 0.03, 0.2, 0.2, 2.0, 1.0, 3.0, 1e-12)
    bangbang_scalar(0.0, 0.0, 1.0, 0.2, 2.0, 0.002)   # the Python-called filters
    bangbang_plan(0.0, 0.0, 1.0, 0.2, 2.0)
    _warm = True


# --------------------------------------------------------------------------- Retargeting
@njit(cache=True)
def base_projection(Jc, g, lam, axes):
    """The Retargeting's base-equilibrium projection (SeikoRetargetingCore.
    _project_base_equilibrium): the minimum-norm change dlam of the enabled wrench rows
    (``axes``) with J_B^T (lam + dlam) = g_B, J_B = Jc[axes, :6], through the 6x6 normal
    equations (Gaussian elimination, partial pivoting). Returns (dlam (m,), the base
    residual g_B - Jc[:, :6]^T (lam + dlam), ok); ok is False (nothing computed) with
    fewer than 6 enabled rows or a singular J_B^T J_B: the caller's least squares."""
    m = Jc.shape[0]
    dlam = np.zeros(m)
    res = np.zeros(6)
    cnt = 0
    for i in range(m):
        if axes[i]:
            cnt += 1
    if cnt < 6:
        return dlam, res, False
    N = np.zeros((6, 7))                       # [J_B^T J_B | r_B]
    for a in range(6):
        r = g[a]
        for i in range(m):
            if axes[i]:
                r -= Jc[i, a] * lam[i]
        N[a, 6] = r
        for b in range(6):
            acc = 0.0
            for i in range(m):
                if axes[i]:
                    acc += Jc[i, a] * Jc[i, b]
            N[a, b] = acc
    for col in range(6):
        piv = col
        for r in range(col + 1, 6):
            if abs(N[r, col]) > abs(N[piv, col]):
                piv = r
        if N[piv, col] == 0.0:
            return dlam, res, False
        if piv != col:
            for j in range(7):
                N[col, j], N[piv, j] = N[piv, j], N[col, j]
        for r in range(col + 1, 6):
            f = N[r, col] / N[col, col]
            for j in range(col, 7):
                N[r, j] -= f * N[col, j]
    y = np.zeros(6)
    for a in range(5, -1, -1):
        acc = N[a, 6]
        for b in range(a + 1, 6):
            acc -= N[a, b] * y[b]
        y[a] = acc / N[a, a]
    for i in range(m):
        if axes[i]:
            acc = 0.0
            for a in range(6):
                acc += Jc[i, a] * y[a]
            dlam[i] = acc
    for a in range(6):
        r = g[a]
        for i in range(m):
            r -= Jc[i, a] * (lam[i] + dlam[i])
        res[a] = r
    return dlam, res, True


# --------------------------------------------------------------------------- Controller
@njit(cache=True)
def torque_law(filtered, tau_read, alpha, tau_f, tau_max, tau_urdf, trigger, eps1,
               eps2_step, eps3, limits_on):
    """Torque law (12) of SeikoControllerCore._torque_law, elementwise in the same
    operations (bit-identical): the low-pass of |tau_read|, then (if ``limits_on``) the
    lowered or recovering limits. Returns (filtered, tau_max) as new arrays."""
    n = filtered.shape[0]
    f_new = np.empty(n)
    t_new = tau_max.copy()
    b = 1 - alpha
    for i in range(n):
        f_new[i] = alpha * filtered[i] + b * abs(tau_read[i])
    if not limits_on:
        return f_new, t_new
    low = trigger - eps3
    for i in range(n):
        rho = f_new[i] / tau_urdf[i]
        lowered = abs(tau_f[i]) + eps1
        tighten = rho > trigger and lowered < tau_max[i]
        if tighten:
            t_new[i] = lowered
        elif rho < low and tau_max[i] < tau_urdf[i]:
            t_new[i] = tau_max[i] + eps2_step
    return f_new, t_new
