"""The compiled assembly of each SEIKO QP: its constants, packed once, and one call per tick.

:class:`RetargetingKernel` and :class:`ControllerKernel` pack, when a core is built, what
its terms (seiko_drake.terms) hold as configuration (weights, limits, the contacts' rows
and columns) into the flat arrays of the kernels of seiko_drake.terms.compiled; their
``assemble(ctx)`` then fills the core's QP from the same tick context the terms read,
in one compiled call, and sets its cost with the LeastSquaresStack's one ``MᵀWM``
product. ``assembly: terms`` in a core's config keeps the term objects (the reference;
both paths agree to ~1e-15, tests/test_qp_assembly_kernels.py).
"""
from __future__ import annotations

import types
from typing import Any, Callable

import numpy as np

from seiko_drake import se3
from seiko_drake.errors import ConfigError
from seiko_drake.terms import compiled as K
from seiko_drake.terms.base import QpAssembly

__all__ = ["ASSEMBLY_PATHS", "check_assembly", "RetargetingKernel", "ControllerKernel"]

# The kernels as plain callables (numba's Dispatcher stub types a fixed signature).
_retargeting_qp: Callable[..., Any] = K.retargeting_qp
_controller_qp: Callable[..., Any] = K.controller_qp

#: The ``assembly`` choices of RetargetingConfig / ControllerConfig.
ASSEMBLY_PATHS = ("compiled", "terms")


def check_assembly(owner: str, value: str) -> None:
    """Raises ConfigError unless ``value`` is one of :data:`ASSEMBLY_PATHS`."""
    if value not in ASSEMBLY_PATHS:
        raise ConfigError(f"{owner}.assembly must be one of {ASSEMBLY_PATHS}, got "
                          f"{value!r}")


def _effector_ints(contacts) -> np.ndarray:
    """(ne, 4) int: is_plane, wrench offset, wrench size, cone rows (compiled.IS_PLANE...)."""
    out = np.zeros((len(contacts), 4), dtype=np.int64)
    for c in contacts:
        out[c.index] = (int(c.slot.is_plane), c.slot.offset, c.size, c.cone_size)
    return out


def _cones(contacts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The contacts' stability rows (C, c, dt C), zero-padded to (ne, rows, 6)."""
    rows = max(c.cone_size for c in contacts)
    C = np.zeros((len(contacts), rows, 6))
    c0 = np.zeros((len(contacts), rows))
    dt_C = np.zeros_like(C)
    for c in contacts:
        nr, sz = c.cone_size, c.size
        C[c.index, :nr, :sz] = c.cone.C
        c0[c.index, :nr] = c.cone.c
        dt_C[c.index, :nr, :sz] = c._dt_C
    return C, c0, dt_C


def _identity_rows(ne: int) -> np.ndarray:
    """(ne, 12) pose rows of the identity (contacts.pose_row)."""
    return np.tile(np.concatenate([np.eye(3).ravel(), np.zeros(3)]), (ne, 1))


class _Kernel:
    """The QP arrays a kernel writes, from a core's QpAssembly."""

    def __init__(self, asm: QpAssembly, vJ: np.ndarray, contacts):
        self.asm, qp = asm, asm.qp
        self._out = (*asm.ls.Buffers(), qp.A_eq, qp.b_eq, qp.A_in, qp.lb, qp.ub,
                     qp.x_lb, qp.x_ub)
        self.vJ = np.ascontiguousarray(vJ, dtype=np.int64)
        self.eff_i = _effector_ints(contacts)

    def assemble(self, ctx) -> None:
        """Fills the QP for the tick ``ctx`` (the core's QP context)."""
        raise NotImplementedError

    def warm_up(self, ctx) -> None:
        """One call on ``ctx`` (zero data of a tick's types) when the core is built, so
        that numba compiles or loads the kernel then, not inside a simulation tick; the
        QP is refilled from scratch by every tick."""
        self.assemble(ctx)

    def _finish(self, rows: int, c_diag: float) -> None:
        self.asm.ls.SetFilled(rows, c_diag)
        self.asm.finish()


class RetargetingKernel(_Kernel):
    """QP (9) of a SeikoRetargetingCore in one compiled call (its ``_make_terms``)."""

    def __init__(self, core):
        super().__init__(core._asm, core.vJ, core.contacts)
        c = core.config
        # Per effector: pose weights (0:6), wrench weights (6:12), enabled scale (12),
        # nominal f_min (13); the switching accelerations are per axis (core.switch_accel).
        self.eff_f = np.zeros((core.layout.count, 14))
        for k in range(core.layout.count):
            bw = core.base_weights[k]
            self.eff_f[k, 0:6] = core.pose_weights[k]
            self.eff_f[k, 6:6 + bw.size] = bw
            self.eff_f[k, 12:14] = (core.enabled_scale[k], core.nominal_f_min[k])
        self.cone_C, self.cone_c, self.dt_C = _cones(core.contacts)
        self.limits = tuple(np.ascontiguousarray(a, dtype=float) for a in (
            core.w_tau, core.u_max, core.theta_min, core.theta_max, core.rate_limit,
            core.tau_max, core.switch_accel))
        self.par = np.array([core.dt, c.momentum_weight, c.joint_rate_weight,
                             c.posture_weight, c.posture_clamp_rad, c.pose_clamp_rad,
                             c.pose_clamp_m, c.hand_orientation_weight, se3.LOG_ZERO_BELOW,
                             c.disabling_scale, c.push_scale])

    @staticmethod
    def zero_tick(core):
        """A tick of zeros with the types of a real one (for :meth:`warm_up`)."""
        m, ne, z = core.model, core.layout.count, np.zeros
        s = types.SimpleNamespace(
            posture_target=z(m.n), enabled=z(ne, dtype=bool), disabling=z(ne, dtype=bool),
            pushing=z(ne, dtype=bool), f_min=z(ne), lam=z(core.m), w=z(core.m),
            push_target=z(core.m), contact_target=_identity_rows(ne))
        J_W = m.frame_jacobians()
        R_E, p_E = m.effector_poses()
        return types.SimpleNamespace(
            s=s, model=m, J_W=J_W, R_E=R_E, p_E=p_E, eq_A=z((core.nv, core.nx)),
            eq_b=z(core.nv), theta=z(m.n), targets=np.tile(np.eye(4), (ne, 1, 1)))

    def assemble(self, ctx) -> None:
        """Fills the QP for the tick ``ctx`` (a RetargetingQpContext)."""
        s = ctx.s
        rows, c_diag, _, _ = _retargeting_qp(
            *self._out, self.vJ, ctx.model.centroidal_momentum_matrix(), ctx.J_W,
            ctx.R_E, ctx.p_E, ctx.eq_A, ctx.eq_b, ctx.theta, s.posture_target,
            ctx.targets, s.enabled, s.disabling, s.pushing, s.f_min, s.lam, s.w,
            s.push_target, s.contact_target, self.eff_i, self.eff_f, self.cone_C,
            self.cone_c, self.dt_C, *self.limits, self.par)
        self._finish(rows, c_diag)


class ControllerKernel(_Kernel):
    """QP (11) of a SeikoControllerCore in one compiled call (its ``_make_terms``)."""

    def __init__(self, core):
        super().__init__(core._asm, core.vJ, core.contacts)
        c = core.config
        self.torque_limits = bool(c.torque_limits)
        self.effort_weights = np.ascontiguousarray(core.effort_weights, dtype=float)
        self.foot_pose_weights = np.array([c.foot_orientation_weight] * 3
                                          + [c.foot_position_weight] * 3)
        self.gains = tuple(np.ascontiguousarray(a, dtype=float) for a in (
            core.K, core.K_inv, core.theta_min, core.theta_max))
        self.par = np.array([core.dt, c.base_weight, c.command_rate_weight,
                             c.command_offset_weight, c.hand_position_weight,
                             c.enabled_hand_orientation_weight, se3.LOG_ZERO_BELOW,
                             c.offset_max])

    @staticmethod
    def zero_tick(core):
        """A tick of zeros with the types of a real one (for :meth:`warm_up`)."""
        m, ne, z = core.model, core.layout.count, np.zeros
        s = types.SimpleNamespace(o=z(m.n), tau_max=z(m.n), enabled=z(ne, dtype=bool),
                                  contact_target=_identity_rows(ne))
        R_E, p_E = m.effector_poses()
        R_d, p_d = m.effector_poses_at(m.default_configuration(core.layout.support_name()))
        return types.SimpleNamespace(
            s=s, eq_A=z((core.nv, core.nx)), eq_b=z(core.nv), J_W=m.frame_jacobians(),
            R_E=R_E, p_E=p_E, R_d=R_d, p_d=p_d, effort=z(core.m), theta_cmd=z(m.n),
            theta_flex=z(m.n))

    def assemble(self, ctx) -> None:
        """Fills the QP for the tick ``ctx`` (a ControllerQpContext)."""
        s = ctx.s
        rows, c_diag, _, _ = _controller_qp(
            *self._out, self.vJ, ctx.eq_A, ctx.eq_b, ctx.J_W, ctx.R_E, ctx.p_E, ctx.R_d,
            ctx.p_d, ctx.effort, ctx.theta_cmd, ctx.theta_flex, s.o, s.tau_max, s.enabled,
            s.contact_target, self.eff_i, self.effort_weights, self.foot_pose_weights,
            *self.gains, self.par, self.torque_limits)
        self._finish(rows, c_diag)
