"""The compiled QP checks (seiko_drake.qp.kernels) against their numpy definitions
(seiko_drake.qp.checks, QpData.Objective) on random QPs, good and bad."""
import math

import numpy as np
import pytest

from seiko_drake.qp import DenseQp, checks, kernels


def _random_qp(rng, n=7, me=3, mi=5) -> DenseQp:
    qp = DenseQp(n, me, mi)
    M = rng.standard_normal((n, n))
    qp.H[:] = M @ M.T + np.eye(n)
    qp.g[:] = rng.standard_normal(n)
    qp.c = float(rng.standard_normal())
    qp.A_eq[:] = rng.standard_normal((me, n))
    qp.b_eq[:] = rng.standard_normal(me)
    qp.A_in[:] = rng.standard_normal((mi, n))
    lo = rng.standard_normal(mi)
    qp.lb[:], qp.ub[:] = lo, lo + rng.uniform(0.0, 2.0, mi)
    qp.lb[0], qp.ub[1] = -math.inf, math.inf           # one-sided rows
    qp.x_lb[:], qp.x_ub[:] = -rng.uniform(0, 3, n), rng.uniform(0, 3, n)
    qp.x_ub[2] = math.inf
    np.copyto(qp._b_eq_lower, qp._b_eq)
    return qp


def _ok(qp) -> bool:
    return kernels.inputs_ok(qp._H, qp._g, float(qp.c), qp._A_all, qp._bl_all, qp._bu_all)


# Each corruption makes the numpy check report a problem.
CORRUPTIONS = [
    ("H", lambda qp: qp.H.__setitem__((1, 2), math.nan)),
    ("g", lambda qp: qp.g.__setitem__(0, math.inf)),
    ("c", lambda qp: setattr(qp, "c", math.nan)),
    ("A_eq", lambda qp: qp.A_eq.__setitem__((0, 1), -math.inf)),
    ("A_in", lambda qp: qp.A_in.__setitem__((2, 3), math.nan)),
    ("lb NaN", lambda qp: qp.lb.__setitem__(3, math.nan)),
    ("ub -inf", lambda qp: qp.ub.__setitem__(2, -math.inf)),
    ("x_lb +inf", lambda qp: qp.x_lb.__setitem__(4, math.inf)),
    ("lb > ub", lambda qp: qp.ub.__setitem__(4, qp.lb[4] - 1.0)),
    ("b_eq NaN", lambda qp: (qp.b_eq.__setitem__(1, math.nan),
                             np.copyto(qp._b_eq_lower, qp._b_eq))),
]


@pytest.mark.parametrize("seed", range(20))
def test_inputs_ok_agrees_with_find_bad_input(seed):
    rng = np.random.default_rng(seed)
    qp = _random_qp(rng)
    assert _ok(qp) and checks.FindBadInput(qp) is None
    label, corrupt = CORRUPTIONS[seed % len(CORRUPTIONS)]
    corrupt(qp)
    assert checks.FindBadInput(qp) is not None, label
    assert not _ok(qp), label


@pytest.mark.parametrize("seed", range(20))
def test_violation_and_objective_agree_with_numpy(seed):
    rng = np.random.default_rng(100 + seed)
    qp = _random_qp(rng, n=int(rng.integers(3, 60)), me=int(rng.integers(0, 25)),
                    mi=int(rng.integers(5, 80)))
    x = 2.0 * rng.standard_normal(qp.num_vars())
    ref = checks.ConstraintViolation(qp, x)
    y_ref = qp._y.copy()
    y = np.empty_like(y_ref)
    got = kernels.max_violation(qp._A_all, x, qp._bl_all, qp._bu_all, y)
    np.testing.assert_allclose(y, y_ref, rtol=1e-13, atol=1e-13)
    assert got == pytest.approx(ref, rel=1e-12, abs=1e-12)
    assert kernels.objective(qp._H, qp._g, float(qp.c), x) == pytest.approx(
        qp.Objective(x), rel=1e-12, abs=1e-12)


def test_solve_reports_the_numpy_message_and_feasible_violation():
    rng = np.random.default_rng(7)
    qp = _random_qp(rng, n=6, me=1, mi=5)
    qp.lb[:], qp.ub[:], qp.x_lb[:], qp.x_ub[:] = -10.0, 10.0, -10.0, 10.0   # feasible
    res = qp.Solve()
    assert res.success and res.max_violation <= 1e-9
    assert res.objective == pytest.approx(qp.Objective(res.x), rel=1e-12, abs=1e-12)
    qp.lb[3] = qp.ub[3] + 1.0
    res = qp.Solve()
    assert not res.success and res.status == "infeasible" and "lb[3]" in res.message


@pytest.mark.parametrize("seed", range(10))
def test_warm_duals_agree_with_numpy(seed):
    from seiko_drake.qp.strategies import WarmDualsReference
    rng = np.random.default_rng(300 + seed)
    m = 40
    prev = rng.standard_normal(m) * (rng.random(m) < 0.6)
    bu, bl = rng.standard_normal(m) + 1.0, rng.standard_normal(m) - 1.0
    bu[rng.random(m) < 0.3], bl[rng.random(m) < 0.3] = 1e30, -1e30
    bu[0], prev[0] = math.inf, 2.0        # a positive multiplier on an infinite bound
    bl[1], prev[1] = -1e31, -3.0
    out = np.full(m, np.nan)
    kernels.warm_duals(prev, bu, bl, 1e30, out)
    ref = WarmDualsReference(prev, bu, bl, 1e30)
    np.testing.assert_array_equal(out, ref)
    assert out[0] == 0.0 and out[1] == 0.0


def test_least_squares_stack_cost_equals_per_term_sums():
    """LeastSquaresStack.AccumulateInto (reused W M buffer, strided diagonal) gives the
    cost of one AddLeastSquaresTerm / AddRegularization per term."""
    from seiko_drake.qp import LeastSquaresStack
    rng = np.random.default_rng(5)
    n = 9
    ls, a, b = LeastSquaresStack(n, 20), DenseQp(n), DenseQp(n)
    for _ in range(2):                         # twice: the buffers are reused
        ls.Clear()
        b.ClearCost()
        A1, t1, w1 = rng.standard_normal((4, n)), rng.standard_normal(4), rng.random(4)
        A2, t2 = rng.standard_normal((3, 5)), rng.standard_normal(3)
        d, td = rng.random(n), rng.standard_normal(n)
        ls.Add(A1, t1, w1)
        ls.Add(A2, t2, 2.0, cols=slice(2, 7))
        ls.AddDiagonal(slice(0, n), td, d)
        ls.AccumulateInto(a)
        b.AddLeastSquaresTerm(A1, t1, w1)
        b.AddLeastSquaresTerm(A2, t2, 2.0, cols=slice(2, 7))
        b.AddLeastSquaresTerm(np.diag(np.sqrt(d)), np.sqrt(d) * td)
        np.testing.assert_allclose(a.H, b.H, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(a.g, b.g, rtol=1e-12, atol=1e-12)
        assert a.c == pytest.approx(b.c, rel=1e-12)
