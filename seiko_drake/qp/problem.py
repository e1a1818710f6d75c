"""The numeric data of a fixed-size dense QP, and the ways to fill them.

:class:`QpData` holds ``H, g, c, A_eq, b_eq, A_in, lb, ub, x_lb, x_ub`` in preallocated
arrays laid out for daqp (``A_all = [A_eq; A_in]``, bounds ``[x bounds; equality rhs;
inequality bounds]``; the public arrays are views into them), with the per-tick filling
operations (clear, neutralise rows, least-squares terms, :meth:`QpData.Update`).
:class:`~seiko_drake.qp.dense_qp.DenseQp` adds the Drake program and the solving.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from seiko_drake.errors import ConfigError
from seiko_drake.qp.least_squares import AccumulateLeastSquares
from seiko_drake.qp.strategies import kDaqpEquality

__all__ = ["QpMatrices", "QpData"]

_kInf = math.inf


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


def _CheckSizes(num_vars, max_eq, max_in) -> None:
    for label, value, minimum in (
        ("num_vars", num_vars, 1), ("max_eq", max_eq, 0), ("max_in", max_in, 0)
    ):
        if not isinstance(value, (int, np.integer)) or value < minimum:
            raise ConfigError(
                f"DenseQp: {label} must be an integer >= {minimum}, got {value!r}"
            )


def _Put(label: str, src, dst: np.ndarray, rows_may_shrink: bool, fill: float) -> None:
    """Copies ``src`` into ``dst`` (see :meth:`QpData.Update`)."""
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


class QpData:
    """The arrays of ``min ½xᵀHx + gᵀx + c`` s.t. ``A_eq x = b_eq``, ``lb ≤ A_in x ≤ ub``,
    ``x_lb ≤ x ≤ x_ub``, with fixed sizes (see :class:`DenseQp` for the whole story).

    A fresh problem has ``H = 0``, ``g = 0``, every row neutralised and ``x`` unbounded.

    Raises:
        ConfigError: bad sizes.
    """

    def __init__(self, num_vars: int, max_eq: int = 0, max_in: int = 0):
        _CheckSizes(num_vars, max_eq, max_in)
        n, me, mi = int(num_vars), int(max_eq), int(max_in)
        self._n, self._me, self._mi = n, me, mi
        # Storage laid out for daqp without per-tick copies: A_all = [A_eq; A_in] and
        # bounds = [x bounds; equality rhs; inequality bounds]; the public arrays are views.
        self._H = np.zeros((n, n))
        self._g = np.zeros(n)
        self.c = 0.0
        self._A_all = np.zeros((me + mi, n))
        self._bu_all = np.zeros(n + me + mi)
        self._bl_all = np.zeros(n + me + mi)
        self._sense = np.zeros(n + me + mi, dtype=np.intc)
        self._sense[n:n + me] = kDaqpEquality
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

    # ------------------------------------------------------------------ sizes & arrays
    def num_vars(self) -> int:
        return self._n

    def max_eq(self) -> int:
        return self._me

    def max_in(self) -> int:
        return self._mi

    H = property(lambda self: self._H, doc="(n, n) symmetric Hessian (writable in place).")
    g = property(lambda self: self._g, doc="(n,) linear cost term (writable in place).")
    A_eq = property(lambda self: self._A_eq, doc="(max_eq, n) equality rows.")
    b_eq = property(lambda self: self._b_eq, doc="(max_eq,) equality right-hand side.")
    A_in = property(lambda self: self._A_in, doc="(max_in, n) inequality rows.")
    lb = property(lambda self: self._lb, doc="(max_in,) inequality lower bounds (-inf ok).")
    ub = property(lambda self: self._ub, doc="(max_in,) inequality upper bounds (+inf ok).")
    x_lb = property(lambda self: self._x_lb, doc="(n,) variable lower bounds (-inf ok).")
    x_ub = property(lambda self: self._x_ub, doc="(n,) variable upper bounds (+inf ok).")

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
        of *that* array (zero rows, zero rhs, ∓inf bounds). The arguments are copied in
        the order of the signature; the first bad one raises.

        Raises:
            ConfigError: on a shape mismatch (names the argument).
        """
        for label, src, dst, rows_may_shrink, fill in (
            ("H", H, self._H, False, 0.0),
            ("g", g, self._g, False, 0.0),
            ("c", c, None, False, 0.0),
            ("A_eq", A_eq, self._A_eq, True, 0.0),
            ("b_eq", b_eq, self._b_eq, True, 0.0),
            ("A_in", A_in, self._A_in, True, 0.0),
            ("lb", lb, self._lb, True, -_kInf),
            ("ub", ub, self._ub, True, _kInf),
            ("x_lb", x_lb, self._x_lb, False, -_kInf),
            ("x_ub", x_ub, self._x_ub, False, _kInf),
        ):
            if src is None:
                continue
            if dst is None:
                self.c = float(src)
            else:
                _Put(label, src, dst, rows_may_shrink, fill)

    # ------------------------------------------------------------------ inspection
    def GetMatrices(self) -> QpMatrices:
        """A copy of the current numeric problem (for tests and debugging)."""
        return QpMatrices(
            self._H.copy(), self._g.copy(), float(self.c), self._A_eq.copy(),
            self._b_eq.copy(), self._A_in.copy(), self._lb.copy(), self._ub.copy(),
            self._x_lb.copy(), self._x_ub.copy(),
        )

    def Objective(self, x: np.ndarray) -> float:
        """``½xᵀHx + gᵀx + c``."""
        return float(0.5 * (x @ (self._H @ x)) + self._g @ x + self.c)
