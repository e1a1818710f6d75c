"""Solve strategies of :class:`DenseQp`, chosen by the ``solver`` config string.

- ``"daqp"``: DAQP called directly on DenseQp's stacked numpy arrays, warm-started from
  the previous tick's multipliers (:class:`_DaqpStrategy`);
- ``"clarabel"``, ``"osqp"``, ``"gurobi"``, ``"mosek"``: one of Drake's solver
  interfaces on DenseQp's ``MathematicalProgram`` (:class:`_DrakeStrategy`).

A strategy has a ``name``, ``ResetWarmStart()`` and ``Solve(qp) -> (x or None, status,
iterations, message)``; DenseQp checks the inputs before and the accuracy after.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Mapping

import numpy as np

from seiko_drake.errors import ConfigError
from seiko_drake.qp import kernels

if TYPE_CHECKING:  # pragma: no cover
    from seiko_drake.qp.dense_qp import DenseQp

__all__ = [
    "kSolverNames", "kClarabelReferenceOptions", "kDaqpEquality", "CheckSolverName",
    "MakeStrategy", "WarmDualsReference",
]

#: Solve strategies accepted by :class:`DenseQp` (the ``solver`` config string).
kSolverNames = ("daqp", "clarabel", "osqp", "gurobi", "mosek")

#: Clarabel options that make it a usable *reference* on condition-1e7 QPs. With Drake's
#: defaults (gap/feasibility tolerances 1e-8) Clarabel's x was only within ~1e-4 (relative)
#: of the known optimum of ``tests/qp_data.py``'s random problems; with these it
#: was within ~1e-9..5e-8 (up to ~2e-6 on degenerate ticks), at ~1.2x the time.
kClarabelReferenceOptions: dict[str, float] = {
    "tol_gap_abs": 1e-12,
    "tol_gap_rel": 1e-12,
    "tol_feas": 1e-12,
    "tol_ktratio": 1e-10,
}

# DAQP constraint-sense bits (daqp constants.h).
kDaqpEquality = 5  # ACTIVE | IMMUTABLE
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
        self._lam: np.ndarray | None = None  # previous multipliers (None = cold start)
        self._lam_ws: np.ndarray | None = None

    def ResetWarmStart(self) -> None:
        self._lam = None

    def Solve(self, qp: "DenseQp"):
        bu, bl = qp._bu_all, qp._bl_all
        dual_start = None
        if self._lam is not None and self._lam_ws is not None:
            # Do not ask for a bound to be active that has since become infinite
            # (compiled; numpy twin: :func:`WarmDualsReference`).
            kernels.warm_duals(self._lam, bu, bl, _kDaqpInf, self._lam_ws)
            dual_start = self._lam_ws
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
        self._x_prev: np.ndarray | None = None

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


def WarmDualsReference(prev: np.ndarray, bu: np.ndarray, bl: np.ndarray,
                       inf: float = _kDaqpInf) -> np.ndarray:
    """The daqp dual start from the previous multipliers (numpy; the definition that
    kernels.warm_duals is tested against): a multiplier that would make a bound
    active that has since become infinite is zeroed."""
    lam = prev.copy()
    lam[(lam > 0.0) & (bu >= inf)] = 0.0
    lam[(lam < 0.0) & (bl <= -inf)] = 0.0
    return lam


def CheckSolverName(name) -> str:
    """The lower-cased strategy name; ConfigError if it is not one of kSolverNames."""
    if not isinstance(name, str) or name.lower() not in kSolverNames:
        raise ConfigError(
            f"unknown QP solver {name!r}; valid: {', '.join(kSolverNames)}"
        )
    return name.lower()


def MakeStrategy(name: str, options):
    """A fresh strategy object (cold start) with the given options."""
    name = CheckSolverName(name)
    if name == "daqp":
        return _DaqpStrategy(options)
    return _DrakeStrategy(name, options)
