"""The dense QP layer shared by the SEIKO Retargeting and Controller systems.

Both SEIKO QPs (seiko-reference.md §2 "QP form") have the same shape: a dense weighted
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
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Mapping, NamedTuple

import numpy as np

from seiko_drake.errors import ConfigError, QpFailure

__all__ = [
    "kSolverNames",
    "kClarabelReferenceOptions",
    "kStatusCodes",
    "kDiagnosticsNames",
    "kDiagnosticsSize",
    "QpMatrices",
    "QpResult",
    "QpDiagnostics",
    "InitialQpDiagnostics",
    "RecordQpDiagnostics",
    "DenseQp",
    "AccumulateLeastSquares",
    "LeastSquaresStack",
    "MakeRandomFeasibleQpSequence",
]

#: Solve strategies accepted by :class:`DenseQp` (the ``solver`` config string).
kSolverNames = ("daqp", "clarabel", "osqp", "gurobi", "mosek")

#: Clarabel options that make it a usable *reference* on condition-1e7 QPs. With Drake's
#: defaults (gap/feasibility tolerances 1e-8) Clarabel's x was only within ~1e-4 (relative)
#: of the known optimum of :func:`MakeRandomFeasibleQpSequence` problems; with these it
#: was within ~1e-9..5e-8 (up to ~2e-6 on degenerate ticks), at ~1.2x the time.
kClarabelReferenceOptions: dict[str, float] = {
    "tol_gap_abs": 1e-12,
    "tol_gap_rel": 1e-12,
    "tol_feas": 1e-12,
    "tol_ktratio": 1e-10,
}

#: Status string -> numeric code (used on the diagnostics port). 0 is the only success.
kStatusCodes: dict[str, int] = {
    "solved": 0,
    "infeasible": 1,
    "unbounded": 2,
    "infeasible_or_unbounded": 3,
    "iteration_limit": 4,
    "invalid_input": 5,
    "nonconvex": 6,
    "inaccurate": 7,
    "solver_error": 8,
    "not_solved": 9,
}

#: Numeric code -> status string (first name of each code).
_kStatusNames: dict[int, str] = {}
for _name, _code in kStatusCodes.items():
    _kStatusNames.setdefault(_code, _name)

_kInf = math.inf
# DAQP constraint-sense bits (daqp constants.h).
_kDaqpEquality = 5  # ACTIVE | IMMUTABLE
_kDaqpInf = 1e30  # DAQP treats |bound| >= 1e30 as infinite
_kDaqpExitStatus = {
    2: "solved",  # soft optimal (no soft constraints are used here)
    1: "solved",
    -1: "infeasible",
    -2: "solver_error",  # cycling
    -3: "unbounded",
    -4: "iteration_limit",
    -5: "nonconvex",
    -6: "infeasible",  # overdetermined initial working set: inconsistent equalities
    -7: "iteration_limit",  # time limit
}
_kDaqpSettings = (
    "primal_tol", "dual_tol", "zero_tol", "pivot_tol", "progress_tol", "cycle_tol",
    "iter_limit", "fval_bound", "eps_prox", "eta_prox", "rho_soft", "rel_subopt",
    "abs_subopt", "sing_tol", "refactor_tol", "time_limit", "eq_reduction",
)


class QpMatrices(NamedTuple):
    """A copy of the numeric problem (see :meth:`DenseQp.GetMatrices`)."""

    H: np.ndarray
    g: np.ndarray
    c: float
    A_eq: np.ndarray
    b_eq: np.ndarray
    A_in: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    x_lb: np.ndarray
    x_ub: np.ndarray


@dataclasses.dataclass
class QpResult:
    """The outcome of :meth:`DenseQp.Solve`, the same for every solve strategy.

    Attributes:
        x: the solution, or ``None`` when ``success`` is False (never NaN: the caller holds
            its last state).
        status: one of :data:`kStatusCodes` (``"solved"`` on success).
        success: True iff the solver reported an optimum, the inputs were finite and the
            solution passed the feasibility check.
        iterations: solver iterations (active-set changes for daqp, interior-point
            iterations for Clarabel, ADMM iterations for OSQP); -1 when not reported.
        solve_time: wall-clock seconds of the whole ``Solve`` call (input checks, data
            transfer, solver).
        objective: ``½xᵀHx + gᵀx + c`` at ``x``; ``inf`` on failure.
        max_violation: largest absolute constraint violation at ``x`` (``inf`` on failure).
        solver: the strategy name that produced it.
        message: a human-readable reason on failure (names the offending array or row).
    """

    x: np.ndarray | None
    status: str
    success: bool
    iterations: int
    solve_time: float
    objective: float
    max_violation: float
    solver: str
    message: str = ""

    @property
    def status_code(self) -> int:
        return kStatusCodes.get(self.status, kStatusCodes["solver_error"])

    def ThrowIfFailed(self) -> "QpResult":
        """Raises :class:`QpFailure` (carrying ``status``) if the solve failed."""
        if not self.success:
            raise QpFailure(
                f"QP solve with '{self.solver}' failed: {self.status}"
                + (f" ({self.message})" if self.message else ""),
                status=self.status,
            )
        return self


#: Layout of the QP diagnostics vector (:func:`RecordQpDiagnostics`, a fixed-size
#: diagnostics output port). Inf is written as 1e300, so the vector is always finite.
kDiagnosticsNames = (
    "success",               # 0: 1.0 if the last solve succeeded, else 0.0
    "status_code",           # 1: kStatusCodes[last status] (0 = solved)
    "iterations",            # 2: last solve's iterations (-1 if not reported)
    "solve_time",            # 3: last solve's wall-clock time [s]
    "objective",             # 4: last objective (1e300 on failure)
    "max_violation",         # 5: last max absolute constraint violation (1e300 on failure)
    "num_solves",            # 6: cumulative solve count
    "num_failures",          # 7: cumulative failure count
    "consecutive_failures",  # 8: failures since the last success
    "max_solve_time",        # 9: largest solve_time so far [s]
)
kDiagnosticsSize = len(kDiagnosticsNames)
_kDiagnosticsBig = 1e300
_kDiag = {name: i for i, name in enumerate(kDiagnosticsNames)}


def InitialQpDiagnostics() -> np.ndarray:
    """The diagnostics vector before any solve (status ``"not_solved"``)."""
    v = np.zeros(kDiagnosticsSize)
    v[_kDiag["status_code"]] = kStatusCodes["not_solved"]
    v[_kDiag["iterations"]] = -1
    v[_kDiag["objective"]] = _kDiagnosticsBig
    v[_kDiag["max_violation"]] = _kDiagnosticsBig
    return v


def RecordQpDiagnostics(vector: np.ndarray, result: QpResult) -> np.ndarray:
    """Updates a :data:`kDiagnosticsNames` vector in place with one solve; returns it.

    Meant for a LeafSystem that keeps the vector in its discrete state (so counters
    survive context cloning) and exports it with ``DeclareStateOutputPort``: in the
    update event, copy the previous value, call this, and write it back.
    """
    v = vector
    v[0] = 1.0 if result.success else 0.0
    v[1] = result.status_code
    v[2] = result.iterations
    v[3] = result.solve_time
    v[4] = min(result.objective, _kDiagnosticsBig)
    v[5] = min(result.max_violation, _kDiagnosticsBig)
    v[6] += 1
    if result.success:
        v[8] = 0
    else:
        v[7] += 1
        v[8] += 1
    v[9] = max(v[9], result.solve_time)
    return v


def _DiagnosticsField(name: str, kind):
    index = _kDiag[name]

    def get(self):
        value = float(self._v[index])
        if kind is bool:
            return value == 1.0
        if kind is int:
            return int(value)
        return _kInf if value >= _kDiagnosticsBig else value

    def set(self, value):
        if kind is float:
            value = min(float(value), _kDiagnosticsBig)
        self._v[index] = float(value)

    return property(get, set, doc=f"entry {index} ({name!r}) of the vector")


class QpDiagnostics:
    """Running record of QP solves, exportable as a fixed-size numeric vector.

    A thin holder of the :data:`kDiagnosticsNames` vector for code that is not a Drake
    system (inside a LeafSystem prefer keeping the vector in the context, see
    :func:`RecordQpDiagnostics`), with named accessors that read and write the vector
    (``num_failures``, ``last_success``, ...; ``last_status`` also sets ``status_code``).
    """

    def __init__(self):
        self._v = InitialQpDiagnostics()
        self._last_status = "not_solved"

    def Reset(self) -> None:
        self._v[:] = InitialQpDiagnostics()
        self.last_status = "not_solved"

    def Record(self, result: QpResult) -> None:
        RecordQpDiagnostics(self._v, result)
        self.last_status = result.status

    def CopyToVector(self, out: np.ndarray | None = None) -> np.ndarray:
        """Writes the :data:`kDiagnosticsNames` layout into ``out`` (or a new vector)."""
        if out is None:
            return self._v.copy()
        out[:] = self._v
        return out

    def SetFromVector(self, vector: np.ndarray) -> None:
        """Restores the record from a :data:`kDiagnosticsNames` vector (e.g. the value
        kept in a LeafSystem's discrete state)."""
        self._v[:] = vector
        code = int(self._v[_kDiag["status_code"]])
        self.last_status = _kStatusNames.get(code, "solver_error")

    last_success = _DiagnosticsField("success", bool)
    last_iterations = _DiagnosticsField("iterations", int)
    last_solve_time = _DiagnosticsField("solve_time", float)
    last_objective = _DiagnosticsField("objective", float)
    last_max_violation = _DiagnosticsField("max_violation", float)
    num_solves = _DiagnosticsField("num_solves", int)
    num_failures = _DiagnosticsField("num_failures", int)
    consecutive_failures = _DiagnosticsField("consecutive_failures", int)
    max_solve_time = _DiagnosticsField("max_solve_time", float)

    @property
    def last_status(self) -> str:
        return self._last_status

    @last_status.setter
    def last_status(self, status: str) -> None:
        self._last_status = status
        self._v[_kDiag["status_code"]] = kStatusCodes.get(status, kStatusCodes["solver_error"])


def AccumulateLeastSquares(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    b: np.ndarray | None = None,
    weight: float | np.ndarray = 1.0,
    cols: slice | None = None,
    scratch: np.ndarray | None = None,
    scratch_hessian: np.ndarray | None = None,
) -> float:
    """Adds the term ``½‖A x[cols] − b‖²_W`` (W = diag(weight)) to a QP cost, in place.

    With the cost written ``½xᵀHx + gᵀx + c``, the term ``½‖A x − b‖²_W`` contributes
    ``H[cols, cols] += AᵀWA``, ``g[cols] −= AᵀWb`` and ``c += ½ bᵀWb``, i.e. the QP
    minimises ``½ Σ_k ‖A_k x − b_k‖²_{W_k}`` (same minimiser as SEIKO's
    ``Σ_k ‖A_k x − b_k‖²_{W_k}``).

    Args:
        H: (n, n) Hessian, updated in place.
        g: (n,) gradient, updated in place.
        A: (r, k) residual Jacobian; ``k`` is the width of ``cols`` (n if ``cols`` is None).
        b: (r,) target, or None for zero.
        weight: scalar or (r,) non-negative diagonal weights.
        cols: the contiguous block of variables the term applies to (None = all).
        scratch: optional (≥r, ≥k) float buffer for ``W A``, and
        scratch_hessian: optional (≥k, ≥k) float buffer for ``AᵀWA``; with both the
            call allocates only a k-vector.

    Returns:
        The constant ``½ bᵀWb`` (add it to ``c`` to keep the objective equal to the
        least-squares value; it does not change the minimiser).
    """
    if cols is None:
        Hb, gb = H, g
    else:
        Hb, gb = H[cols, cols], g[cols]
    r, k = A.shape
    if Hb.shape != (k, k):
        raise ConfigError(
            f"AccumulateLeastSquares: A has {k} columns but the variable block has "
            f"{Hb.shape[0]}"
        )
    w_is_scalar = np.ndim(weight) == 0
    if not w_is_scalar and np.shape(weight) != (r,):
        raise ConfigError(
            f"AccumulateLeastSquares: weight must be a scalar or have {r} entries, "
            f"got shape {np.shape(weight)}"
        )
    if scratch is not None and scratch.shape[0] >= r and scratch.shape[1] >= k:
        WA = scratch[:r, :k]
    else:
        WA = np.empty((r, k))
    if w_is_scalar:
        np.multiply(A, float(weight), out=WA)
    else:
        np.multiply(A, np.asarray(weight)[:, None], out=WA)
    if (scratch_hessian is not None and scratch_hessian.shape[0] >= k
            and scratch_hessian.shape[1] >= k):
        AtWA = np.matmul(A.T, WA, out=scratch_hessian[:k, :k])
    else:
        AtWA = A.T @ WA
    Hb += AtWA
    if b is None:
        return 0.0
    if np.shape(b) != (r,):
        raise ConfigError(
            f"AccumulateLeastSquares: b must have {r} entries, got shape {np.shape(b)}"
        )
    gb -= WA.T @ b  # (W A)ᵀ b = Aᵀ W b
    if w_is_scalar:
        return 0.5 * float(weight) * float(b @ b)
    return 0.5 * float(np.dot(np.asarray(weight) * b, b))


class LeastSquaresStack:
    """A weighted least-squares cost assembled row by row, added to a QP in one product.

    Collects dense terms ``½‖A x[cols] − b‖²_W`` as rows of one preallocated matrix
    ``M`` (with targets and diagonal weights), and diagonal terms ``½ Σ_i w_i (x_i −
    t_i)²`` (regularisation, per-variable targets) in two vectors, then
    :meth:`AccumulateInto` sets the QP's cost to their sum:

        H = MᵀWM + diag(d),   g = −MᵀWb − d∘t,   c = ½ bᵀWb + ½ Σ d t²

    — the same cost as one :meth:`DenseQp.AddLeastSquaresTerm` /
    :meth:`DenseQp.AddRegularization` call per term (the sums are only grouped
    differently), for one matrix product per tick instead of one per term, and no
    Hessian-sized products for diagonal terms. Meant for the per-tick assembly of
    fixed-structure QPs: rows are copied in place (the slice assignment checks the
    shapes), nothing else is validated; :meth:`DenseQp.Solve` checks the result.

    Args:
        num_vars: size of x.
        max_rows: capacity of dense rows.
    """

    def __init__(self, num_vars: int, max_rows: int):
        n = int(num_vars)
        self._n = n
        self._M = np.zeros((int(max_rows), n))
        self._b = np.zeros(int(max_rows))
        self._w = np.zeros(int(max_rows))
        self._rows = 0
        self._d = np.zeros(n)     # diagonal weights
        self._dt = np.zeros(n)    # diagonal weights x targets
        self._c_diag = 0.0
        self._diag = np.diag_indices(n)

    def Clear(self) -> None:
        """Removes every term (start of a tick)."""
        self._rows = 0
        self._d.fill(0.0)
        self._dt.fill(0.0)
        self._c_diag = 0.0

    def Add(self, A: np.ndarray, b: np.ndarray | None = None,
            weight: float | np.ndarray = 1.0, cols: slice | None = None) -> None:
        """Adds ``½‖A x[cols] − b‖²_W`` (``b`` None = 0; ``weight`` scalar or per row)."""
        i = self._rows
        r = A.shape[0]
        if i + r > self._M.shape[0]:
            raise ConfigError(f"LeastSquaresStack: more than {self._M.shape[0]} rows")
        block = self._M[i:i + r]
        if cols is None:
            block[:] = A
        else:
            block.fill(0.0)
            block[:, cols] = A
        self._b[i:i + r] = 0.0 if b is None else b
        self._w[i:i + r] = weight
        self._rows = i + r

    def AddDiagonal(self, index, target: np.ndarray | None = None,
                    weight: float | np.ndarray = 1.0) -> None:
        """Adds ``½ Σ_i weight_i (x_i − target_i)²`` over the variables ``index`` (a
        slice or an integer array without repeats; ``target`` None = 0)."""
        self._d[index] += weight
        if target is not None:
            wt = weight * np.asarray(target)
            self._dt[index] += wt
            self._c_diag += 0.5 * float(wt @ target)

    def AccumulateInto(self, qp: "DenseQp") -> None:
        """Sets the cost of ``qp`` (H, g, c) to the collected terms."""
        r = self._rows
        M, b, w = self._M[:r], self._b[:r], self._w[:r]
        WM = M * w[:, None]
        H = qp.H
        np.matmul(M.T, WM, out=H)
        H[self._diag] += self._d
        g = qp.g
        np.matmul(b, WM, out=g)
        g += self._dt
        np.negative(g, out=g)
        qp.c = 0.5 * float((w * b) @ b) + self._c_diag


# --------------------------------------------------------------------------- strategies


class _DaqpStrategy:
    """Calls ``daqp.solve`` on the stacked matrices, warm-started with the previous duals.

    DAQP's layout: the first ``n`` entries of ``bupper``/``blower`` are simple bounds on x,
    the remaining ones apply to the rows of ``A = [A_eq; A_in]``; equality rows carry sense
    5 (active and immutable). Warm start: the previous solution's multipliers
    (``dual_start``) select the initial working set. daqp 0.11.0's stateless ``solve`` with
    ``dual_start`` measured faster than its ``Model.update`` + ``solve`` for this problem
    size (the setup is dominated by the Cholesky factor and ``A R⁻¹``, which both redo).
    """

    name = "daqp"

    def __init__(self, options: Mapping[str, float] | None):
        try:
            import daqp  # noqa: F401  (imported lazily: a Drake-only user needs no daqp)
        except ImportError as e:  # pragma: no cover - daqp is a declared dependency
            raise ConfigError(f"solver 'daqp' requested but daqp is not installed: {e}")
        self._daqp = daqp
        options = dict(options or {})
        for key in options:
            if key not in _kDaqpSettings:
                raise ConfigError(
                    f"unknown daqp option '{key}'; valid: {', '.join(_kDaqpSettings)}"
                )
        self._options = options
        self._lam = None  # previous multipliers (None = cold start)
        self._lam_ws = None

    def ResetWarmStart(self) -> None:
        self._lam = None

    def Solve(self, qp: "DenseQp"):
        bu, bl = qp._bu_all, qp._bl_all
        dual_start = None
        if self._lam is not None:
            # Do not ask for a bound to be active that has since become infinite.
            lam = self._lam_ws
            np.copyto(lam, self._lam)
            lam[(lam > 0.0) & (bu >= _kDaqpInf)] = 0.0
            lam[(lam < 0.0) & (bl <= -_kDaqpInf)] = 0.0
            dual_start = lam
        x, _, flag, info = self._daqp.solve(
            qp._H, qp._g, qp._A_all, bu, bl, qp._sense, dual_start=dual_start,
            **self._options,
        )
        iterations = int(info["iterations"])
        if flag < 0 and dual_start is not None:
            # A stale working set can be rank deficient: retry from scratch once.
            x, _, flag, info = self._daqp.solve(
                qp._H, qp._g, qp._A_all, bu, bl, qp._sense, **self._options
            )
            iterations += int(info["iterations"])
        status = _kDaqpExitStatus.get(int(flag), "solver_error")
        if status == "solved":
            self._lam = np.array(info["lam"], dtype=float)
            if self._lam_ws is None:
                self._lam_ws = np.empty_like(self._lam)
            return x, status, iterations, ""
        self._lam = None
        return None, status, iterations, f"daqp exitflag {int(flag)}"


class _DrakeStrategy:
    """Solves the ``MathematicalProgram`` with one of Drake's solver interfaces.

    The solver and its ``SolverOptions`` are instantiated once; each call updates the
    program's bindings in place and passes the previous solution as the initial guess
    (used by OSQP; ignored by Clarabel).
    """

    def __init__(self, name: str, options: Mapping[str, float | int | str] | None):
        from pydrake.solvers import (
            ClarabelSolver, GurobiSolver, MosekSolver, OsqpSolver, SolverOptions,
        )

        classes = {
            "clarabel": ClarabelSolver,
            "osqp": OsqpSolver,
            "gurobi": GurobiSolver,
            "mosek": MosekSolver,
        }
        cls = classes[name]
        self.name = name
        self._solver = cls()
        if not (self._solver.available() and self._solver.enabled()):
            raise ConfigError(
                f"QP solver '{name}' ({cls.__name__}) is not usable in this Drake build: "
                f"available()={self._solver.available()}, "
                f"enabled()={self._solver.enabled()}"
                + (" (it needs a licence; see the solver's Drake documentation)"
                   if name in ("gurobi", "mosek") else "")
                + "; use one of 'daqp', 'clarabel', 'osqp'"
            )
        self._options = SolverOptions()
        for key, value in dict(options or {}).items():
            if isinstance(value, (bool, np.bool_, np.integer)):
                value = int(value)
            elif isinstance(value, np.floating):
                value = float(value)
            if not isinstance(key, str) or not isinstance(value, (int, float, str)):
                raise ConfigError(
                    f"{name} option {key!r}: value {value!r} must be an int, float or str"
                )
            self._options.SetOption(cls.id(), key, value)
        self._x_prev = None

    def ResetWarmStart(self) -> None:
        self._x_prev = None

    def Solve(self, qp: "DenseQp"):
        from pydrake.solvers import SolutionResult

        try:
            qp.SyncProgram()
            result = self._solver.Solve(qp._prog, self._x_prev, self._options)
        except (RuntimeError, ValueError) as e:  # e.g. a bad solver option
            self._x_prev = None
            return None, "solver_error", -1, f"{self.name}: {e}"
        details = result.get_solver_details()
        iterations = -1
        for attr in ("iterations", "iter"):
            if hasattr(details, attr):
                iterations = int(getattr(details, attr))
                break
        sr = result.get_solution_result()
        if result.is_success():
            x = np.asarray(result.GetSolution(qp._x), dtype=float)
            self._x_prev = x
            return x, "solved", iterations, ""
        self._x_prev = None
        status = {
            SolutionResult.kInfeasibleConstraints: "infeasible",
            SolutionResult.kUnbounded: "unbounded",
            SolutionResult.kDualInfeasible: "infeasible_or_unbounded",
            SolutionResult.kInfeasibleOrUnbounded: "infeasible_or_unbounded",
            SolutionResult.kIterationLimit: "iteration_limit",
            SolutionResult.kInvalidInput: "invalid_input",
        }.get(sr, "solver_error")
        return None, status, iterations, f"{self.name}: {sr.name}"


def _CheckSolverName(name) -> str:
    if not isinstance(name, str) or name.lower() not in kSolverNames:
        raise ConfigError(
            f"unknown QP solver {name!r}; valid: {', '.join(kSolverNames)}"
        )
    return name.lower()


def _MakeStrategy(name: str, options):
    name = _CheckSolverName(name)
    if name == "daqp":
        return _DaqpStrategy(options)
    return _DrakeStrategy(name, options)


# --------------------------------------------------------------------------- the QP


class DenseQp:
    """A fixed-size dense QP, formulated once as a Drake MathematicalProgram.

    .. math::

        \\min_x \\; \\tfrac12 x^\\top H x + g^\\top x + c \\quad\\text{s.t.}\\quad
        A_{eq} x = b_{eq},\\; lb \\le A_{in} x \\le ub,\\; x_{lb} \\le x \\le x_{ub}

    with ``x ∈ R^num_vars``, ``max_eq`` equality rows and ``max_in`` inequality rows.
    H must be symmetric positive semidefinite; positive definite (every variable carries a
    weight, as in SEIKO §7) is the fast case for daqp, which otherwise switches to
    proximal-point iterations. daqp reads the upper triangle of H only.

    The numeric data live in preallocated numpy arrays exposed as attributes (``H``,
    ``g``, ``A_eq``, ``b_eq``, ``A_in``, ``lb``, ``ub``, ``x_lb``, ``x_ub``; write into
    them, e.g. ``qp.A_in[10:28] = rows``, they cannot be rebound) and the scalar ``c``;
    :meth:`Update` copies whole arrays in with shape checks. A fresh QP has ``H = 0``,
    ``g = 0``, every row neutralised and ``x`` unbounded.

    The program (see :meth:`prog`) has exactly one quadratic cost, one linear-equality,
    one linear-inequality and one bounding-box binding on the fixed variable vector ``x``;
    they are only ever updated in place.

    Args:
        num_vars: size of x.
        max_eq: number of equality rows (unused ones are neutralised to ``0 = 0``).
        max_in: number of inequality rows (unused ones are ``-inf ≤ 0 ≤ inf``).
        solver: the default solve strategy, one of :data:`kSolverNames`.
        solver_options: options of that strategy (daqp settings such as ``primal_tol``,
            ``iter_limit``; or Drake ``SolverOptions`` key/values for a Drake solver).
        violation_tol: a solution that violates a constraint row by more than this,
            relative to the row's Euclidean norm (bounds: absolute), is reported as failed
            with status ``"inaccurate"`` (catches e.g. OSQP's loose defaults; None
            disables). daqp's own ``primal_tol`` (1e-6) uses the same measure.
        var_name: base name of the Drake decision variables.

    Raises:
        ConfigError: bad sizes, an unknown solver name or option, or a solver that is
            not available/enabled (Gurobi and Mosek need licences).
    """

    def __init__(
        self,
        num_vars: int,
        max_eq: int = 0,
        max_in: int = 0,
        *,
        solver: str = "daqp",
        solver_options: Mapping[str, float | int | str] | None = None,
        violation_tol: float | None = 1e-5,
        var_name: str = "x",
    ):
        from pydrake.solvers import MathematicalProgram

        for label, value, minimum in (
            ("num_vars", num_vars, 1), ("max_eq", max_eq, 0), ("max_in", max_in, 0)
        ):
            if not isinstance(value, (int, np.integer)) or value < minimum:
                raise ConfigError(
                    f"DenseQp: {label} must be an integer >= {minimum}, got {value!r}"
                )
        if violation_tol is not None and not violation_tol > 0:
            raise ConfigError(
                f"DenseQp: violation_tol must be > 0 or None, got {violation_tol!r}"
            )
        n, me, mi = int(num_vars), int(max_eq), int(max_in)
        self._n, self._me, self._mi = n, me, mi
        self._violation_tol = violation_tol

        # Storage laid out for daqp without per-tick copies: A_all = [A_eq; A_in] and
        # bounds = [x bounds; equality rhs; inequality bounds]; the public arrays are views.
        self._H = np.zeros((n, n))
        self._g = np.zeros(n)
        self.c = 0.0
        self._A_all = np.zeros((me + mi, n))
        self._bu_all = np.zeros(n + me + mi)
        self._bl_all = np.zeros(n + me + mi)
        self._sense = np.zeros(n + me + mi, dtype=np.intc)
        self._sense[n:n + me] = _kDaqpEquality
        self._A_eq = self._A_all[:me]
        self._A_in = self._A_all[me:]
        self._x_ub = self._bu_all[:n]
        self._b_eq = self._bu_all[n:n + me]
        self._ub = self._bu_all[n + me:]
        self._x_lb = self._bl_all[:n]
        self._b_eq_lower = self._bl_all[n:n + me]
        self._lb = self._bl_all[n + me:]
        self._scratch = np.empty((max(n, 1), n))
        self._scratch_hessian = np.empty((n, n))
        self._y = np.empty(n + me + mi)  # [x; A_eq x; A_in x] for the violation check
        self._tmp = np.empty(n + me + mi)
        self.Clear()

        # The program: built once, bindings updated in place.
        prog = MathematicalProgram()
        self._x = prog.NewContinuousVariables(n, var_name)
        self._cost = prog.AddQuadraticCost(self._H, self._g, self.c, self._x, is_convex=True)
        self._eq = prog.AddLinearEqualityConstraint(self._A_eq, self._b_eq, self._x)
        self._in = prog.AddLinearConstraint(self._A_in, self._lb, self._ub, self._x)
        self._bb = prog.AddBoundingBoxConstraint(self._x_lb, self._x_ub, self._x)
        for binding, desc in (
            (self._cost, "least-squares cost"), (self._eq, "equalities"),
            (self._in, "inequalities"), (self._bb, "variable bounds"),
        ):
            binding.evaluator().set_description(desc)
        self._prog = prog

        self._strategies: dict[str, object] = {}
        self._options_by_solver: dict[str, dict] = {}
        self._default_solver = "daqp"
        self.SetSolver(solver, solver_options or {})

    # ------------------------------------------------------------------ sizes & arrays
    def num_vars(self) -> int:
        return self._n

    def max_eq(self) -> int:
        return self._me

    def max_in(self) -> int:
        return self._mi

    def solver_name(self) -> str:
        return self._default_solver

    H = property(lambda self: self._H, doc="(n, n) symmetric Hessian (writable in place).")
    g = property(lambda self: self._g, doc="(n,) linear cost term (writable in place).")
    A_eq = property(lambda self: self._A_eq, doc="(max_eq, n) equality rows.")
    b_eq = property(lambda self: self._b_eq, doc="(max_eq,) equality right-hand side.")
    A_in = property(lambda self: self._A_in, doc="(max_in, n) inequality rows.")
    lb = property(lambda self: self._lb, doc="(max_in,) inequality lower bounds (-inf ok).")
    ub = property(lambda self: self._ub, doc="(max_in,) inequality upper bounds (+inf ok).")
    x_lb = property(lambda self: self._x_lb, doc="(n,) variable lower bounds (-inf ok).")
    x_ub = property(lambda self: self._x_ub, doc="(n,) variable upper bounds (+inf ok).")

    def x_vars(self) -> np.ndarray:
        """The Drake decision variables (fixed for the lifetime of the QP)."""
        return self._x

    # ------------------------------------------------------------------ filling
    def ClearCost(self) -> None:
        """Sets ``H = 0``, ``g = 0``, ``c = 0`` (start of a tick's cost accumulation)."""
        self._H.fill(0.0)
        self._g.fill(0.0)
        self.c = 0.0

    def NeutralizeEqualities(self, start: int = 0, stop: int | None = None) -> None:
        """Makes equality rows ``[start, stop)`` the trivial ``0·x = 0``."""
        self._A_eq[start:stop] = 0.0
        self._b_eq[start:stop] = 0.0

    def NeutralizeInequalities(self, start: int = 0, stop: int | None = None) -> None:
        """Makes inequality rows ``[start, stop)`` the trivial ``-inf ≤ 0·x ≤ inf``."""
        self._A_in[start:stop] = 0.0
        self._lb[start:stop] = -_kInf
        self._ub[start:stop] = _kInf

    def ClearBounds(self) -> None:
        """Makes every variable unbounded."""
        self._x_lb.fill(-_kInf)
        self._x_ub.fill(_kInf)

    def Clear(self) -> None:
        """Resets the whole problem to the fresh state (zero cost, no constraints)."""
        self.ClearCost()
        self.NeutralizeEqualities()
        self.NeutralizeInequalities()
        self.ClearBounds()

    def AddLeastSquaresTerm(
        self,
        A: np.ndarray,
        b: np.ndarray | None = None,
        weight: float | np.ndarray = 1.0,
        cols: slice | None = None,
    ) -> None:
        """Adds ``½‖A x[cols] − b‖²_W`` to the cost (see :func:`AccumulateLeastSquares`).

        ``H[cols, cols] += AᵀWA``, ``g[cols] −= AᵀWb``, ``c += ½bᵀWb``; uses internal
        scratch buffers for ``WA`` and ``AᵀWA`` (the first grows once if a term has more
        than ``num_vars`` rows), so a term allocates only a small vector.
        """
        A = np.asarray(A, dtype=float)
        if A.ndim != 2:
            raise ConfigError(f"AddLeastSquaresTerm: A must be 2-D, got shape {A.shape}")
        if A.shape[0] > self._scratch.shape[0]:
            self._scratch = np.empty((A.shape[0], self._n))
        self.c += AccumulateLeastSquares(
            self._H, self._g, A, b, weight, cols, scratch=self._scratch,
            scratch_hessian=self._scratch_hessian,
        )

    def AddRegularization(self, weight: float | np.ndarray, cols: slice | None = None) -> None:
        """Adds ``½ Σ_i weight_i x_i²`` over ``cols`` (``H`` diagonal += weight)."""
        idx = np.arange(self._n)[cols if cols is not None else slice(None)]
        self._H[idx, idx] += weight

    def Update(
        self,
        *,
        H: np.ndarray | None = None,
        g: np.ndarray | None = None,
        c: float | None = None,
        A_eq: np.ndarray | None = None,
        b_eq: np.ndarray | None = None,
        A_in: np.ndarray | None = None,
        lb: np.ndarray | None = None,
        ub: np.ndarray | None = None,
        x_lb: np.ndarray | None = None,
        x_ub: np.ndarray | None = None,
    ) -> None:
        """Copies the given arrays into the problem (the others are left as they are).

        Row blocks may be shorter than the capacity: ``A_eq``/``b_eq`` (and ``A_in``/
        ``lb``/``ub``) with ``k < max`` rows fill rows ``[0, k)`` and neutralise the rest
        of *that* array (zero rows, zero rhs, ∓inf bounds).

        Raises:
            ConfigError: on a shape mismatch (names the argument).
        """
        def put(label, src, dst, rows_may_shrink, fill):
            src = np.asarray(src, dtype=float)
            if src.shape == dst.shape:
                np.copyto(dst, src)
                return
            if (rows_may_shrink and src.ndim == dst.ndim and src.shape[0] <= dst.shape[0]
                    and src.shape[1:] == dst.shape[1:]):
                k = src.shape[0]
                dst[:k] = src
                dst[k:] = fill
                return
            raise ConfigError(
                f"DenseQp.Update: {label} has shape {src.shape}, expected {dst.shape}"
                + (" (or fewer rows)" if rows_may_shrink else "")
            )

        if H is not None:
            put("H", H, self._H, False, 0.0)
        if g is not None:
            put("g", g, self._g, False, 0.0)
        if c is not None:
            self.c = float(c)
        if A_eq is not None:
            put("A_eq", A_eq, self._A_eq, True, 0.0)
        if b_eq is not None:
            put("b_eq", b_eq, self._b_eq, True, 0.0)
        if A_in is not None:
            put("A_in", A_in, self._A_in, True, 0.0)
        if lb is not None:
            put("lb", lb, self._lb, True, -_kInf)
        if ub is not None:
            put("ub", ub, self._ub, True, _kInf)
        if x_lb is not None:
            put("x_lb", x_lb, self._x_lb, False, -_kInf)
        if x_ub is not None:
            put("x_ub", x_ub, self._x_ub, False, _kInf)

    # ------------------------------------------------------------------ inspection
    def GetMatrices(self) -> QpMatrices:
        """A copy of the current numeric problem (for tests and debugging)."""
        return QpMatrices(
            self._H.copy(), self._g.copy(), float(self.c), self._A_eq.copy(),
            self._b_eq.copy(), self._A_in.copy(), self._lb.copy(), self._ub.copy(),
            self._x_lb.copy(), self._x_ub.copy(),
        )

    def SyncProgram(self) -> None:
        """Pushes the numeric arrays into the program's bindings, in place.

        Called automatically before a Drake solver runs and by :meth:`prog`; the daqp
        path skips it (it reads the arrays directly).
        """
        self._cost.evaluator().UpdateCoefficients(
            new_Q=self._H, new_b=self._g, new_c=float(self.c), is_convex=True
        )
        self._eq.evaluator().UpdateCoefficients(Aeq=self._A_eq, beq=self._b_eq)
        self._in.evaluator().UpdateCoefficients(
            new_A=self._A_in, new_lb=self._lb, new_ub=self._ub
        )
        self._bb.evaluator().set_bounds(self._x_lb, self._x_ub)

    def prog(self):
        """The MathematicalProgram, synchronised with the current arrays.

        The same object for the lifetime of this QP (it is never rebuilt). Input checks
        are not applied here: call :meth:`CheckInputs` first if the data may be bad.
        """
        self.SyncProgram()
        return self._prog

    def bindings(self) -> dict:
        """The four bindings: ``cost``, ``equalities``, ``inequalities``, ``bounds``."""
        return {"cost": self._cost, "equalities": self._eq,
                "inequalities": self._in, "bounds": self._bb}

    def ConstraintViolation(self, x: np.ndarray) -> float:
        """Largest absolute violation of any constraint at ``x`` (0 if feasible)."""
        np.copyto(self._b_eq_lower, self._b_eq)
        y, tmp = self._y, self._tmp
        y[:self._n] = x
        np.matmul(self._A_all, x, out=y[self._n:])
        np.subtract(y, self._bu_all, out=tmp)
        viol = float(tmp.max())
        np.subtract(self._bl_all, y, out=tmp)
        return max(viol, float(tmp.max()), 0.0)

    def _CheckAccuracy(self, x: np.ndarray) -> tuple[float, str]:
        """(absolute max violation, "" or a message if a row-normalised violation — the
        excess divided by the row's Euclidean norm, as daqp measures it — exceeds
        ``violation_tol``)."""
        viol = self.ConstraintViolation(x)  # fills self._y
        tol = self._violation_tol
        if tol is None or viol <= tol:
            return viol, ""
        excess = np.maximum(self._y - self._bu_all, self._bl_all - self._y)
        norms = np.ones_like(excess)
        norms[self._n:] = np.maximum(np.linalg.norm(self._A_all, axis=1), 1e-300)
        rel = excess / norms
        i = int(np.argmax(rel))
        if rel[i] <= tol:
            return viol, ""
        lower = self._bl_all[i] - self._y[i] > self._y[i] - self._bu_all[i]
        return viol, (f"constraint {self._RowName(i, lower)} violated by {excess[i]:.3g} "
                      f"(row-normalised {rel[i]:.3g} > violation_tol {tol:.3g})")

    def Objective(self, x: np.ndarray) -> float:
        """``½xᵀHx + gᵀx + c``."""
        return float(0.5 * (x @ (self._H @ x)) + self._g @ x + self.c)

    # ------------------------------------------------------------------ checks
    def _RowName(self, i: int, lower: bool) -> str:
        n, me = self._n, self._me
        if i < n:
            return f"{'x_lb' if lower else 'x_ub'}[{i}]"
        if i < n + me:
            return f"b_eq[{i - n}]"
        return f"{'lb' if lower else 'ub'}[{i - n - me}]"

    def _FindBadInput(self) -> tuple[str, str] | None:
        """(status, message) if the data cannot be solved as given, else None.

        Fast path: one sum over H, g and [A_eq; A_in] (a NaN/inf makes it non-finite) and
        one vectorised test of all bounds; the offending entry is searched for only when
        a test fails. Requires ``_b_eq_lower`` to mirror ``b_eq``.
        """
        total = float(self._H.sum()) + float(self._g.sum()) + float(self._A_all.sum())
        if not math.isfinite(total + self.c):
            for label, arr, offset in (("H", self._H, 0), ("g", self._g, 0),
                                       ("A_eq", self._A_eq, 0), ("A_in", self._A_in, 0)):
                bad = np.argwhere(~np.isfinite(arr))
                if len(bad):
                    where = tuple(int(i) for i in bad[0])
                    return ("invalid_input",
                            f"{label} has {len(bad)} non-finite entries, first at "
                            f"{where if len(where) > 1 else where[0]} "
                            f"({arr[tuple(bad[0])]})")
            if not math.isfinite(self.c):
                return "invalid_input", f"c is not finite ({self.c})"
            # (else the sum merely overflowed: the entries are finite)
        bl, bu = self._bl_all, self._bu_all
        if not (bl.max() < _kInf and bu.min() > -_kInf and np.less_equal(bl, bu).all()):
            # (NaN fails every comparison, so it lands here too)
            bad = np.flatnonzero(~((bl <= bu) & (bl < _kInf) & (bu > -_kInf)))
            for lower, arr in ((True, bl), (False, bu)):
                nan = np.flatnonzero(np.isnan(arr))
                if len(nan):
                    return ("invalid_input",
                            f"{self._RowName(int(nan[0]), lower)} is NaN "
                            f"({len(nan)} NaN entries in that array block)")
            for i in bad:
                i = int(i)
                if bl[i] == _kInf or bu[i] == -_kInf:
                    return ("invalid_input",
                            f"{self._RowName(i, bl[i] == _kInf)} is "
                            f"{'+inf' if bl[i] == _kInf else '-inf'}")
            i = int(bad[0])
            return ("infeasible",
                    f"lower bound {self._RowName(i, True)} = {bl[i]:.6g} exceeds upper "
                    f"bound {self._RowName(i, False)} = {bu[i]:.6g}")
        return None

    def CheckInputs(self) -> None:
        """Raises :class:`ConfigError` naming the array if the data are not solvable as
        given (non-finite entries, NaN or wrong-signed infinite bounds, lb > ub)."""
        np.copyto(self._b_eq_lower, self._b_eq)
        bad = self._FindBadInput()
        if bad is not None:
            raise ConfigError(f"DenseQp: {bad[1]}")

    # ------------------------------------------------------------------ solving
    def _GetStrategy(self, name: str):
        key = _CheckSolverName(name)
        strategy = self._strategies.get(key)
        if strategy is None:
            strategy = _MakeStrategy(key, self._options_by_solver.get(key))
            self._strategies[key] = strategy
        return strategy

    def SetSolverOptions(self, solver: str, solver_options: Mapping | None) -> None:
        """Sets the options of one strategy (a fresh solver instance, cold start).

        Raises:
            ConfigError: unknown solver or option, or solver not available/enabled.
        """
        key = _CheckSolverName(solver)
        strategy = _MakeStrategy(key, solver_options)
        self._options_by_solver[key] = dict(solver_options or {})
        self._strategies[key] = strategy

    def SetSolver(self, solver: str, solver_options: Mapping | None = None) -> None:
        """Changes the default strategy (and, if given, its options)."""
        if solver_options is not None:
            self.SetSolverOptions(solver, solver_options)
        self._default_solver = self._GetStrategy(solver).name

    def ResetWarmStart(self) -> None:
        """Forgets every strategy's warm start (next solve starts cold)."""
        for strategy in self._strategies.values():
            strategy.ResetWarmStart()

    def Solve(self, solver: str | None = None) -> QpResult:
        """Solves the current problem; never raises for bad data, never returns NaN.

        Args:
            solver: override the default strategy for this call (e.g. to compare paths on
                the same data); each strategy keeps its own warm start.

        Returns:
            A :class:`QpResult`. On failure ``x`` is None, ``objective`` and
            ``max_violation`` are inf, and ``status``/``message`` say why (non-finite
            input names the array; ``lb > ub`` names the row).
        """
        t0 = time.perf_counter()
        strategy = self._GetStrategy(solver if solver is not None else self._default_solver)
        np.copyto(self._b_eq_lower, self._b_eq)
        bad = self._FindBadInput()
        if bad is not None:
            strategy.ResetWarmStart()
            return QpResult(None, bad[0], False, 0, time.perf_counter() - t0,
                            _kInf, _kInf, strategy.name, bad[1])
        x, status, iterations, message = strategy.Solve(self)
        if x is not None and not np.isfinite(x).all():
            x, status, message = None, "solver_error", "solver returned a non-finite x"
            strategy.ResetWarmStart()
        objective = violation = _kInf
        if x is not None:
            violation, problem = self._CheckAccuracy(x)
            if problem:
                x, status, message, violation = None, "inaccurate", problem, _kInf
                strategy.ResetWarmStart()
            else:
                objective = self.Objective(x)
        success = x is not None
        return QpResult(x, status, success, iterations, time.perf_counter() - t0,
                        objective, violation, strategy.name, message)


# --------------------------------------------------------------------------- test data


def _AwayFromZero(a: np.ndarray, gap: float) -> np.ndarray:
    return np.where(a < 0.0, np.minimum(a, -gap), np.maximum(a, gap))


def MakeRandomFeasibleQpSequence(
    num_problems: int = 60,
    *,
    num_vars: int = 56,
    num_eq: int = 24,
    num_in: int = 200,
    num_active: int = 18,
    condition: float = 1e7,
    drift: float = 0.02,
    bounded_vars: int = 8,
    num_switching: int = 6,
    lam_scale: float = 1e4,
    row_density: float = 1.0,
    min_activity: float = 0.005,
    seed: int = 0,
):
    """Random, strictly convex, feasible QPs shaped like SEIKO's Controller QP.

    Each problem is built backwards from a known optimum ``x*`` and KKT multipliers, so it
    is feasible and its solution is known: dense ``H = Q diag(logspace(0, log10
    condition)) Qᵀ``, ``num_eq`` equality rows, ``num_in`` one-sided rows ``A_in x ≤ ub``
    (``lb = -inf``) of which ``num_active`` are always active and ``num_switching`` switch
    between active and inactive along the sequence, and box bounds on the first
    ``bounded_vars`` variables (some active). The matrices, the optimum and each
    constraint's "activity" drift slowly (sinusoids of ``k * drift``), so consecutive
    problems differ slightly and the active set changes now and then (exercising warm
    starts). Active multipliers are ``lam_scale * |activity|``, inactive slacks
    ``10 * activity``. ``row_density < 1`` keeps only that fraction of each inequality
    row's entries (at random) (SEIKO's rows are partly sparse; sparse interior-point solvers care,
    dense daqp does not). Activities are kept at least ``min_activity`` away from 0, so a
    switching constraint jumps from slack ``10·min_activity`` to multiplier
    ``lam_scale·min_activity`` instead of passing through a degenerate (weakly active)
    state; ``min_activity=0`` keeps those degenerate ticks (interior-point solvers are
    then only accurate to ~1e-6 there). Meant for tests and benchmarks.

    Yields:
        dicts with keys ``H, g, A_eq, b_eq, A_in, lb, ub, x_lb, x_ub`` and ``x_star``.
    """
    rng = np.random.default_rng(seed)
    n, me, mi = num_vars, num_eq, num_in
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    H = (Q * np.logspace(0.0, np.log10(condition), n)) @ Q.T
    H = 0.5 * (H + H.T)
    A_eq0 = rng.standard_normal((me, n))
    A_in0 = rng.standard_normal((mi, n))
    if row_density < 1.0:  # sparse rows (at least one nonzero each)
        keep = rng.random((mi, n)) < row_density
        keep[np.arange(mi), rng.integers(0, n, mi)] = True
        A_in0 *= keep
    A_in_drift = rng.standard_normal((mi, n))  # keeps the sparsity pattern
    x0 = rng.standard_normal(n)
    nu = rng.standard_normal(me)
    # Constraint "activity" a_i(t) = act0_i + 0.05 sin(t + phase_i): active when < 0.
    # num_active rows are firmly active; num_switching rows cross 0 at a random time
    # inside the sequence (so the active set does change).
    num_active = min(num_active, mi)
    num_switching = min(num_switching, mi - num_active)
    phase = rng.uniform(0.0, 2 * np.pi, mi)
    perm = rng.permutation(mi)
    act0 = rng.uniform(0.06, 1.0, mi)
    act0[perm[:num_active]] = rng.uniform(-1.0, -0.06, num_active)
    switching = perm[num_active:num_active + num_switching]
    t_cross = rng.uniform(0.1, 0.9, num_switching) * num_problems * drift
    act0[switching] = -0.05 * np.sin(t_cross + phase[switching])
    nb = min(bounded_vars, n)
    bact0 = rng.uniform(-0.4, 0.6, nb)
    bphase = rng.uniform(0.0, 2 * np.pi, nb)
    bside = rng.choice([-1.0, 1.0], nb)  # which bound may become active
    for k in range(num_problems):
        t = k * drift
        s = 0.05 * np.sin(t)
        A_eq = A_eq0 + s * np.roll(A_eq0, 1, axis=1)
        A_in = A_in0 * (1.0 + s * A_in_drift)
        x_star = x0 + 0.3 * np.sin(t + np.arange(n))
        act = _AwayFromZero(act0 + 0.05 * np.sin(t + phase), min_activity)
        slack = 10.0 * np.maximum(act, 0.0)
        lam = lam_scale * np.maximum(-act, 0.0)
        bact = _AwayFromZero(bact0 + 0.1 * np.sin(t + bphase), min_activity)
        bslack = 2.0 * np.maximum(bact, 0.0) + 0.0
        blam = lam_scale * np.maximum(-bact, 0.0)
        x_lb = np.full(n, -np.inf)
        x_ub = np.full(n, np.inf)
        # bside = +1: upper bound x_ub = x* + slack (multiplier +blam); -1: lower bound.
        up = bside > 0
        x_ub[:nb][up] = x_star[:nb][up] + bslack[up]
        x_lb[:nb][up] = x_star[:nb][up] - 5.0
        x_lb[:nb][~up] = x_star[:nb][~up] - bslack[~up]
        x_ub[:nb][~up] = x_star[:nb][~up] + 5.0
        mu = np.zeros(n)
        mu[:nb] = bside * blam
        # KKT: H x* + g + A_eqᵀ ν + A_inᵀ λ + μ = 0.
        g = -(H @ x_star) - A_eq.T @ nu - A_in.T @ lam - mu
        yield dict(
            H=H, g=g, A_eq=A_eq, b_eq=A_eq @ x_star, A_in=A_in,
            lb=np.full(mi, -np.inf), ub=A_in @ x_star + slack,
            x_lb=x_lb, x_ub=x_ub, x_star=x_star,
        )
