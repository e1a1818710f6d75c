"""The compiled assembly of QP (9) and QP (11) (seiko_drake.terms.kernel) against the
term objects (seiko_drake.terms, the reference), on random ticks: the same H, g, c,
equalities, inequalities and bounds to 1e-12 (relative to each array's largest entry).

Random states cover every branch of the terms: enabled / disabling / pushing / free
contacts of each kind, small, ordinary and near-pi rotation errors (the three branches
of the SO(3) log), pose errors above and below the clamps, joints outside their range,
raised minimum normal forces, the Controller with and without its torque rows (11i).
"""
import dataclasses

import numpy as np
import pytest

from seiko_drake import compiled as compiled_kernels
from seiko_drake import se3
from seiko_drake.controller import ControllerConfig, ControllerInput, SeikoControllerCore
from seiko_drake.errors import ConfigError
from seiko_drake.model import WholeBodyModel
from seiko_drake.retargeting import RetargetingConfig, SeikoRetargetingCore
from seiko_drake.robot import load_robot_description

ROBOTS = (None, "g1", "go1")
#: The quadruped's own limits (diagrams/quadruped/stand.yaml): the defaults are a
#: humanoid's, under which its static start has no solution.
GO1 = dict(foot_normal_min=10.0, foot_normal_max=120.0, hand_normal_min=2.0,
           hand_normal_max=30.0, foot_force_rate=20.0)
TICKS = 40
TOL = 1e-12


@pytest.fixture(scope="module", params=ROBOTS, ids=lambda r: r or "default")
def model(request):
    return WholeBodyModel(load_robot_description(request.param))


def _retargeting(model, **kw):
    config = RetargetingConfig(**(GO1 if model.robot.name == "go1" else {}), **kw)
    return SeikoRetargetingCore(model=model, config=config)


def _rotation(rng, angle):
    axis = rng.normal(size=3)
    return se3.so3_exp_unchecked(angle * axis / np.linalg.norm(axis))


def _angle(rng):
    """An angle from each branch of so3_log: zero, first order, ordinary, near pi."""
    return float(rng.choice([0.0, 3e-7, rng.uniform(1e-3, 0.5), rng.uniform(2.8, 3.1)]))


def _flags(rng, ne):
    enabled = rng.random(ne) < 0.6
    disabling = enabled & (rng.random(ne) < 0.3)
    pushing = enabled & ~disabling & (rng.random(ne) < 0.4)
    return enabled, disabling, pushing


def _pose_row(rng, R, p):
    R_t = _rotation(rng, _angle(rng)) @ R
    return np.concatenate([R_t.ravel(), p + rng.normal(scale=rng.choice([1e-3, 0.1]),
                                                       size=3)])


def _snapshot(asm):
    """The QP's arrays and the cost rows behind H and g (LeastSquaresStack buffers)."""
    M, b, w, d, dt = asm.ls.Buffers()
    r = asm.ls._rows
    rows = {"M": M[:r].copy(), "b": b[:r].copy(), "w": w[:r].copy(), "d": d.copy(),
            "d_t": dt.copy(), "c_diag": np.array([asm.ls._c_diag])}
    return {**asm.qp.GetMatrices()._asdict(), **rows}


def _compare(asm, build):
    """Builds the QP with the kernel, then with the terms; returns the largest
    difference, relative to max(1, |reference entry|) for every entry (the weights
    exactly relative), except H and g: relative to the array's largest entry (they are
    the same MᵀWM product of the rows compared entry by entry)."""
    build(True)
    fast = _snapshot(asm)
    build(False)
    ref = _snapshot(asm)
    worst = 0.0
    for name in ref:
        a, b = np.atleast_1d(fast[name]).astype(float), np.atleast_1d(ref[name]).astype(float)
        assert a.shape == b.shape, name
        assert np.array_equal(np.isinf(a), np.isinf(b)), name
        fin = np.isfinite(b)
        if name in ("H", "g"):
            scale = np.full(b.shape, max(1.0, float(np.max(np.abs(b[fin]), initial=0.0))))
        elif name in ("w", "d"):
            scale = np.abs(b)
        else:
            scale = np.maximum(1.0, np.abs(b))
        err = np.abs(a[fin] - b[fin]) / np.where(scale[fin] > 0, scale[fin], 1.0)
        worst = max(worst, float(np.max(err, initial=0.0)))
        assert np.all(err <= TOL), (name, float(np.max(err)))
    return worst


def _random_retargeting_state(core, s0, rng):
    m, ne = core.model, core.layout.count
    s = s0.copy()
    s.q[7:] += rng.uniform(-0.3, 0.3, size=m.nq - 7)
    s.q[m.q_index[:3]] = core.theta_max[:3] + 0.05      # outside the range: moving back
    s.q[4:7] += rng.normal(scale=0.02, size=3)
    s.enabled, s.disabling, s.pushing = _flags(rng, ne)
    s.lam = rng.normal(scale=50.0, size=core.m)
    s.w = rng.normal(scale=5.0, size=core.m)
    s.push_target = rng.normal(scale=30.0, size=core.m)
    s.f_min = rng.uniform(0.0, 1.2, size=ne) * core.nominal_f_min
    s.posture_target = s.q[m.q_index] + rng.uniform(-0.4, 0.4, size=m.n)
    m.set_configuration(s.q)
    R_E, p_E = m.effector_poses()
    s.contact_target = np.array([_pose_row(rng, R_E[k], p_E[k]) for k in range(ne)])
    targets = np.zeros((ne, 4, 4))
    for k in range(ne):
        row = _pose_row(rng, R_E[k], p_E[k])
        targets[k, :3, :3], targets[k, :3, 3], targets[k, 3, 3] = \
            row[:9].reshape(3, 3), row[9:], 1.0
    return s, targets


@pytest.mark.parametrize("switch_all_axes", [False, True])
def test_retargeting_kernel_matches_terms(model, switch_all_axes):
    core = _retargeting(model, switch_all_axes=switch_all_axes)
    s0 = core.initial_state()
    rng = np.random.default_rng(24)
    kernel, worst = core._kernel, 0.0
    for _ in range(TICKS):
        s, targets = _random_retargeting_state(core, s0, rng)

        def build(compiled, s=s, targets=targets):
            core._kernel = kernel if compiled else None
            core.model.set_configuration(s.q)
            core._build_qp(s, targets, 0.0)
        worst = max(worst, _compare(core._asm, build))
    assert worst <= TOL


def _controller_tick(core, rt_core, rs, rng):
    m, ne = core.model, core.layout.count
    inp = ControllerInput(
        q_d=rs.q.copy(), theta_d_rate=np.zeros(m.n), lambda_d=rs.lam.copy(),
        lambda_d_rate=np.zeros(core.m), enabled=rs.enabled.copy(),
        lambda_read=rs.lam.copy(), lambda_read_rate=np.zeros(core.m),
        tau_read=np.zeros(m.n))
    s = core.initial_state(inp)
    s.q[7:] += rng.uniform(-0.2, 0.2, size=m.nq - 7)
    s.q[4:7] += rng.normal(scale=0.02, size=3)
    s.enabled = rng.random(ne) < 0.6
    s.lam = rng.normal(scale=50.0, size=core.m) * core.layout.axes(s.enabled)
    s.o = rng.uniform(-0.6, 0.6, size=m.n)
    s.tau_max = rng.uniform(0.2, 1.0, size=m.n) * core.tau_urdf
    m.set_configuration(s.q)
    R_E, p_E = m.effector_poses()
    s.contact_target = np.array([_pose_row(rng, R_E[k], p_E[k]) for k in range(ne)])
    inp.q_d = s.q.copy()
    inp.q_d[7:] += rng.uniform(-0.3, 0.3, size=m.nq - 7)
    theta_cmd = inp.q_d[m.q_index] + s.o
    effort = rng.normal(scale=20.0, size=core.m) * core.layout.axes(s.enabled)
    return s, inp, theta_cmd, effort


@pytest.mark.parametrize("torque_limits", [True, False])
def test_controller_kernel_matches_terms(model, torque_limits):
    rt_core = _retargeting(model)
    rs = rt_core.initial_state()
    core = SeikoControllerCore(model=model,
                               config=ControllerConfig(torque_limits=torque_limits))
    rng = np.random.default_rng(11)
    kernel, worst = core._kernel, 0.0
    for _ in range(TICKS):
        s, inp, theta_cmd, effort = _controller_tick(core, rt_core, rs, rng)
        axes = core.layout.axes(s.enabled)

        def build(compiled, s=s, inp=inp, theta_cmd=theta_cmd, effort=effort, axes=axes):
            core._kernel = kernel if compiled else None
            core._build_qp(s, inp, theta_cmd, effort, axes)
        worst = max(worst, _compare(core._asm, build))
    assert worst <= TOL


def test_assembly_path_is_checked():
    with pytest.raises(ConfigError, match="RetargetingConfig.assembly"):
        RetargetingConfig(assembly="fast").validate()
    with pytest.raises(ConfigError, match="ControllerConfig.assembly"):
        dataclasses.replace(ControllerConfig(), assembly="numpy").validate()


def test_the_base_tilt_task_is_assembled_by_the_terms():
    """The kernel holds the paper's QP (9) only: a Retargeting with the base tilt task
    (an addition) assembles with the terms, which include it."""
    core = SeikoRetargetingCore(config=RetargetingConfig(base_tilt_weight=100.0))
    assert core._kernel is None
    assert any(type(t).__name__ == "BaseTiltTask" for t in core.terms)
    assert SeikoRetargetingCore()._kernel is not None


def test_base_projection_kernel_matches_numpy(model):
    """The Retargeting's base-equilibrium projection (seiko_drake.compiled.base_projection)
    against its numpy normal equations, at random configurations and contact sets
    (those where J_B has full column rank: every humanoid set with a sole, three point
    feet)."""
    core = _retargeting(model)
    s0 = core.initial_state()
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(TICKS):
        s, _ = _random_retargeting_state(core, s0, rng)
        axes = core.layout.axes(s.enabled)
        s.lam *= axes
        m = core.model
        m.set_configuration(s.q)
        Jc, g = m.contact_jacobians(), m.gravity_vector()
        dlam, residual, ok = compiled_kernels.base_projection(Jc, g, s.lam, axes)
        if axes.sum() < 6:
            assert not ok
            continue
        J_B = Jc[axes, :6]
        if np.linalg.cond(J_B) > 1e6:     # e.g. two point contacts only: rank 5
            continue
        r_B = g[:6] - J_B.T @ s.lam[axes]
        ref = np.zeros(core.m)
        ref[axes] = J_B @ np.linalg.solve(J_B.T @ J_B, r_B)
        ref_residual = g[:6] - Jc[:, :6].T @ (s.lam + ref)
        assert ok
        assert np.allclose(dlam, ref, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(ref).max()))
        assert np.allclose(residual, ref_residual, rtol=0.0, atol=1e-9)
        assert np.abs(residual).max() < 1e-8          # the projection did its job
        checked += 1
    assert checked > TICKS // 4


def test_torque_law_kernel_is_bit_identical(model):
    """Torque law (12): the compiled step against the numpy one, on random torques
    around the trigger (both lowering and recovering joints)."""
    core = SeikoControllerCore(model=model)
    rng = np.random.default_rng(3)
    n, u = model.n, core.tau_urdf
    inp = _controller_input(core, model)
    s0 = core.initial_state(inp)
    for _ in range(TICKS):
        s = dataclasses.replace(s0, tau_read_filtered=rng.uniform(0.4, 1.0, n) * u,
                                tau_f=rng.uniform(-0.8, 0.8, n) * u,
                                tau_max=rng.uniform(0.3, 1.0, n) * u)
        inp.tau_read = rng.uniform(-1.0, 1.0, n) * u
        out = []
        for compiled in (True, False):
            t = s.copy()
            model.compiled = compiled
            try:
                core._torque_law(t, inp)
            finally:
                model.compiled = True
            out.append((t.tau_read_filtered, t.tau_max))
        assert np.array_equal(out[0][0], out[1][0])
        assert np.array_equal(out[0][1], out[1][1])
        assert not np.array_equal(out[0][1], s.tau_max)      # the law did act


def _controller_input(core, model):
    rs = _retargeting(model).initial_state()
    return ControllerInput(
        q_d=rs.q, theta_d_rate=np.zeros(model.n), lambda_d=rs.lam,
        lambda_d_rate=np.zeros(core.m), enabled=rs.enabled, lambda_read=rs.lam,
        lambda_read_rate=np.zeros(core.m), tau_read=np.zeros(model.n))
