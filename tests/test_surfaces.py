"""Contact frames from the touched surface (seiko_drake.surfaces, issue 20 item 2)."""
import math

import numpy as np
import pytest
from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import Simulator

from seiko_drake.diagram import build_scenario
from seiko_drake.model import WholeBodyModel
from seiko_drake.retargeting import SeikoRetargetingCore
from seiko_drake.scenario import load_scenario
from seiko_drake.surfaces import ContactSurfaces, frame_from_normal
from seiko_drake.errors import ConfigError
from seiko_drake.world import Handrail, SideWall, Slope, Wall, nearest_surface


def test_nearest_surface_faces_and_cylinder():
    d, n, what = nearest_surface([Wall(distance=0.5)], [0.45, 0.0, 1.0])
    assert (d, what) == (pytest.approx(0.05), "props[0] (Wall)")
    np.testing.assert_allclose(n, [-1.0, 0.0, 0.0])
    d, n, _ = nearest_surface([SideWall(y_face=0.5)], [0.0, 0.45, 1.0])   # on the left
    assert d == pytest.approx(0.05)
    np.testing.assert_allclose(n, [0.0, -1.0, 0.0])
    d, n, _ = nearest_surface([Handrail(y=-0.45, height=0.9, radius=0.02)],
                              [0.1, -0.45, 0.97])                       # above the bar
    assert d == pytest.approx(0.05)
    np.testing.assert_allclose(n, [0.0, 0.0, 1.0], atol=1e-12)
    d, n, what = nearest_surface([], [0.0, 0.0, 0.3])
    assert (d, what) == (0.3, "ground")
    # A rail pitched up along +x: its axis rises tan(a) per metre, the normal of its top
    # is tilted back by a.
    a = math.radians(18.43)
    rail = Handrail(y=-0.45, height=0.9, x_center=0.2, radius=0.02, pitch_deg=18.43)
    n_top = np.array([-math.sin(a), 0.0, math.cos(a)])
    axis_at = np.array([0.5, -0.45, 0.9 + 0.3 * math.tan(a)])
    d, n, _ = nearest_surface([rail], axis_at + 0.07 * n_top)
    assert d == pytest.approx(0.05)
    np.testing.assert_allclose(n, n_top, atol=1e-12)
    with pytest.raises(ConfigError, match="Handrail.pitch_deg"):
        nearest_surface([Handrail(pitch_deg=90.0)], [0.0, 0.0, 1.0])
    # A slope's top face: the normal is tilted back by the slope angle.
    a = math.radians(15.0)
    p_on = np.array([0.5 + 0.3 * math.cos(a), 0.0, 0.3 * math.sin(a)])
    n_slope = np.array([-math.sin(a), 0.0, math.cos(a)])
    d, n, _ = nearest_surface([Slope(x_start=0.5, angle_deg=15.0)], p_on + 0.02 * n_slope)
    assert d == pytest.approx(0.02)
    np.testing.assert_allclose(n, n_slope, atol=1e-12)


def test_frame_from_normal_turns_the_default_least():
    R0 = RollPitchYaw(0.0, -math.pi / 2, 0.0).ToRotationMatrix().matrix()   # normal -x
    assert np.array_equal(frame_from_normal(R0, R0[:, 2]), R0)             # unchanged
    R = frame_from_normal(R0, [0.0, -1.0, 0.0])
    np.testing.assert_allclose(R[:, 2], [0.0, -1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    # The least rotation (about z0 x n = world z) keeps the axis along it (R0's x).
    np.testing.assert_allclose(R[:, 0], R0[:, 0], atol=1e-12)
    R = frame_from_normal(R0, -R0[:, 2])                                    # opposite
    np.testing.assert_allclose(R[:, 2], -R0[:, 2], atol=1e-12)


@pytest.fixture(scope="module")
def side_wall_core():
    """A Retargeting core whose left hand has a side wall 5 cm to its left (the ball
    radius: the ball touches it)."""
    model = WholeBodyModel()
    model.set_configuration(model.default_configuration("left_foot"))
    p = model.effector_pose("left_hand")[1]
    wall = SideWall(y_face=float(p[1]) + 0.05, length=1.0, x_center=float(p[0]))
    core = SeikoRetargetingCore(model, surfaces=ContactSurfaces([wall]))
    return core


def test_a_hand_enabled_on_a_side_wall_gets_its_normal(side_wall_core):
    core = side_wall_core
    k = core.layout.index("left_hand")
    s = core.initial_state()
    R_default = core.model.robot_contact_frame("left_hand")
    assert np.array_equal(s.contact_frame[k].reshape(3, 3), R_default)   # not enabled
    cmd = core.zero_command()
    cmd.contact_desired[k] = 1.0
    s1, info = core.step(s, cmd)
    assert info.success and s1.enabled[k]
    R = s1.contact_frame[k].reshape(3, 3)
    np.testing.assert_allclose(R[:, 2], [0.0, -1.0, 0.0], atol=1e-9)   # into the robot
    np.testing.assert_allclose(core.model.contact_frame_rotation("left_hand"), R)
    # The hand's rows of lambda are forces in that frame: the contact Jacobian is
    # R_WC^T J_lin.
    J = core.model.contact_jacobian("left_hand")
    np.testing.assert_allclose(J, R.T @ core.model.frame_jacobian("left_hand")[3:],
                               atol=1e-12)


def test_without_a_surface_near_the_default_frame_is_kept():
    core = SeikoRetargetingCore(surfaces=ContactSurfaces([Wall(distance=2.0)]))
    k = core.layout.index("left_hand")
    cmd = core.zero_command()
    cmd.contact_desired[k] = 1.0
    s1, _ = core.step(core.initial_state(), cmd)
    assert np.array_equal(s1.contact_frame[k].reshape(3, 3),
                          core.model.robot_contact_frame("left_hand"))


LEFT_WALL = """
name: left_side_wall
duration_s: 0.6
station:
  props:
    # At the default posture the left ball hand's centre is at (0.416, 0.350, 0.971)
    # (r = 2 cm): the face at y = 0.366 presses it 4 mm (as diagrams/contact_switch.yaml
    # does the right hand).
    - !SideWall {y_face: 0.366, height: 2.0, length: 0.6, x_center: 0.416}
pipeline:
  enabled: true
  initial_contacts: [left_foot, right_foot, left_hand]
"""


@pytest.fixture(scope="module")
def left_wall_run():
    built = build_scenario(load_scenario(overrides=LEFT_WALL))
    sim = Simulator(built.diagram)
    sim.Initialize()
    sim.AdvanceTo(0.6)   # past the Controller's start (start_time_s 0.5)
    return built, sim.get_context()


def test_retargeting_controller_and_read_model_agree(left_wall_run):
    built, ctx = left_wall_run
    p = built.pipeline
    lay = built.layout
    k = lay.index("left_hand")
    rt_ctx = p.retargeting.GetMyContextFromRoot(ctx)
    frames = p.retargeting.get_output_port_contact_frames().Eval(rt_ctx).reshape(-1, 3, 3)
    R = frames[k]
    np.testing.assert_allclose(R[:, 2], [0.0, -1.0, 0.0], atol=1e-9)
    for model in (p.controller.core.model, p.read_model._model):
        np.testing.assert_array_equal(model.contact_frame_rotation("left_hand"), R)
    # The measured hand force (4 mm into the wall): its normal row is the wall's push
    # along the wall normal (-y), f_C = R_WC^T f_W.
    read_ctx = p.read_model.GetMyContextFromRoot(ctx)
    f_C = p.read_model.get_output_port_wrench("left_hand").Eval(read_ctx)
    f_W = p.read_model.get_output_port_wrench_W("left_hand").Eval(read_ctx)
    np.testing.assert_allclose(f_C, R.T @ f_W, atol=1e-9)
    assert f_C[2] == pytest.approx(-f_W[1]) and f_C[2] > 3.0
    # The planned one too (lambda_d's hand rows, z = the normal).
    lam = p.retargeting.get_output_port_lambda_d().Eval(rt_ctx)
    assert lam[lay.slot(k).normal] > 3.0


def test_a_sole_moved_onto_a_slope_lies_in_its_frame():
    """!MoveTo onto_surface: the target sole frame is the slope's (z = its normal, the
    heading kept), h above it along the normal."""
    from seiko_drake.sequencing import move_target, pose_from_list
    from seiko_drake.timeline import MoveTo
    a = math.radians(15.0)
    slope = Slope(x_start=0.2, angle_deg=15.0, length=1.0)
    X_WM = pose_from_list([0.0, 0.085, 0.0])
    X_M0 = pose_from_list([0.0, -0.17, 0.0, 0.0, 0.0, 0.1])     # yawed 0.1 rad
    X = X_WM @ move_target(MoveTo(pose=[0.33, -0.085, 0.05], onto_surface=True),
                           X_M0, X_WM, [slope])
    n = np.array([-math.sin(a), 0.0, math.cos(a)])
    np.testing.assert_allclose(X[:3, 2], n, atol=1e-12)
    on = np.array([0.33, -0.085, 0.13 * math.tan(a)])
    np.testing.assert_allclose(X[:3, 3], on + 0.05 * n, atol=1e-12)
    heading = X[:3, 0]
    assert math.atan2(heading[1], heading[0]) == pytest.approx(0.1, abs=0.01)
    # On the ground beside the slope: level, at the height asked.
    X = X_WM @ move_target(MoveTo(pose=[-0.5, 0.0, 0.02], onto_surface=True),
                           X_M0, X_WM, [slope])
    np.testing.assert_allclose(X[:3, 2], [0.0, 0.0, 1.0], atol=1e-12)
    assert X[2, 3] == pytest.approx(0.02)


@pytest.mark.parametrize("event", [
    dict(pose=[0.3, 0.0, 0.0], frame="current"),
    dict(offset=[0.3, 0.0, 0.0]),
    dict(pose=[0.3, 0.0, 0.0, 0.0, 0.0, 0.0]),
])
def test_onto_surface_needs_a_world_position(event):
    from seiko_drake.errors import ConfigError
    from seiko_drake.timeline import MoveTo, validate_timeline
    with pytest.raises(ConfigError, match=r"timeline\[0\] \(!MoveTo\)\.onto_surface needs"):
        validate_timeline([MoveTo(onto_surface=True, **event)])


def test_after_previous_needs_an_earlier_move_of_the_effector():
    from seiko_drake.errors import ConfigError
    from seiko_drake.timeline import MoveTo, validate_timeline
    later = MoveTo(effector="right_foot", offset=[0.1, 0.0, 0.0], after_previous_m=0.005)
    validate_timeline([MoveTo(effector="right_foot", offset=[0.0, 0.0, 0.1]), later])
    with pytest.raises(ConfigError, match=r"timeline\[1\] \(!MoveTo\)\.after_previous_m "
                                          r"needs an earlier !MoveTo of right_foot"):
        validate_timeline([MoveTo(effector="left_foot", offset=[0.0, 0.0, 0.1]), later])
    with pytest.raises(ConfigError, match=r"after_previous_m must be > 0"):
        validate_timeline([MoveTo(offset=[0.0, 0.0, 0.1]),
                           MoveTo(offset=[0.1, 0.0, 0.0], after_previous_m=-1.0)])
