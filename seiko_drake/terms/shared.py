"""QP terms that the Retargeting (QP (9)) and the Controller (QP (11)) share.

Both QPs are in rate form over x = [u; w] and linearise an equilibrium
``A x = -b / dt`` around the current model (the Retargeting's quasi-static one, eq. (9g),
the Controller's flexible one, eq. (5)); the context gives its rows as ``eq_A`` (nv x nx)
and ``eq_b`` (nv).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from seiko_drake.contacts import pose_error
from seiko_drake.terms.base import QpAssembly

__all__ = ["BaseEquilibrium", "FixedContacts", "WrenchRateBounds", "add_disabled_wrench_cost"]


@dataclasses.dataclass(frozen=True)
class BaseEquilibrium:
    """Equality (9g) / (11f): the six floating-base rows of the linearised equilibrium,
    ``eq_A[:6] x = -eq_b[:6] / dt`` (the base is unactuated: no torque balances them)."""

    def add_to(self, qp: QpAssembly, ctx) -> None:
        r = qp.eq_row
        qp.qp.A_eq[r:r + 6] = ctx.eq_A[:6]
        qp.qp.b_eq[r:r + 6] = -ctx.eq_b[:6] / ctx.dt
        qp.eq_row = r + 6


@dataclasses.dataclass(frozen=True)
class FixedContacts:
    """Equality (9h) / (11g): each enabled contact stays at the pose stored when it was
    enabled (``ctx.contact_target[k]``), through its own fixed rows (all six for a plane
    contact, the linear three for a point contact), with the unclamped pose error."""

    def add_to(self, qp: QpAssembly, ctx) -> None:
        row = qp.eq_row
        A_eq, b_eq = qp.qp.A_eq, qp.qp.b_eq
        for c in ctx.contacts:
            k = c.index
            if ctx.enabled[k]:
                err = pose_error(ctx.contact_target[k], ctx.R_E[k], ctx.p_E[k])
                row = c.add_fixed_rows(A_eq, b_eq, row, ctx.J_W[k], err, ctx.dt)
        qp.eq_row = row


@dataclasses.dataclass(frozen=True, eq=False)
class WrenchRateBounds:
    """Bounds on the wrench rates w: zero for a disabled contact (its wrench stays zero,
    so the problem's size never changes), ``+-rate_limit`` (per stacked-wrench row,
    (9m)) for an enabled one, or unbounded when ``rate_limit`` is None."""
    rate_limit: np.ndarray | None = None

    def add_to(self, qp: QpAssembly, ctx) -> None:
        x_lb, x_ub, rate = qp.qp.x_lb, qp.qp.x_ub, self.rate_limit
        for c in ctx.contacts:
            cols = c.columns
            if not ctx.enabled[c.index]:
                x_lb[cols] = 0.0
                x_ub[cols] = 0.0
            elif rate is not None:
                x_lb[cols] = -rate[c.wrench]
                x_ub[cols] = rate[c.wrench]


def add_disabled_wrench_cost(qp: QpAssembly, contact) -> None:
    """A disabled contact's wrench rate gets a unit weight: its w is bounded to zero
    (WrenchRateBounds), the weight only keeps the Hessian positive definite."""
    qp.ls.AddDiagonal(contact.column_index, None, 1.0)
