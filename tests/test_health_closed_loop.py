"""The health monitor in closed loop (issue 21's done criteria): the operator mistakes
and the F/T dropout on the push, each scenario run once (module fixtures)."""
from pathlib import Path

import numpy as np
import pytest

from seiko_drake.layout import default_layout
from seiko_drake.run import run_scenario
from seiko_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
HAND = default_layout().slot("left_hand")

pytestmark = pytest.mark.slow


def _run(tmp_path_factory, path, duration_s, overrides=None):
    s = load_scenario(ROOT / path, overrides=overrides) if overrides else load_scenario(
        ROOT / path)
    out = tmp_path_factory.mktemp(s.name)
    metrics = run_scenario(s, progress=False, duration_s=duration_s, record_dir=out,
                           replay=False)
    return metrics, dict(np.load(out / "logs.npz"))


def _events(metrics, what):
    return [e for e in metrics["health_events"] if e["what"] == what]


@pytest.fixture(scope="module")
def impact(tmp_path_factory):
    # Without the monitor this run fell at 4.05 s (measured at a73c57e and on this
    # branch with pipeline.health.enabled: false).
    return _run(tmp_path_factory, "diagrams/faults/hand_impact.yaml", 5.0)


def test_the_hand_impact_is_logged_and_the_robot_stands(impact):
    metrics, logs = impact
    assert metrics["error"] is None and not metrics["fell"]
    hits = _events(metrics, "impact")
    assert len(hits) == 1 and hits[0]["target"] == "left_hand"
    assert hits[0]["action"] == "stop_command"
    # The hand reaches the wall (4.4 cm) at 0.5 m/s after ~2.29 s with the command lag.
    assert 2.05 < hits[0]["t"] < 2.4
    # The command stopped: the desired hand position stays within 3 cm of the wall
    # face's ball-centre position (0.46 m; measured 0.480 m, the command filter's
    # deceleration; without the monitor it went to 0.61 m) and the admittance then
    # backs it off in front of the wall.
    x_d = logs["effector_position_d"][:, 3 * HAND.index]
    assert x_d.max() < 0.49
    assert x_d[-1] < 0.46
    assert np.isfinite(logs["servo_command"]).all()


@pytest.fixture(scope="module")
def in_air(tmp_path_factory):
    return _run(tmp_path_factory, "diagrams/faults/contact_in_air.yaml", 4.5)


def test_a_contact_enabled_in_the_air_is_refused_within_1_s(in_air):
    metrics, logs = in_air
    assert not metrics["fell"]
    refused = _events(metrics, "contact_refused")
    assert [e["target"] for e in refused] == ["left_hand"]
    assert 3.0 < refused[0]["t"] <= 4.0           # the enable is at 3.0 s
    t = logs["time"]
    enabled = logs["contact_state"][:, HAND.index] > 0.5
    assert enabled[(t > 3.1) & (t < 3.4)].all()   # accepted by the Retargeting, then
    assert not enabled[t > 4.0].any()             # removed within 1 s of the enable
    flex = np.linalg.norm(logs["lambda_flex"][:, HAND.wrench], axis=1)
    assert flex.max() < 20.0


@pytest.fixture(scope="module")
def dropout(tmp_path_factory):
    return _run(tmp_path_factory, "diagrams/wall_push.yaml", 16.5,
                "station: {faults: [!FtDropout {ft_sensor: left_hand, start_s: 14.0, "
                "duration_s: 0.5}]}\npipeline: {health: {enabled: true}}")


def test_an_ft_dropout_on_the_push_ends_it_safely(dropout):
    metrics, logs = dropout
    assert metrics["error"] is None and not metrics["fell"]
    ev = metrics["health_events"]
    assert all(e["t"] >= 14.0 for e in ev)        # nothing before the fault
    assert [(e["what"], e["action"]) for e in ev[:3]] == [
        ("ft_dropout", "drop_ft"), ("integrators_frozen", "freeze"),
        ("push_ended", "end_push")]
    assert ev[0]["t"] == pytest.approx(14.0, abs=0.0041)
    t, n = logs["time"], HAND.normal
    after = t > 14.0
    # No wind-up on the blind contact: the flexible model stays within 8 N above
    # lambda_d (measured 5.1 N, after the F/T is readmitted at 14.7 s; 1.9 N before the
    # fault). Without the monitor: 19.0 N (77 -> 85 N during the dropout, 94 N after).
    assert ev[3]["what"] == "ft_readmitted" and ev[3]["t"] == pytest.approx(14.7, abs=0.01)
    assert np.max(logs["lambda_flex"][after, n] - logs["lambda_d"][after, n]) < 8.0
    # The push ramps down toward the 15 N touch (at <= 10 N/s: measured 51.2 N at
    # 16.5 s) and the hand stays on the wall.
    end = t > 16.4
    assert logs["lambda_d"][end, n].max() < 55.0
    assert logs["lambda_read"][end, n].min() > 30.0
    assert (logs["contact_state"][t > 14.0, HAND.index] > 0.5).all()
    assert np.isfinite(logs["servo_command"]).all()


@pytest.fixture(scope="module")
def frozen_and_servos(tmp_path_factory):
    # wall_push's push ramp (lambda_d rising at 10 N/s from 6.0 s): the pushing hand's
    # F/T frozen for 0.5 s, then the left elbow's servo stuck, then the right (free)
    # elbow's effort capped at 5 % (3.5 N m; it holds ~8 N m).
    return _run(tmp_path_factory, "diagrams/wall_push.yaml", 7.7, (
        "station: {faults: [!FtFrozen {ft_sensor: left_hand, start_s: 6.5, duration_s: 0.5},"
        " !ServoStuck {joint: arm_left_4_joint, start_s: 7.2},"
        " !ServoEffortCap {joint: arm_right_4_joint, start_s: 7.45, effort_fraction: 0.05}]}"
        "\npipeline: {health: {enabled: true}}"))


def test_a_frozen_ft_is_dropped_and_its_integrator_held(frozen_and_servos):
    metrics, logs = frozen_and_servos
    assert metrics["error"] is None and not metrics["fell"]
    ev = metrics["health_events"]
    assert all(e["t"] >= 6.5 for e in ev)         # nothing before the first fault
    assert [(e["what"], e["target"], e["action"]) for e in ev[:3]] == [
        ("ft_frozen", "left_hand", "drop_ft"), ("integrators_frozen", "left_hand", "freeze"),
        ("push_ended", "left_hand", "end_push")]
    # Still from 6.5 s; the model's normal force moves ~10 N/s: 1 N (frozen_model_n)
    # and 0.1 s (frozen_s) later (measured 6.684 s).
    assert 6.6 <= ev[0]["t"] <= 6.8
    readmitted = _events(metrics, "ft_readmitted")
    assert readmitted and readmitted[0]["t"] == pytest.approx(7.0 + 0.2, abs=0.01)
    # Held: the hand's lambda_flex - lambda_d stands still while the F/T is dropped
    # (measured -6.75 N from 6.7 to 7.2 s), the feedback (10) not integrating.
    t, n = logs["time"], HAND.normal
    held = (t > ev[0]["t"] + 0.01) & (t < readmitted[0]["t"] - 0.01)
    gap = logs["lambda_flex"][held, n] - logs["lambda_d"][held, n]
    assert held.sum() > 30 and np.ptp(gap) < 0.05


def test_stuck_and_capped_servos_are_told_apart_and_safe_stop(frozen_and_servos):
    metrics, logs = frozen_and_servos
    stuck = _events(metrics, "servo_stuck")
    assert [(e["target"], e["action"]) for e in stuck] == [("arm_left_4_joint", "safe_stop")]
    assert 7.2 < stuck[0]["t"] <= 7.35             # measured 7.276 s
    capped = _events(metrics, "servo_effort_capped")
    assert [e["target"] for e in capped] == ["arm_right_4_joint"]
    assert 7.45 < capped[0]["t"] <= 7.6          # measured 7.502 s
    # Safe stop: faded to the Retargeting-only command, nothing non-finite sent.
    fade = logs["health_status"][:, -3]
    assert fade[logs["time"] > stuck[0]["t"] + 0.1].min() > 0.0
    assert np.isfinite(logs["servo_command"]).all()
    assert not _events(metrics, "servo_not_tracking")
