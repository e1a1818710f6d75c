"""The SeikoRetargeting LeafSystem: structure, ticking, and open loop on the station."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from seiko_drake.systems.retargeting import SeikoRetargeting


@pytest.fixture(scope="module")
def dut():
    return SeikoRetargeting()


def test_structure(dut):
    n = dut.core.n
    inputs = {dut.get_input_port(i).get_name(): dut.get_input_port(i).size()
              for i in range(dut.num_input_ports())}
    assert inputs == {"velocity_command": 24, "admittance_velocity": 24, "pose_command": 28,
                      "pose_command_active": 4, "contact_desired": 4, "push_mode": 4,
                      "push_force_rate": 4, "lambda_measured": 18}
    outputs = {dut.get_output_port(i).get_name(): dut.get_output_port(i).size()
               for i in range(dut.num_output_ports())}
    assert outputs == {"q_d": 32, "theta_d": n, "theta_d_rate": n, "lambda_d": 18,
                       "lambda_d_rate": 18, "tau_d": n, "contact_state": 12, "contact_frames": 36,
                       "desired_state": 2 * n, "diagnostics": len(dut.diagnostics_names)}
    attr = dut.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attr.period_sec() == pytest.approx(0.002) and attr.offset_sec() == 0.0
    # Outputs come from the state only (no direct feedthrough: a one-tick delay).
    for i in range(dut.num_input_ports()):
        for j in range(dut.num_output_ports()):
            assert not dut.HasDirectFeedthrough(i, j)


def test_unconnected_inputs_hold_the_initial_posture(dut):
    ctx = dut.CreateDefaultContext()
    theta0 = dut.GetOutputPort("theta_d").Eval(ctx).copy()
    np.testing.assert_allclose(theta0, dut.core.model.robot.default_posture, atol=1e-12)
    for _ in range(5):
        ctx.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(ctx))
    d = dut.GetOutputPort("diagnostics").Eval(ctx)
    assert d[dut.diagnostics_names.index("qp_num_solves")] == 5
    assert d[dut.diagnostics_names.index("qp_num_failures")] == 0
    assert d[dut.diagnostics_names.index("base_residual_norm")] < 1e-6
    cs = dut.GetOutputPort("contact_state").Eval(ctx)
    np.testing.assert_array_equal(cs[:4], [1, 1, 0, 0])


def test_velocity_command_through_the_port(dut):
    ctx = dut.CreateDefaultContext()
    s = dut.state_of(ctx)
    s.ramp[0] = 1.0
    dut.set_state(ctx, s)
    v = np.zeros(24)
    v[2 * 6 + 3] = 0.05            # left hand, +x
    dut.GetInputPort("velocity_command").FixValue(ctx, v)
    model = dut.core.model
    _, p0 = model.effector_pose("left_hand", dut.GetOutputPort("q_d").Eval(ctx))
    for _ in range(250):
        ctx.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(ctx))
    _, p1 = model.effector_pose("left_hand", dut.GetOutputPort("q_d").Eval(ctx))
    assert p1[0] - p0[0] > 0.01
    ds = dut.GetOutputPort("desired_state").Eval(ctx)
    assert np.all(np.isfinite(ds))
    theta = dut.GetOutputPort("theta_d").Eval(ctx)
    rate = dut.GetOutputPort("theta_d_rate").Eval(ctx)
    np.testing.assert_allclose(ds[:25], theta + 0.006 * rate)   # look-ahead


def test_open_loop_on_the_station_moves_the_hand_and_stays_up():
    """Retargeting only (no Controller): its look-ahead command drives the PD servos."""
    from seiko_drake.station import RobotStation
    station = RobotStation()
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    rt = builder.AddSystem(SeikoRetargeting())
    v = np.zeros(24)
    v[2 * 6 + 5] = 0.05             # left hand up at 5 cm/s
    src = builder.AddSystem(ConstantVectorSource(v))
    builder.Connect(src.get_output_port(), rt.GetInputPort("velocity_command"))
    builder.Connect(rt.GetOutputPort("desired_state"), st.GetInputPort("desired_state"))
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    pc = station.plant.GetMyContextFromRoot(ctx)
    hand = station.plant.GetBodyByName("left_hand_frame")
    h0 = station.base_height(pc)
    sim.AdvanceTo(2.5)   # past the 2 s start-up ramp
    p0 = hand.EvalPoseInWorld(pc).translation().copy()
    sim.AdvanceTo(3.5)
    p1 = hand.EvalPoseInWorld(pc).translation()
    # The real hand follows the commanded 5 cm/s (within 1 cm/s: servo flexibility).
    assert p1[2] - p0[2] == pytest.approx(0.05, abs=0.01)
    assert abs(p1[0] - p0[0]) < 0.01 and abs(p1[1] - p0[1]) < 0.01
    assert abs(station.base_height(pc) - h0) < 0.02
    assert station.base_tilt(pc) < np.radians(3)
