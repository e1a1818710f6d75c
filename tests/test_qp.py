"""Tests of seiko_drake.qp: the dense QP layer (daqp fast path vs Drake solvers).

Accuracy measure used throughout: ``‖x − x_ref‖₂ / max(‖x_ref‖₂, 1)`` (relative to the
solution norm). The random problems are SEIKO-Controller-shaped (56 variables, dense
Hessian of condition 1e7, 24 equality rows, 200 one-sided rows with ~20 active) and built
from a known optimum ``x*`` (see ``MakeRandomFeasibleQpSequence`` in tests/qp_data.py).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from seiko_drake.errors import ConfigError, InputError, QpFailure
from seiko_drake.qp import (
    AccumulateLeastSquares,
    DenseQp,
    InitialQpDiagnostics,
    QpDiagnostics,
    RecordQpDiagnostics,
    kClarabelReferenceOptions,
    kDiagnosticsNames,
    kDiagnosticsSize,
    kStatusCodes,
)

from qp_data import MakeRandomFeasibleQpSequence

NX, NEQ, NIN = 56, 24, 200
_DATA_KEYS = ("H", "g", "A_eq", "b_eq", "A_in", "lb", "ub", "x_lb", "x_ub")


def _rel(x, ref):
    return float(np.linalg.norm(x - ref) / max(np.linalg.norm(ref), 1.0))


def _data(p):
    return {k: p[k] for k in _DATA_KEYS}


def _active_set(p):
    x = p["x_star"]
    rows = np.flatnonzero(p["A_in"] @ x - p["ub"] > -1e-9)
    at_bound = np.flatnonzero((x - p["x_ub"] > -1e-9) | (p["x_lb"] - x > -1e-9))
    return tuple(rows), tuple(at_bound)


def _make_qp(max_eq=NEQ, max_in=NIN, **kwargs):
    qp = DenseQp(NX, max_eq, max_in, **kwargs)
    qp.SetSolverOptions("clarabel", kClarabelReferenceOptions)
    return qp


@pytest.fixture(scope="module")
def sequence():
    return list(MakeRandomFeasibleQpSequence(60, seed=0))


def test_daqp_matches_clarabel_over_slowly_varying_sequence(sequence):
    """≥ 50 ticks, warm-started daqp vs the Clarabel reference (and vs the known x*)."""
    qp = _make_qp()
    sets = [_active_set(p) for p in sequence]
    assert sum(a != b for a, b in zip(sets, sets[1:])) >= 2, "active set never changes"
    assert all(15 <= len(rows) <= 25 for rows, _ in sets)
    iterations = []
    worst_ref = worst_star = 0.0
    for p in sequence:
        qp.Update(**_data(p))
        rd = qp.Solve()  # default: daqp
        rc = qp.Solve("clarabel")
        assert rd.success and rc.success, (rd.status, rc.status)
        assert rd.solver == "daqp" and rc.solver == "clarabel"
        worst_ref = max(worst_ref, _rel(rd.x, rc.x))
        worst_star = max(worst_star, _rel(rd.x, p["x_star"]))
        assert rd.max_violation <= 1e-6 and rc.max_violation <= 1e-6
        assert abs(rd.objective - rc.objective) <= 1e-6 * max(abs(rc.objective), 1.0)
        iterations.append(rd.iterations)
    assert worst_ref <= 1e-6, worst_ref
    assert worst_star <= 1e-9, worst_star
    # Warm start exercised: the first (cold) solve adds ~20 constraints one at a time,
    # later ones start from the previous active set.
    assert iterations[0] >= 10
    assert np.median(iterations[1:]) <= 2
    # And it matters: a cold solve of the last problem takes many more iterations.
    qp.ResetWarmStart()
    assert qp.Solve().iterations >= 10


def test_osqp_path_never_returns_garbage(sequence):
    """OSQP with Drake defaults is loose on these QPs; the result is either accurate or
    flagged (status "inaccurate"), never a silently wrong x."""
    qp = _make_qp(solver="osqp")
    for p in sequence[:5]:
        qp.Update(**_data(p))
        r = qp.Solve()
        assert r.solver == "osqp"
        if r.success:
            assert r.max_violation <= 1e-5
            assert _rel(r.x, p["x_star"]) < 1e-2
        else:
            assert r.x is None and r.status in kStatusCodes and r.message


@pytest.mark.parametrize("solver", ["daqp", "clarabel"])
def test_infeasible_problems_fail_cleanly(sequence, solver):
    qp = _make_qp(max_in=NIN + 2, solver=solver)
    p = sequence[0]
    diagnostics = QpDiagnostics()
    a = np.random.default_rng(3).standard_normal(NX)
    c0 = a @ p["x_star"]

    # 1) Two rows each feasible alone, jointly infeasible: only the solver can tell.
    qp.Update(**_data(p))
    qp.A_in[NIN] = a
    qp.ub[NIN] = c0 - 1.0
    qp.A_in[NIN + 1] = a
    qp.lb[NIN + 1] = c0 + 1.0
    r = qp.Solve()
    diagnostics.Record(r)
    assert not r.success and r.x is None
    assert r.status in ("infeasible", "infeasible_or_unbounded"), r.status
    assert r.objective == math.inf and r.max_violation == math.inf and r.message
    with pytest.raises(QpFailure) as info:
        r.ThrowIfFailed()
    assert info.value.status == r.status

    # 2) Inconsistent equalities.
    qp.NeutralizeInequalities(NIN)
    qp.A_eq[0] = qp.A_eq[1]
    qp.b_eq[0] = qp.b_eq[1] + 1.0
    r = qp.Solve()
    diagnostics.Record(r)
    assert not r.success and r.x is None
    assert r.status in ("infeasible", "infeasible_or_unbounded"), r.status

    # 3) A row with lb > ub: caught before the solver, the message names the row.
    qp.Update(**_data(p))
    qp.lb[7], qp.ub[7] = 2.0, 1.0
    r = qp.Solve()
    diagnostics.Record(r)
    assert not r.success and r.x is None and r.status == "infeasible"
    assert "lb[7]" in r.message and "ub[7]" in r.message

    # Recovers on the next feasible tick, without NaN anywhere along the way.
    qp.Update(**_data(p))
    r = qp.Solve()
    diagnostics.Record(r)
    assert r.success and _rel(r.x, p["x_star"]) <= 1e-6
    v = diagnostics.CopyToVector()
    assert np.isfinite(v).all()
    assert v[kDiagnosticsNames.index("num_failures")] == 3
    assert v[kDiagnosticsNames.index("consecutive_failures")] == 0


_BAD_INPUTS = [
    ("H", lambda qp: qp.H.__setitem__((3, 5), np.nan)),
    ("g", lambda qp: qp.g.__setitem__(2, np.inf)),
    ("A_eq", lambda qp: qp.A_eq.__setitem__((1, 0), -np.inf)),
    ("b_eq", lambda qp: qp.b_eq.__setitem__(4, np.nan)),
    ("b_eq", lambda qp: qp.b_eq.__setitem__(4, np.inf)),
    ("A_in", lambda qp: qp.A_in.__setitem__((10, 9), np.nan)),
    ("lb", lambda qp: qp.lb.__setitem__(3, np.nan)),
    ("lb", lambda qp: qp.lb.__setitem__(3, np.inf)),
    ("ub", lambda qp: qp.ub.__setitem__(3, np.nan)),
    ("ub", lambda qp: qp.ub.__setitem__(3, -np.inf)),
    ("x_lb", lambda qp: qp.x_lb.__setitem__(0, np.nan)),
    ("x_ub", lambda qp: qp.x_ub.__setitem__(0, -np.inf)),
]


@pytest.mark.parametrize("solver", ["daqp", "clarabel"])
@pytest.mark.parametrize(
    "name,spoil", _BAD_INPUTS, ids=[f"{n}{i}" for i, (n, _) in enumerate(_BAD_INPUTS)]
)
def test_non_finite_input_is_rejected_naming_the_array(sequence, solver, name, spoil):
    qp = _make_qp(solver=solver)
    p = sequence[0]
    qp.Update(**_data(p))
    assert qp.Solve().success
    spoil(qp)
    r = qp.Solve()
    assert not r.success and r.x is None and r.status == "invalid_input"
    assert name in r.message, r.message
    assert not np.isnan([r.objective, r.max_violation, r.solve_time]).any()
    with pytest.raises(InputError, match=name):
        qp.CheckInputs()
    # The next good tick solves again.
    qp.Update(**_data(p))
    assert qp.Solve().success


def test_neutralised_rows_do_not_change_the_solution(sequence):
    """Rows switched off (zero row, ∓inf bounds / 0 = 0) are exactly absent, also when
    they switch on and off from tick to tick under a warm start."""
    me, mi = 18, 180  # the "real" problem uses fewer rows than the capacity
    big = _make_qp(max_eq=NEQ, max_in=NIN)
    rng = np.random.default_rng(7)
    for k, p in enumerate(sequence[:20]):
        # A problem of exact size (reference, cold each tick).
        small = _make_qp(max_eq=me, max_in=mi)
        small.Update(H=p["H"], g=p["g"], A_eq=p["A_eq"][:me], b_eq=p["b_eq"][:me],
                     A_in=p["A_in"][:mi], lb=p["lb"][:mi], ub=p["ub"][:mi],
                     x_lb=p["x_lb"], x_ub=p["x_ub"])
        ref = small.Solve()
        assert ref.success
        # The same rows in the big one, at scattered positions; the others neutralised.
        # Which rows are used changes every tick (contacts switching).
        eq_rows = np.sort(rng.choice(NEQ, me, replace=False))
        in_rows = np.sort(rng.choice(NIN, mi, replace=False))
        big.ClearCost()
        big.NeutralizeEqualities()
        big.NeutralizeInequalities()
        big.H[:] = p["H"]
        big.g[:] = p["g"]
        big.A_eq[eq_rows] = p["A_eq"][:me]
        big.b_eq[eq_rows] = p["b_eq"][:me]
        big.A_in[in_rows] = p["A_in"][:mi]
        big.lb[in_rows] = p["lb"][:mi]
        big.ub[in_rows] = p["ub"][:mi]
        big.x_lb[:] = p["x_lb"]
        big.x_ub[:] = p["x_ub"]
        r = big.Solve()
        assert r.success, (k, r.status, r.message)
        assert _rel(r.x, ref.x) <= 1e-9, k
        if k % 5 == 0:
            rc = big.Solve("clarabel")
            assert rc.success and _rel(rc.x, ref.x) <= 1e-6, k


def test_warm_start_survives_active_bounds_becoming_infinite(sequence):
    """Rows active last tick whose bound is now ±inf (A row kept) must not be forced into
    the working set: compare with a cold solve."""
    p = sequence[0]
    qp = _make_qp()
    qp.Update(**_data(p))
    first = qp.Solve()
    assert first.success
    active_rows = np.flatnonzero(qp.A_in @ first.x - qp.ub > -1e-9)
    active_bounds = np.flatnonzero((first.x - qp.x_ub > -1e-9) | (qp.x_lb - first.x > -1e-9))
    assert len(active_rows) >= 10 and len(active_bounds) >= 1
    qp.ub[active_rows[::2]] = np.inf
    qp.x_lb[active_bounds] = -np.inf
    qp.x_ub[active_bounds] = np.inf
    warm = qp.Solve()
    qp.ResetWarmStart()
    cold = qp.Solve()
    assert warm.success and cold.success
    assert _rel(warm.x, cold.x) <= 1e-9
    assert _rel(warm.x, qp.Solve("clarabel").x) <= 1e-6


def test_daqp_on_degenerate_active_set_changes():
    """With min_activity=0 a switching row passes through weakly-active states; daqp stays
    within its primal tolerance of the known optimum on every tick."""
    qp = _make_qp()
    worst = 0.0
    for p in MakeRandomFeasibleQpSequence(60, seed=4, min_activity=0.0):
        qp.Update(**_data(p))
        r = qp.Solve()
        assert r.success, r.message
        worst = max(worst, _rel(r.x, p["x_star"]))
    assert worst <= 1e-6, worst


def test_update_shorter_row_blocks_neutralise_the_rest(sequence):
    p = sequence[0]
    qp = _make_qp(max_eq=NEQ + 3, max_in=NIN + 5)
    qp.A_eq[:] = 1.0
    qp.lb[:] = 0.0
    qp.Update(**_data(p))
    assert np.all(qp.A_eq[NEQ:] == 0.0) and np.all(qp.b_eq[NEQ:] == 0.0)
    assert np.all(qp.A_in[NIN:] == 0.0)
    assert np.all(qp.lb[NIN:] == -np.inf) and np.all(qp.ub[NIN:] == np.inf)
    r = qp.Solve()
    assert r.success and _rel(r.x, p["x_star"]) <= 1e-9
    with pytest.raises(ConfigError, match="A_in"):
        qp.Update(A_in=np.zeros((NIN + 6, NX)))
    with pytest.raises(ConfigError, match="H"):
        qp.Update(H=np.zeros((NX, NX + 1)))
    with pytest.raises(AttributeError):
        qp.H = np.zeros((NX, NX))  # the arrays are filled in place, never rebound


def test_least_squares_accumulation_matches_numpy():
    rng = np.random.default_rng(11)
    n = 20
    qp = DenseQp(n, 0, 0)
    terms = [  # (rows, cols, weight kind)
        (6, slice(0, n), "vector"),
        (n, slice(0, n), "scalar"),
        (4, slice(5, 11), "vector"),
        (30, slice(12, 20), "scalar"),  # more rows than n: the scratch buffer grows
        (3, None, "vector"),
    ]
    A_full, b_full, w_full = [], [], []
    for rows, cols, kind in terms:
        width = n if cols is None else cols.stop - cols.start
        A = rng.standard_normal((rows, width))
        b = rng.standard_normal(rows)
        w = rng.uniform(1e-3, 1e3, rows) if kind == "vector" else 7.5
        qp.AddLeastSquaresTerm(A, b, w, cols)
        Af = np.zeros((rows, n))
        Af[:, cols if cols is not None else slice(None)] = A
        A_full.append(Af)
        b_full.append(b)
        w_full.append(np.broadcast_to(w, (rows,)))
    A, b, W = np.vstack(A_full), np.concatenate(b_full), np.diag(np.concatenate(w_full))
    np.testing.assert_allclose(qp.H, A.T @ W @ A, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(qp.g, -A.T @ W @ b, rtol=1e-12, atol=1e-9)
    assert qp.c == pytest.approx(0.5 * b @ W @ b, rel=1e-12)
    x = rng.standard_normal(n)
    assert qp.Objective(x) == pytest.approx(0.5 * (A @ x - b) @ W @ (A @ x - b), rel=1e-10)
    # The solution is the weighted least-squares solution.
    r = qp.Solve()
    assert r.success
    np.testing.assert_allclose(r.x, np.linalg.solve(A.T @ W @ A, A.T @ W @ b), rtol=1e-8)
    # Regularisation adds to the diagonal only.
    H0 = qp.H.copy()
    qp.AddRegularization(2.0, slice(3, 6))
    np.testing.assert_array_equal(np.diag(qp.H - H0), [0] * 3 + [2.0] * 3 + [0] * (n - 6))
    # The free function works on any arrays; b=None means a zero target.
    H, g = np.zeros((n, n)), np.zeros(n)
    Ar = rng.standard_normal((5, n))
    assert AccumulateLeastSquares(H, g, Ar, None, 3.0) == 0.0
    np.testing.assert_allclose(H, 3.0 * Ar.T @ Ar)
    with pytest.raises(ConfigError, match="columns"):
        AccumulateLeastSquares(H, g, Ar, None, 1.0, slice(0, 4))
    with pytest.raises(ConfigError, match="weight"):
        AccumulateLeastSquares(H, g, Ar, None, np.ones(4))


def test_program_is_built_once_and_updated_in_place(sequence):
    qp = _make_qp()
    prog = qp.prog()
    bindings = qp.bindings()
    evaluators = {k: b.evaluator() for k, b in bindings.items()}
    counts = (prog.num_vars(), len(prog.GetAllCosts()), len(prog.GetAllConstraints()))
    assert counts == (NX, 1, 3)
    for k, p in enumerate(sequence[:12]):
        qp.Update(**_data(p))
        if k % 3 == 1:  # a contact switching off
            qp.NeutralizeInequalities(150, 170)
            qp.NeutralizeEqualities(20)
        assert qp.Solve("daqp" if k % 2 else "clarabel").success
        assert qp.prog() is prog
        assert (prog.num_vars(), len(prog.GetAllCosts()),
                len(prog.GetAllConstraints())) == counts
        for key, b in qp.bindings().items():
            assert b.evaluator() is evaluators[key], key
        # The bindings hold exactly the current arrays (build-separately-from-solve).
        m = qp.GetMatrices()
        cost = evaluators["cost"]
        np.testing.assert_array_equal(cost.Q(), m.H)
        np.testing.assert_array_equal(cost.b(), m.g)
        np.testing.assert_array_equal(evaluators["equalities"].GetDenseA(), m.A_eq)
        np.testing.assert_array_equal(evaluators["equalities"].upper_bound(), m.b_eq)
        np.testing.assert_array_equal(evaluators["inequalities"].GetDenseA(), m.A_in)
        np.testing.assert_array_equal(evaluators["inequalities"].lower_bound(), m.lb)
        np.testing.assert_array_equal(evaluators["inequalities"].upper_bound(), m.ub)
        np.testing.assert_array_equal(evaluators["bounds"].lower_bound(), m.x_lb)
        np.testing.assert_array_equal(evaluators["bounds"].upper_bound(), m.x_ub)
    assert all(v is bindings[k].evaluator() for k, v in evaluators.items())


def test_diagnostics_layout():
    d = QpDiagnostics()
    v = d.CopyToVector()
    assert v.shape == (kDiagnosticsSize,) == (len(kDiagnosticsNames),)
    np.testing.assert_array_equal(v, InitialQpDiagnostics())
    assert v[kDiagnosticsNames.index("status_code")] == kStatusCodes["not_solved"]
    qp = DenseQp(2, 1, 0)
    qp.Update(H=np.eye(2), g=[-1.0, -1.0], A_eq=[[1.0, -1.0]], b_eq=[0.0])
    ok = qp.Solve()
    d.Record(ok)
    qp.x_lb[0], qp.x_ub[0] = 1.0, 0.0
    failed = qp.Solve()
    d.Record(failed)
    out = np.full(kDiagnosticsSize, -7.0)
    d.CopyToVector(out)
    assert np.isfinite(out).all()
    expect = {
        "success": 0.0, "status_code": kStatusCodes["infeasible"], "num_solves": 2,
        "num_failures": 1, "consecutive_failures": 1, "objective": 1e300,
        "max_violation": 1e300, "iterations": 0, "solve_time": failed.solve_time,
        "max_solve_time": max(ok.solve_time, failed.solve_time),
    }
    for name, value in expect.items():
        assert out[kDiagnosticsNames.index(name)] == value, name
    assert d.num_failures == 1 and d.num_solves == 2 and d.consecutive_failures == 1
    assert d.last_status == "infeasible" and not d.last_success
    assert d.last_objective == math.inf and d.last_iterations == 0
    # Accessors write through to the vector; a record can be restored from a vector.
    d.num_failures += 1
    d.last_status = "solver_error"
    v = d.CopyToVector()
    assert v[kDiagnosticsNames.index("num_failures")] == 2
    assert v[kDiagnosticsNames.index("status_code")] == kStatusCodes["solver_error"]
    e = QpDiagnostics()
    e.SetFromVector(v)
    assert e.num_failures == 2 and e.last_status == "solver_error" and e.num_solves == 2


def test_diagnostics_on_a_leaf_system_port():
    """The intended use: the vector lives in discrete state, exported as a port."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import LeafSystem

    class QpSystem(LeafSystem):
        def __init__(self):
            super().__init__()
            self.qp = DenseQp(2, 1, 0)
            self.qp.Update(H=np.eye(2), A_eq=[[1.0, -1.0]], b_eq=[0.0])
            state = self.DeclareDiscreteState(InitialQpDiagnostics())
            self.DeclareStateOutputPort("qp_diagnostics", state)
            self.DeclarePeriodicDiscreteUpdateEvent(0.002, 0.0, self._Tick)

        def _Tick(self, context, discrete_state):
            tick = int(round(context.get_time() / 0.002))
            self.qp.g[:] = -float(tick)
            self.qp.x_lb[0] = 1.0 if tick % 4 == 3 else -np.inf  # every 4th tick:
            self.qp.x_ub[0] = 0.0 if tick % 4 == 3 else np.inf   # lb > ub, fails
            v = context.get_discrete_state(0).get_value().copy()
            RecordQpDiagnostics(v, self.qp.Solve())
            discrete_state.set_value(0, v)

    system = QpSystem()
    simulator = Simulator(system)
    simulator.AdvanceTo(0.0150)  # ticks 0..7
    v = system.GetOutputPort("qp_diagnostics").Eval(simulator.get_context())
    assert v[kDiagnosticsNames.index("num_solves")] == 8
    assert v[kDiagnosticsNames.index("num_failures")] == 2  # ticks 3 and 7
    assert v[kDiagnosticsNames.index("consecutive_failures")] == 1
    assert v[kDiagnosticsNames.index("success")] == 0.0
    assert np.isfinite(v).all()


def test_solver_configuration_errors():
    with pytest.raises(ConfigError, match="unknown QP solver 'quadprog'"):
        DenseQp(3, solver="quadprog")
    with pytest.raises(ConfigError, match="unknown daqp option 'tolerance'"):
        DenseQp(3, solver_options={"tolerance": 1e-9})
    with pytest.raises(ConfigError, match="num_vars"):
        DenseQp(0)
    from pydrake.solvers import GurobiSolver, MosekSolver

    for name, cls in (("gurobi", GurobiSolver), ("mosek", MosekSolver)):
        solver = cls()
        if solver.available() and solver.enabled():
            assert DenseQp(3, solver=name).solver_name() == name
        else:
            with pytest.raises(ConfigError, match=f"'{name}'.*not usable"):
                DenseQp(3, solver=name)
    qp = DenseQp(3)
    assert qp.solver_name() == "daqp"
    qp.SetSolver("CLARABEL", {"max_iter": 50})
    assert qp.solver_name() == "clarabel"
    qp.AddRegularization(1.0)
    assert qp.Solve().success
    qp.SetSolverOptions("clarabel", {"no_such_option": 1})
    r = qp.Solve()  # bad Drake options surface at solve time, as a failure
    assert not r.success and r.status == "solver_error" and "no_such_option" in r.message
