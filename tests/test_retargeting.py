"""SEIKO Retargeting: open-loop behaviour of the QP (9) state machine (issue acceptance)."""
import numpy as np
import pytest

from seiko_drake.contact_cones import ContactConeParams, contact_rows
from seiko_drake.retargeting import RetargetingCommand, SeikoRetargetingCore

LF, RF, LH, RH = range(4)


@pytest.fixture(scope="module")
def core():
    return SeikoRetargetingCore()


def check_limits(core, s, info, tol=1e-6):
    """Every hard constraint, paper (9i)-(9m), on the integrated state, checked every tick."""
    m, c = core.model, core.config
    theta = s.q[m.q_index]
    assert np.all(theta >= core.theta_min - 1e-12) and np.all(theta <= core.theta_max + 1e-12)
    uJ = s.u[core.vJ]
    assert np.all(np.abs(uJ) <= core.u_max * (1 + 1e-9))
    assert np.all(np.abs(s.tau) <= core.tau_max + tol), np.max(np.abs(s.tau) / core.tau_max)
    assert np.all(np.abs(s.w) <= core.rate_limit * (1 + 1e-9))
    for slot in core.layout:
        k = slot.index
        if not s.enabled[k]:
            assert np.all(s.lam[slot.wrench] == 0.0)
            continue
        params = ContactConeParams(mu=c.mu, cop_x=c.cop_x, cop_y=c.cop_y,
                                   f_min=float(s.f_min[k]), f_max=float(core.f_max[k]))
        rows = contact_rows(slot.kind, params)
        margins = rows.margins(s.lam[slot.wrench])
        assert np.all(margins >= -tol), (slot.name, margins.min())
    # Base rows of the equilibrium (9g) at the new state.
    assert np.max(np.abs(info.base_residual)) <= 1e-6
    assert np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.lam))


def run(core, s, cmd_fn, ticks, check=True):
    infos = []
    for i in range(ticks):
        s, info = core.step(s, cmd_fn(i))
        assert info.success, (i, info.status, info.message)
        if check:
            check_limits(core, s, info)
        infos.append(info)
    return s, infos


def test_initial_state_is_static_equilibrium(core):
    s = core.initial_state()
    weight = core.model.total_mass * 9.81
    assert s.lam[5] + s.lam[11] == pytest.approx(weight, rel=1e-6)
    assert np.max(np.abs(core._base_residual(s))) < 1e-8
    assert s.ramp[0] == 0.0


def test_hand_velocity_command_moves_the_hand(core):
    s = core.initial_state()
    _, p0 = core.model.effector_pose("left_hand", s.q)
    v = np.array([0.0, 0.0, 0.0, 0.05, 0.0, 0.03])
    cmd = RetargetingCommand.zero()
    cmd.velocity[LH] = v

    s, infos = run(core, s, lambda i: cmd, 1500)   # 3 s: 2 s ramp + 1 s
    _, p1 = core.model.effector_pose("left_hand", s.q)
    d = p1 - p0
    # It moved along the command, and at the commanded speed once the ramp is over.
    assert np.dot(d, v[3:]) / np.linalg.norm(v[3:]) > 0.06
    assert np.linalg.norm(np.cross(d, v[3:])) / np.linalg.norm(v[3:]) < 0.01
    s2, _ = run(core, s, lambda i: cmd, 250)
    _, p2 = core.model.effector_pose("left_hand", s2.q)
    speed = np.linalg.norm(p2 - p1) / 0.5
    assert speed == pytest.approx(np.linalg.norm(v[3:]), rel=0.1)
    # The feet did not move (enabled contacts fixed, 9h).
    for e in ("left_foot", "right_foot"):
        R0, f0 = core.model.effector_pose(e, core.initial_state().q)
        R1, f1 = core.model.effector_pose(e, s2.q)
        assert np.linalg.norm(f1 - f0) < 1e-6


def test_unreachable_target_saturates_smoothly(core):
    s = core.initial_state()
    s.ramp[0] = 1.0
    cmd = RetargetingCommand.zero()
    cmd.velocity[LH] = [0, 0, 0, 0.2, 0.0, 0.0]    # far forward, faster than feasible
    s, infos = run(core, s, lambda i: cmd, 5000)   # 10 s: 2 m asked for
    _, p_end = core.model.effector_pose("left_hand", s.q)
    s_more, _ = run(core, s, lambda i: cmd, 250)
    _, p_more = core.model.effector_pose("left_hand", s_more.q)
    # Stopped at the feasibility boundary (< 1 mm/s), far short of the 2 m asked.
    assert np.linalg.norm(p_more - p_end) / 0.5 < 1e-3
    _, p0 = core.model.effector_pose("left_hand", core.initial_state().q)
    assert 0.1 < p_end[0] - p0[0] < 1.0


def test_disabling_a_foot_transfers_its_load_at_the_rate_limit():
    core = SeikoRetargetingCore()
    s = core.initial_state(contacts=("left_foot", "right_foot", "right_hand"))
    s.ramp[0] = 1.0
    assert s.enabled[RH] == 1.0
    cmd = RetargetingCommand.zero()
    cmd.contact_desired[RF] = 0.0
    normal = [s.lam[11]]
    removed_at = None
    for i in range(6000):
        s, info = core.step(s, cmd)
        assert info.success, (i, info.status, info.message)
        check_limits(core, s, info)
        normal.append(s.lam[11])
        if "right_foot" in info.removed:
            removed_at = i
            break
    assert removed_at is not None, "the right foot was never removed"
    dt, a = core.dt, core.config.foot_force_accel
    rates = -np.diff(normal) / dt
    # The feet's force-rate limit; the tolerance covers the post-solve base-equilibrium
    # projection (changes of ~1e-7 N per tick, i.e. < 1e-4 N/s).
    assert np.max(np.abs(rates)) <= 60.0 + 1e-3
    # The ramp is smooth: its rate changes by at most foot_force_accel per second, it
    # reaches the limit, and it brakes so that the force arrives at zero with ~zero rate
    # (the last tick removes the < 0.12 N left; the discrete braking curve
    # decelerates ~2 % harder than a near its end).
    assert np.max(np.abs(np.diff(rates[:-1]))) <= 1.05 * a * dt
    assert np.max(rates) >= 60.0 - 1e-3
    lam_before = np.asarray(normal[:-2])
    assert np.all(rates[:-1] <= np.sqrt(2 * a * np.maximum(lam_before, 0.0)) + 1e-3)
    # It unloaded close to the limit on average: load / 60 N/s is the minimum time, plus
    # 60 / a for the acceleration and the braking.
    assert removed_at * dt < normal[0] / 60.0 + 60.0 / a + 0.5
    assert s.enabled[RF] == 0.0 and np.all(s.lam[core.layout.slot(RF).wrench] == 0.0)
    # The load went to the left foot and the right hand.
    weight = core.model.total_mass * 9.81
    assert s.lam[5] > 0.7 * weight and s.lam[17] > 10.0

    # Re-enabled where it is, the foot loads up again, its rate growing by at most
    # foot_force_accel per second while its minimum force is below the nominal one.
    cmd.contact_desired[RF] = 1.0
    loading, f_min = [0.0], []
    for i in range(1500):
        s, info = core.step(s, cmd)
        assert info.success, (i, info.status, info.message)
        loading.append(s.lam[11])
        f_min.append(s.f_min[RF])
    rates = np.diff(loading) / dt
    early = np.asarray(f_min) < core.config.foot_normal_min
    assert early[0] and np.max(rates) >= 60.0 - 1e-3      # it reached the rate limit
    assert np.max(np.diff(rates)[early[1:]]) <= a * dt + 1e-3
    assert loading[-1] > core.config.foot_normal_min


def test_removal_the_robot_cannot_balance_without_never_completes():
    core = SeikoRetargetingCore()
    s = core.initial_state()
    s.ramp[0] = 1.0
    cmd = RetargetingCommand.zero()
    cmd.contact_desired[[LF, RF]] = 0.0       # both supporting feet at once
    s, infos = run(core, s, lambda i: cmd, 1500)
    assert s.enabled[LF] == 1.0 and s.enabled[RF] == 1.0
    assert not any(info.removed for info in infos)
    weight = core.model.total_mass * 9.81
    assert s.lam[5] + s.lam[11] == pytest.approx(weight, rel=1e-3)
    assert infos[-1].stalled[LF] or infos[-1].stalled[RF]


def test_pushing_mode_reaches_the_commanded_normal_force():
    core = SeikoRetargetingCore()
    s = core.initial_state()
    s.ramp[0] = 1.0
    cmd = RetargetingCommand.zero()
    cmd.contact_desired[LH] = 1.0
    s, _ = run(core, s, lambda i: cmd, 10)
    assert s.enabled[LH] == 1.0
    cmd.contact_desired[LH] = -1
    cmd.contact_desired[:] = np.nan
    cmd.push[LH] = 1.0
    target = 75.0
    fn = []

    def push_cmd(i):
        # The operator ramps the target at 10 N/s until 75 N (paper Fig. 3), then holds it.
        cmd.push_rate[LH] = 10.0 if i * core.dt < target / 10.0 else 0.0
        return cmd

    for i in range(5000):
        s, info = core.step(s, push_cmd(i))
        assert info.success, (i, info.status, info.message)
        check_limits(core, s, info)
        fn.append(s.lam[17 - 3])
    fn = np.array(fn)
    assert abs(fn[-1] - target) <= 1.0
    assert np.max(np.abs(np.diff(fn))) / core.dt <= 10.0 + 1e-3
    # The wall pushes the hand back (-x); the feet's sagittal tangential forces balance
    # it (paper Fig. 3; the soles are flat, so sole x = world x).
    assert s.lam[3] + s.lam[9] == pytest.approx(target, rel=0.02)


# Clarabel as the reference needs tighter-than-default gaps here: while a contact is being
# disabled its wrench term (weight 1e4, target -lambda/dt, docs/algorithm.md#contact-switching)
# makes the objective ~1e9, and a 1e-12 relative gap still leaves ~2e-5 relative error in x.
CLARABEL_TIGHT = {"tol_gap_abs": 1e-14, "tol_gap_rel": 1e-14, "tol_feas": 1e-13,
                  "tol_ktratio": 1e-12}


@pytest.mark.parametrize("disable_foot", [False, True], ids=["hand_motion", "foot_disabling"])
def test_daqp_and_clarabel_agree_on_recorded_ticks(disable_foot):
    core = SeikoRetargetingCore()
    core.qp.SetSolverOptions("clarabel", CLARABEL_TIGHT)
    s = core.initial_state(contacts=("left_foot", "right_foot", "right_hand"))
    s.ramp[0] = 1.0
    cmd = RetargetingCommand.zero()
    cmd.velocity[LH] = [0, 0, 0.1, 0.05, 0.02, 0.02]
    if disable_foot:
        cmd.contact_desired[RF] = 0.0
    worst = 0.0
    for i in range(300):
        s, info = core.step(s, cmd)
        assert info.success
        if i % 20 == 0:   # the QP of this tick, solved again by both paths
            x_daqp = core.qp.Solve("daqp").x
            x_ref = core.qp.Solve("clarabel").x
            assert x_daqp is not None and x_ref is not None
            worst = max(worst, np.max(np.abs(x_daqp - x_ref)) / max(1.0, np.linalg.norm(x_ref)))
    # Measured: <= 1e-6 with the hand moving; <= 1.6e-6 while the foot is disabled with
    # its switching-rate bound active (3e-5 N/s on a hand wrench rate, Clarabel's side).
    assert worst <= 5e-6, worst


def test_failed_solve_holds_the_state_and_is_counted():
    core = SeikoRetargetingCore()
    s = core.initial_state()
    s.ramp[0] = 1.0
    s.f_min[LF] = s.f_min[RF] = 900.0   # both feet asked for >= 900 N: infeasible
    s_next, info = core.step(s, RetargetingCommand.zero())
    assert not info.success
    np.testing.assert_array_equal(s_next.q, s.q)
    np.testing.assert_array_equal(s_next.lam, s.lam)
    assert s_next.diagnostics[7] == 1.0 and np.all(s_next.u == 0.0)
    assert np.all(np.isfinite(s_next.q))


def test_pushing_a_hand_keeps_its_tangential_force():
    """Pushing mode: the push target is the current wrench; only the normal part is commanded."""
    core = SeikoRetargetingCore()
    s = core.initial_state(contacts=("left_foot", "right_foot", "right_hand"))
    s.ramp[0] = 1.0
    f0 = s.lam[core.layout.slot(RH).wrench].copy()
    assert np.linalg.norm(f0[:2]) > 1.0
    cmd = RetargetingCommand.zero()
    cmd.push[RH] = 1.0
    s, _ = run(core, s, lambda i: cmd, 500)
    assert s.pushing[RH] == 1.0
    np.testing.assert_allclose(s.lam[core.layout.slot(RH).wrench][:2], f0[:2], atol=0.05)


def test_non_finite_command_is_refused_and_changes_nothing(core):
    from seiko_drake.errors import InputError
    s = core.initial_state()
    cmd = RetargetingCommand.zero()
    cmd.velocity[LH, 3] = np.nan
    with pytest.raises(InputError, match="velocity"):
        core.step(s, cmd)
    s2, info = core.step(s, RetargetingCommand.zero())
    assert info.success and np.all(np.isfinite(s2.command))


def test_posture_target_is_the_posture_at_reset():
    core = SeikoRetargetingCore()
    theta = core.model.robot.default_posture.copy()
    theta[core.model.joint_names.index("arm_left_4_joint")] = -1.2
    s = core.initial_state(theta)
    s.ramp[0] = 1.0
    s, _ = run(core, s, lambda i: RetargetingCommand.zero(), 500)
    j = core.model.joint_names.index("arm_left_4_joint")
    # It stays (the torque cost (9d) alone moves it by a few mrad), instead of drifting
    # 0.2 rad to the default posture (-1.4169).
    assert s.q[core.model.q_index][j] == pytest.approx(-1.2, abs=0.02)


def _release_strained_hand(rate: float, **config):
    """The right hand on a contact with its elbow 0.2 rad off the reset posture, then
    released: (posture targets, reset posture, elbow rates) from the removal on."""
    from seiko_drake.retargeting import RetargetingConfig
    core = SeikoRetargetingCore(config=RetargetingConfig(posture_return_rate=rate, **config))
    j = core.model.joint_names.index("arm_right_4_joint")
    theta = core.model.robot.default_posture.copy()
    theta[j] += 0.2
    s = core.initial_state(theta, contacts=("left_foot", "right_foot", "right_hand"))
    s.posture_reset[:] = s.posture_target[:] = core.model.robot.default_posture
    s.ramp[0] = 1.0
    cmd = RetargetingCommand.zero()
    cmd.contact_desired[RH] = 0.0
    targets, rates, theta_at_removal = [], [], None
    for i in range(4000):
        theta_before = core.theta(s).copy()
        s, info = core.step(s, cmd)
        assert info.success, (i, info.status, info.message)
        if "right_hand" in info.removed:
            theta_at_removal = theta_before
        if theta_at_removal is not None:
            targets.append(s.posture_target.copy())
            rates.append(s.u[core.vJ][j])
            if len(rates) == 500:
                break
    assert theta_at_removal is not None, "the hand was never removed"
    return core, np.array(targets), s.posture_reset, np.abs(rates), theta_at_removal


def test_posture_return_restarts_the_target_at_a_removal_and_limits_the_jolt():
    core, targets, reset, rates, theta0 = _release_strained_hand(0.05)
    step = 0.05 * core.dt
    # At the removal the target is the posture of that tick, moved one step to reset.
    assert np.max(np.abs(targets[0] - theta0)) <= step + 1e-12
    assert np.max(np.abs(np.diff(targets, axis=0))) <= step + 1e-12
    assert np.all(np.abs(targets[-1] - reset) <= np.abs(targets[0] - reset) + 1e-12)
    # The freed elbow, 0.2 rad off the reset posture: without the return it jumps to
    # ~0.39 rad/s at the removal (the hand's pose cost holds the hand, the other arm
    # joints take part of the way); with it, it follows the moving target at < 0.08 rad/s.
    _, _, _, rates_off, _ = _release_strained_hand(0.0)
    assert np.max(rates_off) > 0.3
    assert np.max(rates) < 0.25 * np.max(rates_off)


def _disable_from_rest(**config):
    """Feet and right hand at rest (3000 ticks), then the right foot disabled: the
    joints' largest rate over the first 8 ticks, and the wrench rates of its first."""
    from seiko_drake.retargeting import RetargetingConfig
    core = SeikoRetargetingCore(config=RetargetingConfig(**config))
    s = core.initial_state(contacts=("left_foot", "right_foot", "right_hand"))
    s.ramp[0] = 1.0
    cmd = RetargetingCommand.zero()
    s, _ = run(core, s, lambda i: cmd, 3000, check=False)
    assert np.abs(s.u[core.vJ]).max() < 1e-4        # at rest
    cmd.contact_desired[RF] = 0.0
    s, _ = core.step(s, cmd)
    w_first, u_max = s.w.copy(), np.abs(s.u[core.vJ]).max()
    for _ in range(7):
        s, info = core.step(s, cmd)
        check_limits(core, s, info)
        u_max = max(u_max, np.abs(s.u[core.vJ]).max())
    return core, u_max, w_first


def test_a_smooth_ramp_on_every_axis_removes_the_plans_jolt_at_a_removals_start():
    # Paper ramp: the foot's tangential forces and torques start at their rate limits
    # (the lateral force the hand's contact leaves in the feet) and the plan's joints
    # jump from rest to > 0.01 rad/s within 8 ticks.
    core, u_paper, w = _disable_from_rest()
    rf = core.layout.slot("right_foot").wrench
    assert np.max(np.abs(w[rf][:5])) >= 0.99 * min(core.rate_limit[rf][:5])
    assert u_paper > 0.01
    # Every axis ramped at 120 N/s^2 (torques 4.8 N m/s^2): one tick's rate, and no jolt.
    core, u_smooth, w = _disable_from_rest(switch_all_axes=True)
    assert np.all(np.abs(w[rf]) <= core.switch_accel[rf] * core.dt + 1e-9)
    assert u_smooth < 0.05 * u_paper


def test_posture_return_holds_the_base_tilt_at_a_removal_and_returns_it_at_the_rate():
    # A removal frees what the contact held: with base_tilt_weight the tilt task would
    # pull the pelvis upright within ~0.1 s. Its target restarts at the tilt of that
    # tick (no pull: the task's error is zero) and returns to upright at the rate.
    from seiko_drake.retargeting import RetargetingConfig
    from seiko_drake.terms import BaseTiltTask
    from seiko_drake.terms.retargeting import base_tilt_error
    rate = 0.05
    core = SeikoRetargetingCore(config=RetargetingConfig(
        posture_return_rate=rate, base_tilt_weight=100.0, tilt_return=True, assembly="terms"))
    s = core.initial_state(contacts=("left_foot", "right_foot", "right_hand"))
    pitch = np.radians(5.0)                        # the pelvis pitched 5 deg
    s.q[:4] = [np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0]
    e = base_tilt_error(s.q[:4], core.config.pose_clamp_rad)
    assert np.linalg.norm(e) == pytest.approx(pitch)
    assert np.all(s.tilt_target == 0.0)            # upright until a removal
    core._return_posture(s, True)
    step = rate * core.dt
    assert np.linalg.norm(s.tilt_target) == pytest.approx(pitch - step)
    np.testing.assert_allclose(s.tilt_target / np.linalg.norm(s.tilt_target), e / pitch)

    class Capture:                                 # the one cost the task adds
        def __init__(self):
            self.ls = self
        def AddDiagonal(self, index, target, weight):
            self.index, self.target, self.weight = index, target, weight

    class Ctx:
        dt = core.dt
    ctx = Ctx()
    ctx.s = s
    qp = Capture()
    BaseTiltTask(100.0, core.config.pose_clamp_rad).add_to(qp, ctx)
    # Its target rate is one tick's return step, not the 5 deg error over one tick.
    assert np.linalg.norm(qp.target) == pytest.approx(step / core.dt, rel=1e-9)
    ticks = int(np.ceil(pitch / step)) + 1
    for _ in range(ticks):
        core._return_posture(s, False)
    assert np.all(s.tilt_target == 0.0)            # upright again after pitch / rate


def test_removal_smoothing_spreads_the_plans_jolt_at_a_removal_and_then_fades():
    # Without the posture return the freed elbow jumps to ~0.39 rad/s at the removal;
    # the smoothing (1e6 on |u - u_prev|^2, fading over 2 s) lets it accelerate only
    # gradually, and it is off again after removal_smoothing_s.
    _, _, _, rates_off, _ = _release_strained_hand(0.0)
    core, _, _, rates, _ = _release_strained_hand(
        0.0, removal_smoothing_weight=1e6, removal_smoothing_s=2.0, assembly="terms")
    assert np.max(rates_off) > 0.3
    # Measured: 0.385 rad/s without, 0.026 in the first 50 ms and 0.031 over 1 s with.
    assert np.max(rates[:25]) < 0.1 * np.max(rates_off[:25])      # the first 50 ms
    assert np.max(rates) < 0.15 * np.max(rates_off)
    s = core.initial_state(contacts=("left_foot", "right_foot"))
    s.smoothing[0] = 1.0
    for _ in range(int(round(2.0 / core.dt))):
        core._fade_smoothing(s, False)
    assert s.smoothing[0] == pytest.approx(0.0, abs=1e-9)


def _remove_hand_measured(measured_n, **config):
    """The right hand disabled from rest while its measured normal force is
    measured_n(tick) (None: not measured): (tick of the removal or None, final state)."""
    from seiko_drake.retargeting import RetargetingConfig
    core = SeikoRetargetingCore(config=RetargetingConfig(**config))
    s = core.initial_state(contacts=("left_foot", "right_foot", "right_hand"))
    s.ramp[0] = 1.0
    normal = core.layout.slot(RH).normal
    for i in range(3000):
        cmd = RetargetingCommand.zero()
        cmd.contact_desired[RH] = 0.0
        f = measured_n(i)
        if f is not None:
            cmd.lambda_measured = np.zeros(core.m)
            cmd.lambda_measured[normal] = f
        s, info = core.step(s, cmd)
        assert info.success, (i, info.status, info.message)
        if "right_hand" in info.removed:
            return core, i, s
        if s.unload_wait[RH] > 0.0:
            # Waiting: the plan keeps the hand unloaded and fixed, not counted as stalled.
            assert abs(s.lam[normal]) < core.removal_threshold[RH] and not info.stalled[RH]
    return core, None, s


def test_a_removal_waits_for_the_measured_unload_and_is_bounded_by_the_timeout():
    # Off (the paper's removal at the plan's zero): a measured 20 N does not hold it.
    core, off_at, s = _remove_hand_measured(lambda i: 20.0)
    assert off_at is not None and s.unload_timeouts[RH] == 0.0
    # On: the hand stays in contact at zero planned force until its measured force is at
    # most hand_unload_n (here from tick off_at + 400), then it is removed.
    core, at, s = _remove_hand_measured(lambda i: 20.0 if i < off_at + 400 else 1.5,
                                        hand_unload_n=2.0)
    assert at == off_at + 400 and s.unload_timeouts[RH] == 0.0 and s.unload_wait[RH] == 0.0
    # Never unloaded: removed by the timeout (1 s = 500 ticks after the plan's zero) and
    # counted; unmeasured (None) or NaN readings do not hold a removal.
    core, at, s = _remove_hand_measured(lambda i: 20.0, hand_unload_n=2.0,
                                        unload_timeout_s=1.0)
    assert abs(at - (off_at + 500)) <= 1 and s.unload_timeouts[RH] == 1.0
    for reading in (lambda i: None, lambda i: float("nan")):
        core, at, s = _remove_hand_measured(reading, hand_unload_n=2.0)
        assert at == off_at and s.unload_timeouts[RH] == 0.0

