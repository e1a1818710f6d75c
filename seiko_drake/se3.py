"""SO(3)/SE(3) helpers and configuration integration on Drake's coordinates.

Conventions (seiko-reference §2):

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
  world-frame frame Jacobian, rows [w_W; v_W] (seiko-reference §2).
- Configurations use Drake's ``QuaternionFloatingJoint`` layout:
  ``q = [qw, qx, qy, qz, x, y, z, theta...]`` and
  ``v = [w_W (3), v_W (3), theta_dot...]``, both base velocities in world.
  ``q ⊕ v dt`` rotates the base by LEFT multiplication
  ``R_WB <- exp([w_W dt]_x) R_WB`` (w_W is a world-frame angular velocity),
  translates ``p_WB += v_W dt`` and adds ``dt * theta_dot`` to the joints; the
  quaternion is renormalised. The joint block of q must follow the same order
  as the joint block of v (``WholeBodyModel`` checks this on the plant).
"""
from __future__ import annotations

import math

import numpy as np

from seiko_drake.errors import ConfigError

#: Below this angle (rad) the reference's rotation log returns zero (§2).
LOG_ZERO_BELOW = 1e-6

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
    """exp([w]_x) by Rodrigues' formula (Taylor series below 1e-4 rad)."""
    w = _array(w, (3,), "w")
    th2 = float(w @ w)
    if th2 < 1e-8:
        a = 1.0 - th2 / 6.0 + th2 * th2 / 120.0          # sin(th)/th
        b = 0.5 - th2 / 24.0 + th2 * th2 / 720.0          # (1-cos(th))/th^2
    else:
        th = math.sqrt(th2)
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th2
    W = skew(w)
    return _I3 + a * W + b * (W @ W)


def so3_log(R, zero_below: float = LOG_ZERO_BELOW) -> np.ndarray:
    """Rotation vector w with exp([w]_x) = R (trace formula, seiko-reference §2).

    Returns the zero vector when the angle is below ``zero_below`` rad (the
    reference uses 1e-6; pass 0 for the exact log). Angles are in [0, pi].
    """
    R = _array(R, (3, 3), "R")
    return _so3_log_unchecked(R, zero_below)


def _so3_log_unchecked(R: np.ndarray, zero_below: float) -> np.ndarray:
    # On Python floats: called several times per tick on 3x3 matrices, where numpy's
    # per-call overhead would dominate.
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    sx, sy, sz = 0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)
    sin_th = math.sqrt(sx * sx + sy * sy + sz * sz)
    cos_th = 0.5 * (r00 + r11 + r22 - 1.0)
    th = math.atan2(sin_th, cos_th)
    if th < zero_below:
        return np.zeros(3)
    if cos_th > -0.99:
        # th/sin(th) ~ 1 + th^2/6 for tiny angles (sin_th may be 0 when th is 0).
        k = th / sin_th if sin_th > 1e-12 else 1.0 + th * th / 6.0
        return np.array([k * sx, k * sy, k * sz])
    s = np.array([sx, sy, sz])
    # Near pi the skew part vanishes: axis from the symmetric part,
    # (R + R^T)/2 = cos(th) I + (1 - cos(th)) a a^T.
    B = (0.5 * (R + R.T) - cos_th * _I3) / (1.0 - cos_th)
    i = int(np.argmax(np.diag(B)))
    axis = B[:, i] / math.sqrt(max(B[i, i], 1e-300))
    if axis @ s < 0.0:
        axis = -axis
    return th * axis


def clamp_norm(x, max_norm: float) -> np.ndarray:
    """x scaled down so that |x| <= max_norm (direction kept); clampN of §3.2."""
    x = _vector(x, "x")
    max_norm = _finite_scalar(max_norm, "max_norm")
    if max_norm < 0.0:
        raise ConfigError(f"max_norm: must be >= 0, got {max_norm!r}")
    return _clamp_norm(x, max_norm)


def _clamp_norm(x: np.ndarray, max_norm: float) -> np.ndarray:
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


# ---- pose errors (world frame, §2) -------------------------------------------------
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
    """e_R = log(R_target R^T), world frame (seiko-reference §2)."""
    R_target = _array(R_target, (3, 3), "R_target")
    R = _array(R, (3, 3), "R")
    return _so3_log_unchecked(R_target @ R.T, zero_below)


def pose_error(X_target, X, zero_below: float = LOG_ZERO_BELOW) -> np.ndarray:
    """e = [log(R_target R^T); p_target - p] (6,), world frame, seiko-reference §2.

    ``X_target`` and ``X`` are world poses (RigidTransform, (R, p) or 4x4).
    """
    R_t, p_t = _as_Rp(X_target, "X_target")
    R, p = _as_Rp(X, "X")
    out = np.empty(6)
    out[:3] = _so3_log_unchecked(R_t @ R.T, zero_below)
    out[3:] = p_t - p
    return out


def _pose_error(R_t: np.ndarray, p_t: np.ndarray, R: np.ndarray, p: np.ndarray,
                zero_below: float = LOG_ZERO_BELOW) -> np.ndarray:
    """:func:`pose_error` of (R_t, p_t) w.r.t. (R, p), without the argument checks
    (internal hot path: the SEIKO QPs evaluate it for every effector every tick)."""
    out = np.empty(6)
    out[:3] = _so3_log_unchecked(R_t @ R.T, zero_below)
    out[3:] = p_t - p
    return out


def clamped_pose_error(X_target, X, max_rotation: float = math.radians(10.0),
                       max_translation: float = 0.04) -> np.ndarray:
    """[clampN(e_R, max_rotation); clampN(e_p, max_translation)] (§3.2 term 4).

    Defaults: 10 deg and 0.04 m, the Retargeting's pose-error clamps (§1).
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
    return _integrate(q, v, dt)


def _integrate(q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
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
