"""The scenario's start pose: station.start (seiko_drake.start), a start on a slope."""
import math

import numpy as np
import pytest

from seiko_drake.errors import ConfigError
from seiko_drake.model import WholeBodyModel
from seiko_drake.run import run_scenario
from seiko_drake.scenario import load_scenario
from seiko_drake.start import START_TOLERANCE_M, StartPose
from seiko_drake.station import RobotStation, StationConfig
from seiko_drake.world import Slope, Stairs, surface_under

ANKLE = -0.29265                        # leg_*_5_joint in the default posture (talos.yaml)
SLOPE = Slope(x_start=-1.0, angle_deg=10.0, length=2.5)


def _slope_start(angle_deg=10.0, **kw) -> StartPose:
    """Base upright, both ankles pitched by the slope angle (toes up)."""
    a = ANKLE - math.radians(angle_deg)
    return StartPose(posture={"leg_left_5_joint": a, "leg_right_5_joint": a},
                     base_rpy_deg=[0.0, 0.0, 0.0], **kw)


def _sole_poses(station):
    ctx = station.plant.CreateDefaultContext()
    return {e.name: station.plant.GetBodyByName(e.frame).EvalPoseInWorld(ctx)
            for e in station.robot.effectors if e.type == "plane"}


@pytest.fixture(scope="module")
def slope_station():
    return RobotStation(StationConfig(props=[SLOPE], start=_slope_start()))


def test_a_slope_start_puts_each_sole_on_the_slope(slope_station):
    hx, hy = np.asarray(slope_station.robot.contact.sole_size[:2]) / 2
    for X in _sole_poses(slope_station).values():
        # The sole frame is the slope's: z along its normal (pitched back 10 deg).
        a = math.radians(10.0)
        np.testing.assert_allclose(X.rotation().col(2), [-math.sin(a), 0.0, math.cos(a)],
                                   atol=1e-6)
        for cx in (-hx, hx):
            for cy in (-hy, hy):
                c = X.multiply([cx, cy, 0.0])
                z, what = surface_under([SLOPE], c[0], c[1])
                assert what == "props[0] (Slope)"
                assert abs(c[2] - z) <= START_TOLERANCE_M


def test_the_retargeting_world_stays_gravity_aligned(slope_station):
    """X_WM has no rotation (M's z is up) and the model's soles are the station's."""
    model = WholeBodyModel()
    X_WM = slope_station.model_world_in_scene(model)
    np.testing.assert_allclose(X_WM[:3, :3], np.eye(3), atol=1e-9)
    q = model.default_configuration("left_foot", slope_station.start_posture,
                                    slope_station.support_R_MS)
    model.set_configuration(q)
    for name, X in _sole_poses(slope_station).items():
        R, p = model.effector_pose(name)
        np.testing.assert_allclose(X_WM[:3, :3] @ R, X.rotation().matrix(), atol=1e-9)
        np.testing.assert_allclose(X_WM[:3, :3] @ p + X_WM[:3, 3], X.translation(),
                                   atol=1e-9)


def test_a_start_posture_changes_the_servo_hold(slope_station):
    hold = slope_station.default_desired_state()
    k = slope_station.robot.joint_names.index("leg_left_5_joint")
    assert hold[k] == pytest.approx(ANKLE - math.radians(10.0))


@pytest.mark.parametrize("props, start, match", [
    # Level soles over a slope: the toes are above it.
    ([SLOPE], StartPose(), r"left_foot sole's corner \d would be 0\.0\d+ m above .*Slope"),
    # A base height that puts the soles into the ground.
    ([], StartPose(base_height_m=0.9), r"sole's corner \d would be 0\.1\d+ m inside .*ground"),
    # Both soles settled, but the left one half over a step's edge.
    ([Stairs(x_start=0.0)], StartPose(), r"above the surface under it \(ground\)"),
    ([], StartPose(posture={"leg_left_7_joint": 0.0}), r"station\.start\.posture\.leg_left_7"),
    ([], StartPose(posture={"leg_left_4_joint": 3.0}), r"posture\.leg_left_4_joint = 3\.0"),
    ([], StartPose(base_rpy_deg=[0.0, 1.0]), r"station\.start\.base_rpy_deg"),
])
def test_inconsistent_starts_are_config_errors(props, start, match):
    with pytest.raises(ConfigError, match=match):
        RobotStation(StationConfig(props=props, start=start))


def test_start_and_start_on_props_exclude_each_other():
    with pytest.raises(ConfigError, match="station.start and station.start_on_props"):
        RobotStation(StationConfig(start=StartPose(), start_on_props=True))


def test_a_start_from_the_scenario_file():
    sc = load_scenario(overrides="station: {start: {base_rpy_deg: [0, 0, 0], "
                                 "posture: {leg_left_5_joint: -0.3}}}")
    assert sc.station.start.posture == {"leg_left_5_joint": -0.3}
    with pytest.raises(ConfigError, match=r"station\.start\.posure: unknown key \(did you "
                                          r"mean 'posture'\?\)"):
        load_scenario(overrides="station: {start: {posure: {}}}")


SLOPE_STAND = """
name: slope_stand
duration_s: 3.0
station:
  props:
    - !Slope {x_start: -1.0, angle_deg: 10.0, length: 2.5}
  start:
    base_rpy_deg: [0.0, 0.0, 0.0]
    posture: {leg_left_5_joint: -0.467183, leg_right_5_joint: -0.467183}
pipeline:
  enabled: true
"""


@pytest.mark.slow
def test_the_pipeline_stands_on_a_10_deg_slope():
    """Measured: 3 s, no fall, final drop -0.37 mm, tilt <= 0.85 deg, no QP failure.
    A fall would drop the base by decimetres; 5 mm / 3 deg allow the start transient
    (the soles settling into the compliant contact)."""
    m = run_scenario(load_scenario(overrides=SLOPE_STAND))
    assert m["error"] is None and not m["fell"]
    assert abs(m["final_base_drop_m"]) < 5e-3
    assert m["max_base_tilt_deg"] < 3.0
    assert m["qp_failures"] == 0
