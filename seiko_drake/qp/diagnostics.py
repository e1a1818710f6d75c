"""Solve outcomes and their fixed-size numeric record (the QP diagnostics port).

:class:`QpResult` is what :meth:`DenseQp.Solve` returns for every solve strategy;
:data:`kStatusCodes` maps its status to the numeric code written on diagnostics ports;
:func:`RecordQpDiagnostics` folds one result into the :data:`kDiagnosticsNames` vector
(kept in a LeafSystem's discrete state) and :class:`QpDiagnostics` is a named holder of
that vector for code that is not a Drake system.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from seiko_drake.errors import QpFailure

__all__ = [
    "kStatusCodes",
    "kDiagnosticsNames",
    "kDiagnosticsSize",
    "QpResult",
    "QpDiagnostics",
    "InitialQpDiagnostics",
    "RecordQpDiagnostics",
]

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
