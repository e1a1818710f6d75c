"""DenseQp: the fixed-size dense QP as a Drake MathematicalProgram, and its solve.

The numeric data and their filling are :class:`~seiko_drake.qp.problem.QpData`'s; this
class adds the program (built once, its bindings updated in place), the solve strategies
(:mod:`seiko_drake.qp.strategies`) and the checks around a solve
(:mod:`seiko_drake.qp.checks`).
"""
from __future__ import annotations

import typing

import math
import time
from typing import Mapping

import numpy as np

from seiko_drake.errors import ConfigError, InputError
from seiko_drake.qp import checks, kernels
from seiko_drake.qp.diagnostics import QpResult
from seiko_drake.qp.problem import QpData
from seiko_drake.qp.strategies import CheckSolverName, MakeStrategy

__all__ = ["DenseQp"]

_kInf = math.inf


class DenseQp(QpData):
    """A fixed-size dense QP, formulated once as a Drake MathematicalProgram.

    .. math::

        \\min_x \\; \\tfrac12 x^\\top H x + g^\\top x + c \\quad\\text{s.t.}\\quad
        A_{eq} x = b_{eq},\\; lb \\le A_{in} x \\le ub,\\; x_{lb} \\le x \\le x_{ub}

    with ``x ∈ R^num_vars``, ``max_eq`` equality rows and ``max_in`` inequality rows.
    H must be symmetric positive semidefinite; positive definite (every variable carries a
    weight, as in SEIKO, docs/algorithm.md#qp-form-and-solvers) is the fast case for daqp, which
    otherwise switches to proximal-point iterations. daqp reads the upper triangle of H only.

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
        super().__init__(num_vars, max_eq, max_in)
        if violation_tol is not None and not violation_tol > 0:
            raise ConfigError(
                f"DenseQp: violation_tol must be > 0 or None, got {violation_tol!r}"
            )
        self._violation_tol = violation_tol
        kernels.warm_up()   # compiled (or loaded from the cache) here, not in a tick
        self._BuildProgram(var_name)
        self._strategies: dict[str, typing.Any] = {}
        self._options_by_solver: dict[str, dict] = {}
        self._default_solver = "daqp"
        self.SetSolver(solver, solver_options or {})

    # ------------------------------------------------------------------ the program
    def _BuildProgram(self, var_name: str) -> None:
        """The program: built once, bindings updated in place (:meth:`SyncProgram`)."""
        from pydrake.solvers import MathematicalProgram

        prog = MathematicalProgram()
        self._x = prog.NewContinuousVariables(self._n, var_name)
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

    def x_vars(self) -> np.ndarray:
        """The Drake decision variables (fixed for the lifetime of the QP)."""
        return self._x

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

    # ------------------------------------------------------------------ checks
    def ConstraintViolation(self, x: np.ndarray) -> float:
        """Largest absolute violation of any constraint at ``x`` (0 if feasible)."""
        return checks.ConstraintViolation(self, x)

    def CheckInputs(self) -> None:
        """Raises :class:`InputError` naming the array if the data are not solvable as
        given (non-finite entries, NaN or wrong-signed infinite bounds, lb > ub)."""
        np.copyto(self._b_eq_lower, self._b_eq)
        bad = checks.FindBadInput(self)
        if bad is not None:
            raise InputError(f"DenseQp: {bad[1]}")

    # ------------------------------------------------------------------ solving
    def solver_name(self) -> str:
        return self._default_solver

    def _GetStrategy(self, name: str):
        key = CheckSolverName(name)
        strategy = self._strategies.get(key)
        if strategy is None:
            strategy = MakeStrategy(key, self._options_by_solver.get(key))
            self._strategies[key] = strategy
        return strategy

    def SetSolverOptions(self, solver: str, solver_options: Mapping | None) -> None:
        """Sets the options of one strategy (a fresh solver instance, cold start).

        Raises:
            ConfigError: unknown solver or option, or solver not available/enabled.
        """
        key = CheckSolverName(solver)
        strategy = MakeStrategy(key, solver_options)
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
        # The compiled checks (seiko_drake.qp.kernels); the numpy ones (checks) name the
        # problem when the fast check fails.
        bad = None if kernels.inputs_ok(self._H, self._g, float(self.c), self._A_all,
                                        self._bl_all, self._bu_all) \
            else checks.FindBadInput(self)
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
            x = np.require(x, dtype=float, requirements=("C", "W"))
            violation = kernels.max_violation(self._A_all, x, self._bl_all, self._bu_all,
                                              self._y)
            tol, problem = self._violation_tol, ""
            if tol is not None and violation > tol:
                violation, problem = checks.CheckAccuracy(self, x, tol)
            if problem:
                x, status, message, violation = None, "inaccurate", problem, _kInf
                strategy.ResetWarmStart()
            else:
                objective = kernels.objective(self._H, self._g, float(self.c), x)
        success = x is not None
        return QpResult(x, status, success, iterations, time.perf_counter() - t0,
                        objective, violation, strategy.name, message)
