"""Pure-numpy filters (seiko_drake.filters) against closed forms of docs/algorithm.md."""
import math

import numpy as np
import pytest

from seiko_drake.errors import ConfigError
from seiko_drake import filters as F

DT = 0.002
EPS = 1e-9


def rz(th):
    return F.rotvec_exp([0.0, 0.0, th])


def angle(R):
    return float(np.linalg.norm(F.rotvec_log(R)))


# ---------------------------------------------------------------- SO(3) helpers
def test_rotvec_exp_log_roundtrip_including_near_pi():
    rng = np.random.default_rng(1)
    for _ in range(300):
        w = rng.normal(size=3)
        w *= rng.uniform(0.0, math.pi - 1e-6) / np.linalg.norm(w)
        R = F.rotvec_exp(w)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.allclose(F.rotvec_log(R), w, atol=1e-7)
    for w in ([1e-9, 0, 0], [0, 0, 0], [0, math.pi - 1e-9, 0]):
        assert np.allclose(F.rotvec_exp(F.rotvec_log(F.rotvec_exp(w))), F.rotvec_exp(w), atol=1e-8)


# ---------------------------------------------------------------- low-pass (command step 3)
@pytest.mark.parametrize("fc, expected, places", [(2.0, 0.97518, 5), (0.2, 0.997490, 6),
                                                  (10.0, 0.88177, 5)])
def test_lowpass_alpha_matches_reference_table(fc, expected, places):
    assert round(F.lowpass_alpha(fc, DT), places) == pytest.approx(expected, abs=10 ** -places)


def test_lowpass_step_response_closed_form():
    a = F.lowpass_alpha(2.0, DT)
    y0, x = np.array([1.0, -2.0, 0.5]), np.array([0.0, 3.0, 0.5])
    y = y0.copy()
    for k in range(1, 501):
        y = F.lowpass_step(y, x, a)
        assert np.allclose(y, x + a ** k * (y0 - x), rtol=0, atol=1e-12)
    # time constant sanity: after 1/(2π·2) s ≈ 40 ticks the error is ≈ e^-1
    assert abs(a ** 40 - math.exp(-40 * DT * 2 * math.pi * 2)) < 1e-3


def test_lowpass_rotation_is_slerp_with_fraction_one_minus_alpha():
    a = F.lowpass_alpha(2.0, DT)
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    R_in = F.rotvec_exp(0.8 * axis)
    R = np.eye(3)
    for k in range(1, 301):
        R = F.lowpass_rotation_step(R, R_in, a)
        # along a fixed axis the angle follows the scalar closed form
        assert np.allclose(F.rotvec_log(R), 0.8 * (1 - a ** k) * axis, atol=1e-10)


# ---------------------------------------------------------------- bang-bang (command step 4)
def run_bangbang(p0, v0, target, vmax, amax, n, check=True):
    p, v = np.atleast_1d(np.asarray(p0, float)), np.atleast_1d(np.asarray(v0, float))
    traj = [(p.copy(), v.copy())]
    for _ in range(n):
        p_new, v_new = F.bangbang_step(p, v, target, vmax, amax, DT)
        if check:
            assert np.all(np.abs(v_new) <= vmax * (1 + EPS))
            assert np.all(np.abs(v_new - v) <= amax * DT * (1 + 1e-6) + 1e-12)
            # position consistent with the velocity bound too
            assert np.all(np.abs(p_new - p) <= vmax * DT * (1 + 1e-6) + 1e-12)
        p, v = p_new, v_new
        traj.append((p.copy(), v.copy()))
    return traj


def ticks_to_reach(traj, target):
    for k, (p, v) in enumerate(traj):
        if np.all(np.abs(p - target) < 1e-12) and np.all(v == 0.0):
            if all(np.all(np.abs(q - target) < 1e-12) for q, _ in traj[k:]):
                return k
    return None


@pytest.mark.parametrize("d, vmax, amax, T", [
    (0.1, 0.2, 2.0, 0.1 / 0.2 + 0.2 / 2.0),        # 3 phases: d/v + v/a = 0.6 s
    (0.005, 0.2, 2.0, 2.0 * math.sqrt(0.005 / 2.0)),  # 2 phases: 2 sqrt(d/a) = 0.1 s
    (-0.5, 1.0, 3.0, 0.5 / 1.0 + 1.0 / 3.0),       # angular limits, negative direction
])
def test_bangbang_from_rest_minimum_time_no_overshoot(d, vmax, amax, T):
    assert float(F.bangbang_min_time(0.0, 0.0, d, vmax, amax)) == pytest.approx(T, rel=1e-12)
    traj = run_bangbang(0.0, 0.0, d, vmax, amax, int(T / DT) + 50)
    k = ticks_to_reach(traj, d)
    assert k is not None and abs(k * DT - T) <= DT * 1.01
    ps = np.array([p[0] for p, _ in traj])
    assert np.all(np.sign(d) * np.diff(ps) >= -1e-15)     # monotone
    assert np.all(np.sign(d) * (d - ps) >= -1e-15)        # never beyond the target
    # bang-bang: peak speed reached (3-phase) or the 2-phase peak sqrt(a d)
    vpk = max(abs(v[0]) for _, v in traj)
    assert vpk == pytest.approx(min(vmax, math.sqrt(amax * abs(d))), rel=0.02)


def test_bangbang_random_states_respect_limits_and_min_time():
    rng = np.random.default_rng(2)
    vmax, amax = 0.2, 2.0
    p0 = rng.uniform(-0.2, 0.2, size=40)
    v0 = rng.uniform(-vmax, vmax, size=40)
    target = rng.uniform(-0.2, 0.2, size=40)
    T = F.bangbang_min_time(p0, v0, target, vmax, amax)
    traj = run_bangbang(p0, v0, target, vmax, amax, int(T.max() / DT) + 5)
    for i in range(40):
        k = ticks_to_reach([(p[i:i + 1], v[i:i + 1]) for p, v in traj], target[i:i + 1])
        assert k is not None and abs(k * DT - T[i]) <= DT * 1.01, (i, k, T[i])
    # overshoot case: at full speed 1 mm before the target (stopping needs 10 mm):
    # brakes at once (peak = stopping point v²/2a), then comes back, no further overshoot
    traj = run_bangbang(0.0, vmax, 0.001, vmax, amax, 300)
    ps = np.array([p[0] for p, _ in traj])
    assert ps.max() == pytest.approx(vmax ** 2 / (2 * amax), abs=1e-12)
    k = ticks_to_reach(traj, 0.001)
    assert k is not None and np.all(ps[int(np.argmax(ps)):] >= 0.001 - 1e-15)
    T_over = 0.1 + 2 * math.sqrt(0.009 / 2.0)  # brake 0.1 s, then 2-phase over 9 mm
    assert float(F.bangbang_min_time(0.0, vmax, 0.001, vmax, amax)) == pytest.approx(T_over)
    assert abs(k * DT - T_over) <= 1.01 * DT
    # moving away at 0.1 m/s: stop (0.05 s, −2.5 mm), then 3-phase over 52.5 mm
    T_away = 0.05 + 0.0525 / vmax + vmax / amax
    assert float(F.bangbang_min_time(0.0, -0.1, 0.05, vmax, amax)) == pytest.approx(T_away)


def test_bangbang_clamps_initial_velocity_and_tracks_moving_target():
    p, v = F.bangbang_step(0.0, 5.0, 1.0, 0.2, 2.0, DT)  # |v0| > vmax is clamped first
    assert float(v) <= 0.2 + EPS
    t = np.arange(2000) * DT
    target = 0.1 * np.sin(2 * math.pi * 1.5 * t)  # needs > vmax: limits must bind
    p, v = 0.0, 0.0
    for x in target:
        p_new, v_new = F.bangbang_step(p, v, x, 0.2, 2.0, DT)
        assert abs(v_new) <= 0.2 + EPS and abs(v_new - v) <= 2.0 * DT * (1 + 1e-6)
        p, v = p_new, v_new


def test_bangbang_rotation_limits_and_time():
    R_in = rz(0.5)
    R, w = np.eye(3), np.zeros(3)
    T = 0.5 / 1.0 + 1.0 / 3.0
    reached = None
    for k in range(1, int(T / DT) + 20):
        R_new, w_new = F.bangbang_rotation_step(R, w, R_in, 1.0, 3.0, DT)
        assert np.all(np.abs(w_new) <= 1.0 + EPS)
        assert np.all(np.abs(w_new - w) <= 3.0 * DT * (1 + 1e-6))
        assert angle(R_new @ R.T) <= 1.0 * DT * (1 + 1e-6)
        R, w = R_new, w_new
        if reached is None and angle(R_in @ R.T) < 1e-12:
            reached = k
    assert reached is not None and abs(reached * DT - T) <= 1.01 * DT


# ---------------------------------------------------------------- anchor (command step 2)
def test_anchor_position_never_leaves_ball():
    rng = np.random.default_rng(3)
    c = np.array([0.3, -0.1, 0.8])
    p = c.copy()
    r = 0.03
    hit_surface = False
    for _ in range(3000):
        v = rng.normal(size=3) * rng.choice([0.05, 1.0, 20.0])
        p = F.anchor_step_position(p, c, DT * v, r)
        n = np.linalg.norm(p - c)
        assert n <= r * (1 + 1e-12)
        hit_surface |= n > r * (1 - 1e-9)
    assert hit_surface


def test_anchor_position_line_sphere_rules():
    c, r = np.zeros(3), 0.03
    # free move inside
    assert np.allclose(F.anchor_step_position([0.01, 0, 0], c, [0.001, 0, 0], r), [0.011, 0, 0])
    # clipped on the sphere
    assert np.allclose(F.anchor_step_position([0.029, 0, 0], c, [0.01, 0, 0], r), [0.03, 0, 0])
    # outside and moving away: pulled back onto the sphere (along the line)
    assert np.allclose(F.anchor_step_position([0.05, 0, 0], c, [0.001, 0, 0], r), [0.03, 0, 0])
    # outside, moving toward: moves by |δ| (not yet inside)
    assert np.allclose(F.anchor_step_position([0.05, 0, 0], c, [-0.001, 0, 0], r), [0.049, 0, 0])
    # line misses the sphere: no move
    assert np.allclose(F.anchor_step_position([0.05, 0.05, 0], c, [0.001, 0, 0], r),
                       [0.05, 0.05, 0])
    # zero velocity: no move
    assert np.allclose(F.anchor_step_position([0.05, 0, 0], c, np.zeros(3), r), [0.05, 0, 0])


def test_anchor_rotation_ball_and_left_multiplication():
    rng = np.random.default_rng(4)
    R_c = F.rotvec_exp([0.3, -0.2, 1.0])
    R = R_c.copy()
    for _ in range(3000):
        w = rng.normal(size=3) * rng.choice([0.1, 2.0, 50.0])
        R = F.anchor_step_rotation(R, R_c, DT * w, 0.2)
        assert angle(R @ R_c.T) <= 0.2 * (1 + 1e-9)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-10)
    # unclipped step is exactly exp(δ) R (left multiplication, world frame)
    R0 = F.rotvec_exp([0.05, 0, 0]) @ R_c
    d = np.array([0.0, 0.002, 0.001])
    assert np.allclose(F.anchor_step_rotation(R0, R_c, d, 0.2), F.rotvec_exp(d) @ R0, atol=1e-14)
    # clipped about a fixed axis: lands on the 0.2 rad sphere
    R1 = F.anchor_step_rotation(F.rotvec_exp([0, 0, 0.19]) @ R_c, R_c, [0, 0, 0.05], 0.2)
    assert angle(R1 @ R_c.T) == pytest.approx(0.2, abs=1e-12)


# ---------------------------------------------------------------- CommandProcessor (eq. 8)
def test_command_config_defaults_and_errors():
    c = F.CommandFilterConfig()
    assert (c.max_linear_velocity, c.max_linear_acceleration, c.max_angular_velocity,
            c.max_angular_acceleration, c.lowpass_cutoff_hz, c.anchor_radius_position,
            c.anchor_radius_rotation) == (0.2, 2.0, 1.0, 3.0, 2.0, 0.03, 0.2)
    assert F.CommandProcessor().dt == 0.002        # the pipeline's period, not the config's
    # One idiom: a config checks itself in validate(), which its processor calls.
    bad = F.CommandFilterConfig(max_linear_velocity=-1.0)
    with pytest.raises(ConfigError, match="max_linear_velocity"):
        bad.validate()
    with pytest.raises(ConfigError, match="max_linear_velocity"):
        F.CommandProcessor(config=bad)
    with pytest.raises(ConfigError, match="anchor_radius_rotation"):
        F.CommandFilterConfig(anchor_radius_rotation=4.0).validate()
    with pytest.raises(ConfigError, match="lowpass_cutoff_hz"):   # 2 Hz at a 0.2 s period
        F.CommandProcessor(dt=0.2)
    with pytest.raises(ConfigError, match="config"):
        F.CommandProcessor(config={"dt": 0.002})


def test_command_processor_reset_pack_and_hold():
    proc = F.CommandProcessor()
    X = F.pose(F.rotvec_exp([0.1, 0.2, 0.3]), [0.4, -0.5, 0.6])
    s = proc.reset(X)
    assert s.shape == (proc.state_size,)
    assert np.allclose(proc.pack(proc.unpack(s)), s)
    assert np.allclose(proc.target(s), X)
    for _ in range(50):  # no command, X^d = X: stays put
        s, Xt = proc.step(s, X)
    assert np.allclose(Xt, X, atol=1e-12)


def test_command_processor_chain_respects_ball_and_limits():
    proc = F.CommandProcessor()
    X0 = F.pose(np.eye(3), [0.2, 0.3, 1.0])
    s = proc.reset(X0)
    nu = np.array([0.0, 0.0, 5.0, 1.0, 0.0, 0.0])  # large ω_z and v_x commands
    p_prev, v_prev, R_prev, w_prev = X0[:3, 3].copy(), np.zeros(3), np.eye(3), 0.0
    for _ in range(1500):  # 3 s, X^d fixed at X0
        s, Xt = proc.step(s, X0, nu_op=nu)
        st = proc.unpack(s)
        assert np.linalg.norm(st.anchor_p - X0[:3, 3]) <= 0.03 + 1e-12
        assert angle(st.anchor_R) <= 0.2 + 1e-9
        v = (Xt[:3, 3] - p_prev) / DT
        assert np.all(np.abs(v) <= 0.2 + 1e-9) and np.all(np.abs(v - v_prev) <= 2.0 * DT + 1e-9)
        w = angle(Xt[:3, :3] @ R_prev.T) / DT
        assert w <= 1.0 + 1e-6 and abs(w - w_prev) <= 3.0 * DT + 1e-6
        p_prev, v_prev, R_prev, w_prev = Xt[:3, 3].copy(), v, Xt[:3, :3].copy(), w
    # settles on the ball boundary in the commanded direction
    assert np.allclose(Xt[:3, 3], X0[:3, 3] + [0.03, 0, 0], atol=1e-6)
    assert np.allclose(F.rotvec_log(Xt[:3, :3]), [0, 0, 0.2], atol=1e-6)
    assert np.allclose(Xt[:3, :3].T @ Xt[:3, :3], np.eye(3), atol=1e-12)
    # the admittance input adds to the operator input
    s2 = proc.reset(X0)
    s2, _ = proc.step(s2, X0, nu_op=0.5 * nu, nu_adm=0.5 * nu)
    s3, _ = proc.step(proc.reset(X0), X0, nu_op=nu)
    assert np.allclose(s2, s3)


# ---------------------------------------------------------------- push force (pushing mode)
def test_push_force_filter_clamp_and_limits():
    pf = F.PushForceFilter()
    s = pf.reset(40.0)
    prev_out, prev_rate = 40.0, 0.0
    for _ in range(2000):  # 4 s of +1000 N/s operator command
        s, out = pf.step(s, 1000.0, 40.0)
        assert s[0] <= 45.0 + 1e-12  # clamp ±5 N about the current normal force
        rate = (out - prev_out) / DT
        assert abs(rate) <= 10.0 + 1e-9 and abs(rate - prev_rate) <= 100.0 * DT + 1e-9
        prev_out, prev_rate = out, rate
    assert out == pytest.approx(45.0, abs=1e-6)
    with pytest.raises(ConfigError, match="max_rate"):
        F.PushForceConfig(max_rate=0.0).validate()


# ---------------------------------------------------------------- complementary (eq. 13)
def test_complementary_step_response_closed_form():
    a = F.lowpass_alpha(0.2, DT)
    assert a == pytest.approx(0.997490, abs=5e-7)
    lam0, lam_read = np.array([100.0, -5.0, 3.0]), np.array([300.0, 5.0, 3.0])
    lam = lam0.copy()
    for k in range(1, 2001):
        lam = F.complementary_step(lam, lam_read, np.zeros(3), True, a, DT)
        assert np.allclose(lam, lam_read + a ** k * (lam0 - lam_read), rtol=0, atol=1e-9)


def test_complementary_tracks_consistent_ramp_without_lag():
    a = F.lowpass_alpha(0.2, DT)
    slope = np.array([60.0, -10.0])
    lam = np.array([400.0, 20.0])  # initialised to λ_read(0)
    for k in range(1, 1001):
        lam_read = np.array([400.0, 20.0]) + slope * k * DT
        lam = F.complementary_step(lam, lam_read, slope, True, a, DT)
        assert np.allclose(lam, lam_read, atol=1e-9)
    # without the prediction it lags (steady-state lag ≈ slope·α·Δt/(1−α))
    lam = np.array([0.0])
    for k in range(1, 5001):
        lam = F.complementary_step(lam, [slope[0] * k * DT], [0.0], True, a, DT)
    assert slope[0] * 5000 * DT - lam[0] > 0.5 * slope[0] * a * DT / (1 - a)


def test_complementary_pass_through_when_inactive():
    a = F.lowpass_alpha(0.2, DT)
    out = F.complementary_step([1.0, 1.0], [5.0, 5.0], [100.0, 100.0], [False, True], a, DT)
    assert out[0] == 5.0 and out[1] == pytest.approx(a * (1.0 + 0.2) + (1 - a) * 5.0)


# ---------------------------------------------------------------- wrench derivative
def test_wrench_derivative_ramp_converges_to_slope():
    d = F.WrenchDerivative(2)
    # The default low-pass is 2 Hz (changed from the reference's 10 Hz, see WrenchFilterConfig).
    assert d.lag == 25 and d.alpha == pytest.approx(0.97518, abs=5e-6)
    s = d.initial_state()
    slope = np.array([30.0, -4.0])
    for k in range(1000):
        s, rate = d.step(s, np.array([1.0, 2.0]) + slope * k * DT)
        # raw = slope from the 2nd sample on (oldest available right after reset),
        # so rate_k = slope (1 − α^k)
        assert np.allclose(rate, slope * (1 - d.alpha ** k), atol=1e-9)
    assert np.allclose(rate, slope, atol=1e-6)


def test_wrench_derivative_respects_window():
    d = F.WrenchDerivative(1)
    s = d.initial_state()
    raws = []
    for k in range(100):
        s, _ = d.step(s, [10.0 if k >= 40 else 0.0])
        raws.append(d.raw_rate(s)[0])
    raws = np.array(raws)
    # step of 10 seen as 10/0.05 = 200 for exactly 25 ticks (0.05 s), then 0
    assert np.all(raws[:40] == 0.0)
    assert np.allclose(raws[40:65], 200.0) and np.all(raws[65:] == 0.0)
    # right after reset: oldest available, τ = (count − 1)·Δt
    s = d.initial_state()
    s, _ = d.step(s, [0.0])
    s, _ = d.step(s, [1.0])
    s, _ = d.step(s, [1.0])
    assert d.raw_rate(s)[0] == pytest.approx(1.0 / (2 * DT))


def test_wrench_derivative_ring_buffer_wraps():
    d = F.WrenchDerivative(1, config=F.WrenchFilterConfig(derivative_buffer_size=30))
    s = d.initial_state()
    for k in range(500):  # wraps many times
        s, _ = d.step(s, [math.sin(0.01 * k)])
        if k >= 25:
            expected = (math.sin(0.01 * k) - math.sin(0.01 * (k - 25))) / 0.05
            assert d.raw_rate(s)[0] == pytest.approx(expected, abs=1e-12)


def test_wrench_filter_config_errors():
    with pytest.raises(ConfigError, match="derivative_buffer_size"):
        F.WrenchFilterConfig(derivative_buffer_size=10).validate()
    with pytest.raises(ConfigError, match="complementary_cutoff_hz"):
        F.WrenchFilterConfig(complementary_cutoff_hz=-0.2).validate()
    with pytest.raises(ConfigError, match="derivative_buffer_size"):   # 100 samples < 0.05 s
        F.WrenchDerivative(3, dt=0.0001)


# ---------------------------------------------------------------- admittance (eq. 14)
def test_admittance_deadband_linear_clamp():
    ch = F.AdmittanceConfig().hand_force
    u = np.array([0.0, 0.6, 0.8])
    assert np.all(F.deadband_gain_clamp(9.99 * u, ch) == 0.0)      # inside the deadband
    assert np.allclose(F.deadband_gain_clamp(10.0 * u, ch), 0.0)    # continuous at d
    for n in (12.0, 20.0, 40.0):                                   # linear, slope 0.003
        assert np.allclose(F.deadband_gain_clamp(n * u, ch), 0.003 * (n - 10.0) * u)
    v1, v2 = F.deadband_gain_clamp(20.0 * u, ch), F.deadband_gain_clamp(30.0 * u, ch)
    assert np.linalg.norm(v2 - v1) / 10.0 == pytest.approx(0.003)
    big = F.deadband_gain_clamp(1000.0 * u, ch)                    # clamped at 0.1 m/s
    assert np.linalg.norm(big) == pytest.approx(0.1) and np.allclose(big / 0.1, u)


def test_admittance_velocity_feet_and_hands():
    # hand: force only, ω = 0, yields along the environment force
    v = F.admittance_velocity(np.array([0.0, 0.0, 30.0]))
    assert np.allclose(v, [0, 0, 0, 0, 0, 0.003 * 20.0])
    # foot: torque channel (3 N·m, 0.05, 0.1 rad/s) and force channel (50 N, 0.0005, 0.01)
    v = F.admittance_velocity(np.array([5.0, 0.0, 0.0, 0.0, 0.0, 70.0]))
    assert np.allclose(v, [0.05 * 2.0, 0, 0, 0, 0, 0.0005 * 20.0])
    v = F.admittance_velocity(np.array([0.0, 0.0, -100.0, 0.0, 0.0, 500.0]))
    assert np.allclose(v, [0, 0, -0.1, 0, 0, 0.01])  # both clamped
    assert np.all(F.admittance_velocity(np.array([2.0, 0, 0, 0, 40.0, 0])) == 0.0)
    with pytest.raises(ValueError):
        F.admittance_velocity(np.zeros(4))
    with pytest.raises(ConfigError, match="deadband"):
        F.AdmittanceChannel(deadband=-1.0, gain=0.1, max_norm=1.0).validate()
    with pytest.raises(ConfigError, match="hand_force"):
        F.AdmittanceConfig(hand_force=(10.0, 0.003, 0.1)).validate()


def test_command_processor_rest_shortcut_matches_the_full_chain(monkeypatch):
    """A settled chain with no command returns its state unchanged; the full chain
    (shortcut disabled) gives the same output to 1e-12 whatever X_desired does."""
    from seiko_drake.filters import CommandProcessor
    cp = CommandProcessor()
    X = np.eye(4)
    X[:3, 3] = [0.3, 0.1, 0.9]
    s = cp.reset(X)
    assert cp.at_rest(s)
    for k in range(2000):   # a 1 s rotation + translation command, then settling
        nu = np.array([0, 0, 0.2, 0.05, 0, 0]) if k < 500 else np.zeros(6)
        s, X = cp.step(s, X, nu)
    assert cp.at_rest(s)
    rng = np.random.default_rng(0)
    fast, full = s.copy(), s.copy()
    for _ in range(100):
        X_d = np.eye(4)
        X_d[:3, 3] = rng.normal(size=3)
        fast, X_fast = cp.step(fast, X_d, np.zeros(6), np.zeros(6))
        monkeypatch.setattr(CommandProcessor, "rest_tolerance", -1.0)
        full, X_full = cp.step(full, X_d, np.zeros(6), np.zeros(6))
        monkeypatch.setattr(CommandProcessor, "rest_tolerance", 1e-12)
        assert np.abs(fast - full).max() < 1e-12 and np.abs(X_fast - X_full).max() < 1e-12
    assert np.array_equal(fast, s)
    # Any command, or a moving bang-bang, takes the full chain.
    moved, _ = cp.step(s, X, np.array([0, 0, 0, 0.01, 0, 0]))
    assert not cp.at_rest(moved) and not np.array_equal(moved, s)
