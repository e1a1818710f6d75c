"""Compiled (numba) twins of the checks around every QP solve (seiko_drake.qp.checks).

:meth:`DenseQp.Solve` runs, on each of the two SEIKO QPs every tick, an input check
(finite data, ordered and correctly-signed bounds), the accuracy check of the solution
(largest violation of any row) and the objective. In numpy these are ~15 small calls,
measured 22 + 15 + 6 us per solve on the 49-variable SEIKO QPs (docs/decisions.md#qp-checks);
the loops below do the same in one call each. The numpy functions of
:mod:`seiko_drake.qp.checks` stay the definitions and the test reference
(tests/test_qp_kernels.py); a failed fast check falls back to them for the message.

Rounding: :func:`max_violation` and :func:`objective` sum in loop order where numpy's
``matmul`` uses BLAS, so the reported violation and objective (diagnostics only; the
solution ``x`` is not touched) agree with the numpy ones to rounding: over 12 s of the
wall push and 6 s of the contact switch, objectives within 3.2e-12 relative (4.7e-10
absolute), violations within 1.5e-14 absolute, every control signal bit-identical.
"""
import math

import numpy as np
from numba import njit

__all__ = ["inputs_ok", "max_violation", "objective", "warm_duals", "warm_up"]


@njit(cache=True)
def _all_finite(a):
    """True iff every entry of the contiguous 1-D ``a`` is finite: v * 0 is 0 for a
    finite v and NaN for an infinite or NaN one; four independent sums (no branch per
    entry) keep the loop at about one entry per cycle."""
    s0 = s1 = s2 = s3 = 0.0
    n = a.shape[0]
    k = n - n % 4
    for i in range(0, k, 4):
        s0 += a[i] * 0.0
        s1 += a[i + 1] * 0.0
        s2 += a[i + 2] * 0.0
        s3 += a[i + 3] * 0.0
    for i in range(k, n):
        s0 += a[i] * 0.0
    return s0 + s1 + s2 + s3 == 0.0


@njit(cache=True)
def inputs_ok(H, g, c, A_all, bl, bu):
    """True iff H, g, c and A_all are finite and every bound pair has bl <= bu with
    bl < +inf and bu > -inf (a NaN bound fails): checks.FindBadInput(qp) is None. False
    means "look closer" (checks.FindBadInput names the problem). H and A_all must be
    C-contiguous (QpData's are)."""
    if not (math.isfinite(c) and _all_finite(g) and _all_finite(H.ravel())
            and _all_finite(A_all.ravel())):
        return False
    for i in range(bl.shape[0]):
        lo, hi = bl[i], bu[i]
        if not (lo <= hi and lo < math.inf and hi > -math.inf):
            return False
    return True


@njit(cache=True)
def max_violation(A_all, x, bl, bu, y):
    """Largest absolute violation of [x; A_all x] against [bl, bu] (0 if feasible), as
    checks.ConstraintViolation; leaves [x; A_all x] in y."""
    n = x.shape[0]
    viol = 0.0
    for i in range(n):
        y[i] = x[i]
    for r in range(A_all.shape[0]):
        acc = 0.0
        for j in range(n):
            acc += A_all[r, j] * x[j]
        y[n + r] = acc
    for i in range(y.shape[0]):
        v = max(y[i] - bu[i], bl[i] - y[i])
        if v > viol:
            viol = v
    return viol


@njit(cache=True)
def objective(H, g, c, x):
    """1/2 x^T H x + g^T x + c (QpData.Objective)."""
    n = x.shape[0]
    acc = 0.0
    for i in range(n):
        hx = 0.0
        for j in range(n):
            hx += H[i, j] * x[j]
        acc += x[i] * (0.5 * hx + g[i])
    return acc + c


@njit(cache=True)
def warm_duals(prev, bu, bl, inf, out):
    """out = prev with the multipliers that would ask an infinite bound to be active
    zeroed (prev > 0 where bu >= inf, prev < 0 where bl <= -inf): the dual start of
    the daqp strategy (strategies._DaqpStrategy.Solve, its numpy twin)."""
    for i in range(prev.shape[0]):
        v = prev[i]
        if (v > 0.0 and bu[i] >= inf) or (v < 0.0 and bl[i] <= -inf):
            v = 0.0
        out[i] = v


def warm_up() -> None:
    """Compiles (or loads from numba's cache) the kernels on dummy data, so that it never
    happens inside a tick."""
    H, g, A = np.eye(2), np.zeros(2), np.zeros((1, 2))
    b = np.zeros(3)
    inputs_ok(H, g, 0.0, A, b, b)
    max_violation(A, g, b, b, np.empty(3))
    objective(H, g, 0.0, g)
    warm_duals(b, b, b, 1e30, np.empty(3))
