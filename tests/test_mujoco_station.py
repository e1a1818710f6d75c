"""The MuJoCo station (seiko_drake.mujoco_station, issue #25): its model against the Drake
plant of the same robot, its ports against RobotStation's, standing and F/T checks in
MuJoCo, and (slow) the wall push and the contact switch in closed loop on MuJoCo."""
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from seiko_drake.errors import ConfigError
from seiko_drake.scenario import load_scenario
from seiko_drake.station import RobotStation, StationConfig, make_station

mujoco = pytest.importorskip("mujoco")
from seiko_drake.mujoco_station import MujocoStation  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def station():
    return make_station(StationConfig(engine="mujoco"))


@pytest.fixture(scope="module")
def standing(station):
    """1 s of posture hold on MuJoCo: (station, its system, its context)."""
    b = DiagramBuilder()
    st = b.AddSystem(station.diagram)
    hold = b.AddSystem(ConstantVectorSource(station.default_desired_state()))
    b.Connect(hold.get_output_port(), st.GetInputPort("desired_state"))
    sim = Simulator(b.Build())
    sim.Initialize()
    sim.AdvanceTo(1.0)
    return station, st, sim.get_mutable_context()


def test_engine_selects_the_station(station):
    assert isinstance(station, MujocoStation)
    assert type(make_station(StationConfig())) is RobotStation


def test_bad_engine_and_mujoco_parameters_are_config_errors():
    with pytest.raises(ConfigError, match="station.engine"):
        make_station(StationConfig(engine="bullet"))
    cfg = StationConfig(engine="mujoco")
    cfg.mujoco.solref = [0.0, 1.0]
    with pytest.raises(ConfigError, match="station.mujoco.solref"):
        make_station(cfg)
    cfg = StationConfig(engine="mujoco")
    cfg.mujoco.solimp = [0.9, 2.0]
    with pytest.raises(ConfigError, match="station.mujoco.solimp"):
        make_station(cfg)


def test_scenario_selects_the_engine():
    sc = load_scenario(ROOT / "diagrams" / "stand.yaml",
                       overrides="station: {engine: mujoco, mujoco: {solref: [0.004, 1.0]}}")
    assert sc.station.engine == "mujoco" and sc.station.mujoco.solref == [0.004, 1.0]
    assert load_scenario(ROOT / "diagrams" / "stand.yaml").station.engine == "drake"


def test_same_ports_as_the_drake_station(station):
    drake = RobotStation(StationConfig())

    def ports(d):
        return ({d.get_input_port(i).get_name(): d.get_input_port(i).size()
                 for i in range(d.num_input_ports())},
                {d.get_output_port(i).get_name() for i in range(d.num_output_ports())})
    assert ports(station.diagram) == ports(drake.diagram)


def test_state_map_round_trip_and_kinematics(station):
    """Random Drake states survive Drake -> MuJoCo -> Drake, and MuJoCo's body poses at
    a random configuration are the Drake plant's (same URDF, same frames): 1e-9 m."""
    plant, m = station.plant, station.model
    d = mujoco.MjData(m)
    sm = station.mujoco_plant._map
    rng = np.random.default_rng(0)
    ctx = plant.CreateDefaultContext()
    for _ in range(3):
        q = plant.GetPositions(ctx).copy()
        q[:4] = rng.normal(size=4)
        q[:4] /= np.linalg.norm(q[:4])
        q[4:] += rng.uniform(-0.3, 0.3, size=q.size - 4)
        x = np.concatenate([q, rng.normal(size=plant.num_velocities())])
        sm.drake_to_mujoco(x, d)
        np.testing.assert_allclose(sm.mujoco_to_drake(d.qpos, d.qvel), x, atol=1e-12)
        plant.SetPositionsAndVelocities(ctx, x)
        mujoco.mj_kinematics(m, d)
        for name in ("left_sole_link", "right_hand_frame", "imu_link", "torso_load"):
            X = plant.GetBodyByName(name).EvalPoseInWorld(ctx)
            np.testing.assert_allclose(d.xpos[m.body(name).id], X.translation(), atol=1e-9)
            np.testing.assert_allclose(d.xmat[m.body(name).id].reshape(3, 3),
                                       X.rotation().matrix(), atol=1e-9)


def test_servo_is_the_drake_pd_law_with_its_effort_limit(station):
    """force = K (theta_cmd - theta) + d (rate_cmd - theta_dot), clamped at the effort."""
    m, robot = station.model, station.robot
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    K, D, effort = robot.K, robot.damping, robot.effort
    act = station.mujoco_plant._actuator
    dof = station.mujoco_plant._map.joint_dof
    theta_cmd = np.full(robot.n, 0.001)
    theta_cmd[0] = 1.0                                    # far enough to saturate
    rate_cmd = np.full(robot.n, 0.01)
    d.qvel[dof] = 0.02
    d.ctrl[act] = K * theta_cmd + D * rate_cmd
    mujoco.mj_forward(m, d)
    theta = d.qpos[station.mujoco_plant._map.joint_qpos]
    expected = np.clip(K * (theta_cmd - theta) + D * (rate_cmd - 0.02), -effort, effort)
    np.testing.assert_allclose(d.actuator_force[act], expected, rtol=1e-12, atol=1e-9)
    assert abs(expected[0]) == effort[0]


def test_standing_normal_forces_carry_the_weight(standing):
    """After 1 s of posture hold the soles' F/T normal forces sum to the robot's weight
    (1 %: the residual sway's inertial forces; measured 0.1 N of 886 N) and the base has
    not sunk by more than 1 mm (the contacts' static sink, measured ~0.03 mm)."""
    station, st, root = standing
    ctx = st.GetMyContextFromRoot(root)
    fz = sum(st.GetOutputPort(f"wrench_{e}").Eval(ctx)[5] for e in ("left_foot", "right_foot"))
    weight = station.plant.CalcTotalMass(station.plant_context(root)) * 9.81
    assert fz == pytest.approx(weight, rel=0.01)
    h0 = station.X_WB_default.translation()[2]
    assert abs(station.base_height(station.plant_context(root)) - h0) < 1e-3
    assert np.all(np.isfinite(st.GetOutputPort("joint_torque").Eval(ctx)))


def test_ft_matches_mujoco_contact_forces(standing):
    """Each effector's F/T reading (the force its weld carries, tared) is MuJoCo's contact
    wrench on its contact geom (rotated to the world): both are the same step's forces;
    they differ by the effector link's inertial forces only (1 N, 0.5 N m)."""
    station, st, root = standing
    ctx = st.GetMyContextFromRoot(root)
    contact = st.GetOutputPort("contact_results").Eval(ctx).reshape(-1, 6)
    pctx = station.plant_context(root)
    for k, e in enumerate(station.robot.effector_names):
        w_E = st.GetOutputPort(f"wrench_{e}").Eval(ctx)
        R_WE = station.plant.GetBodyByName(station.robot.effector(e).frame) \
            .EvalPoseInWorld(pctx).rotation().matrix()
        np.testing.assert_allclose(R_WE @ w_E[3:], contact[k, 3:], atol=1.0)
        np.testing.assert_allclose(R_WE @ w_E[:3], contact[k, :3], atol=0.5)
    assert contact[0, 5] > 300 and contact[1, 5] > 300     # the feet carry the robot
