"""!MoveTo pose targets and state-sequenced !Contact events (docs/scenarios.md)."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from seiko_drake.errors import ConfigError
from seiko_drake.model import WholeBodyModel
from seiko_drake.scenario import load_scenario
from seiko_drake.sequencing import move_target, pose_from_list
from seiko_drake.systems.retargeting import SeikoRetargeting
from seiko_drake.timeline import (
    CommandTimeline, Contact, MoveTo, Velocity, When, validate_timeline,
)

COMMANDS = ("velocity_command", "contact_desired", "pose_command", "pose_command_active",
            "push_mode", "push_force_rate")


@pytest.fixture(scope="module")
def model():
    return WholeBodyModel()


def test_move_target_frames():
    X_WM = pose_from_list([0.0, 0.085, 0.0])      # model world: the left sole
    X_M0 = pose_from_list([0.1, -0.2, 0.05, 0.0, 0.0, np.pi / 2])
    world = MoveTo(pose=[0.3, 0.0, 0.1])          # absolute in W, start orientation kept
    X = move_target(world, X_M0, X_WM)
    np.testing.assert_allclose(X[:3, 3], [0.3, -0.085, 0.1], atol=1e-12)
    np.testing.assert_allclose(X[:3, :3], X_M0[:3, :3], atol=1e-12)
    offset = MoveTo(offset=[0.1, 0.0, 0.0])       # along W's x
    np.testing.assert_allclose(move_target(offset, X_M0, X_WM)[:3, 3], [0.2, -0.2, 0.05],
                               atol=1e-12)
    current = MoveTo(offset=[0.1, 0.0, 0.0], frame="current")   # along the effector's x
    np.testing.assert_allclose(move_target(current, X_M0, X_WM)[:3, 3], [0.1, -0.1, 0.05],
                               atol=1e-12)


@pytest.mark.parametrize("event, match", [
    (MoveTo(), "exactly one of pose and offset"),
    (MoveTo(pose=[0, 0, 0], offset=[0, 0, 0]), "exactly one of pose and offset"),
    (MoveTo(offset=[0, 0]), r"\.offset must be"),
    (MoveTo(offset=[0, 0, 0], frame="base"), r"\.frame must be"),
    (MoveTo(offset=[0, 0, 0], max_speed=0.0), r"\.max_speed must be > 0"),
    (Contact(effector="right_foot", when=When()), "needs near_target_m"),
    (Contact(effector="right_foot", when=When(normal_force_n=-1.0)), "normal_force_n"),
    (Contact(effector="left_hand", when=When(near_target_m=0.01)), "has no !MoveTo"),
    (Contact(effector="left_hand", when=When(normal_force_n=1.0, of="tail")), r"when\.of"),
    (Contact(effector="left_hand", when=When(near_target_m=0.01, of="left_foot")),
     "left_foot has no !MoveTo"),
])
def test_bad_sequenced_events_are_rejected(event, match):
    with pytest.raises(ConfigError, match=match):
        validate_timeline([Velocity(), event])


def test_sequenced_events_load_from_yaml():
    s = load_scenario(overrides="""
pipeline: {enabled: true}
timeline:
  - !MoveTo {effector: right_foot, start_s: 1.0, offset: [0.2, 0, 0.05], max_speed: 0.05}
  - !Contact {effector: right_foot, time_s: 1.0, when: {near_target_m: 0.002}}
  - !Contact {effector: left_hand, time_s: 2.0, when: {normal_force_n: 20}}
""")
    move, near, force = s.timeline
    assert isinstance(move, MoveTo) and move.offset == [0.2, 0.0, 0.05]
    assert near.when.near_target_m == 0.002 and near.when.normal_force_n is None
    assert force.when.normal_force_n == 20.0
    with pytest.raises(ConfigError, match="need the robot's model"):
        CommandTimeline(s.timeline)


def _timeline_alone(model, events):
    tl = CommandTimeline(events, model=model)
    ctx = tl.CreateDefaultContext()
    q = model.default_configuration("left_foot")
    tl.get_input_port_q_d().FixValue(ctx, q)
    return tl, ctx, q


def _tick(tl, ctx, t):
    ctx.SetTime(t)
    x = tl.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).get_value().copy()
    ctx.SetDiscreteState(0, x)


def test_move_waits_for_a_free_effector_and_normal_force_triggers(model):
    events = [MoveTo(effector="right_foot", start_s=1.0, offset=[0.0, 0.0, 0.04]),
              Contact(effector="left_hand", time_s=0.5, when=When(normal_force_n=20.0))]
    tl, ctx, q = _timeline_alone(model, events)
    cs = np.zeros(12)
    cs[:2] = 1.0                                   # both feet enabled
    tl.get_input_port_contact_state().FixValue(ctx, cs)
    lam = np.zeros(18)
    lam[14] = 19.0                                 # left hand normal force, below 20 N
    tl.get_input_port_lambda_measured().FixValue(ctx, lam)
    for t in (0.998, 1.0, 1.002):
        _tick(tl, ctx, t)
    assert not tl.GetOutputPort("pose_command_active").Eval(ctx).any()   # foot enabled
    assert tl.GetOutputPort("contact_desired").Eval(ctx)[2] == -1.0
    cs[1] = 0.0                                    # the right foot released
    tl.get_input_port_contact_state().FixValue(ctx, cs)
    lam[14] = 21.0
    tl.get_input_port_lambda_measured().FixValue(ctx, lam)
    _tick(tl, ctx, 2.0)
    ctx.SetTime(2.4)                               # 0.4 s at 0.05 m/s: 2 of 4 cm up
    np.testing.assert_array_equal(tl.GetOutputPort("pose_command_active").Eval(ctx),
                                  [0, 1, 0, 0])
    _, p0 = model.effector_pose("right_foot", q)
    pose = tl.GetOutputPort("pose_command").Eval(ctx)[7:14]
    np.testing.assert_allclose(pose[4:], p0 + [0, 0, 0.02], atol=1e-12)
    np.testing.assert_array_equal(tl.GetOutputPort("contact_desired").Eval(ctx),
                                  [-1, -1, 1, -1])   # fired at t = 2.0 on 21 N


def test_when_of_reads_another_effectors_force(model):
    """``when: {of: right_foot, normal_force_n: 300}`` on the left foot's release: it
    waits for the right foot's measured normal force, not the left's."""
    events = [Contact(effector="left_foot", time_s=0.5, enable=False,
                      when=When(normal_force_n=300.0, of="right_foot"))]
    tl, ctx, _ = _timeline_alone(model, events)
    cs = np.zeros(12)
    cs[:2] = 1.0
    tl.get_input_port_contact_state().FixValue(ctx, cs)
    lam = np.zeros(18)
    lam[5], lam[11] = 800.0, 299.0                 # left carries 800 N, right 299 N
    tl.get_input_port_lambda_measured().FixValue(ctx, lam)
    _tick(tl, ctx, 1.0)
    assert tl.GetOutputPort("contact_desired").Eval(ctx)[0] == -1.0
    lam[11] = 301.0
    tl.get_input_port_lambda_measured().FixValue(ctx, lam)
    _tick(tl, ctx, 1.002)
    assert tl.GetOutputPort("contact_desired").Eval(ctx)[0] == 0.0


def test_conditional_contacts_of_one_effector_fire_in_order(model):
    """A conditional Contact waits for its effector's previous Contact event: the second
    one (enable on 20 N) holds already at t = 0.5 but fires only after the first
    (disable, when the right foot reads 300 N)."""
    events = [Contact(effector="left_hand", time_s=0.5, enable=False,
                      when=When(normal_force_n=300.0, of="right_foot")),
              Contact(effector="left_hand", time_s=0.5, enable=True,
                      when=When(normal_force_n=20.0))]
    tl, ctx, _ = _timeline_alone(model, events)
    tl.get_input_port_contact_state().FixValue(ctx, np.zeros(12))
    lam = np.zeros(18)
    lam[14] = 25.0                                 # the left hand reads 25 N
    tl.get_input_port_lambda_measured().FixValue(ctx, lam)
    _tick(tl, ctx, 1.0)
    assert tl.GetOutputPort("contact_desired").Eval(ctx)[2] == -1.0   # neither fired
    lam[11] = 301.0
    tl.get_input_port_lambda_measured().FixValue(ctx, lam)
    _tick(tl, ctx, 1.002)
    ctx.SetTime(1.003)
    assert tl.GetOutputPort("contact_desired").Eval(ctx)[2] == 0.0    # the first
    _tick(tl, ctx, 1.004)
    ctx.SetTime(1.005)
    assert tl.GetOutputPort("contact_desired").Eval(ctx)[2] == 1.0    # then the second


def test_a_chain_with_equal_events_waits_for_its_own_predecessor(model):
    """The stairs' chains repeat an event with equal fields (an enable on 20 N before and
    after a release): the last release waits for the second enable, not the first."""
    enable = dict(effector="left_hand", time_s=0.5, enable=True,
                  when=When(normal_force_n=20.0))
    release = dict(effector="left_hand", time_s=0.5, enable=False,
                   when=When(normal_force_n=300.0, of="right_foot"))
    events = [Contact(**enable), Contact(**release), Contact(**enable), Contact(**release)]
    tl, ctx, _ = _timeline_alone(model, events)
    tl.get_input_port_contact_state().FixValue(ctx, np.zeros(12))
    lam = np.zeros(18)
    lam[14], lam[11] = 25.0, 301.0       # both conditions hold throughout
    tl.get_input_port_lambda_measured().FixValue(ctx, lam)
    desired = []
    for k in range(5):
        _tick(tl, ctx, 1.0 + 0.002 * k)
        ctx.SetTime(1.001 + 0.002 * k)
        desired.append(tl.GetOutputPort("contact_desired").Eval(ctx)[2])
    assert desired == [1.0, 0.0, 1.0, 0.0, 0.0]    # one event per tick, in file order


def test_an_enable_counts_only_its_approach_move_not_a_lift_before_it(model):
    """Released, the left hand still reads 15 N and its first move is a 4 mm lift: the
    enable (within 2 cm, 5 N) must not fire on that lift's target, only on the approach
    listed just before it (the lowering, latched once the lift has ended its line)."""
    events = [Contact(effector="left_hand", time_s=0.5, enable=False),
              MoveTo(effector="left_hand", start_s=0.5, offset=[0.0, 0.0, 0.004],
                     max_speed=0.002),
              MoveTo(effector="left_hand", start_s=0.5, offset=[0.0, 0.0, -0.004],
                     max_speed=0.002, after_previous_m=0.01),
              Contact(effector="left_hand", time_s=0.5, enable=True,
                      when=When(near_target_m=0.02, normal_force_n=5.0))]
    tl, ctx, _ = _timeline_alone(model, events)
    tl.get_input_port_contact_state().FixValue(ctx, np.zeros(12))   # the hand free
    lam = np.zeros(18)
    lam[14] = 15.0                       # still loaded: the lift has not unloaded it
    tl.get_input_port_lambda_measured().FixValue(ctx, lam)
    fired = []
    for t in np.arange(1.0, 3.1, 0.002):          # the lift: 2 s from t = 1.0
        _tick(tl, ctx, t)
        ctx.SetTime(t + 0.001)
        fired.append(tl.GetOutputPort("contact_desired").Eval(ctx)[2] == 1.0)
    t_fired = 1.0 + 0.002 * fired.index(True)
    assert 3.0 - 1e-9 <= t_fired <= 3.01    # after the lift's line, not at its latch


def test_move_to_ends_within_1_mm_through_the_command_filters(model):
    """Open loop (the Retargeting alone): the left hand moves 10 cm forward and 5 cm up
    at 5 cm/s, then its contact is enabled once within 1 mm of the target."""
    events = [MoveTo(effector="left_hand", start_s=0.5, offset=[0.10, 0.0, 0.05],
                     max_speed=0.05),
              Contact(effector="left_hand", time_s=0.5, when=When(near_target_m=0.001))]
    b = DiagramBuilder()
    rt = b.AddSystem(SeikoRetargeting(model=model))
    tl = b.AddSystem(CommandTimeline(events, model=WholeBodyModel(), layout=rt.layout))
    for name in COMMANDS:
        b.Connect(tl.GetOutputPort(name), rt.GetInputPort(name))
    b.Connect(rt.get_output_port_lambda_d(), tl.get_input_port_lambda_d())
    b.Connect(rt.get_output_port_q_d(), tl.get_input_port_q_d())
    b.Connect(rt.get_output_port_contact_state(), tl.get_input_port_contact_state())
    diagram = b.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(6.0)
    s = rt.state_of(diagram.GetSubsystemContext(rt, sim.get_context()))
    x = tl.sequencing_state(diagram.GetSubsystemContext(tl, sim.get_context()))
    target = tl.move_targets(x)["left_hand"]
    p_start = x[10:13]                             # latched from q_d at the start
    np.testing.assert_allclose(target[:3, 3], p_start + [0.10, 0.0, 0.05], atol=1e-12)
    _, p = model.effector_pose("left_hand", s.q)
    err = np.linalg.norm(p - target[:3, 3])
    assert err < 1e-3, err
    assert s.enabled[2]                            # the conditional contact fired
    fired = x[-1]
    assert 0.5 + 0.112 / 0.05 < fired < 6.0        # after the line (|d| = 11.2 cm)
