"""Weighted least-squares costs added to a QP's ``½xᵀHx + gᵀx + c``.

:func:`AccumulateLeastSquares` adds one term ``½‖A x[cols] − b‖²_W`` in place (what
:meth:`DenseQp.AddLeastSquaresTerm` calls); :class:`LeastSquaresStack` collects a
fixed-structure cost row by row and sets ``H, g, c`` with one ``MᵀWM`` product per tick.
Both give the same cost (the sums are only grouped differently).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from seiko_drake.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from seiko_drake.qp.dense_qp import DenseQp

__all__ = ["AccumulateLeastSquares", "LeastSquaresStack"]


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
        self._WM = np.empty((int(max_rows), n))   # W M, reused every tick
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

    def Buffers(self) -> tuple[np.ndarray, ...]:
        """(M, b, w, d, d∘t): the row, target and weight buffers and the diagonal terms'
        weights and weighted targets, for a compiled assembly that fills them in place
        (seiko_drake.terms.kernel), then calls :meth:`SetFilled`."""
        return self._M, self._b, self._w, self._d, self._dt

    def SetFilled(self, rows: int, c_diag: float) -> None:
        """After filling :meth:`Buffers` directly: ``rows`` dense rows are in use and
        the diagonal terms' constant ``½ Σ d t²`` is ``c_diag``."""
        if not 0 <= rows <= self._M.shape[0]:
            raise ConfigError(f"LeastSquaresStack: {rows} rows of {self._M.shape[0]}")
        self._rows = int(rows)
        self._c_diag = float(c_diag)

    def AccumulateInto(self, qp: "DenseQp") -> None:
        """Sets the cost of ``qp`` (H, g, c) to the collected terms."""
        r = self._rows
        M, b, w = self._M[:r], self._b[:r], self._w[:r]
        WM = np.multiply(M, w[:, None], out=self._WM[:r])
        H = qp.H
        np.matmul(M.T, WM, out=H)
        if H.flags.c_contiguous:
            diag = H.reshape(-1)[::self._n + 1]     # a strided view of H's diagonal
            diag += self._d                          # (same sums as the indexed add)
        else:
            H[self._diag] += self._d
        g = qp.g
        np.matmul(b, WM, out=g)
        g += self._dt
        np.negative(g, out=g)
        qp.c = 0.5 * float((w * b) @ b) + self._c_diag
