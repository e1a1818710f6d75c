"""The terms of the Retargeting QP (paper QP (9), docs/algorithm.md#retargeting).

The context ``ctx`` of a tick (built by SeikoRetargetingCore) holds the desired state
``s``, the model quantities at q_d (``J_W``, ``R_E``, ``p_E``, ``model``), the joint rows
of the linearised equilibrium (``A_J`` and ``b_J``: S tau_next = b_J + dt A_J x), the
current joint posture ``theta``, the effector targets ``targets`` and the period ``dt``.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from seiko_drake import se3
from seiko_drake.terms.base import QpAssembly
from seiko_drake.terms.shared import add_disabled_wrench_cost

__all__ = [
    "MomentumRegularization", "JointRateRegularization", "PostureTask", "BaseTiltTask",
    "RemovalSmoothing",
    "EffectorPoseTask",
    "JointTorqueTask", "WrenchTask", "JointStepBounds", "SwitchingRateBounds",
    "JointTorqueLimits", "ContactStability",
]


@dataclasses.dataclass(frozen=True)
class MomentumRegularization:
    """Cost (9f): ``weight |A_G u|^2``, the centroidal momentum of the model velocity."""
    weight: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        qp.ls.Add(ctx.model.centroidal_momentum_matrix(), None, self.weight, cols=ctx.u_cols)


@dataclasses.dataclass(frozen=True)
class JointRateRegularization:
    """Cost (9f): ``weight |u_J|^2`` on the joint velocities."""
    weight: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        qp.ls.AddDiagonal(ctx.vJ, None, self.weight)


@dataclasses.dataclass(frozen=True)
class PostureTask:
    """Cost (9c): the joints towards the reset posture, ``weight |u_J - e / dt|^2`` with
    the error e clamped to ``clamp_rad`` per joint."""
    weight: float
    clamp_rad: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        err = np.minimum(np.maximum(ctx.s.posture_target - ctx.theta, -self.clamp_rad),
                         self.clamp_rad)
        qp.ls.AddDiagonal(ctx.vJ, err / ctx.dt, self.weight)


@dataclasses.dataclass(frozen=True)
class BaseTiltTask:
    """An addition to QP (9): the floating base's z axis towards the world vertical,
    ``weight |P u_w - P e / dt|^2`` on the horizontal components (P) of the base's world
    angular velocity u_w = u[0:3], with e the rotation vector taking z_B to z_W, its
    angle clamped to ``clamp_rad``, minus the state's ``tilt_target`` (0: upright; the
    tilt held after a removal, docs/decisions.md#posture-return). Yaw is left free.
    Added only when weight > 0 (docs/decisions.md#base-tilt-task)."""
    weight: float
    clamp_rad: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        e = base_tilt_error(ctx.s.q[:4], self.clamp_rad) - ctx.s.tilt_target
        qp.ls.AddDiagonal(slice(0, 2), e[:2] / ctx.dt, self.weight)


@dataclasses.dataclass(frozen=True)
class RemovalSmoothing:
    """An addition to QP (9): ``weight r |u - u_prev|^2`` on the plan's velocity, r the
    state's ``smoothing`` (1 at a contact's removal, fading to 0): a removal changes
    which costs balance which, and the plan would otherwise jump to the new balance
    within ~0.1 s (docs/decisions.md#removal-smoothing). Added only when weight > 0."""
    weight: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        r = float(ctx.s.smoothing[0])
        if r > 0.0:
            qp.ls.AddDiagonal(slice(0, ctx.s.u.shape[0]), ctx.s.u, self.weight * r)


def base_tilt_error(quat_wxyz: np.ndarray, clamp_rad: float) -> np.ndarray:
    """Rotation vector (world) taking the base's z axis z_B onto z_W = (0, 0, 1):
    axis z_B x z_W, angle between them, clamped to ``clamp_rad``."""
    w, x, y, z = quat_wxyz / math.sqrt(float(quat_wxyz @ quat_wxyz))
    z_B = np.array([2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)])
    axis = np.array([z_B[1], -z_B[0], 0.0])          # z_B x (0, 0, 1)
    s = math.sqrt(float(axis @ axis))
    if s < 1e-12:
        return np.zeros(3)
    angle = min(math.atan2(s, float(z_B[2])), clamp_rad)
    return axis * (angle / s)


@dataclasses.dataclass(frozen=True, eq=False)
class EffectorPoseTask:
    """Cost (9b): each free effector towards its target pose, ``W |J_W u - e / dt|^2``
    with the orientation and position errors clamped in norm; and an enabled point
    contact's orientation (free to rotate, softly held at its target)."""
    pose_weights: np.ndarray          # (ne, 6) [orientation x3, position x3]
    clamp_rad: float
    clamp_m: float
    point_orientation_weight: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        ls, targets, R_E, p_E, J_W = qp.ls, ctx.targets, ctx.R_E, ctx.p_E, ctx.J_W
        for c in ctx.contacts:
            k = c.index
            if not ctx.s.enabled[k]:
                err = se3.pose_error_unchecked(targets[k][:3, :3], targets[k][:3, 3],
                                               R_E[k], p_E[k])
                err[:3] = se3.clamp_norm_unchecked(err[:3], self.clamp_rad)
                err[3:] = se3.clamp_norm_unchecked(err[3:], self.clamp_m)
                ls.Add(J_W[k], err / ctx.dt, self.pose_weights[k], cols=ctx.u_cols)
            elif not c.slot.is_plane:
                e_R = se3.clamp_norm_unchecked(se3.so3_log_unchecked(
                    targets[k][:3, :3] @ R_E[k].T, se3.LOG_ZERO_BELOW), self.clamp_rad)
                ls.Add(J_W[k, :3], e_R / ctx.dt, self.point_orientation_weight,
                       cols=ctx.u_cols)


@dataclasses.dataclass(frozen=True, eq=False)
class JointTorqueTask:
    """Cost (9d): the next joint torques towards zero, ``w_tau |A_J x + b_J / dt|^2``."""
    weights: np.ndarray               # (n,)

    def add_to(self, qp: QpAssembly, ctx) -> None:
        qp.ls.Add(ctx.A_J, -ctx.b_J / ctx.dt, self.weights)


@dataclasses.dataclass(frozen=True, eq=False)
class WrenchTask:
    """Cost (9e): each enabled contact's wrench towards zero (or, in pushing mode, the
    push target), ``W |w - (lambda_target - lambda) / dt|^2``. W is the contact's base
    weight vector times ``enabled_scale``, times ``disabling_scale`` while it is being
    removed; all axes at ``push_scale`` while pushing (docs/algorithm.md#contact-switching)."""
    base_weights: tuple               # per effector, (size,) arrays
    enabled_scale: np.ndarray         # (ne,)
    disabling_scale: float
    push_scale: float

    def weights(self, s, k: int) -> np.ndarray:
        if s.disabling[k]:
            return self.disabling_scale * self.base_weights[k]
        if s.pushing[k]:
            return np.full(self.base_weights[k].shape, self.push_scale)
        return self.enabled_scale[k] * self.base_weights[k]

    def add_to(self, qp: QpAssembly, ctx) -> None:
        s, lam = ctx.s, ctx.s.lam
        for c in ctx.contacts:
            k, sl = c.index, c.wrench
            if s.enabled[k]:
                lam_target = s.push_target[sl] if s.pushing[k] else 0.0
                qp.ls.AddDiagonal(c.column_index, (lam_target - lam[sl]) / ctx.dt,
                                  self.weights(s, k))
            else:
                add_disabled_wrench_cost(qp, c)


@dataclasses.dataclass(frozen=True, eq=False)
class JointStepBounds:
    """Bounds (9l) and (9i): |u_J| <= u_max and theta_min <= theta + dt u_J <= theta_max.
    A joint already outside its range may only move back."""
    u_max: np.ndarray
    theta_min: np.ndarray
    theta_max: np.ndarray

    def add_to(self, qp: QpAssembly, ctx) -> None:
        theta, dt = ctx.theta, ctx.dt
        lo = np.maximum(-self.u_max, (self.theta_min - theta) / dt)
        hi = np.minimum(self.u_max, (self.theta_max - theta) / dt)
        lo = np.minimum(lo, hi)
        qp.qp.x_lb[ctx.vJ], qp.qp.x_ub[ctx.vJ] = lo, hi


@dataclasses.dataclass(frozen=True, eq=False)
class SwitchingRateBounds:
    """The wrench rate of a contact being switched changes by at most ``accel`` per
    second on each axis (docs/decisions.md#smooth-contact-switch-ramp).

    A disabling contact's axis accelerates towards zero at most at its rate limit and
    brakes (|w_i| <= sqrt(2 a_i |lambda_i|)) so that it reaches zero with zero rate; a
    contact loading up after an enable (f_min below nominal) accelerates likewise (its
    normal force up, its other axes either way). ``accel`` holds one entry per wrench
    axis: the normal's is ``force_accel``; the tangential forces' and torques' are zero
    (unbounded: the paper's ramp) unless ``switch_all_axes``. It only tightens the bounds
    WrenchRateBounds set (so it comes after it), only on the side the ramp moves; a zero
    rate always stays inside. Bounding every contact's normal force this way made the QP
    infeasible within 117 ticks of a removal.
    """
    accel: np.ndarray                 # (m,) per wrench axis, 0 = off
    nominal_f_min: np.ndarray         # (ne,)

    def add_to(self, qp: QpAssembly, ctx) -> None:
        s, dt = ctx.s, ctx.dt
        for c in ctx.contacts:
            k = c.index
            if not s.enabled[k]:
                continue
            for j, col in zip(range(c.wrench.start, c.wrench.stop), c.column_index):
                a = self.accel[j]
                if a <= 0:
                    continue
                w_prev, lam = float(s.w[j]), float(s.lam[j])
                if s.disabling[k]:
                    brake = math.sqrt(2.0 * a * abs(lam))
                    if lam >= 0.0:
                        qp.qp.x_lb[col] = min(0.0, max(qp.qp.x_lb[col], w_prev - a * dt,
                                                       -brake))
                    else:
                        qp.qp.x_ub[col] = max(0.0, min(qp.qp.x_ub[col], w_prev + a * dt,
                                                       brake))
                elif s.f_min[k] < self.nominal_f_min[k]:
                    qp.qp.x_ub[col] = max(0.0, min(qp.qp.x_ub[col], w_prev + a * dt))
                    if j != c.normal:   # (the normal only grows)
                        qp.qp.x_lb[col] = min(0.0, max(qp.qp.x_lb[col], w_prev - a * dt))


@dataclasses.dataclass(frozen=True, eq=False)
class JointTorqueLimits:
    """Inequality (9j): |tau_next| <= tau_max on the joint rows of the equilibrium."""
    tau_max: np.ndarray

    def add_to(self, qp: QpAssembly, ctx) -> None:
        r, n = qp.in_row, self.tau_max.size
        qp.qp.A_in[r:r + n] = ctx.A_J
        qp.qp.lb[r:r + n] = (-self.tau_max - ctx.b_J) / ctx.dt
        qp.qp.ub[r:r + n] = (self.tau_max - ctx.b_J) / ctx.dt
        qp.in_row = r + n


@dataclasses.dataclass(frozen=True)
class ContactStability:
    """Inequality (9k): each enabled contact's stability rows on lambda + dt w, with its
    current (progressively raised) minimum normal force."""

    def add_to(self, qp: QpAssembly, ctx) -> None:
        row, s = qp.in_row, ctx.s
        for c in ctx.contacts:
            if s.enabled[c.index]:
                row = c.add_cone_rows(qp.qp.A_in, qp.qp.lb, row, s.lam, s.f_min[c.index])
        qp.in_row = row
