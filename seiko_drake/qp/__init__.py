"""The dense QP layer shared by the SEIKO Retargeting and Controller systems.

Both SEIKO QPs (docs/algorithm.md#qp-form-and-solvers) have the same shape: a dense weighted
least-squares cost, a few equality rows and a few hundred one-sided inequality rows, solved
every tick at 500 Hz. This module holds one such QP with *fixed sizes*,

.. math::

    \\min_x \\; \\tfrac12 x^\\top H x + g^\\top x + c
    \\quad\\text{s.t.}\\quad A_{eq} x = b_{eq},\\qquad
    lb \\le A_{in} x \\le ub,\\qquad x_{lb} \\le x \\le x_{ub},

(``lb``/``ub``/``x_lb``/``x_ub`` may hold ``∓inf``), formulated once as a Drake
``MathematicalProgram`` and solved by a strategy chosen by a config string:

- ``"daqp"`` (default): the dual active-set solver DAQP called directly on the numpy
  matrices, warm-started from the previous tick's active set. On the 56-variable
  Controller-shaped QP (examples/benchmark_qp.py) the bare daqp call took ~0.15 ms and
  ``DenseQp.Solve`` (with input and accuracy checks) ~0.2-0.3 ms median;
- ``"clarabel"`` (the reference; see :data:`kClarabelReferenceOptions`), ``"osqp"``,
  ``"gurobi"``, ``"mosek"``: Drake's own solver interfaces on the ``MathematicalProgram``
  (4-10 ms for Clarabel on the same QP; Gurobi/Mosek need a licence).

Typical tick::

    qp = DenseQp(num_vars=56, max_eq=24, max_in=224, solver="daqp")
    ...
    qp.ClearCost()
    qp.AddLeastSquaresTerm(J, target, weights)          # H += JᵀWJ, g -= JᵀW target
    qp.A_eq[:6] = A_base; qp.b_eq[:6] = -b_base / dt     # fill rows in place
    qp.NeutralizeEqualities(6)                          # rows 6.. become 0 = 0
    result = qp.Solve()
    if not result.success:
        ...hold the last command; diagnostics.Record(result) counts the failure...

A fixed-structure per-tick cost is cheaper assembled with :class:`LeastSquaresStack`
(terms collected as rows, one ``MᵀWM`` product into ``H``, diagonal terms straight onto
its diagonal) than with one ``AddLeastSquaresTerm`` per term; both give the same cost.

Sizes never change: unused rows are *neutralised* (equality rows ``0·x = 0``, inequality
rows ``0·x`` in ``[-inf, inf]``), so contacts switching on and off never rebuild the
program nor lose the solver's warm start. The Drake program is built once in the
constructor; its bindings are updated in place (``UpdateCoefficients``/``set_bounds``,
never symbolic expressions) just before a Drake solver runs, or when :meth:`DenseQp.prog`
is asked for it (the daqp path does not pay for that update). :meth:`DenseQp.GetMatrices`
returns a copy of the numeric problem for tests and debugging ("build separately from
solve", as pink's ``build_ik``).

QP-based systems are double-only: nothing here supports AutoDiff or symbolic scalars.

Modules: :mod:`~seiko_drake.qp.problem` (the arrays and their filling),
:mod:`~seiko_drake.qp.dense_qp` (DenseQp: the program and the solve),
:mod:`~seiko_drake.qp.strategies` (daqp and Drake solvers), :mod:`~seiko_drake.qp.checks`
(input and accuracy checks), :mod:`~seiko_drake.qp.least_squares` (cost assembly),
:mod:`~seiko_drake.qp.diagnostics` (results and the diagnostics vector). Random feasible
test problems with a known optimum are generated in ``tests/qp_data.py``.
"""
from __future__ import annotations

from seiko_drake.qp.dense_qp import DenseQp
from seiko_drake.qp.diagnostics import (
    InitialQpDiagnostics,
    QpDiagnostics,
    QpResult,
    RecordQpDiagnostics,
    kDiagnosticsNames,
    kDiagnosticsSize,
    kStatusCodes,
)
from seiko_drake.qp.least_squares import AccumulateLeastSquares, LeastSquaresStack
from seiko_drake.qp.problem import QpData, QpMatrices
from seiko_drake.qp.strategies import kClarabelReferenceOptions, kSolverNames

__all__ = [
    "kSolverNames",
    "kClarabelReferenceOptions",
    "kStatusCodes",
    "kDiagnosticsNames",
    "kDiagnosticsSize",
    "QpMatrices",
    "QpData",
    "QpResult",
    "QpDiagnostics",
    "InitialQpDiagnostics",
    "RecordQpDiagnostics",
    "DenseQp",
    "AccumulateLeastSquares",
    "LeastSquaresStack",
]
