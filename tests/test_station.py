"""The simulated position-controlled Talos: servos, standing, sensors."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from seiko_drake.errors import ConfigError
from seiko_drake.sensors import NoiseConfig, SensorConfig
from seiko_drake.station import HandLoad, ModelErrors, StationConfig, RobotStation


def _standing(config=None):
    station = RobotStation(config)
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    src = builder.AddSystem(ConstantVectorSource(station.default_desired_state()))
    builder.Connect(src.get_output_port(), st.GetInputPort("desired_state"))
    diagram = builder.Build()
    sim = Simulator(diagram)
    return station, st, sim


def test_actuators_are_pd_servos_in_joint_order(robot):
    station = RobotStation()
    plant = station.plant
    assert plant.num_actuators() == robot.n
    for i, a in enumerate(plant.GetJointActuatorIndices()):
        act = plant.get_joint_actuator(a)
        assert act.joint().name() == robot.joint_names[i]
        assert act.has_controller()
        gains = act.get_controller_gains()
        assert gains.p == robot.K[i]
        assert gains.d == pytest.approx(robot.servo_damping_s * robot.K[i])
        assert act.effort_limit() == robot.joints[i].effort
    assert plant.get_desired_state_input_port(station.instance).size() == 2 * robot.n


def test_stiffness_scale_error_knob(robot):
    station = RobotStation(StationConfig(model_errors=ModelErrors(stiffness_scale=0.5)))
    a = station.plant.get_joint_actuator(station.plant.GetJointActuatorIndices()[0])
    assert a.get_controller_gains().p == 0.5 * robot.K[0]


@pytest.fixture(scope="module")
def stood():
    """5 s of standing at the default posture, sampled every 10 ms."""
    station, st, sim = _standing()
    root = sim.get_mutable_context()
    pc = station.plant.GetMyContextFromRoot(root)
    sc = st.GetMyContextFromRoot(root)
    h0 = station.base_height(pc)
    heights, fz_sum, cmd_ok = [], [], True
    sim.Initialize()
    for k in range(1, 501):
        sim.AdvanceTo(0.01 * k)
        heights.append(station.base_height(pc))
        fz_sum.append(st.GetOutputPort("wrench_left_foot").Eval(sc)[5]
                      + st.GetOutputPort("wrench_right_foot").Eval(sc)[5])
        cmd_ok &= bool(np.all(np.isfinite(st.GetOutputPort("joint_torque").Eval(sc))))
    return dict(station=station, st=st, sim=sim, root=root, pc=pc, sc=sc, h0=h0,
                heights=np.array(heights), fz_sum=np.array(fz_sum), cmd_ok=cmd_ok)


def test_standing_five_seconds(stood):
    station = stood["station"]
    # Issue acceptance: base within 2 cm of its start height for 5 s.
    assert np.max(np.abs(stood["heights"] - stood["h0"])) < 0.02
    assert stood["cmd_ok"]
    weight = station.plant.CalcTotalMass(stood["pc"]) * 9.81
    # Sum of sole normal forces = robot weight within 2 % (after the 0.5 s touchdown).
    late = stood["fz_sum"][50:]
    assert np.all(np.abs(late - weight) < 0.02 * weight), (late.min(), late.max(), weight)
    assert station.base_tilt(stood["pc"]) < np.radians(2.0)


def _contact_wrench_on_body(station, pc, body_name):
    """Sum of the hydroelastic contact wrenches on a body, about its origin, in W."""
    plant = station.plant
    inspector = station.scene_graph.model_inspector()
    results = plant.get_contact_results_output_port().Eval(pc)
    body = plant.GetBodyByName(body_name)
    X_WB = body.EvalPoseInWorld(pc)
    force, torque, found = np.zeros(3), np.zeros(3), 0
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        body_M = plant.GetBodyFromFrameId(inspector.GetFrameId(surface.id_M()))
        body_N = plant.GetBodyFromFrameId(inspector.GetFrameId(surface.id_N()))
        # F_Ac_W: the force on body A (the body of id_M) at the centroid C, in W.
        if body_M.index() == body.index():
            sign = 1.0
        elif body_N.index() == body.index():
            sign = -1.0
        else:
            continue
        found += 1
        f = sign * np.asarray(info.F_Ac_W().translational())
        t = sign * np.asarray(info.F_Ac_W().rotational())
        force += f
        torque += t + np.cross(surface.centroid() - X_WB.translation(), f)
    return found, torque, force, X_WB


def test_ft_sensors_agree_with_contact_results(stood):
    station, st, pc, sc = stood["station"], stood["st"], stood["pc"], stood["sc"]
    for eff, body in (("left_foot", "left_sole_link"), ("right_foot", "right_sole_link")):
        found, torque_W, force_W, X_WB = _contact_wrench_on_body(station, pc, body)
        assert found >= 1
        R_BW = X_WB.rotation().inverse()
        expected = np.concatenate([R_BW.multiply(torque_W), R_BW.multiply(force_W)])
        measured = st.GetOutputPort(f"wrench_{eff}").Eval(sc)
        assert measured[5] > 300.0
        # The sensor subtracts the 0.01 kg sole link's weight (0.1 N) statically; the
        # remaining difference is that link's inertial force, well under 0.05 N here.
        np.testing.assert_allclose(measured, expected, atol=0.05)


def test_encoders_torques_imu(stood, robot):
    station, st, pc, sc = stood["station"], stood["st"], stood["pc"], stood["sc"]
    plant = station.plant
    q = np.array([plant.GetJointByName(j).get_angle(pc) for j in robot.joint_names])
    np.testing.assert_allclose(st.GetOutputPort("joint_position").Eval(sc), q, atol=1e-12)
    qd = np.array([plant.GetJointByName(j).get_angular_rate(pc) for j in robot.joint_names])
    np.testing.assert_allclose(st.GetOutputPort("joint_velocity").Eval(sc), qd, atol=1e-12)
    # Servo law tau = -Kp (q - q_d) - Kd v (Drake's PdControllerGains;
    # docs/algorithm.md#simulated-robot), sampled at the last step
    # so compare with a tolerance of one step's change.
    tau = st.GetOutputPort("joint_torque").Eval(sc)
    tau_pd = -robot.K * (q - robot.default_posture) - robot.damping * qd
    np.testing.assert_allclose(tau, tau_pd, atol=0.5)
    imu = plant.GetBodyByName(robot.imu_body)
    V = imu.EvalSpatialVelocityInWorld(pc)
    R = imu.EvalPoseInWorld(pc).rotation()
    np.testing.assert_allclose(st.GetOutputPort("imu_angular_velocity").Eval(sc),
                               R.inverse().multiply(V.rotational()), atol=1e-9)
    quat = st.GetOutputPort("imu_orientation").Eval(sc)
    assert abs(np.linalg.norm(quat) - 1.0) < 1e-12


def test_sensor_noise_is_seeded_and_has_the_asked_spread():
    cfg = StationConfig(sensors=SensorConfig(
        seed=3, joint_position=NoiseConfig(std=0.01, bias=0.1)))
    station, st, sim = _standing(cfg)
    sim.AdvanceTo(0.02)
    sc = st.GetMyContextFromRoot(sim.get_context())
    pc = station.plant.GetMyContextFromRoot(sim.get_context())
    q = np.array([station.plant.GetJointByName(j).get_angle(pc)
                  for j in station.robot.joint_names])
    noisy = st.GetOutputPort("joint_position").Eval(sc)
    again = st.GetOutputPort("joint_position").Eval(sc)
    np.testing.assert_array_equal(noisy, again)  # deterministic for one time step
    err = noisy - q - 0.1
    assert 0.003 < np.std(err) < 0.03 and abs(np.mean(err)) < 0.01


def test_hand_load_attached_at_time(robot):
    cfg = StationConfig(model_errors=ModelErrors(
        hand_loads=[HandLoad(effector="right_hand", mass_kg=9.0, time_s=0.5)]))
    station = RobotStation(cfg)
    events = station.pending_load_events()
    assert len(events) == 1 and events[0][0] == 0.5 and events[0][2] == 9.0
    ctx = station.plant.CreateDefaultContext()
    m0 = station.plant.CalcTotalMass(ctx)
    station.attach_load(ctx, events[0][1], 9.0)
    assert station.plant.CalcTotalMass(ctx) == pytest.approx(m0 + 9.0)


def test_hand_load_at_the_wrist_or_the_hand(robot):
    """at="wrist" welds the load to the link after the last wrist joint, at="hand" to the
    hand's sensor-frame parent; a bad value names the field."""
    welded = {}
    for at in ("hand", "wrist"):
        station = RobotStation(StationConfig(model_errors=ModelErrors(
            hand_loads=[HandLoad(effector="left_hand", mass_kg=3.0, at=at)])))
        plant = station.plant
        _, body = station.hand_load_bodies[0]
        joint = next(plant.get_joint(j) for j in plant.GetJointIndices(body.model_instance())
                     if plant.get_joint(j).child_body().index() == body.index())
        welded[at] = joint.parent_body().name()
    assert welded == {"hand": "gripper_left_base_link", "wrist": "arm_left_7_link"}
    with pytest.raises(ConfigError, match=r"hand_loads\[0\].at"):
        RobotStation(StationConfig(model_errors=ModelErrors(
            hand_loads=[HandLoad(effector="left_hand", mass_kg=1.0, at="elbow")])))


def test_torso_extra_mass(robot):
    base = RobotStation()
    heavy = RobotStation(StationConfig(model_errors=ModelErrors(torso_extra_mass_kg=6.3)))
    m0 = base.plant.CalcTotalMass(base.plant.CreateDefaultContext())
    m1 = heavy.plant.CalcTotalMass(heavy.plant.CreateDefaultContext())
    assert m1 == pytest.approx(m0 + 6.3)


def test_bad_station_config_names_the_field():
    with pytest.raises(ConfigError, match="time_step"):
        RobotStation(StationConfig(time_step=-1.0))
    with pytest.raises(ConfigError, match="discrete_contact_approximation"):
        RobotStation(StationConfig(discrete_contact_approximation="tamsi"))
    with pytest.raises(ConfigError, match=r"hand_loads\[0\].effector"):
        RobotStation(StationConfig(model_errors=ModelErrors(
            hand_loads=[HandLoad(effector="left_foot", mass_kg=1.0)])))
    with pytest.raises(ConfigError, match="sensors.gyro"):
        RobotStation(StationConfig(sensors=SensorConfig(gyro=NoiseConfig(std=-1.0))))
