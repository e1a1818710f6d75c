"""The QP under assembly and the interface of its terms.

Each SEIKO QP is a list of terms (a cost, a group of equality or inequality rows, or
variable bounds); each term is a small frozen dataclass (its configuration) with one
``add_to(qp, ctx)`` that writes its part for the current tick. The Retargeting and the
Controller share the terms that are the same in both (seiko_drake.terms.shared).
"""
from __future__ import annotations

from typing import Any, Protocol

from seiko_drake.qp import DenseQp, LeastSquaresStack

__all__ = ["QpAssembly", "QpTerm", "assemble"]


class QpAssembly:
    """A fixed-size QP being filled for one tick.

    Costs go to ``ls`` (a LeastSquaresStack, added to the QP in one product at the end);
    equality and inequality rows are appended from the row cursors ``eq_row`` and
    ``in_row``; bounds are written in ``qp.x_lb`` / ``qp.x_ub``. :meth:`begin` resets all
    of it (unused rows are neutral, bounds infinite).
    """

    def __init__(self, qp: DenseQp, max_cost_rows: int):
        self.qp = qp
        self.ls = LeastSquaresStack(qp.num_vars(), max_cost_rows)
        self.eq_row = 0
        self.in_row = 0

    def begin(self) -> None:
        self.ls.Clear()
        self.qp.NeutralizeEqualities()
        self.qp.NeutralizeInequalities()
        self.qp.ClearBounds()
        self.eq_row = 0
        self.in_row = 0

    def finish(self) -> None:
        """Sets the QP's cost from the collected cost terms."""
        self.ls.AccumulateInto(self.qp)


class QpTerm(Protocol):
    """One term of a QP: its configuration (the dataclass fields) and ``add_to``."""

    def add_to(self, qp: QpAssembly, ctx: Any) -> None:
        """Writes this term's part of the QP for the tick described by ``ctx``."""


def assemble(qp: QpAssembly, terms, ctx) -> None:
    """Fills ``qp`` with ``terms`` in order (costs keep their order in the sums)."""
    qp.begin()
    for term in terms:
        term.add_to(qp, ctx)
    qp.finish()
