"""The experiment metrics on synthetic logs whose answers are known."""
import math
from pathlib import Path

import numpy as np
import pytest

from seiko_drake import metrics
from seiko_drake.scenario import load_scenario

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"
DT = 0.01


def _logs(duration_s: float) -> dict:
    t = np.arange(0.0, duration_s, DT)
    n = len(t)
    state = np.zeros((n, 63))
    state[:, 0] = 1.0   # identity base orientation (upright)
    return {"time": t, "lambda_d": np.zeros((n, 18)), "lambda_read": np.zeros((n, 18)),
            "contact_state": np.zeros((n, 12)), "plant_state": state,
            "effector_position": np.zeros((n, 12)), "effector_position_d": np.zeros((n, 12))}


def test_push_plateau_rms_and_foot_tangential():
    sc = load_scenario(DIAGRAMS / "wall_push.yaml")
    L = _logs(30.0)
    t = L["time"]
    pushing = (t >= 6.0) & (t < 28.0)
    L["contact_state"][pushing, 8 + 2] = 1.0
    j = 14  # left hand normal force
    # Up at 10 N/s to 75 N (t = 13.5 s), held to 20 s, down at 10 N/s to 15 N.
    up, down = 10.0 * (t - 6.0), 75.0 - 10.0 * (t - 20.0)
    L["lambda_d"][:, j] = np.clip(np.minimum(up, np.maximum(down, 15.0)), 0.0, 75.0) * pushing
    L["lambda_read"][:, j] = L["lambda_d"][:, j]
    plateau = pushing & (np.abs(L["lambda_d"][:, j] - 75.0) <= 0.5)
    assert 6.4 < plateau.sum() * DT < 6.7
    L["lambda_read"][plateau, j] += np.where(np.arange(plateau.sum()) % 2, 2.0, -2.0)
    L["lambda_read"][pushing & (t < 13.0), j] += 10.0  # ramp errors do not count
    L["lambda_read"][pushing, 3] = L["lambda_d"][pushing, 3] + 3.0
    m = metrics.push_metrics(sc, L)
    assert m["push_force_target_n"] == 75.0
    assert m["push_force_rms_error_n"] == pytest.approx(2.0, rel=1e-6)
    assert m["push_force_rms_error_whole_push_n"] > 5.0
    assert m["foot_tangential_rms_error_n"] == pytest.approx(3.0)
    assert m["foot_tangential_rms_error_n_per_foot"]["right_foot"] == pytest.approx(0.0)


def test_contact_switch_rates_and_touchdown_peak():
    sc = load_scenario(DIAGRAMS / "contact_switch.yaml")   # right foot off at 3, on at 23
    L = _logs(36.0)
    t = L["time"]
    rng = np.random.default_rng(0)
    on = (t < 10.0) | (t >= 23.0)
    L["contact_state"][:, 0] = 1.0
    L["contact_state"][on, 1] = 1.0
    # Measured right-foot load: 420 N ramped down at 60 N/s from 3 s to 10 s, lifted at
    # 14 s, a 300 N touchdown spike at 20.2 s, back up at 50 N/s after 23 s.
    f = np.full(len(t), 420.0)
    f = np.where(t >= 3.0, np.maximum(420.0 - 60.0 * (t - 3.0), 0.0), f)
    f = np.where((t >= 20.2) & (t < 20.25), 300.0, f)
    f = np.where(t >= 23.0, np.minimum(50.0 * (t - 23.0), 420.0), f)
    L["lambda_read"][:, 11] = f + rng.normal(0.0, 1.0, len(t))
    L["lambda_read"][:, 5] = 885.0 - f
    L["lambda_d"][:, 11] = f
    L["lambda_d"][:, 5] = 885.0 - f
    m = metrics.contact_switch_metrics(sc, L)
    rates = m["max_vertical_force_rate_n_per_s"]
    # The ramps' slopes (the 0.5 s least-squares slope smooths the 1 N noise; the
    # ramp corners round the slope down, never up).
    assert rates["right_foot"] == pytest.approx(60.0, abs=5.0)
    assert rates["left_foot"] == pytest.approx(60.0, abs=5.0)
    assert m["touchdown_peak_force_n"]["right_foot"] == pytest.approx(300.0, abs=4.0)
    w = m["transfer_windows"]
    assert [x["enable"] for x in w] == [False, True]
    assert w[0]["end_s"] == pytest.approx(10.0, abs=DT)
    assert w[1]["end_s"] == pytest.approx(23.0 + 420.0 / 50.0, abs=0.05)


def test_a_conditional_enable_window_starts_when_the_contact_comes_back():
    """diagrams/stairs_handrail.yaml's pattern: the right foot's disable and its chain of
    ``when:`` events share time_s = 3 s; the foot is still enabled then (its release
    under way until 10 s) and the step-1 enable fires at 20 s (``contact_desired``);
    its window starts at 20 s, not at 3 s, and the step-2 events, which never fire
    here, have no window."""
    sc = load_scenario(DIAGRAMS / "stairs_handrail.yaml")
    L = _logs(30.0)
    t = L["time"]
    L["contact_state"][:, 0] = 1.0
    L["contact_state"][(t < 10.0) | (t >= 20.0), 1] = 1.0
    L["contact_desired"] = np.full((len(t), 4), -1.0)
    L["contact_desired"][t >= 3.0, 1] = 0.0
    L["contact_desired"][t >= 20.0, 1] = 1.0
    f = np.where(t < 10.0, np.clip(420.0 - 60.0 * (t - 3.0), 0.0, 420.0),
                 np.where(t >= 20.0, np.minimum(50.0 * (t - 20.0), 420.0), 0.0))
    L["lambda_d"][:, 11] = L["lambda_read"][:, 11] = f
    w = [x for x in metrics.contact_switch_metrics(sc, L)["transfer_windows"]
         if x["effector"] == "right_foot"]
    assert [x["enable"] for x in w] == [False, True]
    assert w[0]["end_s"] == pytest.approx(10.0, abs=DT)
    assert w[1]["start_s"] == pytest.approx(20.0, abs=DT)
    assert w[1]["end_s"] == pytest.approx(20.0 + 420.0 / 50.0, abs=0.05)


def test_log_decrement_of_a_damped_sine():
    zeta, f_n = 0.08, 1.3
    w_n = 2 * math.pi * f_n
    t = np.arange(0.0, 3.0, DT)
    w_d = w_n * math.sqrt(1 - zeta ** 2)
    x = np.exp(-zeta * w_n * t) * np.sin(w_d * t)
    delta, _ = metrics.log_decrement(x)
    expected = 2 * math.pi * zeta / math.sqrt(1 - zeta ** 2)
    assert delta == pytest.approx(expected, rel=0.05)


def test_reach_stops_counting_when_the_robot_tips_over():
    sc = load_scenario(DIAGRAMS / "far_reach.yaml")   # right hand +x at 4 cm/s from 2 s
    L = _logs(22.0)
    t = L["time"]
    x = np.clip(0.04 * (t - 2.0), 0.0, 0.5)
    L["effector_position"][:, 9] = x
    L["effector_position_d"][:, 9] = x + 0.01
    m = metrics.reach_metrics(sc, L)
    assert m["hand_reach_m"] == pytest.approx(0.5, abs=1e-9)
    assert m["effector_reach_m_desired"]["right_hand"] == pytest.approx(0.5, abs=1e-9)
    # Pitched 40 deg from t = 10 s on: only the reach before counts.
    a = math.radians(40.0) / 2
    L["plant_state"][t >= 10.0, :4] = [math.cos(a), 0.0, math.sin(a), 0.0]
    m = metrics.reach_metrics(sc, L)
    assert m["hand_reach_m"] == pytest.approx(0.04 * (10.0 - DT - 2.0), abs=1e-6)
    # A run that fell at 9 s: only the reach up to 1 s before the fall counts.
    m = metrics.reach_metrics(sc, L, fell_at_s=9.0)
    assert m["hand_reach_m"] == pytest.approx(0.04 * (8.0 - DT - 2.0), abs=1e-6)


def test_experiment_metrics_reads_the_robot_file_once(monkeypatch):
    """experiment_metrics reads the robot file once (the contact switch's timeline has
    two metric families that need the layout: contact switch and reach)."""
    import seiko_drake.robot as robot_module
    import seiko_drake.scenario as scenario_module
    sc = load_scenario(DIAGRAMS / "contact_switch.yaml")
    L = _logs(36.0)
    L["contact_state"][:, :2] = 1.0
    calls = []
    real = robot_module.load_robot_description

    def counting(path=None):
        calls.append(path)
        return real(path)

    for module in (robot_module, scenario_module):
        monkeypatch.setattr(module, "load_robot_description", counting)
    m = metrics.experiment_metrics(sc, L)
    assert len(calls) == 1
    assert m["transfer_windows"] == metrics.contact_switch_metrics(sc, L)["transfer_windows"]
    assert len(calls) == 2      # a family called alone reads it itself
