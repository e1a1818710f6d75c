"""The controller-side whole-body model (seiko_drake.model, seiko_drake.static_solve).

References are independent of the closed forms under test: Drake's own kinematics and
gravity on the double plant, Drake AutoDiffXd, and tangent finite differences through
seiko_drake.se3.integrate.
"""
import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from seiko_drake import se3
from seiko_drake.contact_cones import foot_cone_params, plane_contact_rows
from seiko_drake.errors import ConfigError, QpFailure
from seiko_drake.model import WholeBodyModel
from seiko_drake.static_solve import solve_static_equilibrium

ALL = ["left_foot", "right_foot", "left_hand", "right_hand"]


@pytest.fixture(scope="module")
def model():
    return WholeBodyModel()


def random_lambda(rng, model, contacts):
    parts = []
    for name in contacts:
        if model.wrench_size(name) == 6:
            parts.append(np.r_[rng.normal(size=3) * 10.0, rng.normal(size=2) * 50.0,
                               rng.uniform(100, 600)])
        else:
            parts.append(np.r_[rng.normal(size=2) * 20.0, rng.uniform(10, 150)])
    return np.concatenate(parts) if parts else np.zeros(0)


class DrakeReference:
    """F(q) = g(q) - sum_i J_i^T lambda_i from the double plant's own calls."""

    def __init__(self, model):
        self.m = model
        self.plant = model.plant
        self.ctx = model.plant.CreateDefaultContext()
        self.W = self.plant.world_frame()

    def frame(self, name):
        return self.plant.GetFrameByName(self.m.effector(name).frame)

    def set(self, q):
        self.plant.SetPositions(self.ctx, q)

    def gravity(self):
        return -self.plant.CalcGravityGeneralizedForces(self.ctx)

    def contact_jacobian(self, name):
        f = self.frame(name)
        if self.m.wrench_size(name) == 6:
            return self.plant.CalcJacobianSpatialVelocity(
                self.ctx, JacobianWrtVariable.kV, f, np.zeros(3), self.W, f)
        Jv = self.plant.CalcJacobianTranslationalVelocity(
            self.ctx, JacobianWrtVariable.kV, f, np.zeros(3), self.W, self.W)
        return self.m.contact_frame_rotation(name).T @ Jv

    def F(self, q, contacts, lam):
        self.set(q)
        out = self.gravity()
        lay = self.m.contact_layout(contacts)
        for name, sl in zip(contacts, lay.slices):
            out = out - self.contact_jacobian(name).T @ lam[sl]
        return out


# ---------------------------------------------------------------------------- structure
def test_structure_and_name_mapping(model):
    assert (model.n, model.nq, model.nv) == (25, 32, 31)
    for i, name in enumerate(model.joint_names):
        j = model.plant.GetJointByName(name)
        assert model.q_index[i] == j.position_start()
        assert model.v_index[i] == j.velocity_start()
    assert sorted(model.v_index) == list(range(6, 31))
    assert model.S.shape == (31, 25)
    np.testing.assert_array_equal(model.S.T @ model.S, np.eye(25))
    tau = np.arange(25.0)
    for i, name in enumerate(model.joint_names):
        assert (model.S @ tau)[model.plant.GetJointByName(name).velocity_start()] == tau[i]
    np.testing.assert_array_equal(model.K, model.robot.K)
    np.testing.assert_array_equal(model.reduced_lower, model.robot.reduced_lower)
    assert np.all(model.reduced_lower > model.lower) and np.all(model.reduced_upper < model.upper)


def test_joints_are_mapped_by_name_not_by_order(model):
    """A description listing the joints in another order gives the same physics."""
    import dataclasses
    robot = model.robot
    perm = np.random.default_rng(18).permutation(robot.n)
    shuffled = WholeBodyModel(dataclasses.replace(robot,
                                                  joints=tuple(robot.joints[i] for i in perm)))
    np.testing.assert_array_equal(shuffled.v_index, model.v_index[perm])
    np.testing.assert_array_equal(shuffled.K, model.K[perm])
    np.testing.assert_allclose(shuffled.default_q, model.default_q, atol=1e-15)
    np.testing.assert_array_equal(shuffled.joint_positions(model.default_q),
                                  model.joint_positions(model.default_q)[perm])
    tau = np.arange(25.0)
    np.testing.assert_array_equal(shuffled.S @ tau[perm], model.S @ tau)
    q = model.random_configuration(np.random.default_rng(17))
    lam = random_lambda(np.random.default_rng(16), model, ALL)
    theta_cmd = model.joint_positions(q) + 0.01
    T0, t0 = model.flexible_equilibrium(theta_cmd, ALL, lam, q=q)
    T1, t1 = shuffled.flexible_equilibrium(theta_cmd[perm], ALL, lam, q=q)
    np.testing.assert_allclose(T1, T0, atol=1e-9)
    np.testing.assert_allclose(t1, t0, atol=1e-9)


def test_default_configuration(model):
    q = model.default_q
    np.testing.assert_allclose(model.joint_positions(q), model.robot.default_posture)
    R, p = model.effector_pose("left_foot", q)
    np.testing.assert_allclose(R, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(p, np.zeros(3), atol=1e-12)
    R_r, p_r = model.effector_pose("right_foot", q)
    np.testing.assert_allclose(R_r, np.eye(3), atol=1e-9)   # symmetric default posture
    assert abs(p_r[2]) < 1e-9 and p_r[1] < -0.1
    assert model.com_position(q)[2] > 0.5
    # Computing a default configuration does not change the model's configuration.
    q_other = model.random_configuration(np.random.default_rng(19))
    model.set_configuration(q_other)
    q_right = model.default_configuration(support="right_foot")
    np.testing.assert_array_equal(model.q, q_other)
    R_r, p_r = model.effector_pose("right_foot", q_right)
    np.testing.assert_allclose(R_r, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(p_r, np.zeros(3), atol=1e-12)


def test_mass_com_gravity_match_drake(model):
    rng = np.random.default_rng(20)
    ref = DrakeReference(model)
    for _ in range(5):
        q = model.random_configuration(rng)
        model.set_configuration(q)
        ref.set(q)
        assert model.total_mass == pytest.approx(model.plant.CalcTotalMass(ref.ctx), rel=1e-12)
        np.testing.assert_allclose(model.com_position(),
                                   model.plant.CalcCenterOfMassPositionInWorld(ref.ctx),
                                   atol=1e-12)
        g = model.gravity_vector()
        np.testing.assert_allclose(g, ref.gravity(), atol=1e-9)
        # Paper sign: the base vertical force row of g is +m g_0 (weight pulls down).
        assert g[5] == pytest.approx(model.total_mass * 9.81, rel=1e-12)


# ---------------------------------------------------------------------------- Jacobians
def test_jacobians_match_drake(model):
    rng = np.random.default_rng(21)
    ref = DrakeReference(model)
    for _ in range(5):
        q = model.random_configuration(rng)
        model.set_configuration(q)
        ref.set(q)
        for name in ALL:
            f = ref.frame(name)
            JW = model.plant.CalcJacobianSpatialVelocity(
                ref.ctx, JacobianWrtVariable.kV, f, np.zeros(3), ref.W, ref.W)
            np.testing.assert_allclose(model.frame_jacobian(name), JW, atol=1e-12)
            np.testing.assert_allclose(model.contact_jacobian(name), ref.contact_jacobian(name),
                                       atol=1e-12)
            X = f.CalcPoseInWorld(ref.ctx)
            R, p = model.effector_pose(name)
            np.testing.assert_allclose(R, X.rotation().matrix(), atol=1e-12)
            np.testing.assert_allclose(p, X.translation(), atol=1e-12)
        J = model.stacked_contact_jacobian(["right_hand", "left_foot"])
        np.testing.assert_array_equal(J[:3], model.contact_jacobian("right_hand"))
        np.testing.assert_array_equal(J[3:], model.contact_jacobian("left_foot"))


def test_jacobians_match_pose_finite_differences(model):
    """Column k of J_W = d/dv_k of the world pose along q ⊕ h e_k (tangent FD)."""
    rng = np.random.default_rng(22)
    h = 1e-6
    for _ in range(2):
        q = model.random_configuration(rng)
        model.set_configuration(q)
        JW = {n: model.frame_jacobian(n) for n in ALL}
        JC = {n: model.contact_jacobian(n) for n in ALL}
        poses_p, poses_m = [], []
        for k in range(model.nv):
            dv = np.zeros(model.nv)
            dv[k] = h
            poses_p.append({n: model.effector_pose(n, se3.integrate(q, dv)) for n in ALL})
            poses_m.append({n: model.effector_pose(n, se3.integrate(q, -dv)) for n in ALL})
        for n in ALL:
            fd = np.column_stack([se3.pose_error(poses_p[k][n], poses_m[k][n], zero_below=0.0)
                                  for k in range(model.nv)]) / (2 * h)
            np.testing.assert_allclose(JW[n], fd, atol=1e-7)
            if model.wrench_size(n) == 3:
                C = model.contact_frame_rotation(n)
                np.testing.assert_allclose(JC[n], C.T @ fd[3:], atol=1e-7)
            else:
                R = model.effector_pose(n, q)[0]
                np.testing.assert_allclose(JC[n], np.vstack([R.T @ fd[:3], R.T @ fd[3:]]),
                                           atol=1e-7)


def test_centroidal_momentum_matrix_matches_drake(model):
    rng = np.random.default_rng(23)
    ctx = model.plant.CreateDefaultContext()
    for _ in range(5):
        q = model.random_configuration(rng)
        v = rng.normal(size=model.nv)
        model.set_configuration(q)
        model.plant.SetPositions(ctx, q)
        model.plant.SetVelocities(ctx, v)
        h = model.plant.CalcSpatialMomentumInWorldAboutPoint(ctx, model.com_position())
        np.testing.assert_allclose(model.centroidal_momentum_matrix() @ v,
                                   np.r_[h.rotational(), h.translational()], atol=1e-10)


# ---------------------------------------------------------------------------- equilibrium
def test_residual_matches_drake(model):
    rng = np.random.default_rng(24)
    ref = DrakeReference(model)
    q = model.random_configuration(rng)
    lam = random_lambda(rng, model, ALL)
    tau = rng.normal(size=model.n) * 20
    r = model.equilibrium_residual(tau, ALL, lam, q=q)
    np.testing.assert_allclose(r, ref.F(q, ALL, lam) - model.S @ tau, atol=1e-9)


def test_derivative_matches_autodiff(model):
    """D vs Drake AutoDiffXd: <= 1e-8 relative on 24 random postures, 0..4 contacts."""
    rng = np.random.default_rng(25)
    worst = 0.0
    for i in range(24):
        q = model.random_configuration(rng)
        k = i % 5
        contacts = list(rng.permutation(ALL)[:k])
        lam = random_lambda(rng, model, contacts)
        model.set_configuration(q)
        D = model.equilibrium_derivative(contacts, lam)
        D_ad = model.equilibrium_derivative_autodiff(contacts, lam)
        assert D.shape == D_ad.shape == (31, 31)
        assert np.abs(D_ad).max() > 10.0          # a non-trivial reference
        rel = np.abs(D - D_ad).max() / np.abs(D_ad).max()
        worst = max(worst, rel)
        assert rel <= 1e-8, (i, contacts, rel)
    assert worst < 1e-8


def test_derivative_matches_finite_differences(model):
    """D vs central tangent FD of Drake's g - J^T lambda (independent of AutoDiff)."""
    rng = np.random.default_rng(26)
    ref = DrakeReference(model)
    h = 1e-6
    for _ in range(2):
        q = model.random_configuration(rng)
        lam = random_lambda(rng, model, ALL)
        D = model.equilibrium_derivative(ALL, lam, q=q)
        fd = np.empty_like(D)
        for k in range(model.nv):
            dv = np.zeros(model.nv)
            dv[k] = h
            fd[:, k] = (ref.F(se3.integrate(q, dv), ALL, lam)
                        - ref.F(se3.integrate(q, -dv), ALL, lam)) / (2 * h)
        assert np.abs(D - fd).max() <= 1e-6 * np.abs(D).max()
        # Holding the sole wrench fixed in WORLD instead would be a different matrix.
        assert np.abs(D).max() > 10.0


def test_flexible_equilibrium_blocks_match_finite_differences(model):
    """T, t of paper eq. (5): t = Phi and T delta = dPhi along (q ⊕ h dq, lambda + h dl)."""
    rng = np.random.default_rng(27)
    ref = DrakeReference(model)
    K, S = model.K, model.S
    for contacts in (ALL, ["left_foot", "right_foot"]):
        q = model.random_configuration(rng)
        lam = random_lambda(rng, model, contacts)
        theta_cmd = model.joint_positions(q) + rng.normal(size=model.n) * 0.01

        def phi(q_, lam_):
            tau_f = K * (theta_cmd - model.joint_positions(q_))
            return ref.F(q_, contacts, lam_) - S @ tau_f

        model.set_configuration(q)
        T, t = model.flexible_equilibrium(theta_cmd, contacts, lam)
        m = lam.size
        assert T.shape == (31, 31 + m) and t.shape == (31,)
        np.testing.assert_allclose(t, phi(q, lam), atol=1e-9)
        h = 1e-6
        for _ in range(3):
            dq = rng.normal(size=model.nv)
            dl = rng.normal(size=m) * 10
            fd = (phi(se3.integrate(q, h * dq), lam + h * dl)
                  - phi(se3.integrate(q, -h * dq), lam - h * dl)) / (2 * h)
            np.testing.assert_allclose(T @ np.r_[dq, dl], fd, atol=1e-5 * np.abs(fd).max())
        # The joint-spring block is +S K S^T: T minus D is exactly K on the joint diagonal.
        D = model.equilibrium_derivative(contacts, lam)
        np.testing.assert_allclose(T[:, :31] - D, S @ np.diag(K) @ S.T, atol=1e-9)
        np.testing.assert_allclose(T[:, 31:], -model.stacked_contact_jacobian(contacts).T,
                                   atol=1e-12)


def test_command_change_eq7_restores_joint_equilibrium(model):
    rng = np.random.default_rng(28)
    ref = DrakeReference(model)
    K, S = model.K, model.S
    q = model.random_configuration(rng)
    lam = random_lambda(rng, model, ALL)
    theta_cmd = model.joint_positions(q) + rng.normal(size=model.n) * 0.01
    model.set_configuration(q)
    T, t = model.flexible_equilibrium(theta_cmd, ALL, lam)
    T_J, t_J = model.joint_rows(T, t)
    np.testing.assert_array_equal(T_J, T[model.v_index])
    delta = np.r_[rng.normal(size=model.nv), rng.normal(size=lam.size) * 10] * 1e-3
    dtheta = model.command_change(T_J, t_J, delta)
    np.testing.assert_allclose(K * dtheta, T_J @ delta + t_J, rtol=1e-12)
    # After the step, with theta_cmd + dtheta, the joint rows of Phi are second order.
    q1 = se3.integrate(q, delta[:31])
    lam1 = lam + delta[31:]

    def phi_J(theta_c):
        tau_f = K * (theta_c - model.joint_positions(q1))
        return (ref.F(q1, ALL, lam1) - S @ tau_f)[model.v_index]

    before = np.abs(phi_J(theta_cmd)).max()
    after = np.abs(phi_J(theta_cmd + dtheta)).max()
    assert before > 1.0
    assert after < 1e-3 * before


# ---------------------------------------------------------------------------- static solve
def test_static_solve_at_default_posture(model):
    sol = solve_static_equilibrium(model, model.default_q, ["left_foot", "right_foot"])
    mg = model.total_mass * 9.81
    f_W = np.zeros(3)
    rows = plane_contact_rows(foot_cone_params())
    for name in sol.contacts:
        R, _ = model.effector_pose(name, model.default_q)
        w = sol.wrench(model, name)
        f_W += R @ w[3:]
        assert rows.satisfied(w, tol=1e-6), rows.margins(w)
        assert w[5] > 300.0                     # load shared between the feet
    assert f_W[2] == pytest.approx(mg, rel=1e-6)
    assert np.abs(f_W[:2]).max() < 1e-6
    assert np.abs(sol.base_residual).max() <= 1e-8
    r = model.equilibrium_residual(sol.tau, sol.contacts, sol.lambda_, q=model.default_q)
    assert np.abs(r[:6]).max() <= 1e-8
    assert np.abs(r).max() <= 1e-8             # torques follow from the joint rows
    assert np.all(np.abs(sol.tau) <= 0.65 * model.effort + 1e-9)


def test_static_solve_with_a_hand_and_infeasible_case(model):
    sol = solve_static_equilibrium(model, model.default_q, ["left_foot", "right_foot",
                                                            "left_hand"])
    assert sol.wrench(model, "left_hand")[2] >= 10.0 - 1e-6
    assert np.abs(sol.base_residual).max() <= 1e-8
    heavy = foot_cone_params(f_min=600.0)      # 2 x 600 N > m g: infeasible
    with pytest.raises(QpFailure):
        solve_static_equilibrium(model, model.default_q, ["left_foot", "right_foot"],
                                 cone_params={"left_foot": heavy, "right_foot": heavy})


# ---------------------------------------------------------------------------- bad input
def test_bad_inputs_raise_config_error(model):
    q = model.default_q
    with pytest.raises(ConfigError, match="q"):
        model.set_configuration(q[:-1])
    bad = q.copy()
    bad[10] = np.nan
    with pytest.raises(ConfigError, match="q"):
        model.set_configuration(bad)
    bad = q.copy()
    bad[0:4] = 0.0
    with pytest.raises(ConfigError, match="quaternion"):
        model.set_configuration(bad)
    with pytest.raises(ConfigError, match="left_elbow"):
        model.frame_jacobian("left_elbow")
    with pytest.raises(ConfigError, match="left_elbow"):
        model.equilibrium_derivative(["left_elbow"], np.zeros(6))
    with pytest.raises(ConfigError, match="lambda_"):
        model.equilibrium_derivative(["left_foot"], np.zeros(3))
    with pytest.raises(ConfigError, match="lambda_"):
        model.equilibrium_derivative(["left_hand"], np.array([0.0, np.inf, 1.0]))
    with pytest.raises(ConfigError, match="contacts"):
        model.stacked_contact_jacobian("left_foot")
    with pytest.raises(ConfigError, match="contacts"):
        model.stacked_contact_jacobian([["left_foot"]])
    with pytest.raises(ConfigError, match="duplicate"):
        model.stacked_contact_jacobian(["left_foot", "left_foot"])
    with pytest.raises(ConfigError, match="tau"):
        model.equilibrium_residual(np.zeros(3), [], np.zeros(0))
    with pytest.raises(ConfigError, match="theta_cmd"):
        model.flexible_equilibrium(np.zeros(24), [], np.zeros(0))
    with pytest.raises(ConfigError, match="contacts"):
        solve_static_equilibrium(model, q, [])
