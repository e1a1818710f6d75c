"""Linearised contact-stability rows (paper (9k); docs/algorithm.md#contact-stability-rows).

Form: every row is a ONE-SIDED inequality

    C lambda + c >= 0

which is the one-sided inequality form of both QPs (docs/algorithm.md#qp-form-and-solvers) and maps
directly onto a QP's linear inequality: Drake
``prog.AddLinearConstraint(C, -c, +inf, lambda_vars)`` (see :meth:`ConeRows.bounds`),
or daqp/quadprog lower-bounded rows ``C lambda >= -c``. For a wrench rate w with
``lambda_next = lambda + dt w`` the rows become ``(dt C) w + (C lambda + c) >= 0``.

Plane contact (sole frame, lambda = [tau_x, tau_y, tau_z, f_x, f_y, f_z]), 18 rows:
  0..1   f_min <= f_z <= f_max
  2..5   |f_x| <= mu f_z, |f_y| <= mu f_z                 (friction pyramid)
  6..9   |tau_y| <= X f_z, |tau_x| <= Y f_z               (CoP in the X x Y box)
  10..17 yaw torque (Caron, Pham, Nakamura 2015), all sign combinations of
         -mu (X+Y) f_z + |Y f_x - mu tau_x| + |X f_y - mu tau_y| <= tau_z
         tau_z <= mu (X+Y) f_z - |Y f_x + mu tau_x| - |X f_y + mu tau_y|
Point contact (fixed contact frame C, lambda = [f_x, f_y, f_z]), 6 rows:
  0..1   f_min <= f_z <= f_max
  2..5   |f_x| <= mu f_z, |f_y| <= mu f_z
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from seiko_drake.errors import ConfigError

#: Row-group names of a plane contact (18 rows), in row order.
PLANE_ROW_GROUPS: tuple[tuple[str, slice], ...] = (
    ("normal_min", slice(0, 1)), ("normal_max", slice(1, 2)),
    ("friction_x", slice(2, 4)), ("friction_y", slice(4, 6)),
    ("cop_x", slice(6, 8)), ("cop_y", slice(8, 10)),
    ("yaw_min", slice(10, 14)), ("yaw_max", slice(14, 18)))

#: Row-group names of a point contact (6 rows), in row order.
POINT_ROW_GROUPS: tuple[tuple[str, slice], ...] = (
    ("normal_min", slice(0, 1)), ("normal_max", slice(1, 2)),
    ("friction_x", slice(2, 4)), ("friction_y", slice(4, 6)))


@dataclasses.dataclass(frozen=True)
class ContactConeParams:
    """Contact-stability parameters of one contact.

    Defaults: the Retargeting's, default robot (docs/algorithm.md#retargetingconfig):
    mu = 0.6 for all contacts; CoP half-box X = 0.04 m (sole x), Y = 0.03 m (sole y),
    also used as X, Y in the yaw rows; feet normal force 100..1000 N, hands
    10..150 N (see :func:`foot_cone_params`, :func:`hand_cone_params`). Override f_min
    with ``dataclasses.replace(params, f_min=0.0)`` (contact switching lowers it,
    docs/algorithm.md#contact-switching).
    """
    mu: float = 0.6
    cop_x: float = 0.04
    cop_y: float = 0.03
    f_min: float = 100.0
    f_max: float = 1000.0

    def __post_init__(self):
        for name in ("mu", "cop_x", "cop_y", "f_min", "f_max"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"ContactConeParams.{name} = {v!r} is not a finite number")
        if self.mu <= 0.0:
            raise ConfigError(f"ContactConeParams.mu = {self.mu!r} must be > 0")
        if self.cop_x <= 0.0 or self.cop_y <= 0.0:
            raise ConfigError(f"ContactConeParams.cop_x/cop_y = {self.cop_x!r}, "
                              f"{self.cop_y!r} must be > 0")
        if self.f_min < 0.0 or self.f_max < self.f_min:
            raise ConfigError(f"ContactConeParams: need 0 <= f_min <= f_max, got f_min = "
                              f"{self.f_min!r}, f_max = {self.f_max!r}")


def foot_cone_params(**overrides) -> ContactConeParams:
    """Feet (plane contacts): mu 0.6, CoP 0.04 x 0.03 m, 100..1000 N
    (docs/algorithm.md#retargetingconfig)."""
    return dataclasses.replace(ContactConeParams(f_min=100.0, f_max=1000.0), **overrides)


def hand_cone_params(**overrides) -> ContactConeParams:
    """Hands (point contacts): mu 0.6, 10..150 N (docs/algorithm.md#retargetingconfig)."""
    return dataclasses.replace(ContactConeParams(f_min=10.0, f_max=150.0), **overrides)


def default_cone_params(contact_type: str, **overrides) -> ContactConeParams:
    """The default parameters for a "plane" (foot) or "point" (hand) contact."""
    if contact_type == "plane":
        return foot_cone_params(**overrides)
    if contact_type == "point":
        return hand_cone_params(**overrides)
    raise ConfigError(f"contact_type: expected 'plane' or 'point', got {contact_type!r}")


class ConeRows(NamedTuple):
    """Rows ``C lambda + c >= 0``."""
    C: np.ndarray
    c: np.ndarray

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, lb, ub) for ``lb <= A lambda <= ub`` (Drake AddLinearConstraint):
        A = C, lb = -c, ub = +inf."""
        return self.C, -self.c, np.full(self.c.shape, np.inf)

    def margins(self, lambda_) -> np.ndarray:
        """C lambda + c (>= 0 where satisfied)."""
        lam = np.asarray(lambda_, dtype=float)
        if lam.shape != (self.C.shape[1],):
            raise ConfigError(f"lambda_: expected shape ({self.C.shape[1]},), got "
                              f"{lam.shape}")
        return self.C @ lam + self.c

    def satisfied(self, lambda_, tol: float = 0.0) -> bool:
        """True if every row holds (C lambda + c >= -tol)."""
        return bool(np.all(self.margins(lambda_) >= -tol))


def plane_contact_rows(params: ContactConeParams | None = None) -> ConeRows:
    """The 18 plane-contact rows (module docstring), lambda = [tau; f] in the sole frame."""
    p = params if params is not None else foot_cone_params()
    mu, X, Y = p.mu, p.cop_x, p.cop_y
    C = np.zeros((18, 6))
    c = np.zeros(18)
    TX, TY, TZ, FX, FY, FZ = range(6)
    # normal bounds
    C[0, FZ], c[0] = 1.0, -p.f_min
    C[1, FZ], c[1] = -1.0, p.f_max
    # friction pyramid: mu fz -+ fx >= 0, mu fz -+ fy >= 0
    C[2, [FX, FZ]] = (-1.0, mu)
    C[3, [FX, FZ]] = (1.0, mu)
    C[4, [FY, FZ]] = (-1.0, mu)
    C[5, [FY, FZ]] = (1.0, mu)
    # CoP: X fz -+ tau_y >= 0, Y fz -+ tau_x >= 0
    C[6, [TY, FZ]] = (-1.0, X)
    C[7, [TY, FZ]] = (1.0, X)
    C[8, [TX, FZ]] = (-1.0, Y)
    C[9, [TX, FZ]] = (1.0, Y)
    # yaw torque (Caron et al. 2015), s1, s2 in {+1, -1}:
    #   tau_z + mu(X+Y) fz - s1 (Y fx - mu tau_x) - s2 (X fy - mu tau_y) >= 0
    #  -tau_z + mu(X+Y) fz - s1 (Y fx + mu tau_x) - s2 (X fy + mu tau_y) >= 0
    row = 10
    for upper in (False, True):
        sz = -1.0 if upper else 1.0
        st = 1.0 if upper else -1.0      # sign of mu tau inside the absolute values
        for s1 in (1.0, -1.0):
            for s2 in (1.0, -1.0):
                C[row, TZ] = sz
                C[row, FZ] = mu * (X + Y)
                C[row, FX] = -s1 * Y
                C[row, TX] = -s1 * st * mu
                C[row, FY] = -s2 * X
                C[row, TY] = -s2 * st * mu
                row += 1
    return ConeRows(C, c)


def point_contact_rows(params: ContactConeParams | None = None) -> ConeRows:
    """The 6 point-contact rows (module docstring), lambda = f in the contact frame C."""
    p = params if params is not None else hand_cone_params()
    mu = p.mu
    C = np.zeros((6, 3))
    c = np.zeros(6)
    C[0, 2], c[0] = 1.0, -p.f_min
    C[1, 2], c[1] = -1.0, p.f_max
    C[2, [0, 2]] = (-1.0, mu)
    C[3, [0, 2]] = (1.0, mu)
    C[4, [1, 2]] = (-1.0, mu)
    C[5, [1, 2]] = (1.0, mu)
    return ConeRows(C, c)


def contact_rows(contact_type: str, params: ContactConeParams | None = None) -> ConeRows:
    """Rows of one contact of type "plane" or "point" (params default to the Retargeting's
    values)."""
    if contact_type == "plane":
        return plane_contact_rows(params)
    if contact_type == "point":
        return point_contact_rows(params)
    raise ConfigError(f"contact_type: expected 'plane' or 'point', got {contact_type!r}")


def stacked_contact_rows(contact_types: Sequence[str],
                         params: Sequence[ContactConeParams | None] | None = None
                         ) -> ConeRows:
    """Block-diagonal rows for a stacked wrench vector (contacts in the given order)."""
    if isinstance(contact_types, str):
        raise ConfigError(f"contact_types: expected a sequence, got {contact_types!r}")
    if params is None:
        params = [None] * len(contact_types)
    if len(params) != len(contact_types):
        raise ConfigError(f"params: expected {len(contact_types)} entries, got {len(params)}")
    blocks = [contact_rows(t, p) for t, p in zip(contact_types, params)]
    nr = sum(b.C.shape[0] for b in blocks)
    nc = sum(b.C.shape[1] for b in blocks)
    C = np.zeros((nr, nc))
    c = np.zeros(nr)
    r = k = 0
    for b in blocks:
        C[r:r + b.C.shape[0], k:k + b.C.shape[1]] = b.C
        c[r:r + b.C.shape[0]] = b.c
        r += b.C.shape[0]
        k += b.C.shape[1]
    return ConeRows(C, c)
