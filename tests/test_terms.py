"""Each QP term of seiko_drake.terms on a small synthetic problem: the rows, bounds and
cost it writes, against the formula in its docstring."""
import math
import types

import numpy as np
import pytest

from seiko_drake import se3
from seiko_drake import terms as T
from seiko_drake.contact_cones import ContactConeParams
from seiko_drake.contacts import make_contacts
from seiko_drake.layout import EffectorLayout
from seiko_drake.qp import DenseQp
from seiko_drake.terms.retargeting import base_tilt_error

NV, N, DT = 9, 3, 0.002          # 6 base + 3 joint velocities
LAYOUT = EffectorLayout([("foot", "plane"), ("hand", "point")])
M = LAYOUT.wrench_size            # 9
NX = NV + M
VJ = np.arange(6, 9)
rng = np.random.default_rng(7)


def make_qp(max_eq=20, max_in=40):
    qp = T.QpAssembly(DenseQp(NX, max_eq, max_in), 40)
    qp.begin()
    return qp


def cost(term, ctx):
    """(H, g) of a single cost term."""
    qp = make_qp()
    term.add_to(qp, ctx)
    qp.finish()
    return qp.qp.H.copy(), qp.qp.g.copy()


def least_squares(A, b, w, cols=slice(0, NX)):
    """H, g of 1/2 |A x[cols] - b|^2_W on the full x."""
    Af = np.zeros((A.shape[0], NX))
    Af[:, cols] = A
    W = np.broadcast_to(w, (A.shape[0],))
    return Af.T @ (W[:, None] * Af), -Af.T @ (W * b)


def random_rotation():
    q = rng.normal(size=4)
    return se3.quat_to_rotation(q / np.linalg.norm(q))


def state(enabled=(True, False), disabling=(False, False), pushing=(False, False)):
    return types.SimpleNamespace(
        enabled=np.array(enabled), disabling=np.array(disabling),
        pushing=np.array(pushing), lam=rng.normal(size=M) + 50.0,
        w=rng.normal(size=M), f_min=np.array([10.0, 2.0]),
        push_target=rng.normal(size=M), posture_target=rng.normal(size=N),
        contact_target=np.array([np.r_[random_rotation().ravel(), rng.normal(size=3)]
                                 for _ in range(2)]),
        o=rng.normal(size=N) * 0.1, tau_max=np.full(N, 40.0),
        tilt_target=np.zeros(3), smoothing=np.zeros(1), u=rng.normal(size=NV))


def context(s=None, **kw):
    s = state() if s is None else s
    contacts = make_contacts(LAYOUT, lambda slot: ContactConeParams(f_min=0.0, f_max=500.0),
                             NV, DT)
    ctx = types.SimpleNamespace(
        s=s, contacts=contacts, dt=DT, vJ=VJ, u_cols=slice(0, NV),
        enabled=s.enabled, contact_target=s.contact_target,
        J_W=rng.normal(size=(2, 6, NV)),
        R_E=np.array([random_rotation() for _ in range(2)]), p_E=rng.normal(size=(2, 3)),
        theta=rng.normal(size=N), eq_A=rng.normal(size=(NV, NX)), eq_b=rng.normal(size=NV))
    ctx.A_J, ctx.b_J = ctx.eq_A[VJ], ctx.eq_b[VJ]
    for k, v in kw.items():
        setattr(ctx, k, v)
    return ctx


# ---- shared -------------------------------------------------------------------------
def test_base_equilibrium_rows():
    ctx, qp = context(), make_qp()
    T.BaseEquilibrium().add_to(qp, ctx)
    assert qp.eq_row == 6
    np.testing.assert_array_equal(qp.qp.A_eq[:6], ctx.eq_A[:6])
    np.testing.assert_allclose(qp.qp.b_eq[:6], -ctx.eq_b[:6] / DT)


def test_fixed_contacts_plane_six_rows_point_three():
    s = state(enabled=(True, True))
    ctx, qp = context(s), make_qp()
    qp.eq_row = 6
    T.FixedContacts().add_to(qp, ctx)
    assert qp.eq_row == 6 + 6 + 3
    for k, rows, jrows in ((0, slice(6, 12), slice(0, 6)), (1, slice(12, 15), slice(3, 6))):
        t = s.contact_target[k]
        err = se3.pose_error((t[:9].reshape(3, 3), t[9:]), (ctx.R_E[k], ctx.p_E[k]))
        np.testing.assert_array_equal(qp.qp.A_eq[rows, :NV], ctx.J_W[k, jrows])
        np.testing.assert_array_equal(qp.qp.A_eq[rows, NV:], 0.0)
        np.testing.assert_allclose(qp.qp.b_eq[rows], err[jrows] / DT)
    # a disabled contact adds no row
    ctx2, qp2 = context(state(enabled=(False, True))), make_qp()
    T.FixedContacts().add_to(qp2, ctx2)
    assert qp2.eq_row == 3


def test_wrench_rate_bounds():
    ctx, qp = context(state(enabled=(True, False))), make_qp()
    rate = np.arange(1.0, M + 1)
    T.WrenchRateBounds(rate).add_to(qp, ctx)
    np.testing.assert_array_equal(qp.qp.x_ub[NV:NV + 6], rate[:6])
    np.testing.assert_array_equal(qp.qp.x_lb[NV:NV + 6], -rate[:6])
    np.testing.assert_array_equal(qp.qp.x_lb[NV + 6:], 0.0)
    np.testing.assert_array_equal(qp.qp.x_ub[NV + 6:], 0.0)
    qp2 = make_qp()
    T.WrenchRateBounds(None).add_to(qp2, ctx)       # enabled: unbounded
    assert np.all(np.isinf(qp2.qp.x_ub[NV:NV + 6])) and np.all(qp2.qp.x_ub[NV + 6:] == 0)


# ---- Retargeting --------------------------------------------------------------------
def test_momentum_and_joint_rate_regularisation():
    A_G = rng.normal(size=(6, NV))
    ctx = context(model=types.SimpleNamespace(centroidal_momentum_matrix=lambda: A_G))
    H, g = cost(T.MomentumRegularization(1e-3), ctx)
    H_e, g_e = least_squares(A_G, np.zeros(6), 1e-3, slice(0, NV))
    np.testing.assert_allclose(H, H_e, atol=1e-15)
    np.testing.assert_allclose(g, g_e, atol=1e-15)
    H, g = cost(T.JointRateRegularization(7.0), ctx)
    np.testing.assert_allclose(np.diag(H)[VJ], 7.0)
    assert np.count_nonzero(H) == N and not g.any()


def test_posture_task_clamps_the_error():
    ctx = context()
    clamp = 0.05
    H, g = cost(T.PostureTask(10.0, clamp), ctx)
    err = np.clip(ctx.s.posture_target - ctx.theta, -clamp, clamp)
    np.testing.assert_allclose(np.diag(H)[VJ], 10.0)
    np.testing.assert_allclose(g[VJ], -10.0 * err / DT)
    assert np.max(np.abs(err)) == pytest.approx(clamp)   # the random error was clamped


def test_base_tilt_task_rotates_z_b_onto_the_vertical():
    """The base pitched 0.3 rad about y (the clamp 0.2 rad): the cost pulls the world
    angular velocity's x, y towards -0.2 / dt about y (rotating z_B back up)."""
    ctx = context()
    a = 0.3
    ctx.s.q = np.r_[math.cos(a / 2), 0.0, math.sin(a / 2), 0.0, rng.normal(size=3)]
    H, g = cost(T.BaseTiltTask(7.0, 0.2), ctx)
    np.testing.assert_allclose(np.diag(H)[:3], [7.0, 7.0, 0.0])
    np.testing.assert_allclose(g[:2], -7.0 * np.array([0.0, -0.2]) / DT, atol=1e-9)
    assert np.count_nonzero(H) == 2 and np.count_nonzero(g) <= 2
    # Unclamped, the error's angle is the tilt; upright gives no pull.
    e = base_tilt_error(ctx.s.q[:4], 1.0)
    np.testing.assert_allclose(e, [0.0, -a, 0.0], atol=1e-12)
    np.testing.assert_allclose(base_tilt_error(np.array([1.0, 0, 0, 0]), 1.0), 0.0)
    # A tilt target (held after a removal) equal to the error: no pull.
    ctx.s.tilt_target = base_tilt_error(ctx.s.q[:4], 0.2)
    H, g = cost(T.BaseTiltTask(7.0, 0.2), ctx)
    np.testing.assert_allclose(g, 0.0, atol=1e-9)


def test_removal_smoothing_pulls_u_towards_the_previous_rate_with_its_fading_weight():
    ctx = context()
    H, g = cost(T.RemovalSmoothing(5.0), ctx)            # smoothing 0: no cost
    assert np.count_nonzero(H) == 0 and np.count_nonzero(g) == 0
    ctx.s.smoothing[0] = 0.4
    H, g = cost(T.RemovalSmoothing(5.0), ctx)
    np.testing.assert_allclose(np.diag(H)[:NV], 2.0)
    np.testing.assert_allclose(g[:NV], -2.0 * ctx.s.u, atol=1e-12)
    assert np.count_nonzero(H) == NV and np.count_nonzero(g[NV:]) == 0


def test_effector_pose_task_free_and_enabled_point():
    weights = np.array([[1.0, 2, 3, 4, 5, 6], [7.0, 8, 9, 10, 11, 12]])
    targets = np.tile(np.eye(4), (2, 1, 1))
    for k in range(2):
        targets[k][:3, :3] = random_rotation()
        targets[k][:3, 3] = rng.normal(size=3)
    term = T.EffectorPoseTask(weights, np.radians(10), 0.04, 3.0)
    # The foot free, the hand an enabled point contact.
    ctx = context(state(enabled=(False, True)), targets=targets)
    H, g = cost(term, ctx)
    e = se3.pose_error((targets[0][:3, :3], targets[0][:3, 3]), (ctx.R_E[0], ctx.p_E[0]))
    e[:3] = se3.clamp_norm(e[:3], np.radians(10))
    e[3:] = se3.clamp_norm(e[3:], 0.04)
    H0, g0 = least_squares(ctx.J_W[0], e / DT, weights[0], slice(0, NV))
    e_R = se3.clamp_norm(se3.pose_error((targets[1][:3, :3], np.zeros(3)),
                                         (ctx.R_E[1], np.zeros(3)))[:3], np.radians(10))
    H1, g1 = least_squares(ctx.J_W[1, :3], e_R / DT, 3.0, slice(0, NV))
    np.testing.assert_allclose(H, H0 + H1, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(g, g0 + g1, rtol=1e-12, atol=1e-6)
    # An enabled plane contact has no pose cost: only the free hand's six rows remain.
    ctx = context(state(enabled=(True, False)), targets=targets)
    H, g = cost(term, ctx)
    e = se3.pose_error((targets[1][:3, :3], targets[1][:3, 3]), (ctx.R_E[1], ctx.p_E[1]))
    e[:3] = se3.clamp_norm(e[:3], np.radians(10))
    e[3:] = se3.clamp_norm(e[3:], 0.04)
    H1, _ = least_squares(ctx.J_W[1], e / DT, weights[1], slice(0, NV))
    np.testing.assert_allclose(H, H1, rtol=1e-12, atol=1e-9)
    assert np.count_nonzero(H[:NV, :NV]) > 0   # the free hand's pose


def test_joint_torque_task():
    ctx = context()
    w = np.array([1.0, 2.0, 3.0])
    H, g = cost(T.JointTorqueTask(w), ctx)
    H_e, g_e = least_squares(ctx.A_J, -ctx.b_J / DT, w)
    np.testing.assert_allclose(H, H_e, rtol=1e-12)
    np.testing.assert_allclose(g, g_e, rtol=1e-12)


def test_wrench_task_weights_by_mode():
    base = (np.arange(1.0, 7.0), np.arange(1.0, 4.0))
    term = T.WrenchTask(base, np.array([0.5, 2.0]), 100.0, 1000.0)
    s = state(enabled=(True, True), pushing=(False, True))
    H, g = cost(term, context(s))
    d = np.diag(H)[NV:]
    np.testing.assert_allclose(d[:6], 0.5 * base[0])          # enabled
    np.testing.assert_allclose(d[6:], 1000.0)                 # pushing: all axes
    np.testing.assert_allclose(g[NV:NV + 6], -0.5 * base[0] * (0.0 - s.lam[:6]) / DT)
    np.testing.assert_allclose(g[NV + 6:], -1000.0 * (s.push_target[6:] - s.lam[6:]) / DT)
    s = state(enabled=(True, False), disabling=(True, False))
    H, g = cost(term, context(s))
    np.testing.assert_allclose(np.diag(H)[NV:NV + 6], 100.0 * base[0])   # disabling
    np.testing.assert_allclose(np.diag(H)[NV + 6:], 1.0)                 # disabled: unit
    assert not g[NV + 6:].any()


def test_joint_step_bounds_and_outside_range():
    term = T.JointStepBounds(np.full(N, 1.0), np.full(N, -0.5), np.full(N, 0.5))
    theta = np.array([0.0, 0.4999, 0.7])          # free, near the upper bound, outside
    qp = make_qp()
    term.add_to(qp, context(theta=theta))
    np.testing.assert_allclose(qp.qp.x_ub[VJ], [1.0, 0.0001 / DT, -0.2 / DT])
    np.testing.assert_allclose(qp.qp.x_lb[VJ], [-1.0, -1.0, -0.2 / DT])


def _normal_accel(foot: float, hand: float) -> np.ndarray:
    """The per-axis accelerations with only the normals ramped (the paper's ramp)."""
    accel = np.zeros(M)
    accel[5], accel[8] = foot, hand
    return accel


def test_switching_rate_bounds_brake_and_accelerate():
    term = T.SwitchingRateBounds(_normal_accel(120.0, 0.0), np.array([100.0, 10.0]))
    s = state(enabled=(True, True), disabling=(True, False))
    s.lam[5], s.w[5] = 0.5, -30.0
    qp = make_qp()
    T.WrenchRateBounds(np.full(M, 60.0)).add_to(qp, context(s))
    term.add_to(qp, context(s))
    # |w_n| <= sqrt(2 a lambda_n) = sqrt(120) < 30: the braking bound
    assert qp.qp.x_lb[NV + 5] == pytest.approx(-np.sqrt(2 * 120 * 0.5))
    assert qp.qp.x_ub[NV + 5] == 60.0
    assert qp.qp.x_lb[NV + 8] == -60.0          # a = 0: off
    s = state(enabled=(True, True))
    s.f_min[0], s.w[5] = 50.0, 10.0             # loading up after an enable
    qp = make_qp()
    T.WrenchRateBounds(np.full(M, 60.0)).add_to(qp, context(s))
    term.add_to(qp, context(s))
    assert qp.qp.x_ub[NV + 5] == pytest.approx(10.0 + 120.0 * DT)


def test_switching_rate_bounds_on_every_axis():
    """switch_all_axes: a disabling foot's tangential force and torque brake towards zero
    from either sign; while it loads up they move at most a dt either way (0 inside)."""
    accel = _normal_accel(120.0, 0.0)
    accel[:3], accel[3:5] = 4.8, 120.0
    term = T.SwitchingRateBounds(accel, np.array([100.0, 10.0]))
    s = state(enabled=(True, True), disabling=(True, False))
    s.lam[0], s.w[0] = -0.3, 0.0       # a negative torque: its rate goes up to zero
    s.lam[3], s.w[3] = 40.0, -1.0      # a positive tangential force: down
    qp = make_qp()
    T.WrenchRateBounds(np.full(M, 60.0)).add_to(qp, context(s))
    term.add_to(qp, context(s))
    assert qp.qp.x_ub[NV + 0] == pytest.approx(4.8 * DT)          # 0 + a dt < brake
    assert qp.qp.x_lb[NV + 0] == -60.0
    assert qp.qp.x_lb[NV + 3] == pytest.approx(-1.0 - 120.0 * DT)
    assert qp.qp.x_ub[NV + 3] == 60.0
    s = state(enabled=(True, True))
    s.f_min[0], s.w[3], s.w[1] = 50.0, 10.0, 0.0   # loading up: either way, 0 inside
    qp = make_qp()
    T.WrenchRateBounds(np.full(M, 60.0)).add_to(qp, context(s))
    term.add_to(qp, context(s))
    assert qp.qp.x_ub[NV + 3] == pytest.approx(10.0 + 120.0 * DT)
    assert qp.qp.x_lb[NV + 3] == 0.0
    assert qp.qp.x_ub[NV + 1] == pytest.approx(4.8 * DT)
    assert qp.qp.x_lb[NV + 1] == pytest.approx(-4.8 * DT)


def test_joint_torque_limits_rows():
    ctx, qp = context(), make_qp()
    tau_max = np.array([10.0, 20.0, 30.0])
    T.JointTorqueLimits(tau_max).add_to(qp, ctx)
    assert qp.in_row == N
    np.testing.assert_array_equal(qp.qp.A_in[:N], ctx.A_J)
    np.testing.assert_allclose(qp.qp.lb[:N], (-tau_max - ctx.b_J) / DT)
    np.testing.assert_allclose(qp.qp.ub[:N], (tau_max - ctx.b_J) / DT)


def test_contact_stability_rows_of_enabled_contacts():
    s = state(enabled=(True, True))
    ctx, qp = context(s), make_qp()
    T.ContactStability().add_to(qp, ctx)
    foot, hand = ctx.contacts
    assert qp.in_row == foot.cone_size + hand.cone_size == 18 + 6
    C, c = foot.cone.C, foot.cone.c.copy()
    c[0] = -s.f_min[0]
    np.testing.assert_allclose(qp.qp.A_in[:18, NV:NV + 6], DT * C)
    np.testing.assert_allclose(qp.qp.lb[:18], -(C @ s.lam[:6] + c))
    # lambda + dt w satisfies the rows iff (dt C) w >= lb
    w = rng.normal(size=6)
    lhs = qp.qp.A_in[:18, NV:NV + 6] @ w - qp.qp.lb[:18]
    c_full = foot.cone.c.copy()
    c_full[0] = -s.f_min[0]
    np.testing.assert_allclose(lhs, C @ (s.lam[:6] + DT * w) + c_full, atol=1e-9)
    assert np.all(np.isinf(qp.qp.ub[:18]))


# ---- Controller ---------------------------------------------------------------------
def controller_context(s=None, **kw):
    ctx = context(s, **kw)
    ctx.O = rng.normal(size=(N, NX))
    ctx.o0 = rng.normal(size=N)
    ctx.effort = rng.normal(size=M)
    ctx.R_d = np.array([random_rotation() for _ in range(2)])
    ctx.p_d = rng.normal(size=(2, 3))
    ctx.theta_cmd, ctx.theta_flex = rng.normal(size=N), rng.normal(size=N)
    ctx.T_J, ctx.t_J = rng.normal(size=(N, NX)), rng.normal(size=N)
    return ctx


def test_base_regularisation_and_effort_tracking():
    ctx = controller_context(state(enabled=(True, False)))
    H, _ = cost(T.BaseRegularization(1e-6), ctx)
    np.testing.assert_allclose(np.diag(H)[:6], 1e-6)
    weights = np.arange(1.0, M + 1)
    H, g = cost(T.EffortTracking(weights), ctx)
    np.testing.assert_allclose(np.diag(H)[NV:NV + 6], weights[:6])
    np.testing.assert_allclose(g[NV:NV + 6], -weights[:6] * ctx.effort[:6])
    np.testing.assert_allclose(np.diag(H)[NV + 6:], 1.0)        # disabled: unit weight
    assert not g[NV + 6:].any()


def test_command_rate_and_offset():
    ctx = controller_context()
    H, g = cost(T.CommandRate(3.0), ctx)
    H_e, g_e = least_squares(ctx.O, -ctx.o0, 3.0)
    np.testing.assert_allclose(H, H_e, rtol=1e-12)
    np.testing.assert_allclose(g, g_e, rtol=1e-12)
    H, g = cost(T.CommandOffset(5.0), ctx)
    H_e, g_e = least_squares(DT * ctx.O, -(ctx.s.o + DT * ctx.o0), 5.0)
    np.testing.assert_allclose(H, H_e, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(g, g_e, rtol=1e-12, atol=1e-18)


def test_free_effector_tracking():
    term = T.FreeEffectorTracking(np.arange(1.0, 7.0), 20.0, 100.0)
    ctx = controller_context(state(enabled=(False, False)))
    H, g = cost(term, ctx)
    e0 = se3.pose_error((ctx.R_d[0], ctx.p_d[0]), (ctx.R_E[0], ctx.p_E[0]))
    e1 = se3.pose_error((ctx.R_d[1], ctx.p_d[1]), (ctx.R_E[1], ctx.p_E[1]))
    H0, g0 = least_squares(ctx.J_W[0], e0 / DT, np.arange(1.0, 7.0), slice(0, NV))
    H1, g1 = least_squares(ctx.J_W[1, 3:], e1[3:] / DT, 20.0, slice(0, NV))
    np.testing.assert_allclose(H, H0 + H1, rtol=1e-12)
    np.testing.assert_allclose(g, g0 + g1, rtol=1e-12)
    ctx = controller_context(state(enabled=(True, True)))
    H, g = cost(term, ctx)
    e1 = se3.pose_error((ctx.R_d[1], ctx.p_d[1]), (ctx.R_E[1], ctx.p_E[1]))
    H1, g1 = least_squares(ctx.J_W[1, :3], e1[:3] / DT, 100.0, slice(0, NV))
    np.testing.assert_allclose(H, H1, rtol=1e-12)
    np.testing.assert_allclose(g, g1, rtol=1e-12)


def test_command_limits():
    term = T.CommandLimits(np.full(N, -1.0), np.full(N, 1.0), 0.5)
    ctx, qp = controller_context(), make_qp()
    T.JointTorqueLimits(np.ones(N)).add_to(qp, ctx)   # rows after other terms' rows
    term.add_to(qp, ctx)
    r = slice(N, 2 * N)
    np.testing.assert_allclose(qp.qp.A_in[r], DT * ctx.O)
    base = DT * ctx.o0
    lo = np.maximum(-1.0 - ctx.theta_cmd, -0.5 - ctx.s.o) - base
    hi = np.minimum(1.0 - ctx.theta_cmd, 0.5 - ctx.s.o) - base
    np.testing.assert_allclose(qp.qp.lb[r], np.minimum(lo, hi))
    np.testing.assert_allclose(qp.qp.ub[r], hi)


def test_flex_torque_limits():
    K = np.array([100.0, 200.0, 300.0])
    sel = np.zeros((N, NX))
    sel[np.arange(N), VJ] = 1.0
    ctx, qp = controller_context(), make_qp()
    T.FlexTorqueLimits(K, K[:, None] * sel).add_to(qp, ctx)
    np.testing.assert_allclose(qp.qp.A_in[:N], DT * (ctx.T_J - K[:, None] * sel))
    off = K * (ctx.theta_cmd - ctx.theta_flex) + ctx.t_J
    np.testing.assert_allclose(qp.qp.ub[:N], ctx.s.tau_max - off)
    np.testing.assert_allclose(qp.qp.lb[:N], np.minimum(-ctx.s.tau_max - off,
                                                         ctx.s.tau_max - off))


def test_assemble_resets_between_ticks():
    ctx = context(state(enabled=(True, True)))
    qp = T.QpAssembly(DenseQp(NX, 20, 40), 40)
    terms = [T.BaseEquilibrium(), T.FixedContacts(), T.ContactStability()]
    T.assemble(qp, terms, ctx)
    rows_eq, rows_in = qp.eq_row, qp.in_row
    ctx2 = context(state(enabled=(False, False)))
    T.assemble(qp, terms, ctx2)
    assert (rows_eq, rows_in) == (15, 24) and (qp.eq_row, qp.in_row) == (6, 0)
    assert not qp.qp.A_eq[6:].any() and not qp.qp.A_in.any()
