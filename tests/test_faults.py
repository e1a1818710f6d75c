"""Injected faults (station.faults): what the controller side reads, what the servos do."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from seiko_drake.diagram import add_posture_hold
from seiko_drake.errors import ConfigError
from seiko_drake.faults import (
    EncoderFrozen, EncoderOffset, FtBias, FtDropout, FtFrozen, FtNaN, FtSpike, ImuDropout,
    ServoEffortCap, ServoStuck, TorqueLost,
)
from seiko_drake.scenario import load_scenario
from seiko_drake.station import StationConfig, RobotStation

JOINT = "arm_left_4_joint"


def _station(*faults):
    """The station with ``faults`` in a Diagram that commands the default posture."""
    station = RobotStation(StationConfig(faults=list(faults)))
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    add_posture_hold(builder, station, st)
    diagram = builder.Build()
    return station, st, diagram


def _read(fault, port, t):
    """(faulty reading, the sensors' own reading) of ``port`` at time ``t`` (static
    evaluation of the default context: no simulation)."""
    station, st, diagram = _station(fault)
    root = diagram.CreateDefaultContext()
    root.SetTime(t)
    sctx = station.sensors.GetMyContextFromRoot(root)
    raw = np.array(station.sensors.GetOutputPort(port).Eval(sctx))
    return np.array(st.GetOutputPort(port).Eval(st.GetMyContextFromRoot(root))), raw


def _simulated(fault, port, t_end):
    """(faulty reading, the sensors' reading) of ``port`` after simulating to t_end."""
    station, st, diagram = _station(fault)
    sim = Simulator(diagram)
    sim.AdvanceTo(t_end)
    root = sim.get_context()
    raw = np.array(station.sensors.GetOutputPort(port).Eval(
        station.sensors.GetMyContextFromRoot(root)))
    return np.array(st.GetOutputPort(port).Eval(st.GetMyContextFromRoot(root))), raw, station


def test_no_faults_no_fault_systems():
    station = RobotStation()
    assert station.sensor_faults is None and station.servo_faults is None


def test_ft_dropout_reads_zeros_only_while_active_and_only_its_sensor():
    fault = FtDropout(ft_sensor="left_foot", start_s=1.0, duration_s=0.5)
    out, raw = _read(fault, "wrench_left_foot", 1.2)
    assert np.all(out == 0.0) and np.any(raw != 0.0)
    out, raw = _read(fault, "wrench_left_foot", 1.5)   # [start, start + duration)
    np.testing.assert_array_equal(out, raw)
    out, raw = _read(fault, "wrench_left_foot", 0.9)
    np.testing.assert_array_equal(out, raw)
    out, raw = _read(fault, "wrench_right_foot", 1.2)
    np.testing.assert_array_equal(out, raw)


def test_ft_spike_and_bias_add_in_the_sensor_frame():
    spike = FtSpike(ft_sensor="right_hand", start_s=2.0, force=[0, 0, 50], torque=[1, 0, 0])
    out, raw = _read(spike, "wrench_right_hand", 2.001)
    np.testing.assert_allclose(out - raw, [1, 0, 0, 0, 0, 50])
    out, raw = _read(spike, "wrench_right_hand", 2.002)   # default 2 ms: over
    np.testing.assert_array_equal(out, raw)
    bias = FtBias(ft_sensor="left_foot", start_s=3.0, force=[5, 0, 20])
    out, raw = _read(bias, "wrench_left_foot", 100.0)     # default: until the end
    np.testing.assert_allclose(out - raw, [0, 0, 0, 5, 0, 20])


def test_ft_nan():
    out, _ = _read(FtNaN(ft_sensor="left_hand", start_s=0.5), "wrench_left_hand", 0.5)
    assert np.all(np.isnan(out))


def test_ft_frozen_holds_the_value_at_its_start():
    fault = FtFrozen(ft_sensor="left_foot", start_s=0.005)
    out, raw, station = _simulated(fault, "wrench_left_foot", 0.05)
    # The robot settles on its soles in the first 50 ms: the live reading moved.
    assert np.linalg.norm(out - raw) > 1.0
    held = station.sensor_faults
    assert held is not None
    before, _ = _read(FtFrozen(ft_sensor="left_foot", start_s=1.0), "wrench_left_foot", 0.0)
    assert not np.allclose(out, before)   # latched at 5 ms, not the initial reading
    # At start_s itself, before the latch has run, the live reading (it read zeros for
    # that tick before: the health monitor saw an FtFrozen onset as a dropout).
    onset, raw = _read(FtFrozen(ft_sensor="left_foot", start_s=1.0), "wrench_left_foot", 1.0)
    np.testing.assert_array_equal(onset, raw)
    assert np.any(raw != 0.0)


def test_encoder_frozen_and_offset():
    out, raw, station = _simulated(EncoderFrozen(joint="leg_left_4_joint", start_s=0.005),
                                   "joint_position", 0.05)
    j = station.robot.joint_names.index("leg_left_4_joint")
    others = np.arange(len(out)) != j
    np.testing.assert_array_equal(out[others], raw[others])
    assert out[j] != raw[j]
    vel, _ = _read(EncoderFrozen(joint="leg_left_4_joint"), "joint_velocity", 0.1)
    assert vel[j] == 0.0
    out, raw = _read(EncoderOffset(joint=JOINT, start_s=1.0, offset_rad=0.05),
                     "joint_position", 1.0)
    j = station.robot.joint_names.index(JOINT)
    assert out[j] - raw[j] == pytest.approx(0.05)
    assert np.count_nonzero(out - raw) == 1


def test_torque_lost_and_imu_dropout():
    out, raw, station = _simulated(TorqueLost(joint="leg_left_4_joint", start_s=0.01),
                                   "joint_torque", 0.02)
    j = station.robot.joint_names.index("leg_left_4_joint")
    assert out[j] == 0.0 and raw[j] != 0.0
    assert np.count_nonzero(out - raw) == 1
    gyro, _ = _read(ImuDropout(start_s=0.0), "imu_angular_velocity", 0.1)
    np.testing.assert_array_equal(gyro, 0.0)
    quat, raw_quat, _ = _simulated(ImuDropout(start_s=0.0), "imu_orientation", 0.01)
    # Latched at t = 0: the initial orientation, a unit quaternion.
    assert np.linalg.norm(quat) == pytest.approx(1.0)


def _servo(fault, q_d, v_d=None):
    station, st, diagram = _station(fault)
    root = diagram.CreateDefaultContext()
    servo = station.servo_faults
    ctx = servo.GetMyContextFromRoot(root)
    n = station.robot.n
    x_d = np.concatenate([q_d, np.zeros(n) if v_d is None else v_d])
    servo.get_input_port_desired_state().FixValue(ctx, x_d)
    root.SetTime(fault.start_s + 0.1)
    return station, np.array(servo.get_output_port_servo_desired_state().Eval(ctx))


def test_servo_effort_cap_limits_the_pd_torque():
    fault = ServoEffortCap(joint=JOINT, start_s=1.0, effort_fraction=0.25)
    station0 = RobotStation()
    robot = station0.robot
    j = robot.joint_names.index(JOINT)
    q_d = np.array(robot.default_posture)
    q_d[j] += 1.0                                       # K * 1 rad >> the effort limit
    station, out = _servo(fault, q_d)
    q = np.array(robot.default_posture)                 # the default context's state
    tau = robot.K[j] * (out[j] - q[j]) + robot.damping[j] * out[robot.n + j]
    assert tau == pytest.approx(0.25 * robot.joints[j].effort)
    others = np.arange(robot.n) != j
    np.testing.assert_array_equal(out[:robot.n][others], q_d[others])
    q_d[j] = q[j] + 1e-4                                # under the cap: unchanged
    _, out = _servo(fault, q_d)
    assert out[j] == q_d[j]


def test_servo_stuck_holds_its_command():
    station, st, diagram = _station(ServoStuck(joint=JOINT, start_s=0.005))
    sim = Simulator(diagram)
    sim.AdvanceTo(0.01)
    servo = station.servo_faults
    ctx = servo.GetMyContextFromRoot(sim.get_mutable_context())
    n, j = station.robot.n, station.robot.joint_names.index(JOINT)
    held = station.default_desired_state()
    x_d = held.copy()
    x_d[j] += 0.3
    x_d[n + j] = 1.0
    servo.get_input_port_desired_state().FixValue(ctx, x_d)
    out = np.array(servo.get_output_port_servo_desired_state().Eval(ctx))
    assert out[j] == held[j] and out[n + j] == 0.0


def test_faults_in_the_scenario_yaml(tmp_path):
    p = tmp_path / "f.yaml"
    p.write_text("""name: f
duration_s: 1.0
station:
  faults:
    - !FtDropout {ft_sensor: left_hand, start_s: 0.5, duration_s: 0.1}
    - !FtBias {ft_sensor: left_foot, start_s: 0.2, force: [0, 0, 20]}
    - !EncoderOffset {joint: arm_left_4_joint, start_s: 0.2, offset_rad: 0.05}
    - !ServoEffortCap {joint: arm_left_7_joint, start_s: 0.3, effort_fraction: 0.5}
    - !ImuDropout {start_s: 0.4}
""")
    s = load_scenario(p)
    kinds = [type(f).__name__ for f in s.station.faults]
    assert kinds == ["FtDropout", "FtBias", "EncoderOffset", "ServoEffortCap", "ImuDropout"]
    assert s.station.faults[1].duration_s == math.inf
    station = RobotStation(s.station)
    assert station.sensor_faults is not None and station.servo_faults is not None


@pytest.mark.parametrize("fault, match", [
    (FtDropout(ft_sensor="nose"), "ft_sensor = 'nose'"),
    (EncoderOffset(joint="knee"), "joint = 'knee'"),
    (ServoEffortCap(effort_fraction=1.5), "effort_fraction"),
    (FtSpike(force=[1.0, float("nan"), 0.0]), "force"),
    (TorqueLost(start_s=-1.0), "start_s"),
    (ImuDropout(duration_s=0.0), "duration_s"),
])
def test_bad_faults_are_refused(fault, match):
    with pytest.raises(ConfigError, match=match):
        RobotStation(StationConfig(faults=[fault]))


def test_servo_effort_cap_in_the_plant():
    # The standing left knee carries ~41 N m; capped at 5 % of its 400 N m from 0.2 s.
    fault = ServoEffortCap(joint="leg_left_4_joint", start_s=0.2, effort_fraction=0.05)
    station, st, diagram = _station(fault)
    j = station.robot.joint_names.index("leg_left_4_joint")
    sim = Simulator(diagram)
    stc = st.GetMyContextFromRoot(sim.get_mutable_context())
    tau = {}
    for k in range(1, 41):
        sim.AdvanceTo(0.01 * k)
        tau[k] = abs(float(st.GetOutputPort("joint_torque").Eval(stc)[j]))
    assert max(tau[k] for k in range(1, 20)) > 30.0
    # Measured 21.07 N m over 0.21-0.8 s: the plant's implicit PD sees the next step's state.
    assert max(tau[k] for k in range(21, 41)) < 1.1 * 20.0


def _nan_run(tmp_path, extra=""):
    from pathlib import Path
    from seiko_drake.run import run_scenario
    s = load_scenario(Path(__file__).resolve().parents[1] / "diagrams" / "wall_push.yaml",
                      overrides="station: {faults: [!FtNaN {ft_sensor: left_foot, "
                      "start_s: 0.1}]}" + extra)
    metrics = run_scenario(s, progress=False, duration_s=0.2, record_dir=tmp_path,
                           replay=False)
    return metrics, np.load(tmp_path / "logs.npz")


def test_an_ft_nan_mid_run_is_dropped_by_the_health_monitor(tmp_path):
    # With the health monitor (opt-in): the NaN foot F/T is replaced by the
    # Controller's model of that contact the tick it arrives, the run goes on.
    metrics, logs = _nan_run(tmp_path, "\npipeline: {health: {enabled: true}}")
    assert metrics["error"] is None and not metrics["fell"]
    first = metrics["health_events"][0]
    assert (first["what"], first["target"], first["action"]) == (
        "ft_nonfinite", "left_foot", "drop_ft")
    assert first["t"] == pytest.approx(0.1, abs=0.0021)
    assert not np.isfinite(logs["wrench_left_foot"][-1]).any()   # the sensor still NaN
    assert np.isfinite(logs["servo_command"]).all()
    assert np.isfinite(logs["lambda_filtered"]).all()


def test_an_ft_nan_without_the_monitor_stops_the_run_before_the_servos(tmp_path):
    # Without it (pipeline.health.enabled: false, the default): at the next 500 Hz tick a SEIKO
    # system refuses the non-finite input (here the Retargeting, its
    # admittance_velocity) and run_scenario stops there.
    metrics, logs = _nan_run(tmp_path, "\npipeline: {health: {enabled: false}}")
    assert metrics["error"].startswith("InputError at t = 0.102 s")
    assert "is not finite" in metrics["error"] and not metrics["fell"]
    assert "health_events" not in metrics
    assert not np.isfinite(logs["wrench_left_foot"][-1]).any()
    assert np.isfinite(logs["servo_command"]).all()
