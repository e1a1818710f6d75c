"""The packed model kernels (one returned array, seiko_drake.compiled.*_packed) hold
exactly the values of the kernels they wrap, and the model built on them still matches
its numpy reference (WholeBodyModel(compiled=False)) on random configurations."""
import numpy as np
import pytest

from seiko_drake import compiled
from seiko_drake.model import WholeBodyModel


@pytest.fixture(scope="module")
def models():
    return WholeBodyModel(), WholeBodyModel(compiled=False)


def _random_q(m, rng):
    q = m.default_q.copy()
    q[m.q_index] += rng.uniform(-0.3, 0.3, m.n)
    quat = rng.standard_normal(4)
    q[0:4] = quat / np.linalg.norm(quat)
    q[4:7] += rng.uniform(-0.2, 0.2, 3)
    return q


@pytest.mark.parametrize("seed", range(5))
def test_packed_kernels_equal_the_unpacked_ones(models, seed):
    m = models[0]
    q = _random_q(m, np.random.default_rng(seed))
    X = compiled.forward_kinematics(q, m._k_q_joint, m._k_parent, m._k_T, m._k_U,
                                    m._k_axis)
    ref = compiled.post_fk(X, m._Y_ext, m._k_eff_root, m._mem, m._m_r)
    got = compiled.unpack(compiled.post_fk_packed(X, m._Y_ext, m._k_eff_root, m._mem,
                                                  m._m_r), m._fk_shapes)
    assert len(got) == len(ref) == 8
    for a, b in zip(got, ref):
        np.testing.assert_array_equal(a, b)
    R_E, p_E = compiled.effector_poses(X, m._k_Y_eff, m._k_eff_root)
    R2, p2 = compiled.unpack(compiled.effector_poses_packed(X, m._k_Y_eff, m._k_eff_root),
                             m._fk_shapes[3:5])
    np.testing.assert_array_equal(R2, R_E)
    np.testing.assert_array_equal(p2, p_E)


@pytest.mark.parametrize("seed", range(5))
def test_model_on_packed_kernels_matches_numpy_reference(models, seed):
    fast, ref = models
    rng = np.random.default_rng(10 + seed)
    q, q_other = _random_q(fast, rng), _random_q(fast, rng)
    for m in models:
        m.set_configuration(q)
    np.testing.assert_allclose(fast.gravity_vector(), ref.gravity_vector(), atol=1e-9)
    np.testing.assert_allclose(fast.contact_jacobians(), ref.contact_jacobians(),
                               atol=1e-12)
    for (a, b) in zip(fast.effector_poses(), ref.effector_poses()):
        np.testing.assert_allclose(a, b, atol=1e-12)
    # effector_poses_at: new arrays at another q, the current configuration unchanged.
    R_E0 = np.array(fast.effector_poses()[0])
    for (a, b) in zip(fast.effector_poses_at(q_other), ref.effector_poses_at(q_other)):
        np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_array_equal(fast.effector_poses()[0], R_E0)
    # The Drake context (skipped by the compiled kinematics) is synced when Drake reads it.
    np.testing.assert_allclose(fast.velocity_to_qdot_map(), ref.velocity_to_qdot_map(),
                               atol=1e-15)
