"""SO(3)/SE(3) helpers and configuration integration (seiko_drake.se3)."""
import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from seiko_drake import se3
from seiko_drake.errors import ConfigError


@pytest.fixture(scope="module")
def model():
    from seiko_drake.model import WholeBodyModel
    return WholeBodyModel()


def _random_rotvec(rng, angle):
    axis = rng.normal(size=3)
    return angle * axis / np.linalg.norm(axis)


def test_exp_matches_drake_angle_axis():
    rng = np.random.default_rng(1)
    for angle in [1e-9, 1e-5, 0.3, 1.5, 3.0, math.pi - 1e-6]:
        w = _random_rotvec(rng, angle)
        R_drake = RotationMatrix(AngleAxis(angle, w / angle)).matrix()
        np.testing.assert_allclose(se3.so3_exp(w), R_drake, atol=1e-14)


def test_log_matches_drake_and_inverts_exp():
    rng = np.random.default_rng(2)
    for _ in range(50):
        R = RotationMatrix(RollPitchYaw(rng.uniform(-math.pi, math.pi, 3))).matrix()
        aa = RotationMatrix(R).ToAngleAxis()
        w_drake = aa.angle() * np.asarray(aa.axis())
        np.testing.assert_allclose(se3.so3_log(R), w_drake, atol=1e-12)
    for angle in [2e-6, 1e-3, 1.0, 2.5, math.pi - 1e-3, math.pi - 1e-7]:
        w = _random_rotvec(rng, angle)
        np.testing.assert_allclose(se3.so3_log(se3.so3_exp(w)), w, atol=1e-9)


def test_log_is_zero_below_threshold_and_exact_when_asked():
    w = np.array([3e-7, -4e-7, 0.0])  # 5e-7 rad
    R = se3.so3_exp(w)
    np.testing.assert_array_equal(se3.so3_log(R), np.zeros(3))
    np.testing.assert_allclose(se3.so3_log(R, zero_below=0.0), w, rtol=1e-9, atol=1e-20)
    w2 = 4.0 * w  # 2e-6 rad: above the threshold
    np.testing.assert_allclose(se3.so3_log(se3.so3_exp(w2)), w2, rtol=1e-8)


def _angles_small_to_pi():
    """Angles across every branch of the rule: tiny, both sides of the 1e-6 series and
    first-order thresholds, generic, both sides of cos = -0.9 (154.16 deg), near pi."""
    c = math.acos(se3.LOG_SYMMETRIC_AXIS_BELOW_COS)
    return ([0.0, 1e-12, 1e-9, 3e-7, 1e-6 * (1 - 1e-9), 1e-6, 1e-6 * (1 + 1e-9), 2e-6,
             1e-4, 0.3, 1.5, 2.5, c - 1e-9, c + 1e-9, math.pi - 1e-2, math.pi - 1e-6,
             math.pi - 1e-9])


def test_small_angle_rule_against_drake_and_80_bit_exp():
    """exp stays within ~1 rounding of an 80-bit Rodrigues (and of Drake's) on every
    branch (measured 1.1e-16 below 1e-2 rad, 4.9e-16 above);
    the exact log (zero_below=0) inverts it to 2e-15 absolute (near pi too: the sign of
    the skew part picks the axis) and, at small angles, to the first-order rule's
    relative t^2/6 (1.7e-13 at 1e-6 rad)."""
    rng = np.random.default_rng(11)
    L = np.longdouble
    for angle in _angles_small_to_pi():
        for _ in range(30):
            w = _random_rotvec(rng, angle) if angle > 0 else np.zeros(3)
            R = se3.so3_exp(w)
            if angle > 0:
                tol = 2.5e-16 if angle < 1e-2 else 1e-15
                R_drake = RotationMatrix(AngleAxis(angle, w / angle)).matrix()
                assert np.abs(R - R_drake).max() < tol, angle
                th, W = L(angle), se3.skew(w).astype(L)
                R_80 = np.eye(3, dtype=L) + (np.sin(th) / th) * W \
                    + ((1 - np.cos(th)) / (th * th)) * (W @ W)
                assert float(np.abs(R.astype(L) - R_80).max()) < tol, angle
            w_back = se3.so3_log(R, zero_below=0.0)
            tol_log = 2e-13 * angle if angle < 1e-5 else 2e-15
            assert np.abs(w_back - w).max() <= tol_log, angle


def test_filters_rotvec_helpers_are_the_se3_rule():
    """filters.rotvec_exp/rotvec_log are se3's exp and exact log, to the bit."""
    from seiko_drake import filters as F
    rng = np.random.default_rng(12)
    for angle in _angles_small_to_pi():
        w = _random_rotvec(rng, angle) if angle > 0 else np.zeros(3)
        R = se3.so3_exp(w)
        np.testing.assert_array_equal(F.rotvec_exp(w), R)
        np.testing.assert_array_equal(F.rotvec_log(R), se3.so3_log(R, zero_below=0.0))
    # the reference's zeroing stays the default of se3 (the QP pose errors), not the
    # filters' (they must converge all the way)
    R = se3.so3_exp([5e-7, 0.0, 0.0])
    assert not se3.so3_log(R).any() and F.rotvec_log(R)[0] > 0.0


def test_pose_error_world_frame_and_clamps():
    rng = np.random.default_rng(3)
    R = se3.so3_exp(_random_rotvec(rng, 1.0))
    p = rng.normal(size=3)
    w = np.array([0.1, -0.2, 0.05])
    d = np.array([0.03, 0.0, -0.1])
    R_t = se3.so3_exp(w) @ R          # target rotated by w in WORLD (left) frame
    e = se3.pose_error((R_t, p + d), (R, p))
    np.testing.assert_allclose(e, np.r_[w, d], atol=1e-12)
    # RigidTransform and 4x4 inputs give the same answer.
    X_t = RigidTransform(RotationMatrix(R_t), p + d)
    X = RigidTransform(RotationMatrix(R), p)
    np.testing.assert_allclose(se3.pose_error(X_t, X), e, atol=1e-12)
    np.testing.assert_allclose(se3.pose_error(X_t.GetAsMatrix4(), X.GetAsMatrix4()), e,
                               atol=1e-12)
    # A right-multiplied (body-frame) rotation gives a different error.
    e_body = se3.pose_error((R @ se3.so3_exp(w), p), (R, p))
    assert np.linalg.norm(e_body[:3] - w) > 1e-3
    # Clamps: norms limited, directions kept.
    ec = se3.clamped_pose_error((R_t, p + d), (R, p), max_rotation=0.1, max_translation=0.04)
    assert np.linalg.norm(ec[:3]) == pytest.approx(0.1)
    assert np.linalg.norm(ec[3:]) == pytest.approx(0.04)
    np.testing.assert_allclose(ec[:3] / 0.1, w / np.linalg.norm(w), atol=1e-12)
    np.testing.assert_allclose(ec[3:] / 0.04, d / np.linalg.norm(d), atol=1e-12)
    small = np.array([0.01, 0.0, 0.0])
    np.testing.assert_array_equal(se3.clamp_norm(small, 0.04), small)


def test_quaternion_round_trip():
    rng = np.random.default_rng(4)
    for _ in range(20):
        Q = rng.normal(size=4)
        Q /= np.linalg.norm(Q)
        R = se3.quat_to_rotation(Q)
        R_drake = RotationMatrix(Quaternion(Q)).matrix()
        np.testing.assert_allclose(R, R_drake, atol=1e-14)
        Q2 = se3.rotation_to_quat(R)
        assert min(np.abs(Q2 - Q).max(), np.abs(Q2 + Q).max()) < 1e-12


def test_integrate_keeps_unit_quaternion(model):
    rng = np.random.default_rng(5)
    q = model.random_configuration(rng)
    for _ in range(500):
        v = rng.normal(size=model.nv) * 5.0
        q = se3.integrate(q, v, 0.01)
        assert abs(np.linalg.norm(q[0:4]) - 1.0) < 1e-14


def test_integrate_matches_drake_qdot_map(model):
    rng = np.random.default_rng(6)
    plant, ctx = model.plant, model.plant.CreateDefaultContext()
    for _ in range(10):
        q = model.random_configuration(rng)
        v = rng.normal(size=model.nv)
        plant.SetPositions(ctx, q)
        qdot = plant.MapVelocityToQDot(ctx, v)
        h = 1e-6
        qdot_fd = (se3.integrate(q, v, h) - se3.integrate(q, v, -h)) / (2 * h)
        np.testing.assert_allclose(qdot_fd, qdot, atol=1e-8)
        # The base rotation is a LEFT multiplication by exp([w_W dt]).
        dt = 0.3
        R1 = se3.quat_to_rotation(se3.integrate(q, v, dt)[0:4])
        np.testing.assert_allclose(R1, se3.so3_exp(v[0:3] * dt) @ se3.quat_to_rotation(q[0:4]),
                                   atol=1e-13)


def test_difference_inverts_integrate(model):
    rng = np.random.default_rng(7)
    for _ in range(20):
        q0 = model.random_configuration(rng)
        v = rng.normal(size=model.nv)
        q1 = se3.integrate(q0, v, 0.5)
        np.testing.assert_allclose(se3.difference(q1, q0), 0.5 * v, atol=1e-12)
        np.testing.assert_allclose(se3.integrate(q0, se3.difference(q1, q0)), q1, atol=1e-12)
    # The double cover: -Q is the same rotation.
    q_flip = q0.copy()
    q_flip[0:4] *= -1
    np.testing.assert_allclose(se3.difference(q_flip, q0), np.zeros(model.nv), atol=1e-12)


def test_bad_inputs_raise_config_error():
    q = np.r_[1.0, np.zeros(6 + 3)]
    with pytest.raises(ConfigError, match="v"):
        se3.integrate(q, np.zeros(5), 0.1)
    with pytest.raises(ConfigError, match="q"):
        se3.integrate(np.r_[q[:-1], np.nan], np.zeros(9), 0.1)
    with pytest.raises(ConfigError, match="dt"):
        se3.integrate(q, np.zeros(9), float("inf"))
    with pytest.raises(ConfigError, match="R"):
        se3.so3_log(np.eye(2))
    with pytest.raises(ConfigError, match="max_norm"):
        se3.clamp_norm(np.ones(3), -1.0)
    with pytest.raises(ConfigError, match="X_target"):
        se3.pose_error(np.eye(5), np.eye(4))
