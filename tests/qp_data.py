"""Test data for seiko_drake.qp: random feasible QPs with a known optimum.

Used by tests/test_qp.py and examples/benchmark_qp.py (which puts tests/ on sys.path).
"""
from __future__ import annotations

import numpy as np

__all__ = ["MakeRandomFeasibleQpSequence"]


def _AwayFromZero(a: np.ndarray, gap: float) -> np.ndarray:
    return np.where(a < 0.0, np.minimum(a, -gap), np.maximum(a, gap))


def _RandomMatrices(rng, n: int, me: int, mi: int, condition: float, row_density: float):
    """The fixed part of the sequence: H, the base constraint rows, x0 and ν."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    H = (Q * np.logspace(0.0, np.log10(condition), n)) @ Q.T
    H = 0.5 * (H + H.T)
    A_eq0 = rng.standard_normal((me, n))
    A_in0 = rng.standard_normal((mi, n))
    if row_density < 1.0:  # sparse rows (at least one nonzero each)
        keep = rng.random((mi, n)) < row_density
        keep[np.arange(mi), rng.integers(0, n, mi)] = True
        A_in0 *= keep
    A_in_drift = rng.standard_normal((mi, n))  # keeps the sparsity pattern
    x0 = rng.standard_normal(n)
    nu = rng.standard_normal(me)
    return dict(H=H, A_eq0=A_eq0, A_in0=A_in0, A_in_drift=A_in_drift, x0=x0, nu=nu)


def _RandomActivities(rng, mi: int, n: int, num_active: int, num_switching: int,
                      bounded_vars: int, num_problems: int, drift: float):
    """Constraint "activity" a_i(t) = act0_i + 0.05 sin(t + phase_i): active when < 0.

    ``num_active`` rows are firmly active; ``num_switching`` rows cross 0 at a random
    time inside the sequence (so the active set does change); likewise for the bounds.
    """
    num_active = min(num_active, mi)
    num_switching = min(num_switching, mi - num_active)
    phase = rng.uniform(0.0, 2 * np.pi, mi)
    perm = rng.permutation(mi)
    act0 = rng.uniform(0.06, 1.0, mi)
    act0[perm[:num_active]] = rng.uniform(-1.0, -0.06, num_active)
    switching = perm[num_active:num_active + num_switching]
    t_cross = rng.uniform(0.1, 0.9, num_switching) * num_problems * drift
    act0[switching] = -0.05 * np.sin(t_cross + phase[switching])
    nb = min(bounded_vars, n)
    bact0 = rng.uniform(-0.4, 0.6, nb)
    bphase = rng.uniform(0.0, 2 * np.pi, nb)
    bside = rng.choice([-1.0, 1.0], nb)  # which bound may become active
    return dict(phase=phase, act0=act0, nb=nb, bact0=bact0, bphase=bphase, bside=bside)


def _VariableBounds(x_star, bslack, bside, nb: int):
    """bside = +1: upper bound x_ub = x* + slack (multiplier +blam); -1: lower bound."""
    n = x_star.shape[0]
    x_lb = np.full(n, -np.inf)
    x_ub = np.full(n, np.inf)
    up = bside > 0
    x_ub[:nb][up] = x_star[:nb][up] + bslack[up]
    x_lb[:nb][up] = x_star[:nb][up] - 5.0
    x_lb[:nb][~up] = x_star[:nb][~up] - bslack[~up]
    x_ub[:nb][~up] = x_star[:nb][~up] + 5.0
    return x_lb, x_ub


def _Problem(k: int, m: dict, a: dict, drift: float, lam_scale: float,
             min_activity: float) -> dict:
    """Problem ``k`` of the sequence, built from its optimum and KKT multipliers."""
    H, nu, nb, bside = m["H"], m["nu"], a["nb"], a["bside"]
    n, mi = H.shape[0], m["A_in0"].shape[0]
    t = k * drift
    s = 0.05 * np.sin(t)
    A_eq = m["A_eq0"] + s * np.roll(m["A_eq0"], 1, axis=1)
    A_in = m["A_in0"] * (1.0 + s * m["A_in_drift"])
    x_star = m["x0"] + 0.3 * np.sin(t + np.arange(n))
    act = _AwayFromZero(a["act0"] + 0.05 * np.sin(t + a["phase"]), min_activity)
    slack = 10.0 * np.maximum(act, 0.0)
    lam = lam_scale * np.maximum(-act, 0.0)
    bact = _AwayFromZero(a["bact0"] + 0.1 * np.sin(t + a["bphase"]), min_activity)
    bslack = 2.0 * np.maximum(bact, 0.0) + 0.0
    blam = lam_scale * np.maximum(-bact, 0.0)
    x_lb, x_ub = _VariableBounds(x_star, bslack, bside, nb)
    mu = np.zeros(n)
    mu[:nb] = bside * blam
    # KKT: H x* + g + A_eqᵀ ν + A_inᵀ λ + μ = 0.
    g = -(H @ x_star) - A_eq.T @ nu - A_in.T @ lam - mu
    return dict(
        H=H, g=g, A_eq=A_eq, b_eq=A_eq @ x_star, A_in=A_in,
        lb=np.full(mi, -np.inf), ub=A_in @ x_star + slack,
        x_lb=x_lb, x_ub=x_ub, x_star=x_star,
    )


def MakeRandomFeasibleQpSequence(
    num_problems: int = 60,
    *,
    num_vars: int = 56,
    num_eq: int = 24,
    num_in: int = 200,
    num_active: int = 18,
    condition: float = 1e7,
    drift: float = 0.02,
    bounded_vars: int = 8,
    num_switching: int = 6,
    lam_scale: float = 1e4,
    row_density: float = 1.0,
    min_activity: float = 0.005,
    seed: int = 0,
):
    """Random, strictly convex, feasible QPs shaped like SEIKO's Controller QP.

    Each problem is built backwards from a known optimum ``x*`` and KKT multipliers, so it
    is feasible and its solution is known: dense ``H = Q diag(logspace(0, log10
    condition)) Qᵀ``, ``num_eq`` equality rows, ``num_in`` one-sided rows ``A_in x ≤ ub``
    (``lb = -inf``) of which ``num_active`` are always active and ``num_switching`` switch
    between active and inactive along the sequence, and box bounds on the first
    ``bounded_vars`` variables (some active). The matrices, the optimum and each
    constraint's "activity" drift slowly (sinusoids of ``k * drift``), so consecutive
    problems differ slightly and the active set changes now and then (exercising warm
    starts). Active multipliers are ``lam_scale * |activity|``, inactive slacks
    ``10 * activity``. ``row_density < 1`` keeps only that fraction of each inequality
    row's entries (at random) (SEIKO's rows are partly sparse; sparse interior-point
    solvers care, dense daqp does not). Activities are kept at least ``min_activity``
    away from 0, so a switching constraint jumps from slack ``10·min_activity`` to
    multiplier ``lam_scale·min_activity`` instead of passing through a degenerate (weakly
    active) state; ``min_activity=0`` keeps those degenerate ticks (interior-point
    solvers are then only accurate to ~1e-6 there). Meant for tests and benchmarks.

    Yields:
        dicts with keys ``H, g, A_eq, b_eq, A_in, lb, ub, x_lb, x_ub`` and ``x_star``.
    """
    rng = np.random.default_rng(seed)
    m = _RandomMatrices(rng, num_vars, num_eq, num_in, condition, row_density)
    a = _RandomActivities(rng, num_in, num_vars, num_active, num_switching, bounded_vars,
                          num_problems, drift)
    for k in range(num_problems):
        yield _Problem(k, m, a, drift, lam_scale, min_activity)
