"""SO(3)/SE(3) helpers and configuration integration on Drake's coordinates.

Conventions (docs/algorithm.md#conventions):

- Rotation vectors come from the trace formula: the angle is that of
  ``cos(angle) = (tr(R) - 1) / 2`` and the axis comes from the skew part
  ``(R - R^T)/2 = sin(angle) [axis]_x``. We evaluate the angle as
  ``atan2(|vee(R - R^T)|/2, (tr(R) - 1)/2)``, which is the same angle as
  ``acos((tr(R) - 1)/2)`` but keeps full precision at small angles. Below
  1e-6 rad the reference's log returns zero (``so3_log`` default); the
  configuration difference uses the exact log (``zero_below=0``) so that it
  is the true inverse of :func:`integrate`. Near pi the axis is taken from the
  symmetric part.
- Pose errors are world-frame and split (no SE(3) log):
  ``e = [log(R_target R^T); p_target - p]`` (rows [rotation; translation]),
  so that to first order ``e(q ⊕ u dt) ≈ e - J_W u dt`` with ``J_W`` the
  world-frame frame Jacobian, rows [w_W; v_W] (docs/algorithm.md#pose-errors).
- Configurations use Drake's ``QuaternionFloatingJoint`` layout:
  ``q = [qw, qx, qy, qz, x, y, z, theta...]`` and
  ``v = [w_W (3), v_W (3), theta_dot...]``, both base velocities in world.
  ``q ⊕ v dt`` rotates the base by LEFT multiplication
  ``R_WB <- exp([w_W dt]_x) R_WB`` (w_W is a world-frame angular velocity),
  translates ``p_WB += v_W dt`` and adds ``dt * theta_dot`` to the joints; the
  quaternion is renormalised. The joint block of q must follow the same order
  as the joint block of v (``WholeBodyModel`` checks this on the plant).

Small angles (the one rule of the project's SO(3) exp/log: :func:`so3_exp` and
:func:`so3_log` here, called by ``filters.rotvec_exp``/``rotvec_log``, and their numba
twins ``compiled._exp``/``compiled._log``, tested against these):

- exp: Rodrigues ``I + a [w]_x + b [w]_x^2``, ``a = sin t / t``, ``b = (1 - cos t)/t^2``;
  below ``EXP_SERIES_BELOW = 1e-6`` rad, ``a = 1 - t^2/6``, ``b = 1/2 - t^2/24``, whose
  truncation errors (``t^4/120 = 8.3e-27``, ``t^4/720 = 1.4e-27`` at 1e-6) are far
  below one rounding of the entries. Above it the cancellation in ``1 - cos t`` costs
  ``b`` a relative 2e-16/t^2 (2e-4 at 1e-6), but ``b`` enters R times ``t^2``, so the
  entries stay within ~eps: measured against 80-bit references (4000 random rotations
  per band), max entry error 5.6e-17 below 1e-6 rad, 1.1e-16 in [1e-6, 1e-2),
  4.9e-16 up to pi.
- log: below ``LOG_FIRST_ORDER_BELOW = 1e-6`` rad (and not zeroed by ``zero_below``) the
  first-order ``vee(R - R^T)/2 = sin(t) axis`` is returned: relative error ``t^2/6 <
  1.7e-13``, absolute ``t^3/6 < 1.7e-19`` rad (measured max 1.5e-19); above it
  ``(t / sin t) vee(R - R^T)/2`` (max error 2.2e-19 below 1e-3 rad, 4.4e-16 up to 2.5
  rad); where ``cos t <= LOG_SYMMETRIC_AXIS_BELOW_COS = -0.9`` (t >= 154 deg), where the
  skew part vanishes, the axis comes from the symmetric part (max error 8.9e-16 within
  0.45 rad of pi: the conditioning of a rotation near pi).
- Why these thresholds: the earlier se3 rule (exp series to ``t^4`` below 1e-4 rad, log
  axis from the symmetric part below cos -0.99) measured as accurate (5.6e-17 in
  [1e-6, 1e-4)); this one was already the filters' and the compiled kernels', so the
  whole command chain keeps its exact results, and the QP pose errors (log with
  ``zero_below = 1e-6``) change only for rotation errors beyond 154 deg, by rounding.
- :func:`quat_exp` (a different map: to a quaternion, used by :func:`integrate`) keeps its
  series ``cos(t/2) = 1 - t^2/8``, ``sin(t/2)/t = 1/2 - t^2/48`` below 1e-4 rad
  (truncation ``t^4/384 = 2.6e-19``, ``t^4/3840 = 2.6e-20``): its closed form has no
  cancellation, so the threshold only avoids 0/0 and changing it would change the bits
  of every integration step.
"""
from __future__ import annotations

import math

import numpy as np

from seiko_drake.errors import ConfigError

#: Below this angle (rad) the reference's rotation log returns zero (docs/algorithm.md#pose-errors).
LOG_ZERO_BELOW = 1e-6
#: Below this angle (rad) :func:`so3_exp` uses the series of its coefficients.
EXP_SERIES_BELOW = 1e-6
_EXP_SERIES_BELOW_SQ = 1e-12  # EXP_SERIES_BELOW ** 2
#: Below this angle (rad) the (exact) :func:`so3_log` returns ``vee(R - R^T)/2``.
LOG_FIRST_ORDER_BELOW = 1e-6
#: Where cos(angle) is at most this (angle >= 154.2 deg), :func:`so3_log` takes the axis
#: from the symmetric part of R.
LOG_SYMMETRIC_AXIS_BELOW_COS = -0.9

_I3 = np.eye(3)


# ---- validation --------------------------------------------------------------------
def _array(x, shape: tuple[int, ...], name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{name}: expected a float array of shape {shape}, got {x!r}") from e
    if a.shape != shape:
        raise ConfigError(f"{name}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name}: contains non-finite values: {a!r}")
    return a


def _vector(x, name: str, size: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{name}: expected a float vector, got {x!r}") from e
    if a.ndim != 1 or (size is not None and a.shape[0] != size):
        want = f"({size},)" if size is not None else "a 1-D vector"
        raise ConfigError(f"{name}: expected shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name}: contains non-finite values: {a!r}")
    return a


def _finite_scalar(x, name: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{name}: expected a number, got {x!r}") from e
    if not math.isfinite(v):
        raise ConfigError(f"{name}: expected a finite number, got {x!r}")
    return v


# ---- SO(3) -------------------------------------------------------------------------
def skew(w) -> np.ndarray:
    """[w]_x, the 3x3 matrix with [w]_x u = w x u."""
    w = np.asarray(w, dtype=float)
    return np.array([[0.0, -w[2], w[1]],
                     [w[2], 0.0, -w[0]],
                     [-w[1], w[0], 0.0]])


def so3_exp(w) -> np.ndarray:
    """exp([w]_x) by Rodrigues' formula (see :func:`so3_exp_unchecked`)."""
    return so3_exp_unchecked(_array(w, (3,), "w"))


def so3_exp_unchecked(w) -> np.ndarray:
    """:func:`so3_exp` without the argument checks (hot path: the command filters call it
    every tick), for any 3-sequence of floats.

    ``I + a [w]_x + b [w]_x^2`` with ``a = sin(t)/t``, ``b = (1 - cos(t))/t^2`` (series
    below :data:`EXP_SERIES_BELOW` rad, see the module's "Small angles" section), written
    entry by entry on Python floats (numpy's per-call overhead would dominate on 3x3).
    """
    x, y, z = np.asarray(w, dtype=float).tolist()
    th2 = x * x + y * y + z * z
    if th2 < _EXP_SERIES_BELOW_SQ:
        a, b = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    # [w]_x^2 = w w^T - |w|^2 I
    bxy, bxz, byz = b * x * y, b * x * z, b * y * z
    return np.array([[1.0 - b * (y * y + z * z), bxy - a * z, bxz + a * y],
                     [bxy + a * z, 1.0 - b * (x * x + z * z), byz - a * x],
                     [bxz - a * y, byz + a * x, 1.0 - b * (x * x + y * y)]])


def so3_log(R, zero_below: float = LOG_ZERO_BELOW) -> np.ndarray:
    """Rotation vector w with exp([w]_x) = R (trace formula, docs/algorithm.md#pose-errors).

    Returns the zero vector when the angle is below ``zero_below`` rad (the
    reference uses 1e-6; pass 0 for the exact log). Angles are in [0, pi].
    """
    R = _array(R, (3, 3), "R")
    return so3_log_unchecked(R, zero_below)


def so3_log_unchecked(R: np.ndarray, zero_below: float = LOG_ZERO_BELOW) -> np.ndarray:
    """:func:`so3_log` without the argument checks (hot path), for a (3, 3) ndarray.

    The angle is ``atan2(|v|, (tr R - 1)/2)`` with ``v = vee(R - R^T)/2 = sin(t) axis``;
    below :data:`LOG_FIRST_ORDER_BELOW` rad the result is ``v`` itself, above it
    ``(t / |v|) v`` while ``cos t > LOG_SYMMETRIC_AXIS_BELOW_COS``, and beyond that (near
    pi, where ``v`` vanishes) the axis comes from the symmetric part
    ``(R + R^T)/2 = cos(t) I + (1 - cos t) axis axis^T`` with the sign of ``v``.
    """
    # On Python floats: called several times per tick on 3x3 matrices, where numpy's
    # per-call overhead would dominate.
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    vx, vy, vz = 0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)
    s = math.sqrt(vx * vx + vy * vy + vz * vz)  # sin(t)
    c = max(-1.0, min(1.0, 0.5 * (r00 + r11 + r22 - 1.0)))  # cos(t)
    th = math.atan2(s, c)
    if th < zero_below:
        return np.zeros(3)
    if th < LOG_FIRST_ORDER_BELOW:
        return np.array([vx, vy, vz])
    if c > LOG_SYMMETRIC_AXIS_BELOW_COS:
        k = th / s
        return np.array([k * vx, k * vy, k * vz])
    v = np.array([vx, vy, vz])
    B = 0.5 * (R + R.T) - c * _I3
    i = int(np.argmax(np.diag(B)))
    axis = B[:, i] / math.sqrt(max(B[i, i], 1e-300) * (1.0 - c))
    axis /= np.linalg.norm(axis)
    if axis @ v < 0.0:
        axis = -axis
    return th * axis


def clamp_norm(x, max_norm: float) -> np.ndarray:
    """x scaled down so that |x| <= max_norm (direction kept); clampN of paper (9b)."""
    x = _vector(x, "x")
    max_norm = _finite_scalar(max_norm, "max_norm")
    if max_norm < 0.0:
        raise ConfigError(f"max_norm: must be >= 0, got {max_norm!r}")
    return clamp_norm_unchecked(x, max_norm)


def clamp_norm_unchecked(x: np.ndarray, max_norm: float) -> np.ndarray:
    """:func:`clamp_norm` without the argument checks (internal hot path)."""
    nrm = math.sqrt(float(x @ x))
    if nrm > max_norm:
        return x * (max_norm / nrm)
    return x.copy()


# ---- quaternions (w, x, y, z) ------------------------------------------------------
def quat_to_rotation(Q) -> np.ndarray:
    """R from a (not necessarily unit) quaternion (qw, qx, qy, qz)."""
    Q = _array(Q, (4,), "quaternion")
    n2 = float(Q @ Q)
    if n2 < 1e-20:
        raise ConfigError(f"quaternion: zero norm {Q!r}")
    w, x, y, z = Q / math.sqrt(n2)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rotation_to_quat(R) -> np.ndarray:
    """Unit quaternion (qw, qx, qy, qz), qw >= 0, of a rotation matrix (Shepperd)."""
    R = _array(R, (3, 3), "R")
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        Q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                      (R[1, 0] - R[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + R[i, i] - R[j, j] - R[k, k], 1e-300))
        Q = np.empty(4)
        Q[0] = (R[k, j] - R[j, k]) / s
        Q[1 + i] = 0.25 * s
        Q[1 + j] = (R[j, i] + R[i, j]) / s
        Q[1 + k] = (R[k, i] + R[i, k]) / s
    if Q[0] < 0.0:
        Q = -Q
    return Q / np.linalg.norm(Q)


def quat_multiply(Q1, Q2) -> np.ndarray:
    """Hamilton product Q1 ⊗ Q2 (so that R(Q1 ⊗ Q2) = R(Q1) R(Q2))."""
    return np.array(_quat_multiply(Q1, Q2))


def _quat_multiply(Q1, Q2) -> list:
    w1, x1, y1, z1 = Q1
    w2, x2, y2, z2 = Q2
    return [w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2]


def quat_exp(w) -> np.ndarray:
    """Unit quaternion of the rotation exp([w]_x)."""
    return np.array(_quat_exp(np.asarray(w, dtype=float).tolist()))


def _quat_exp(w: list) -> list:
    x, y, z = w
    th2 = x * x + y * y + z * z
    if th2 < 1e-8:
        c = 1.0 - th2 / 8.0
        k = 0.5 - th2 / 48.0                               # sin(th/2)/th
    else:
        th = math.sqrt(th2)
        c = math.cos(0.5 * th)
        k = math.sin(0.5 * th) / th
    return [c, k * x, k * y, k * z]


def quat_log(Q) -> np.ndarray:
    """Rotation vector of a unit quaternion (exact, shortest rotation)."""
    Q = np.asarray(Q, dtype=float)
    if Q[0] < 0.0:
        Q = -Q
    vn = float(np.linalg.norm(Q[1:]))
    th = 2.0 * math.atan2(vn, Q[0])
    if vn < 1e-12:
        return 2.0 * Q[1:] / max(Q[0], 1e-300)
    return (th / vn) * Q[1:]


# ---- pose errors (world frame, docs/algorithm.md#pose-errors) -------------------
def _as_Rp(X, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(R, p) from a RigidTransform, a (R, p) pair, or a 4x4 / 3x4 matrix."""
    if hasattr(X, "rotation") and hasattr(X, "translation"):
        return X.rotation().matrix(), np.asarray(X.translation(), dtype=float)
    if isinstance(X, (tuple, list)) and len(X) == 2:
        return _array(X[0], (3, 3), f"{name}[0] (rotation)"), \
            _array(X[1], (3,), f"{name}[1] (position)")
    try:
        M = np.asarray(X, dtype=float)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{name}: expected a pose, got {X!r}") from e
    if M.shape in ((4, 4), (3, 4)):
        if not np.all(np.isfinite(M)):
            raise ConfigError(f"{name}: contains non-finite values")
        return M[:3, :3], M[:3, 3]
    raise ConfigError(f"{name}: expected a RigidTransform, an (R, p) pair or a 4x4 "
                      f"matrix, got shape {M.shape}")


def rotation_error(R_target, R, zero_below: float = LOG_ZERO_BELOW) -> np.ndarray:
    """e_R = log(R_target R^T), world frame (docs/algorithm.md#pose-errors)."""
    R_target = _array(R_target, (3, 3), "R_target")
    R = _array(R, (3, 3), "R")
    return so3_log_unchecked(R_target @ R.T, zero_below)


def pose_error(X_target, X, zero_below: float = LOG_ZERO_BELOW) -> np.ndarray:
    """e = [log(R_target R^T); p_target - p] (6,), world frame, docs/algorithm.md#pose-errors.

    ``X_target`` and ``X`` are world poses (RigidTransform, (R, p) or 4x4).
    """
    R_t, p_t = _as_Rp(X_target, "X_target")
    R, p = _as_Rp(X, "X")
    out = np.empty(6)
    out[:3] = so3_log_unchecked(R_t @ R.T, zero_below)
    out[3:] = p_t - p
    return out


def pose_error_unchecked(R_t: np.ndarray, p_t: np.ndarray, R: np.ndarray, p: np.ndarray,
                zero_below: float = LOG_ZERO_BELOW) -> np.ndarray:
    """:func:`pose_error` of (R_t, p_t) w.r.t. (R, p), without the argument checks
    (internal hot path: the SEIKO QPs evaluate it for every effector every tick)."""
    out = np.empty(6)
    out[:3] = so3_log_unchecked(R_t @ R.T, zero_below)
    out[3:] = p_t - p
    return out


def clamped_pose_error(X_target, X, max_rotation: float = math.radians(10.0),
                       max_translation: float = 0.04) -> np.ndarray:
    """[clampN(e_R, max_rotation); clampN(e_p, max_translation)] (paper (9b), term 4).

    Defaults: 10 deg and 0.04 m, the Retargeting's pose-error clamps
    (docs/algorithm.md#retargeting-costs).
    """
    e = pose_error(X_target, X)
    return np.concatenate([clamp_norm(e[:3], max_rotation),
                           clamp_norm(e[3:], max_translation)])


# ---- configuration integration on Drake's coordinates ------------------------------
def _check_qv(q, v, dt=None):
    q = _vector(q, "q")
    v = _vector(v, "v")
    if q.shape[0] < 7 or v.shape[0] != q.shape[0] - 1:
        raise ConfigError(f"q/v: expected nq = nv + 1 >= 7 (floating base first), got "
                          f"nq={q.shape[0]}, nv={v.shape[0]}")
    if dt is not None:
        dt = _finite_scalar(dt, "dt")
    return q, v, dt


def integrate(q, v, dt: float = 1.0) -> np.ndarray:
    """q ⊕ v dt on Drake's coordinates (see the module docstring).

    ``Q <- quat_exp(w_W dt) ⊗ Q`` (left multiplication: R <- exp([w_W dt]) R),
    ``p <- p + v_W dt``, ``theta <- theta + dt theta_dot``; Q renormalised.
    """
    q, v, dt = _check_qv(q, v, dt)
    return integrate_unchecked(q, v, dt)


def integrate_unchecked(q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
    """:func:`integrate` without the argument checks (internal hot path)."""
    out = np.empty_like(q)
    Q = _quat_multiply(_quat_exp((v[0:3] * dt).tolist()), q[0:4].tolist())
    n = math.sqrt(Q[0] * Q[0] + Q[1] * Q[1] + Q[2] * Q[2] + Q[3] * Q[3])
    out[0:4] = [Q[0] / n, Q[1] / n, Q[2] / n, Q[3] / n]
    out[4:7] = q[4:7] + dt * v[3:6]
    out[7:] = q[7:] + dt * v[6:]
    return out


def difference(q1, q0) -> np.ndarray:
    """Tangent vector v with q0 ⊕ v = q1 (the inverse of :func:`integrate`, dt = 1).

    v = [log(R1 R0^T) (world-frame rotation vector); p1 - p0; theta1 - theta0].
    """
    q1 = _vector(q1, "q1")
    q0 = _vector(q0, "q0")
    if q1.shape != q0.shape or q1.shape[0] < 7:
        raise ConfigError(f"q1/q0: expected equal sizes >= 7, got {q1.shape}, {q0.shape}")
    n0 = np.linalg.norm(q0[0:4])
    n1 = np.linalg.norm(q1[0:4])
    if n0 < 1e-10 or n1 < 1e-10:
        raise ConfigError("q1/q0: zero quaternion")
    Q0 = q0[0:4] / n0
    Q1 = q1[0:4] / n1
    Q0_inv = np.array([Q0[0], -Q0[1], -Q0[2], -Q0[3]])
    out = np.empty(q1.shape[0] - 1)
    out[0:3] = quat_log(quat_multiply(Q1, Q0_inv))
    out[3:6] = q1[4:7] - q0[4:7]
    out[6:] = q1[7:] - q0[7:]
    return out


def normalize_configuration(q) -> np.ndarray:
    """Copy of q with a unit base quaternion (qw >= 0 is not enforced)."""
    q = _vector(q, "q")
    if q.shape[0] < 7:
        raise ConfigError(f"q: expected at least 7 entries, got {q.shape[0]}")
    n = np.linalg.norm(q[0:4])
    if n < 1e-10:
        raise ConfigError("q: zero base quaternion")
    out = q.copy()
    out[0:4] /= n
    return out
