"""Checks around a solve: is the data solvable as given, and is the solution accurate.

Functions of a :class:`~seiko_drake.qp.problem.QpData` (they read its stacked arrays
``_A_all``, ``_bl_all``, ``_bu_all``; ``_b_eq_lower`` must mirror ``b_eq``, which
:meth:`DenseQp.Solve` and :meth:`DenseQp.CheckInputs` ensure). Rows are numbered as in
those stacks: ``[x bounds (n); equality rows (max_eq); inequality rows (max_in)]``.
"""
from __future__ import annotations

import math

import numpy as np

from seiko_drake.qp.problem import QpData

__all__ = ["RowName", "FindBadInput", "ConstraintViolation", "CheckAccuracy"]

_kInf = math.inf


def RowName(qp: QpData, i: int, lower: bool) -> str:
    """The name of stacked row ``i``'s lower (or upper) bound, e.g. ``"lb[3]"``."""
    n, me = qp._n, qp._me
    if i < n:
        return f"{'x_lb' if lower else 'x_ub'}[{i}]"
    if i < n + me:
        return f"b_eq[{i - n}]"
    return f"{'lb' if lower else 'ub'}[{i - n - me}]"


def _NonFiniteData(qp: QpData) -> tuple[str, str] | None:
    """Fast path: one sum over H, g and [A_eq; A_in] (a NaN/inf makes it non-finite);
    the offending entry is searched for only when the sum is not finite."""
    total = float(qp._H.sum()) + float(qp._g.sum()) + float(qp._A_all.sum())
    if math.isfinite(total + qp.c):
        return None
    for label, arr in (("H", qp._H), ("g", qp._g), ("A_eq", qp._A_eq), ("A_in", qp._A_in)):
        bad = np.argwhere(~np.isfinite(arr))
        if len(bad):
            where = tuple(int(i) for i in bad[0])
            return ("invalid_input",
                    f"{label} has {len(bad)} non-finite entries, first at "
                    f"{where if len(where) > 1 else where[0]} "
                    f"({arr[tuple(bad[0])]})")
    if not math.isfinite(qp.c):
        return "invalid_input", f"c is not finite ({qp.c})"
    return None  # the sum merely overflowed: the entries are finite


def _BadBounds(qp: QpData) -> tuple[str, str] | None:
    """One vectorised test of all bounds; the offending row is searched for only when it
    fails (NaN fails every comparison, so it lands there too)."""
    bl, bu = qp._bl_all, qp._bu_all
    if bl.max() < _kInf and bu.min() > -_kInf and np.less_equal(bl, bu).all():
        return None
    bad = np.flatnonzero(~((bl <= bu) & (bl < _kInf) & (bu > -_kInf)))
    for lower, arr in ((True, bl), (False, bu)):
        nan = np.flatnonzero(np.isnan(arr))
        if len(nan):
            return ("invalid_input",
                    f"{RowName(qp, int(nan[0]), lower)} is NaN "
                    f"({len(nan)} NaN entries in that array block)")
    for b in bad:
        i = int(b)
        if bl[i] == _kInf or bu[i] == -_kInf:
            return ("invalid_input",
                    f"{RowName(qp, i, bl[i] == _kInf)} is "
                    f"{'+inf' if bl[i] == _kInf else '-inf'}")
    i = int(bad[0])
    return ("infeasible",
            f"lower bound {RowName(qp, i, True)} = {bl[i]:.6g} exceeds upper "
            f"bound {RowName(qp, i, False)} = {bu[i]:.6g}")


def FindBadInput(qp: QpData) -> tuple[str, str] | None:
    """(status, message) if the data cannot be solved as given, else None: non-finite
    entries of H, g, c, A_eq, A_in; NaN or wrong-signed infinite bounds; lb > ub."""
    bad = _NonFiniteData(qp)
    return bad if bad is not None else _BadBounds(qp)


def ConstraintViolation(qp: QpData, x: np.ndarray) -> float:
    """Largest absolute violation of any constraint at ``x`` (0 if feasible); leaves
    ``[x; A_eq x; A_in x]`` in ``qp._y``."""
    np.copyto(qp._b_eq_lower, qp._b_eq)
    y, tmp = qp._y, qp._tmp
    y[:qp._n] = x
    np.matmul(qp._A_all, x, out=y[qp._n:])
    np.subtract(y, qp._bu_all, out=tmp)
    viol = float(tmp.max())
    np.subtract(qp._bl_all, y, out=tmp)
    return max(viol, float(tmp.max()), 0.0)


def CheckAccuracy(qp: QpData, x: np.ndarray, tol: float | None) -> tuple[float, str]:
    """(absolute max violation, "" or a message if a row-normalised violation — the
    excess divided by the row's Euclidean norm, as daqp measures it — exceeds ``tol``;
    bounds are absolute; ``tol`` None disables the message)."""
    viol = ConstraintViolation(qp, x)  # fills qp._y
    if tol is None or viol <= tol:
        return viol, ""
    y, bl, bu = qp._y, qp._bl_all, qp._bu_all
    excess = np.maximum(y - bu, bl - y)
    norms = np.ones_like(excess)
    norms[qp._n:] = np.maximum(np.linalg.norm(qp._A_all, axis=1), 1e-300)
    rel = excess / norms
    i = int(np.argmax(rel))
    if rel[i] <= tol:
        return viol, ""
    lower = bl[i] - y[i] > y[i] - bu[i]
    return viol, (f"constraint {RowName(qp, i, lower)} violated by {excess[i]:.3g} "
                  f"(row-normalised {rel[i]:.3g} > violation_tol {tol:.3g})")
