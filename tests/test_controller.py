"""SEIKO Controller: the flexible model, the feedback and torque laws, closed loop."""
import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from seiko_drake import se3
from seiko_drake.controller import ControllerConfig, ControllerInput, SeikoControllerCore
from seiko_drake.model import WholeBodyModel
from seiko_drake.static_solve import solve_static_equilibrium
from seiko_drake.systems.controller import DIAGNOSTICS_NAMES, SeikoController


@pytest.fixture(scope="module")
def model():
    return WholeBodyModel()


def standing_input(model, theta=None):
    q_d = model.default_configuration("left_foot", theta)
    sol = solve_static_equilibrium(model, q_d, ["left_foot", "right_foot"])
    lam = np.zeros(18)
    lam[:12] = sol.lambda_
    n = model.n
    return ControllerInput(q_d=q_d, theta_d_rate=np.zeros(n), lambda_d=lam,
                           lambda_d_rate=np.zeros(18), enabled=np.array([1.0, 1, 0, 0]),
                           lambda_read=lam.copy(), lambda_read_rate=np.zeros(18),
                           tau_read=np.zeros(n))


def test_run_init_converges_to_the_flexible_equilibrium(model):
    core = SeikoControllerCore(model)
    inp = standing_input(model)
    s = core.initial_state(inp)
    theta_cmd = inp.q_d[model.q_index]
    model.set_configuration(s.q)
    T, t = model.flexible_equilibrium(theta_cmd, ["left_foot", "right_foot", "left_hand",
                                                  "right_hand"], s.lam)
    assert np.max(np.abs(t)) < 1e-6          # the full equilibrium (5) holds
    # The joints deflect by tau / K under the load (the springs of eq. (4)).
    tau_f = model.K * (theta_cmd - s.q[model.q_index])
    assert np.max(np.abs(tau_f)) > 10.0
    # The feet stayed where they were.
    for e in ("left_foot", "right_foot"):
        np.testing.assert_allclose(model.effector_pose(e, s.q)[1],
                                   model.effector_pose(e, inp.q_d)[1], atol=1e-9)
    assert s.lam[5] + s.lam[11] == pytest.approx(model.total_mass * 9.81, rel=1e-9)


def test_feedback_law_and_its_sign(model):
    core = SeikoControllerCore(model, ControllerConfig(Kp=0.5, Kd=0.02))
    inp = standing_input(model)
    inp.lambda_read = inp.lambda_d - 10.0
    inp.lambda_read_rate = np.full(18, 100.0)
    inp.lambda_d_rate = np.full(18, 1.0)
    eff = core.effort_rate(inp)
    # (10) in rate form with the implementation's + sign on Kd (docs/decisions.md#damping-sign).
    np.testing.assert_allclose(eff, 1.0 + 0.5 * 10.0 + 0.02 * 100.0)
    core_paper = SeikoControllerCore(model, ControllerConfig(Kp=0.5, Kd=0.02,
                                                             damping_sign=-1.0))
    np.testing.assert_allclose(core_paper.effort_rate(inp), 1.0 + 5.0 - 2.0)


def test_a_held_contact_stops_integrating_its_feedback(model):
    # The health monitor's freeze: the held contact's rows get lambda_dot_d only, so
    # lambda_flex keeps the correction it had; the others keep their feedback (10).
    core = SeikoControllerCore(model, ControllerConfig(Kp=0.5, Kd=0.02))
    inp = standing_input(model)
    inp.lambda_read = inp.lambda_d - 10.0
    inp.lambda_read_rate = np.full(18, 100.0)
    inp.lambda_d_rate = np.full(18, 1.0)
    inp.feedback_hold = np.array([False, True, False, False])
    eff = core.effort_rate(inp)
    np.testing.assert_allclose(eff[6:12], 1.0)                    # right foot: held
    np.testing.assert_allclose(eff[:6], 1.0 + 5.0 + 2.0)          # left foot: (10)


def test_torque_law_tightens_and_recovers(model):
    cfg = ControllerConfig(torque_trigger_ratio=0.6)
    core = SeikoControllerCore(model, cfg)
    inp = standing_input(model)
    s = core.initial_state(inp)
    j = model.joint_names.index("arm_left_4_joint")
    inp.tau_read = np.zeros(model.n)
    inp.tau_read[j] = 0.7 * model.effort[j]   # over the 0.6 trigger
    s.tau_read_filtered[j] = 0.7 * model.effort[j]
    s2, _ = core.step(s, inp)
    assert s2.tau_max[j] == pytest.approx(abs(s.tau_f[j]) + 1.0)   # eps1 = 1 N m (law (12))
    other = [i for i in range(model.n) if i != j]
    np.testing.assert_array_equal(s2.tau_max[other], model.effort[other])
    inp.tau_read[j] = 0.0
    s3 = s2
    for _ in range(200):   # 0.4 s: the 2 Hz filter drops the ratio under 0.5
        s3, _ = core.step(s3, inp)
    assert s3.tau_max[j] > s2.tau_max[j]
    assert s3.tau_max[j] <= s2.tau_max[j] + 200 * 10.0 * 0.002 + 1e-9   # eps2 = 10 N m/s


def test_structure_and_disabled_variant(model):
    dut = SeikoController(model=model)
    outputs = {dut.get_output_port(i).get_name(): dut.get_output_port(i).size()
               for i in range(dut.num_output_ports())}
    assert outputs == {"desired_state": 50, "lambda_flex": 18, "tau_flex": 25,
                       "wrench_rate": 18, "enabled": 4, "integrating": 1,
                       "diagnostics": len(DIAGNOSTICS_NAMES)}
    assert dut.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == pytest.approx(0.002)
    core = SeikoControllerCore(model, ControllerConfig(enabled=False))
    inp = standing_input(model)
    inp.theta_d_rate = np.full(model.n, 0.1)
    s = core.initial_state(inp)
    for _ in range(5):
        s, tick = core.step(s, inp)
    theta, rate = core.theta_cmd(s, inp.q_d[model.q_index], inp.theta_d_rate)
    np.testing.assert_allclose(theta, inp.q_d[model.q_index] + 0.006 * 0.1)  # theta_d_ahead
    assert np.all(s.o == 0.0)


def test_prediction_matches_the_plant_static_equilibrium(model):
    """For a held theta_cmd, the predicted (q_flex, lambda_flex) is what the simulated
    plant (same model, no errors) settles to: normal forces within 2 %, base within 2 mm."""
    from seiko_drake.station import RobotStation
    core = SeikoControllerCore(model)
    inp = standing_input(model)
    s = core.initial_state(inp)
    theta_cmd = model.robot.default_posture.copy()
    theta_cmd[model.joint_names.index("arm_left_2_joint")] += 0.3    # arm out: CoM left
    theta_cmd[model.joint_names.index("torso_2_joint")] += 0.1       # lean forward
    for _ in range(20):
        core.run_init(s, theta_cmd)
    predicted = np.array([s.lam[5], s.lam[11]])

    station = RobotStation()
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    src = builder.AddSystem(ConstantVectorSource(np.concatenate([theta_cmd, np.zeros(25)])))
    builder.Connect(src.get_output_port(), st.GetInputPort("desired_state"))
    sim = Simulator(builder.Build())
    # Start the plant in the predicted flexible equilibrium (so the comparison does not
    # depend on the touchdown history that friction would lock in). The model's world has
    # the left sole at its origin; the simulator's has it at X_WsL.
    plant = station.plant
    pc = plant.GetMyContextFromRoot(sim.get_mutable_context())
    X_WsL = plant.GetBodyByName("left_sole_link").EvalPoseInWorld(pc)
    R, p = se3.quat_to_rotation(s.q[0:4]), s.q[4:7]
    X_WmB = RigidTransform(RotationMatrix(R), p)
    for name, angle in zip(model.joint_names, s.q[model.q_index]):
        plant.GetJointByName(name).set_angle(pc, angle)
    plant.SetFreeBodyPose(pc, plant.GetBodyByName("base_link"), X_WsL.multiply(X_WmB))
    measured = []
    for k in range(40):
        sim.AdvanceTo(2.0 + 0.025 * k)
        sc = st.GetMyContextFromRoot(sim.get_context())
        measured.append([st.GetOutputPort("wrench_left_foot").Eval(sc)[5],
                         st.GetOutputPort("wrench_right_foot").Eval(sc)[5]])
    measured = np.mean(measured, axis=0)
    # The perturbation must matter for the test to mean something. (A perturbation that
    # stresses the closed leg chain, e.g. +0.02 rad of hip roll, is relieved in the plant by
    # slow frictional creep of the soles, which the quasi-static model does not have.)
    assert abs(predicted[0] - predicted[1]) > 40.0
    np.testing.assert_allclose(predicted, measured, rtol=0.02)
    X_WsB = plant.GetBodyByName("base_link").EvalPoseInWorld(pc)
    assert np.linalg.norm(X_WsB.translation() - X_WsL.multiply(X_WmB).translation()) < 2e-3


def _closed_loop(enabled, duration, sample_dt=0.1):
    from seiko_drake.pipeline import add_seiko_pipeline
    from seiko_drake.station import ModelErrors, StationConfig, RobotStation
    # 6.3 kg unmodelled (the paper's real-robot mass error), 0.1 m left of the torso: it
    # loads the left foot.
    cfg = StationConfig(model_errors=ModelErrors(torso_extra_mass_kg=6.3,
                                                 torso_mass_offset_m=[0.0, 0.1, 0.1]))
    station = RobotStation(cfg)
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    p = add_seiko_pipeline(builder, st, controller=ControllerConfig(enabled=enabled))
    sim = Simulator(builder.Build())
    ctx = sim.get_mutable_context()
    times, errors, commands = [], [], []
    lo, hi = station.robot.lower, station.robot.upper
    t = 0.0
    while t < duration - 1e-9:
        t += 0.002
        sim.AdvanceTo(t)
        cmd = p.controller.GetOutputPort("desired_state").Eval(
            p.controller.GetMyContextFromRoot(ctx))[:25]
        commands.append(cmd.copy())
        if abs(t / sample_dt - round(t / sample_dt)) < 1e-6:
            sc = st.GetMyContextFromRoot(ctx)
            f = [st.GetOutputPort("wrench_left_foot").Eval(sc)[5],
                 st.GetOutputPort("wrench_right_foot").Eval(sc)[5]]
            lam = p.retargeting.GetOutputPort("lambda_d").Eval(
                p.retargeting.GetMyContextFromRoot(ctx))
            # The per-foot error once the common unmodelled weight is split equally,
            # i.e. the error of the load distribution (the total cannot match lambda_d:
            # the model does not know the 6.3 kg).
            errors.append((f[0] - f[1]) / 2 - (lam[5] - lam[11]) / 2)
            times.append(t)
    commands = np.array(commands)
    assert np.all(np.isfinite(commands))
    # No command jump a servo cannot follow: docs/algorithm.md#command-jump-bound,
    # |d cmd| per tick <= dt * range / 0.75 s.
    jump = np.max(np.abs(np.diff(commands, axis=0)), axis=0)
    assert np.all(jump <= 0.002 * (hi - lo) / 0.75), jump
    diag = p.controller.GetOutputPort("diagnostics").Eval(p.controller.GetMyContextFromRoot(ctx))
    assert diag[DIAGNOSTICS_NAMES.index("qp_num_failures")] == 0
    assert station.base_tilt(station.plant.GetMyContextFromRoot(ctx)) < np.radians(5)
    return np.array(times), np.array(errors)


@pytest.mark.slow
def test_closed_loop_tracks_the_load_distribution_with_unmodelled_mass():
    start = ControllerConfig().start_time_s      # the Controller resets at 0.5 s
    t, err = _closed_loop(True, start + 4.0)
    t_ol, err_ol = _closed_loop(False, 2.0)
    print("with controller", np.round(err, 1))
    print("open loop", np.round(err_ol, 1))
    assert np.all(np.abs(err_ol[t_ol >= 1.0]) > 20.0)     # open loop: off by the error
    # Converged within 5 N in 3 s of the Controller's start, and stays there.
    assert np.all(np.abs(err[t >= start + 3.0]) <= 5.0)


def _reach_with_load(torque_limits, duration):
    """Right ball hand driven forward at 5 cm/s with an unmodelled 9 kg load (the far-reach
    set-up of paper Fig. 6), trigger ratio 0.6; measured torque ratios every 0.1 s."""
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from seiko_drake.pipeline import add_seiko_pipeline
    from seiko_drake.station import HandLoad, ModelErrors, StationConfig, RobotStation
    station = RobotStation(StationConfig(model_errors=ModelErrors(
        hand_loads=[HandLoad(effector="right_hand", mass_kg=9.0, time_s=0.0)])))
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    p = add_seiko_pipeline(builder, st, controller=ControllerConfig(
        torque_limits=torque_limits, torque_trigger_ratio=0.6))
    v = np.zeros((24, 3))
    v[18 + 3, 1] = 0.05
    src = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold([0, 2.5, 99], v)))
    builder.Connect(src.get_output_port(), p.retargeting.GetInputPort("velocity_command"))
    sim = Simulator(builder.Build())
    ratios, previous, worst_jump = [], None, 0.0
    robot = station.robot
    jump_limit = 0.002 * (robot.upper - robot.lower) / 0.75   # the command-jump bound
    for k in range(1, int(round(duration / 0.002)) + 1):
        sim.AdvanceTo(0.002 * k)
        cmd = p.controller.GetOutputPort("desired_state").Eval(
            p.controller.GetMyContextFromRoot(sim.get_context()))[:robot.n]
        assert np.all(np.isfinite(cmd))
        if previous is not None:
            worst_jump = max(worst_jump, np.max(np.abs(cmd - previous) / jump_limit))
        previous = cmd.copy()
        if k % 50 == 0:   # every 0.1 s
            sc = st.GetMyContextFromRoot(sim.get_context())
            ratios.append(np.abs(st.GetOutputPort("joint_torque").Eval(sc)) / robot.effort)
    # Every tick: no command jump larger than the servo can follow.
    assert worst_jump <= 1.0, worst_jump
    return np.arange(1, len(ratios) + 1) * 0.1, np.array(ratios), station


@pytest.mark.slow
def test_torque_limit_law_brings_the_measured_ratio_back():
    t, ratio, station = _reach_with_load(True, 14.0)
    _, ratio_off, _ = _reach_with_load(False, 14.0)
    # Smooth over 0.5 s as the law's own 2 Hz filter does.
    kernel = np.ones(5) / 5
    smooth = np.array([np.convolve(r, kernel, mode="same") for r in ratio.T]).T
    smooth_off = np.array([np.convolve(r, kernel, mode="same") for r in ratio_off.T]).T
    crossed = np.argwhere(smooth[:, :] > 0.6)
    assert crossed.size, "the reach never drove a joint past the 0.6 trigger"
    k0, j = crossed[0]
    print("trigger", station.robot.joint_names[j], "at", t[k0])
    after = t >= t[k0] + 2.0
    assert np.max(smooth[after & (t <= 13.5), j]) <= 0.6 + 0.05
    # Without (11i) and (12) the same joint goes further past the trigger.
    assert np.max(smooth_off[after & (t <= 13.5)]) > 0.6 + 0.05
