"""The terms of the Controller QP (paper QP (11), docs/algorithm.md#controller).

The context ``ctx`` of a tick (built by SeikoControllerCore) holds the flexible-model
state ``s``, its kinematics (``J_W``, ``R_E``, ``p_E``), the goal model's effector poses
(``R_d``, ``p_d``), the effort rates ``effort`` of the feedback law (10), the offset rate
map ``o_dot = O x + o0`` from eq. (7), the joint rows ``T_J``, ``t_J`` of the flexible
equilibrium (5), the joint command ``theta_cmd`` and the period ``dt``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from seiko_drake import se3
from seiko_drake.terms.base import QpAssembly
from seiko_drake.terms.shared import add_disabled_wrench_cost

__all__ = ["BaseRegularization", "EffortTracking", "CommandRate", "CommandOffset",
           "FreeEffectorTracking", "CommandLimits", "FlexTorqueLimits"]


@dataclasses.dataclass(frozen=True)
class BaseRegularization:
    """Cost: ``weight |u_B|^2`` on the floating-base velocity of the flexible model."""
    weight: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        qp.ls.AddDiagonal(slice(0, 6), None, self.weight)


@dataclasses.dataclass(frozen=True, eq=False)
class EffortTracking:
    """Cost (11b): each enabled contact's wrench rate towards the effort rate of law
    (10), ``W |w - lambda_dot_eff|^2``; disabled contacts a unit weight."""
    weights: np.ndarray               # (m,) per stacked-wrench row

    def add_to(self, qp: QpAssembly, ctx) -> None:
        for c in ctx.contacts:
            if ctx.s.enabled[c.index]:
                sl = c.wrench
                qp.ls.AddDiagonal(c.column_index, ctx.effort[sl], self.weights[sl])
            else:
                add_disabled_wrench_cost(qp, c)


@dataclasses.dataclass(frozen=True)
class CommandRate:
    """Cost (11e): ``weight |o_dot|^2``, the change of the joint command offset."""
    weight: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        qp.ls.Add(ctx.O, -ctx.o0, self.weight)


@dataclasses.dataclass(frozen=True)
class CommandOffset:
    """Cost (11d): ``weight |o + dt o_dot|^2``, the next offset (radians)."""
    weight: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        dt = ctx.dt
        qp.ls.Add(dt * ctx.O, -(ctx.s.o + dt * ctx.o0), self.weight)


@dataclasses.dataclass(frozen=True, eq=False)
class FreeEffectorTracking:
    """Cost (11c): each free effector of the flexible model follows its pose in q_d
    (feet: orientation and position, hands: position); an enabled point contact's
    orientation follows q_d's."""
    foot_pose_weights: np.ndarray     # (6,) [orientation x3, position x3]
    hand_position_weight: float
    enabled_hand_orientation_weight: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        ls, J_W, R_E, p_E, R_d, p_d = qp.ls, ctx.J_W, ctx.R_E, ctx.p_E, ctx.R_d, ctx.p_d
        u = ctx.u_cols
        for c in ctx.contacts:
            k = c.index
            if not ctx.s.enabled[k]:
                err = se3.pose_error_unchecked(R_d[k], p_d[k], R_E[k], p_E[k])
                if c.slot.is_plane:
                    ls.Add(J_W[k], err / ctx.dt, self.foot_pose_weights, cols=u)
                else:
                    ls.Add(J_W[k, 3:], err[3:] / ctx.dt, self.hand_position_weight, cols=u)
            elif not c.slot.is_plane:
                e_R = se3.so3_log_unchecked(R_d[k] @ R_E[k].T, se3.LOG_ZERO_BELOW)
                ls.Add(J_W[k, :3], e_R / ctx.dt, self.enabled_hand_orientation_weight,
                       cols=u)


@dataclasses.dataclass(frozen=True, eq=False)
class CommandLimits:
    """Inequality (11h): theta_min <= theta_cmd + dt o_dot <= theta_max together with
    |o + dt o_dot| <= offset_max, on the same rows dt O x (already outside: only moving
    back is allowed)."""
    theta_min: np.ndarray
    theta_max: np.ndarray
    offset_max: float

    def add_to(self, qp: QpAssembly, ctx) -> None:
        dt, s, r, n = ctx.dt, ctx.s, qp.in_row, self.theta_min.size
        base = dt * ctx.o0
        lo = np.maximum(self.theta_min - ctx.theta_cmd, -self.offset_max - s.o) - base
        hi = np.minimum(self.theta_max - ctx.theta_cmd, self.offset_max - s.o) - base
        lo = np.minimum(lo, hi)
        qp.qp.A_in[r:r + n] = dt * ctx.O
        qp.qp.lb[r:r + n], qp.qp.ub[r:r + n] = lo, hi
        qp.in_row = r + n


@dataclasses.dataclass(frozen=True, eq=False)
class FlexTorqueLimits:
    """Inequality (11i): the flexible model's joint torques inside the adaptive limits
    of law (12): |tau_flex + dtau_flex| <= tau_max_tilde, with
    dtau_flex = dt T_J x + t_J - dt K u_J."""
    K: np.ndarray                     # (n,)
    K_sel_uJ: np.ndarray              # (n, nx): K S^T on x = [u; w]

    def add_to(self, qp: QpAssembly, ctx) -> None:
        s, dt, r, n = ctx.s, ctx.dt, qp.in_row, self.K.size
        tau_f = self.K * (ctx.theta_cmd - ctx.theta_flex)
        off = tau_f + ctx.t_J
        lo = -s.tau_max - off
        hi = s.tau_max - off
        lo = np.minimum(lo, hi)
        qp.qp.A_in[r:r + n] = dt * (ctx.T_J - self.K_sel_uJ)
        qp.qp.lb[r:r + n], qp.qp.ub[r:r + n] = lo, hi
        qp.in_row = r + n
