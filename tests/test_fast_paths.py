"""The per-tick fast paths agree with the general APIs they replace (to rounding)."""
import numpy as np
import pytest

from seiko_drake import se3
from seiko_drake.model import WholeBodyModel
from seiko_drake.qp import DenseQp, LeastSquaresStack


@pytest.fixture(scope="module")
def model():
    return WholeBodyModel()


def _random_q(model, rng):
    q = model.default_configuration()
    q[model.q_index] += 0.1 * rng.standard_normal(model.n)
    q[0:4] = se3.quat_exp(0.2 * rng.standard_normal(3))
    q[4:7] += 0.05 * rng.standard_normal(3)
    return q


def test_bulk_kinematics_match_the_per_effector_accessors(model):
    rng = np.random.default_rng(0)
    q = _random_q(model, rng)
    model.set_configuration(q)
    R_E, p_E = model.effector_poses()
    J_W = model.frame_jacobians()
    J_C = model.contact_jacobians()
    names = model.effector_names
    np.testing.assert_array_equal(J_C, model.stacked_contact_jacobian(names))
    for e, name in enumerate(names):
        R, p = model.effector_pose(name)
        np.testing.assert_array_equal(R_E[e], R)
        np.testing.assert_array_equal(p_E[e], p)
        np.testing.assert_array_equal(J_W[e], model.frame_jacobian(name))
    # Read-only views: the caches cannot be corrupted through them.
    for a in (R_E, p_E, J_W, J_C):
        with pytest.raises(ValueError):
            a[...] = 0.0


def test_poses_only_path_matches_and_leaves_the_configuration_alone(model):
    rng = np.random.default_rng(1)
    q0, q1 = _random_q(model, rng), _random_q(model, rng)
    model.set_configuration(q0)
    q_before, J0 = model.q, model.contact_jacobians().copy()
    R, p = model.effector_poses_at(q1)
    np.testing.assert_array_equal(model.q, q_before)                  # configuration kept
    np.testing.assert_array_equal(model.contact_jacobians(), J0)      # caches untouched
    other = WholeBodyModel(model.robot)
    other.set_configuration(q1)
    R1, p1 = other.effector_poses()
    np.testing.assert_allclose(R, R1, atol=1e-15)
    np.testing.assert_allclose(p, p1, atol=1e-15)
    R0, p0 = model.effector_poses_at(q0)     # the current configuration: from the cache
    np.testing.assert_array_equal(R0, model.effector_poses()[0])


def test_least_squares_stack_equals_term_by_term_accumulation():
    rng = np.random.default_rng(2)
    n = 12
    ref, fast = DenseQp(n), DenseQp(n)
    stack = LeastSquaresStack(n, 20)
    A1, b1, w1 = rng.standard_normal((5, 8)), rng.standard_normal(5), rng.random(5)
    A2, b2 = rng.standard_normal((7, n)), rng.standard_normal(7)
    idx, t = np.array([1, 4, 9]), rng.standard_normal(3)
    ref.ClearCost()
    ref.AddLeastSquaresTerm(A1, b1, w1, cols=slice(2, 10))
    ref.AddLeastSquaresTerm(A2, b2, 3.0)
    ref.AddLeastSquaresTerm(np.eye(n)[idx], t, 2.0)
    ref.AddRegularization(0.5, cols=slice(10, 12))
    stack.Clear()
    stack.Add(A1, b1, w1, cols=slice(2, 10))
    stack.Add(A2, b2, 3.0)
    stack.AddDiagonal(idx, t, 2.0)
    stack.AddDiagonal(slice(10, 12), None, 0.5)
    fast.H[...] = 7.0       # overwritten, not accumulated
    stack.AccumulateInto(fast)
    np.testing.assert_allclose(fast.H, ref.H, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(fast.g, ref.g, rtol=1e-13, atol=1e-13)
    assert fast.c == pytest.approx(ref.c, rel=1e-13)
