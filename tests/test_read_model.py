"""ReadModel: raw F/T readings into SEIKO's contact frames, with the measured posture."""
import numpy as np
import pytest

from seiko_drake.model import WholeBodyModel
from seiko_drake.systems.read_model import ReadModel


@pytest.fixture(scope="module")
def dut():
    return ReadModel()


def test_frames(dut):
    m = WholeBodyModel()
    rng = np.random.default_rng(4)
    q_d = m.default_configuration()
    theta = m.robot.default_posture + 0.05 * rng.standard_normal(m.n)
    ctx = dut.CreateDefaultContext()
    dut.GetInputPort("joint_position").FixValue(ctx, theta)
    dut.GetInputPort("q_d").FixValue(ctx, q_d)
    dut.GetInputPort("contact_state").FixValue(ctx, np.r_[1, 1, 0, 0, np.zeros(8)])
    raw = {e: rng.standard_normal(6) for e in ("left_foot", "right_foot", "left_hand",
                                               "right_hand")}
    for e, w in raw.items():
        dut.GetInputPort(f"wrench_{e}").FixValue(ctx, w)
    # The read model: measured joints, left sole where q_d has it.
    q_read = dut.read_configuration(theta, q_d, [1, 1, 0, 0])
    for e in ("left_foot",):
        np.testing.assert_allclose(m.effector_pose(e, q_read)[0], m.effector_pose(e, q_d)[0],
                                   atol=1e-12)
        np.testing.assert_allclose(m.effector_pose(e, q_read)[1], m.effector_pose(e, q_d)[1],
                                   atol=1e-12)
    np.testing.assert_allclose(q_read[m.q_index], theta)
    # Feet: unchanged in the sole frame; world version rotated by R_WS of the read model.
    np.testing.assert_array_equal(dut.GetOutputPort("wrench_left_foot").Eval(ctx),
                                  raw["left_foot"])
    R_WS = m.effector_pose("right_foot", q_read)[0]
    np.testing.assert_allclose(dut.GetOutputPort("wrench_right_foot_W").Eval(ctx),
                               np.r_[R_WS @ raw["right_foot"][:3], R_WS @ raw["right_foot"][3:]],
                               atol=1e-12)
    # Hands: f_C = R_WC^T R_WE f_E (docs/algorithm.md#read-model).
    for e in ("left_hand", "right_hand"):
        R_WE = m.effector_pose(e, q_read)[0]
        f_W = R_WE @ raw[e][3:]
        np.testing.assert_allclose(dut.GetOutputPort(f"wrench_{e}_W").Eval(ctx), f_W,
                                   atol=1e-12)
        np.testing.assert_allclose(dut.GetOutputPort(f"wrench_{e}").Eval(ctx),
                                   m.contact_frame_rotation(e).T @ f_W, atol=1e-12)
