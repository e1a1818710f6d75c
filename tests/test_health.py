"""The health monitor's logic (seiko_drake.health): each check and its policy, on
hand-made inputs (no simulation)."""
import dataclasses
import math

import numpy as np
import pytest

from seiko_drake.errors import ConfigError
from seiko_drake.health import HealthConfig, HealthCore, HealthInput
from seiko_drake.layout import EffectorLayout

LAY = EffectorLayout([("left_foot", "plane"), ("right_foot", "plane"),
                      ("left_hand", "point"), ("right_hand", "point")])
N = 4                       # joints
DT = 0.002
WEIGHT = 900.0
FOOT, HAND = LAY.slot("left_foot"), LAY.slot("left_hand")


def _core(**config):
    return HealthCore(LAY, weight_n=WEIGHT, velocity_limit=np.full(N, 5.0),
                      config=HealthConfig(**config), dt=DT,
                      joint_names=[f"j{i}" for i in range(N)])


def _input(t, k=0, **kw) -> HealthInput:
    """Standing on both feet (450 N each, the model agreeing), hands free and reading 0;
    ``k`` makes every reading move a little (a live sensor)."""
    read = np.zeros(LAY.wrench_size)
    for slot in (FOOT, LAY.slot("right_foot")):
        read[slot.wrench] = [0.1, 0.2, 0.0, 1.0, 2.0, 450.0 + 1e-3 * k]
    force_W = np.zeros((LAY.count, 3))
    force_W[:2, 2] = 450.0
    d = dict(t=t, read=read, force_W=force_W,
             lambda_flex=read.copy(), enabled=np.array([True, True, False, False]),
             disabling=np.zeros(LAY.count, bool),
             integrating=True, joint_position=np.full(N, 0.1) + 1e-6 * k,
             joint_torque=np.full(N, 5.0) + 1e-6 * k, velocity=np.zeros(6 * LAY.count),
             pose_active=np.zeros(LAY.count, bool), contact_desired=np.full(LAY.count, -1.0),
             push_mode=np.zeros(LAY.count), lambda_d=read.copy(), qp_streak=0)
    d.update(kw)
    return HealthInput(**d)


def _run(core, ticks, make=None, s=None):
    """Steps ``ticks`` ticks from t = 0; ``make(t, k)`` gives the input (default
    nominal); returns the state and every event."""
    s = core.initial_state() if s is None else s
    events = []
    for k in range(ticks):
        t = k * DT
        s, new = core.step(s, (make or (lambda t, k: _input(t, k)))(t, k))
        events += new
    return s, events


def test_nominal_standing_has_no_event():
    s, events = _run(_core(), 500)
    assert events == [] and not s.dropped.any() and math.isnan(s.fade_from)


def test_a_nan_on_one_ft_is_replaced_by_the_model_at_once_and_dropped():
    core = _core()
    s, _ = _run(core, 10)
    inp = _input(0.02, 10)
    inp.read[FOOT.wrench] = np.nan
    inp.lambda_flex[FOOT.wrench] = [0, 0, 0, 0, 0, 440.0]
    # The same tick, before the monitor's update: the feedback reads the model.
    fb = core.feedback_wrench(s, inp.read, inp.lambda_flex, inp.enabled)
    np.testing.assert_array_equal(fb[FOOT.wrench], [0, 0, 0, 0, 0, 440.0])
    assert np.isfinite(fb).all()
    s, events = core.step(s, inp)
    assert [(e["what"], e["target"], e["action"]) for e in events] == [
        ("ft_nonfinite", "left_foot", "drop_ft"),
        ("integrators_frozen", "left_foot", "freeze")]
    assert s.dropped[FOOT.index] and not core.trusted(s, inp.read)[FOOT.index]
    # The Controller's feedback on that contact is held (its integrator frozen), only.
    assert core.feedback_hold(s).tolist() == [True, False, False, False]
    # Plausible again for readmit_s (0.2 s): readmitted, once, and released.
    s, events = _run(core, 150, lambda t, k: _input(0.022 + t, 20 + k), s)
    assert [e["what"] for e in events] == ["ft_readmitted"] and not s.dropped.any()
    assert not core.feedback_hold(s).any()
    assert events[0]["t"] == pytest.approx(0.222, abs=DT + 1e-9)


def test_a_dropout_of_the_pushing_hand_drops_it_and_ends_the_push():
    core = _core()

    def pushing(t, k, zero=False):
        inp = _input(t, k, push_mode=np.array([0, 0, 1.0, 0]))
        inp.enabled[HAND.index] = True
        inp.read[HAND.wrench] = [0.0, 0.0, 0.0] if zero else [1.0, 0.5, 75.0 + 1e-3 * k]
        inp.lambda_flex[HAND.wrench] = inp.lambda_d[HAND.wrench] = [0, 0, 75.0]
        return inp
    s, events = _run(core, 50, pushing)
    assert events == []
    s, events = core.step(s, pushing(0.1, 50, zero=True))
    assert [(e["what"], e["action"]) for e in events] == [
        ("ft_dropout", "drop_ft"), ("integrators_frozen", "freeze"),
        ("push_ended", "end_push")]
    inp = pushing(0.102, 51, zero=True)
    _, _, _, mode, rate = core.commands(s, inp.velocity, inp.pose_active,
                                        inp.contact_desired, np.array([0, 0, 1.0, 0]),
                                        np.array([0, 0, 10.0, 0]), inp.lambda_d)
    # Toward the 15 N touch at the push's own bang-bang limit: -10 N/s.
    assert mode[HAND.index] == 1.0 and rate[HAND.index] == pytest.approx(-10.0)
    fb = core.feedback_wrench(s, inp.read, inp.lambda_flex, inp.enabled)
    np.testing.assert_array_equal(fb[HAND.wrench], [0, 0, 75.0])


def _frozen_foot(k_freeze, flex_rate, noise=0.0, raw=True):
    """The left foot's reading frozen from tick k_freeze (raw sensor frame: the raw F/T
    input, else the ReadModel's reading), the flexible model's normal moving at
    ``flex_rate`` N per tick; ``noise``: a live reading's noise (std, N)."""
    rng = np.random.default_rng(0)

    def make(t, k):
        inp = _input(t, k)
        inp.lambda_flex[FOOT.normal] = 450.0 + flex_rate * k
        live = inp.read[FOOT.wrench] + noise * rng.standard_normal(6)
        value = _input(0.0, k_freeze).read[FOOT.wrench] if k >= k_freeze else live
        if raw:
            inp.raw_ft = np.full(6 * LAY.count, np.nan)
            inp.raw_ft[6 * FOOT.index:6 * FOOT.index + 6] = value
            inp.raw_ft[6:12] = inp.read[LAY.slot("right_foot").wrench]
        else:
            inp.read[FOOT.wrench] = value
        return inp
    return make


@pytest.mark.parametrize("raw", [True, False])
def test_free_hands_reading_zero_and_a_frozen_loaded_foot(raw):
    # The model moves 0.02 N per tick: 1 N (frozen_model_n) in 50 ticks (0.1 s).
    core = _core(frozen_s=0.1, frozen_model_n=1.0)
    s, events = _run(core, 200, _frozen_foot(100, 0.02, raw=raw))
    assert [(e["what"], e["target"]) for e in events] == [
        ("ft_frozen", "left_foot"), ("integrators_frozen", "left_foot")]
    assert events[0]["t"] == pytest.approx(0.198 + 0.1, abs=2 * DT)


def test_a_still_reading_while_the_model_is_still_is_not_frozen():
    # Nothing moves (a quantised sensor at rest could repeat itself): not a fault.
    _, events = _run(_core(frozen_s=0.1, frozen_model_n=1.0), 200, _frozen_foot(100, 0.0))
    assert events == []


def test_a_frozen_noisy_ft_is_told_from_its_noise_floor():
    # With the sensor's noise std known (0.5 N, the figures' noise), a live reading
    # never sits still; the frozen one (latched, still noisy-valued) does.
    core = HealthCore(LAY, weight_n=WEIGHT, velocity_limit=np.full(N, 5.0),
                      config=HealthConfig(frozen_s=0.1), dt=DT, ft_noise_std=0.5)
    _, events = _run(core, 100, _frozen_foot(1000, 0.02, noise=0.5))
    assert events == []
    _, events = _run(core, 200, _frozen_foot(100, 0.02, noise=0.5))
    assert [e["what"] for e in events][:1] == ["ft_frozen"]


@pytest.mark.parametrize("ticks, dropped, disabling", [(20, False, False), (30, True, False),
                                                     (30, False, True)])
def test_a_reading_against_the_model_must_persist(ticks, dropped, disabling):
    # ... on a contact that is not being removed (an unloading one lags its model).
    core = _core(mismatch_s=0.05, mismatch_n=40.0, mismatch_fraction=0.5)

    def make(t, k):
        inp = _input(t, k)
        inp.disabling[FOOT.index] = disabling
        if 260 <= k < 260 + ticks:      # after the 0.5 s settling of the initial contacts
            # Just beyond the tolerance 40 N + 0.5 max(read, flex) = 40 + 0.5 x 450 N.
            inp.read[FOOT.normal] = 450.0 - 40.0 - 0.5 * 450.0 - 1.0
        return inp
    s, events = _run(core, 260 + ticks + 1, make)
    assert bool(s.dropped[FOOT.index]) is dropped
    if dropped:
        assert events[0]["what"] == "ft_model_mismatch"


def _hand_moving(v, f_W, k_hit=20, k_end=40):
    def make(t, k):
        inp = _input(t, k, velocity=v.copy() if k < k_end else np.zeros_like(v))
        if k >= k_hit:
            inp.force_W[HAND.index] = f_W
            inp.read[HAND.wrench] = [0.0, 0.0, np.linalg.norm(f_W)]
        return inp
    return make


def test_an_impact_stops_that_effector_until_its_command_ends():
    core = _core(impact_n=40.0)
    v = np.zeros(6 * LAY.count)
    v[6 * HAND.index + 3] = 0.5                  # forward, +x
    make = _hand_moving(v, [-41.0, 0.0, 0.0])    # the wall pushes back: -x on the hand
    s, events = _run(core, 21, make)
    assert [(e["what"], e["target"], e["action"]) for e in events] == [
        ("impact", "left_hand", "stop_command")]
    vel, *_ = core.commands(s, v, np.zeros(LAY.count), np.full(LAY.count, -1.0),
                            np.zeros(LAY.count), np.zeros(LAY.count), np.zeros(LAY.wrench_size))
    assert not vel.any()           # the hand's twist is stopped ...
    w = v.copy()
    w[6 * FOOT.index + 5] = 0.01   # ... and only the hand's
    vel, *_ = core.commands(s, w, np.zeros(LAY.count), np.full(LAY.count, -1.0),
                            np.zeros(LAY.count), np.zeros(LAY.count), np.zeros(LAY.wrench_size))
    assert vel[6 * FOOT.index + 5] == 0.01 and not vel[6 * HAND.index:6 * HAND.index + 6].any()
    s, events = _run(core, 20, lambda t, k: make(0.042 + t, 21 + k), s)
    assert not s.stopped.any() and events == []   # the command ended: re-armed


def test_a_carried_load_across_the_motion_is_not_an_impact():
    v = np.zeros(6 * LAY.count)
    v[6 * HAND.index + 3] = 0.04                 # far_reach: forward with 9 kg hung on
    _, events = _run(_core(impact_n=40.0), 30, _hand_moving(v, [0.0, 0.0, -88.3]))
    assert events == []


def test_a_contact_enabled_without_a_contact_is_refused_and_a_touch_confirms():
    core = _core(confirm_n=5.0, confirm_timeout_s=0.5)

    def make(touch):
        def f(t, k):
            want = np.array([-1.0, -1.0, 1.0 if k >= 10 else -1.0, -1.0])
            inp = _input(t, k, contact_desired=want)
            inp.enabled[HAND.index] = k >= 11
            inp.read[HAND.wrench] = [0, 0, 6.0 + 1e-3 * k if touch and k > 100 else 0.0]
            return inp
        return f
    s, events = _run(core, 10 + 251, make(False))
    assert [(e["what"], e["action"]) for e in events] == [("contact_refused",
                                                            "refuse_contact")]
    assert events[0]["t"] == pytest.approx(0.02 + 0.5, abs=DT)
    _, _, desired, *_ = core.commands(s, np.zeros(6 * LAY.count), np.zeros(LAY.count),
                                      np.array([-1.0, -1.0, 1.0, -1.0]), np.zeros(LAY.count),
                                      np.zeros(LAY.count), np.zeros(LAY.wrench_size))
    assert desired[HAND.index] == 0.0
    s2, events = _run(core, 400, make(True))
    assert events == [] and s2.request_at[HAND.index] == math.inf
    # A new request (disable, then enable again) is judged afresh.
    s, _ = core.step(s, _input(0.6, 300))
    assert not s.refused.any()


def test_an_encoder_step_fades_to_the_retargeting_command():
    core = _core(fade_s=1.0)

    def make(t, k):
        inp = _input(t, k)
        if k >= 50:
            inp.joint_position[2] += 0.05    # 0.05 rad in 2 ms >> 3 x 5 rad/s x 2 ms
        return inp
    s, events = _run(core, 100, make)
    assert [(e["what"], e["target"], e["action"]) for e in events] == [
        ("encoder_jump", "j2", "fade"), ("integrators_frozen", "controller", "freeze")]
    assert core.feedback_hold(s).all()       # every contact's feedback held
    assert core.fade_ratio(s, 0.1) == pytest.approx(0.0)
    assert core.fade_ratio(s, 0.6) == pytest.approx(0.5)
    assert core.fade_ratio(s, 5.0) == 1.0


def test_a_lost_torque_reading_reads_frozen_a_saturated_one_does_not():
    core = HealthCore(LAY, weight_n=WEIGHT, velocity_limit=np.full(N, 5.0),
                      config=HealthConfig(frozen_s=0.1), dt=DT,
                      joint_names=[f"j{i}" for i in range(N)], effort_limit=np.full(N, 50.0))

    def make(t, k):
        inp = _input(t, k)
        if k >= 50:
            inp.joint_torque[1] = 0.0
            inp.joint_torque[3] = -50.0      # at its effort limit: saturated
        return inp
    _, events = _run(core, 120, make)
    assert [(e["what"], e["target"]) for e in events] == [
        ("joint_torque_frozen", "j1"), ("integrators_frozen", "controller")]


def test_a_qp_failure_streak_safe_stops():
    core = _core(qp_streak=25)
    s, events = _run(core, 40, lambda t, k: _input(t, k, qp_streak=max(0, k - 10)))
    assert [(e["what"], e["action"]) for e in events] == [("qp_failures", "safe_stop"),
                                                          ("integrators_frozen", "freeze")]
    v = np.ones(6 * LAY.count)
    vel, active, desired, mode, rate = core.commands(
        s, v, np.ones(LAY.count), np.ones(LAY.count), np.array([0, 0, 1.0, 0]),
        np.array([0, 0, 10.0, 0]), np.zeros(LAY.wrench_size))
    assert not vel.any() and not active.any() and (desired == -1.0).all()
    assert rate[HAND.index] == pytest.approx(10.0)   # toward the 15 N touch from 0 N


def test_the_sum_of_normal_forces_against_the_weight_is_reported_once():
    def make(t, k):
        inp = _input(t, k)
        if k >= 10:
            inp.force_W[1, 2] -= 400.0
        return inp
    _, events = _run(_core(weight_s=0.5, weight_tolerance=0.3), 400, make)
    assert [(e["what"], e["action"]) for e in events] == [("weight_mismatch", "report")]


@pytest.mark.parametrize("field, value", [("impact_n", -1.0), ("frozen_s", math.nan),
                                          ("qp_streak", 0), ("enabled", "yes")])
def test_bad_health_config_names_the_key(field, value):
    cfg = dataclasses.replace(HealthConfig(), **{field: value})
    with pytest.raises(ConfigError, match=f"pipeline.health.{field}"):
        cfg.validate()


def test_the_flexible_model_cannot_wind_up_past_the_contact_limit():
    core = HealthCore(LAY, weight_n=WEIGHT, velocity_limit=np.full(N, 5.0), dt=DT,
                      normal_max=np.array([1000.0, 1000.0, 150.0, 150.0]))

    def make(t, k):
        inp = _input(t, k)
        inp.enabled[HAND.index] = True
        inp.read[HAND.wrench] = [0.1, 0.0, 120.0 + 1e-3 * k]
        inp.lambda_flex[HAND.wrench] = [0.0, 0.0, 149.0 + 0.1 * k]
        return inp
    s, events = _run(core, 20, make)
    assert [(e["what"], e["target"], e["action"]) for e in events] == [
        ("flex_limit", "left_hand", "drop_ft")]
    assert events[0]["t"] == pytest.approx(11 * DT)   # the first tick above 150 N
    # Not frozen: the feedback on lambda_flex is what pulls the model back to lambda_d.
    assert not core.feedback_hold(s).any()


def test_a_newly_enabled_contact_is_not_checked_against_its_model_while_it_settles():
    # contact_switch's re-enabled foot: 40.5 N read while its model starts at 0.
    core = _core(settle_s=0.5, mismatch_s=0.05)

    def make(t, k):
        inp = _input(t, k)
        inp.enabled[1] = k >= 100
        slot = LAY.slot("right_foot")
        inp.read[slot.wrench] = [0.1, 0.2, 0.0, 1.0, 2.0, 85.0 + 1e-3 * k]   # > 40 + 42.5
        inp.lambda_flex[slot.wrench] = 0.0
        return inp
    s, events = _run(core, 100 + 240, make)          # 0.48 s after the enable
    assert events == []
    s, events = _run(core, 60, lambda t, k: make(0.68 + t, 340 + k), s)
    assert [e["what"] for e in events] == ["ft_model_mismatch", "integrators_frozen"]


def test_an_unmodelled_load_the_feedback_compensates_is_not_a_sensor_fault():
    # far_reach (9 kg unmodelled on the hand): the right foot read 539.6 N against a
    # flexible model of 316.5 N at 8.97 s (the feedback (10) lowers lambda_flex below
    # lambda_d = 467 N while the reading stays above it): |diff| 223 N, inside
    # 40 N + 0.5 max(540, 316) = 310 N.
    def make(t, k):
        inp = _input(t, k)
        inp.read[FOOT.normal] = 539.6 + 1e-3 * k
        inp.lambda_flex[FOOT.normal] = 316.5
        return inp
    s, events = _run(_core(), 500, make)
    assert events == [] and not s.dropped.any()


def _enable_hand(t, k):
    inp = _input(t, k, contact_desired=np.array([-1.0, -1.0, 1.0 if k >= 10 else -1.0,
                                                 -1.0]))
    inp.enabled[HAND.index] = k >= 11
    return inp


def test_an_effector_not_sensed_while_free_is_enabled_unchecked_with_an_event():
    # A hand without an F/T (wrench_source joint_torques) reads no wrench while free:
    # its enable cannot be confirmed; it is accepted and reported, not refused.
    core = HealthCore(LAY, weight_n=WEIGHT, velocity_limit=np.full(N, 5.0), dt=DT,
                      ft_sensor=np.array([False] * 4),
                      free_sensed=np.array([True, True, False, False]))
    s, events = _run(core, 400, _enable_hand)
    assert [(e["what"], e["target"], e["action"]) for e in events] == [
        ("contact_unchecked", "left_hand", "report")]
    assert not s.refused.any()
    # The same hand sensed while free (an F/T) is refused after the timeout.
    _, events = _run(_core(), 400, _enable_hand)
    assert [e["what"] for e in events] == ["contact_refused"]


K_SERVO, D_SERVO, EFFORT = np.full(N, 5000.0), np.full(N, 25.0), np.full(N, 100.0)


def _servo_core():
    return HealthCore(LAY, weight_n=WEIGHT, velocity_limit=np.full(N, 5.0),
                      config=HealthConfig(servo_s=0.05, servo_residual_fraction=0.1), dt=DT,
                      joint_names=[f"j{i}" for i in range(N)], effort_limit=EFFORT,
                      stiffness=K_SERVO, damping=D_SERVO)


def _servo(fault=None, k_fault=50):
    """Joint 1's command ramps at 0.1 rad/s from 0.1 rad, the joints follow ~0.002 rad
    behind (20 N m); the torque reads the servo law, or after k_fault: a servo stuck at
    the command of k_fault, or capped at 5 N m."""
    def make(t, k):
        inp = _input(t, k)
        theta_cmd = np.full(N, 0.1) + 1e-6 * k    # live encoders and torques
        theta_cmd[1] = 0.1 + 0.1 * t
        q = theta_cmd - (0.004 + 1e-7 * k)
        rate = np.zeros(N)
        rate[1] = 0.1
        tau = K_SERVO * (theta_cmd - q) + D_SERVO * (rate - rate)
        if fault == "stuck" and k >= k_fault:
            q[1] = 0.1 + 0.1 * k_fault * DT - 0.004 + 1e-7 * k   # held, barely moving
            tau[1] = K_SERVO[1] * (0.1 + 0.1 * k_fault * DT - q[1]) - D_SERVO[1] * 0.0
        if fault == "cap" and k >= k_fault:
            tau[1] = 5.0
        inp.joint_position, inp.joint_torque = q, tau
        inp.joint_velocity = rate
        inp.command = np.concatenate([theta_cmd, rate])
        return inp
    return make


def test_a_tracking_servo_raises_nothing():
    _, events = _run(_servo_core(), 300, _servo())
    assert events == []


@pytest.mark.parametrize("fault, what", [("stuck", "servo_stuck"),
                                         ("cap", "servo_effort_capped")])
def test_a_servo_that_does_not_do_what_it_is_sent_safe_stops(fault, what):
    s, events = _run(_servo_core(), 300, _servo(fault))
    assert [(e["what"], e["target"], e["action"]) for e in events][:1] == [
        (what, "j1", "safe_stop")]
    assert s.safe_stop and core_fades(s)


def core_fades(s) -> bool:
    return not math.isnan(s.fade_from)
