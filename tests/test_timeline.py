"""The scenario timeline: event validation and the CommandTimeline system's outputs."""
import numpy as np
import pytest
from pydrake.multibody.tree import BodyIndex

from seiko_drake.errors import ConfigError
from seiko_drake.layout import default_layout
from seiko_drake.timeline import (
    CommandTimeline, Contact, ExternalPush, Push, PushTo, Velocity, timeline_end,
    validate_timeline,
)

NORMAL_INDEX = tuple(default_layout().normal_index)


def _outputs(system, t, lambda_d=None):
    ctx = system.CreateDefaultContext()
    ctx.SetTime(t)
    if lambda_d is not None:
        system.GetInputPort("lambda_d").FixValue(ctx, lambda_d)
    names = ("velocity_command", "contact_desired", "push_mode", "push_force_rate")
    out = {n: system.GetOutputPort(n).Eval(ctx).copy() for n in names}
    out["applied_spatial_force"] = system.GetOutputPort("applied_spatial_force").Eval(ctx)
    return out


def test_timeline_ports_follow_the_robot_layout():
    system = CommandTimeline([])
    assert system.layout == default_layout()
    assert system.GetOutputPort("velocity_command").size() == 6 * 4
    assert system.GetInputPort("lambda_d").size() == 18
    assert NORMAL_INDEX == (5, 11, 14, 17)


def test_velocity_events_add_over_half_open_intervals():
    events = [
        Velocity(effector="left_hand", start_s=1.0, end_s=4.0, twist=[0, 0, 0, 0.05, 0, 0]),
        Velocity(effector="left_hand", start_s=2.0, end_s=3.0, twist=[0, 0, 0.1, 0, 0, 0.02]),
        Velocity(effector="right_foot", start_s=0.0, end_s=1.0, twist=[0, 0, 0, 0, 0, 0.03]),
    ]
    sys = CommandTimeline(events)
    lh, rf = 2 * 6, 1 * 6
    v = _outputs(sys, 0.5)["velocity_command"]
    assert v[rf + 5] == pytest.approx(0.03) and np.count_nonzero(v) == 1
    v = _outputs(sys, 1.0)["velocity_command"]   # start included, end excluded
    np.testing.assert_allclose(v[lh:lh + 6], [0, 0, 0, 0.05, 0, 0])
    assert v[rf + 5] == 0.0
    v = _outputs(sys, 2.5)["velocity_command"]
    np.testing.assert_allclose(v[lh:lh + 6], [0, 0, 0.1, 0.05, 0, 0.02])
    v = _outputs(sys, 3.999)["velocity_command"]
    np.testing.assert_allclose(v[lh:lh + 6], [0, 0, 0, 0.05, 0, 0])
    assert not np.any(_outputs(sys, 4.0)["velocity_command"])
    # A 500 Hz sample computed as 0.002 * 500 = 1.0000000000000002 or 0.9999999999 counts.
    assert _outputs(sys, 1.0 - 1e-12)["velocity_command"][lh + 3] == pytest.approx(0.05)


def test_contact_requests_hold_until_the_next_event():
    events = [Contact(effector="right_foot", time_s=3.0, enable=False),
              Contact(effector="right_foot", time_s=20.0, enable=True),
              Contact(effector="left_hand", time_s=5.0, enable=True)]
    sys = CommandTimeline(events)
    np.testing.assert_array_equal(_outputs(sys, 0.0)["contact_desired"], [-1, -1, -1, -1])
    np.testing.assert_array_equal(_outputs(sys, 3.0)["contact_desired"], [-1, 0, -1, -1])
    np.testing.assert_array_equal(_outputs(sys, 10.0)["contact_desired"], [-1, 0, 1, -1])
    np.testing.assert_array_equal(_outputs(sys, 25.0)["contact_desired"], [-1, 1, 1, -1])


def test_push_mode_and_rates():
    events = [Push(effector="left_hand", start_s=1.0, end_s=2.0, force_rate_n_per_s=8.0),
              PushTo(effector="right_hand", start_s=1.5, end_s=3.0, target_n=50.0,
                     time_constant_s=0.5, max_rate_n_per_s=10.0)]
    sys = CommandTimeline(events)
    lam = np.zeros(18)
    lam[NORMAL_INDEX[3]] = 47.0
    o = _outputs(sys, 1.2, lam)
    np.testing.assert_array_equal(o["push_mode"], [0, 0, 1, 0])
    np.testing.assert_allclose(o["push_force_rate"], [0, 0, 8, 0])
    o = _outputs(sys, 1.7, lam)
    np.testing.assert_array_equal(o["push_mode"], [0, 0, 1, 1])
    np.testing.assert_allclose(o["push_force_rate"], [0, 0, 8, (50 - 47) / 0.5])
    lam[NORMAL_INDEX[3]] = 10.0                      # far below: the rate saturates
    assert _outputs(sys, 2.5, lam)["push_force_rate"][3] == pytest.approx(10.0)
    lam[NORMAL_INDEX[3]] = 120.0
    assert _outputs(sys, 2.5, lam)["push_force_rate"][3] == pytest.approx(-10.0)
    o = _outputs(sys, 3.0, lam)
    assert not np.any(o["push_mode"]) and not np.any(o["push_force_rate"])
    # Outside its interval PushTo does not need lambda_d.
    assert not np.any(_outputs(sys, 0.5)["push_force_rate"])
    with pytest.raises(Exception, match="lambda_d"):
        _outputs(sys, 2.0)


def test_external_push_forces():
    events = [ExternalPush(body="torso_2_link", start_s=1.0, duration_s=0.1,
                           force=[40.0, 0.0, 0.0], point=[0.0, 0.0, 0.1])]
    sys = CommandTimeline(events, body_indices={"torso_2_link": BodyIndex(7)})
    assert sys.has_external_pushes and not sys.has_push_to
    assert _outputs(sys, 0.99)["applied_spatial_force"] == []
    forces = _outputs(sys, 1.05)["applied_spatial_force"]
    assert len(forces) == 1
    f = forces[0]
    assert int(f.body_index) == 7
    np.testing.assert_allclose(f.F_Bq_W.translational(), [40, 0, 0])
    np.testing.assert_allclose(f.F_Bq_W.rotational(), [0, 0, 0])
    np.testing.assert_allclose(f.p_BoBq_B, [0, 0, 0.1])
    assert _outputs(sys, 1.1)["applied_spatial_force"] == []
    with pytest.raises(ConfigError, match="body"):
        CommandTimeline(events)   # no body index given
    assert timeline_end(events) == pytest.approx(1.1)


@pytest.mark.parametrize("event, field", [
    (Velocity(effector="left_hnd"), "effector"),
    (Velocity(start_s=2.0, end_s=1.0), "end_s"),
    (Velocity(start_s=-1.0), "start_s"),
    (Velocity(twist=[0, 0, 0, 1]), "twist"),
    (Velocity(twist=[0, 0, 0, float("nan"), 0, 0]), "twist"),
    (Contact(time_s=-0.5), "time_s"),
    (Push(force_rate_n_per_s=float("inf")), "force_rate_n_per_s"),
    (PushTo(target_n=-5.0), "target_n"),
    (PushTo(time_constant_s=0.0), "time_constant_s"),
    (ExternalPush(duration_s=0.0), "duration_s"),
    (ExternalPush(force=[1.0, 2.0]), "force"),
])
def test_bad_events_are_rejected_naming_the_field(event, field):
    with pytest.raises(ConfigError, match=rf"timeline\[1\] \(!{type(event).__name__}\)\.{field}"):
        validate_timeline([Velocity(), event])


def test_duplicate_contact_events_are_rejected():
    with pytest.raises(ConfigError, match="already has a Contact event"):
        validate_timeline([Contact(effector="left_hand", time_s=1.0),
                           Contact(effector="left_hand", time_s=1.0, enable=False)])
