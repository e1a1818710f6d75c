"""Static force distribution: a consistent (q, lambda, tau) start
(docs/algorithm.md#initialisation).

At a given posture q and set of enabled contacts, solve over the contact wrenches only

    min_lambda  sum_j w_tau,j tau_j^2 + sum_c ||lambda_c - lambda_c^target||^2_{W_c}
    s.t.        g_B(q) - J_B^T lambda = 0                  (base rows of eq. (2))
                -r_tau tau_URDF <= tau <= r_tau tau_URDF   (torque limits, 9j)
                C lambda + c >= 0                          (contact stability, 9k)
    with        tau = g_J(q) - J_J^T lambda                (joint rows of eq. (2))

(torques are eliminated through the joint rows, docs/algorithm.md#retargeting-variables).
Weights (the Retargeting's, docs/algorithm.md#retargeting-costs):
torque weight 0.005 on arm_left_1..7 / arm_right_1..4 and 2e-5 on legs and torso;
wrench weights = scale x vector, plane [1,1,1,1,1,0.01] x 0.002 (enabled feet),
point [1,1,0.01] x 0.005 (enabled hands); torque limit ratio 0.65.

Solved once at initialisation with Drake's MathematicalProgram + ClarabelSolver, in
matrix form. The interior-point solution is then projected (minimum-norm correction)
onto the base-row equality so that the base residual is at round-off level; the
inequalities are re-checked after the projection.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

from seiko_drake.contact_cones import ContactConeParams, ConeRows, default_cone_params, \
    stacked_contact_rows
from seiko_drake.errors import ConfigError, QpFailure
from seiko_drake.model import WholeBodyModel

#: Torque weights of the Retargeting (arms vs legs and torso).
ARM_TORQUE_WEIGHT = 0.005
OTHER_TORQUE_WEIGHT = 2e-5
#: Wrench weight vectors and enabled scales (docs/algorithm.md#retargeting-costs).
PLANE_WRENCH_WEIGHT = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.01])
POINT_WRENCH_WEIGHT = np.array([1.0, 1.0, 0.01])
PLANE_ENABLED_SCALE = 0.002
POINT_ENABLED_SCALE = 0.005
TORQUE_LIMIT_RATIO = 0.65


def default_torque_weights(model: WholeBodyModel) -> np.ndarray:
    """w_tau (n,): 0.005 for arm_left_1..7 and arm_right_1..4, 2e-5 otherwise."""
    return np.array([ARM_TORQUE_WEIGHT if name.startswith("arm_") else OTHER_TORQUE_WEIGHT
                     for name in model.joint_names])


def default_wrench_weights(model: WholeBodyModel, contacts: Sequence[str]) -> np.ndarray:
    """W (m,): the enabled-contact wrench weights (scale x vector), stacked like lambda."""
    out = []
    for name in contacts:
        if model.wrench_size(name) == 6:
            out.append(PLANE_ENABLED_SCALE * PLANE_WRENCH_WEIGHT)
        else:
            out.append(POINT_ENABLED_SCALE * POINT_WRENCH_WEIGHT)
    return np.concatenate(out) if out else np.zeros(0)


@dataclasses.dataclass(frozen=True)
class StaticSolution:
    """A quasi-static state consistent with the equilibrium (docs/algorithm.md#initialisation).

    lambda_ is stacked in the order of ``contacts``; tau is in the description's joint
    order; base_residual = g_B - J_B^T lambda (6,).
    """
    q: np.ndarray
    contacts: tuple[str, ...]
    lambda_: np.ndarray
    tau: np.ndarray
    base_residual: np.ndarray
    cost: float
    solver_status: str

    def wrench(self, model: WholeBodyModel, name: str) -> np.ndarray:
        """The wrench of one contact (a copy)."""
        sl = model.contact_layout(self.contacts).slices[self.contacts.index(name)]
        return self.lambda_[sl].copy()


def solve_static_equilibrium(
        model: WholeBodyModel,
        q,
        contacts: Sequence[str] = ("left_foot", "right_foot"),
        *,
        cone_params: Mapping[str, ContactConeParams] | None = None,
        torque_weights=None,
        wrench_weights=None,
        lambda_target=None,
        torque_limit_ratio: float | None = TORQUE_LIMIT_RATIO,
        feasibility_tol: float = 1e-6,
) -> StaticSolution:
    """Static force distribution at posture q with the given enabled contacts.

    Args:
        model: the whole-body model (its configuration is set to q).
        q: (nq,) posture.
        contacts: enabled effectors, their order sets the layout of lambda.
        cone_params: per-contact ContactConeParams (default: the feet / hands values of
            docs/algorithm.md#contact-stability-rows).
        torque_weights: (n,) w_tau (default :func:`default_torque_weights`).
        wrench_weights: (m,) W (default :func:`default_wrench_weights`).
        lambda_target: (m,) wrench target (default 0).
        torque_limit_ratio: |tau| <= ratio x URDF effort; None disables the rows.
        feasibility_tol: allowed violation (N, N m) of the inequalities after the final
            projection onto the base equality.

    Raises:
        QpFailure: the QP is infeasible or the solver failed.
        ConfigError: bad arguments.
    """
    model.set_configuration(q)
    lay = model.contact_layout(contacts)
    if lay.size == 0:
        raise ConfigError("contacts: at least one contact is needed for a static solve")
    w_tau, W, lam_t = _static_weights(model, lay, torque_weights, wrench_weights,
                                      lambda_target)
    rows = _static_cone_rows(model, lay.names, cone_params)

    g = model.gravity_vector()
    J = model.stacked_contact_jacobian(lay.names)              # (m, nv)
    J_B = J[:, :6]
    J_J = J[:, model.v_index]                                  # (m, n), description order
    g_B = g[:6]
    g_J = g[model.v_index]
    tau_max = None if torque_limit_ratio is None else float(torque_limit_ratio) * model.effort

    lam, status = _solve_static_qp(J_B, J_J, g_B, g_J, w_tau, W, lam_t, rows, tau_max,
                                   lay.names)
    # Minimum-norm projection onto J_B^T lam = g_B (round-off-level base residual).
    r_B = J_B.T @ lam - g_B
    lam = lam - J_B @ np.linalg.solve(J_B.T @ J_B, r_B)
    tau = g_J - J_J.T @ lam
    base_residual = g_B - J_B.T @ lam
    viol = -min(0.0, float(np.min(rows.margins(lam))))
    if tau_max is not None:
        viol = max(viol, float(np.max(np.abs(tau) - tau_max)))
    if viol > feasibility_tol:
        raise QpFailure(f"static force distribution: inequality violated by {viol:.3g} after "
                        "the equality projection", status)
    cost = float(np.sum(w_tau * tau**2) + np.sum(W * (lam - lam_t) ** 2))
    return StaticSolution(q=model.q, contacts=lay.names, lambda_=lam, tau=tau,
                          base_residual=base_residual, cost=cost, solver_status=status)


def _static_weights(model: WholeBodyModel, lay, torque_weights, wrench_weights,
                    lambda_target) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """w_tau, W and lambda_target of the cost: the given ones checked, or the defaults."""
    m = lay.size
    w_tau = (default_torque_weights(model) if torque_weights is None
             else model._vec(torque_weights, model.n, "torque_weights"))
    W = (default_wrench_weights(model, lay.names) if wrench_weights is None
         else model._vec(wrench_weights, m, "wrench_weights"))
    lam_t = np.zeros(m) if lambda_target is None else model._vec(lambda_target, m,
                                                                  "lambda_target")
    if np.any(w_tau < 0) or np.any(W < 0):
        raise ConfigError("torque_weights/wrench_weights: must be >= 0")
    return w_tau, W, lam_t


def _static_cone_rows(model: WholeBodyModel, names: Sequence[str],
                      cone_params: Mapping[str, ContactConeParams] | None) -> ConeRows:
    """Contact stability rows of the enabled contacts (given cone parameters or defaults)."""
    cone_params = dict(cone_params or {})
    unknown = set(cone_params) - set(names)
    if unknown:
        raise ConfigError(f"cone_params: entries for contacts not enabled: {sorted(unknown)}")
    types = ["plane" if model.wrench_size(n) == 6 else "point" for n in names]
    return stacked_contact_rows(
        types, [cone_params.get(n) or default_cone_params(t) for n, t in zip(names, types)])


def _solve_static_qp(J_B, J_J, g_B, g_J, w_tau, W, lam_t, rows: ConeRows, tau_max,
                     names: Sequence[str]) -> tuple[np.ndarray, str]:
    """The QP of the module docstring over lambda with Clarabel: (lambda, solver status)."""
    m = len(lam_t)
    # Cost 1/2 x^T Q x + b^T x:  (g_J - J_J^T x)^T diag(w_tau) (g_J - J_J^T x)
    #                            + (x - lam_t)^T diag(W) (x - lam_t).
    Q = 2.0 * ((J_J * w_tau) @ J_J.T + np.diag(W))
    b = -2.0 * ((J_J * w_tau) @ g_J + W * lam_t)

    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(m, "lambda")
    prog.AddQuadraticCost(Q, b, x, is_convex=True)
    prog.AddLinearEqualityConstraint(J_B.T, g_B, x)
    A_c, lb_c, ub_c = rows.bounds()
    prog.AddLinearConstraint(A_c, lb_c, ub_c, x)
    if tau_max is not None:
        # tau = g_J - J_J^T x in [-tau_max, tau_max]  <=>  J_J^T x in [g_J - tau_max, g_J + tau_max]
        prog.AddLinearConstraint(J_J.T, g_J - tau_max, g_J + tau_max, x)
    solver = ClarabelSolver()
    if not solver.available():
        raise QpFailure("ClarabelSolver is not available in this Drake build", "unavailable")
    options = SolverOptions()
    for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
        options.SetOption(solver.id(), name, 1e-10)
    result = solver.Solve(prog, None, options)
    status = str(result.get_solution_result())
    if not result.is_success():
        raise QpFailure(f"static force distribution failed for contacts {list(names)}: "
                        f"{status}", status)
    return np.asarray(result.GetSolution(x), dtype=float), status
