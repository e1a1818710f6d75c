"""Closed-loop scenarios (SEIKO pipeline + timeline) run end to end through the CLI.

The pipeline runs at ~0.3x real time, so the default test simulates 0.8 s only (the
Controller starts at ControllerConfig.start_time_s = 0.5 s); the full
experiments (diagrams/wall_push.yaml etc., 20-36 s of simulated time, minutes of wall
time each) are marked slow.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from seiko_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]

METRIC_KEYS = (
    "sim_time_s", "wall_time_s", "realtime_factor", "fell", "min_base_height_m", "error",
    "qp_failures", "retargeting_ms_median", "controller_ms_median", "max_torque_ratio",
    "retargeting_qp_solve_ms_median", "controller_qp_solve_ms_median", "contacts_final",
    "contact_switches", "normal_force_tracking",
)
LOG_KEYS = (
    "time", "joint_torque", "wrench_left_hand", "plant_state", "lambda_d", "lambda_read",
    "lambda_flex", "lambda_filtered", "contact_state", "retargeting_diagnostics",
    "controller_diagnostics", "effector_position", "effector_position_d", "q_d",
    "velocity_command", "push_mode", "push_force_rate", "contact_desired",
)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "seiko_drake.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=3600)


def _check_outputs(out: Path, name: str, duration: float) -> dict:
    metrics = json.loads((out / "metrics.json").read_text())
    for key in METRIC_KEYS:
        assert key in metrics, key
    assert metrics["error"] is None
    # The run stops early only when the robot fell.
    assert metrics["fell"] or metrics["sim_time_s"] == pytest.approx(duration)
    assert metrics["pipeline_enabled"] is True
    html = (out / "replay.html").read_text()
    assert html.startswith("<") and "meshcat" in html.lower()
    assert load_scenario(out / "config.yaml").name == name
    logs = np.load(out / "logs.npz")
    for key in LOG_KEYS:
        assert key in logs.files, key
    n = len(logs["time"])
    assert n > 0 and all(len(logs[k]) == n for k in LOG_KEYS)
    assert logs["lambda_d"].shape[1] == 18 and logs["lambda_read"].shape[1] == 18
    for png in ("forces.png", "torque_ratios.png", "feet_tangential.png"):
        assert (out / png).stat().st_size > 1000, png
    return metrics


def test_short_wall_push_run_writes_every_output(tmp_path):
    out = tmp_path / "out"
    r = _cli("run", str(ROOT / "diagrams" / "wall_push.yaml"), "--record", str(out),
             "--duration", "0.8", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    metrics = _check_outputs(out, "wall_push", 0.8)
    assert json.loads(r.stdout[r.stdout.index("{"):r.stdout.rindex("}") + 1]) == metrics
    assert metrics["controller_enabled"] is True
    assert metrics["qp_failures"] == 0 and metrics["fell"] is False
    assert metrics["retargeting_qp_solves"] == 400 and metrics["controller_qp_solves"] > 0
    assert metrics["retargeting_ms_median"] > 0 and metrics["controller_ms_median"] > 0
    assert 0 < metrics["max_torque_ratio"] < 1
    assert metrics["contacts_final"] == ["left_foot", "right_foot"]
    assert (out / "push_left_hand.png").is_file() and (out / "effector_positions.png").is_file()


def test_short_run_without_controller(tmp_path):
    out = tmp_path / "out"
    r = _cli("run", str(ROOT / "diagrams" / "wall_push.yaml"), "--record", str(out),
             "--duration", "0.2", "--no-controller", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["controller_enabled"] is False
    assert load_scenario(out / "config.yaml").pipeline.controller.enabled is False


# Full experiments (paper Figs. 3-6, docs/results.md#paper-figures), each run once per
# module (with and without the Controller where the acceptance compares them) and
# shared by the tests below.
_RUNS = {}


def _experiment(name: str, tmp_path_factory, *, no_controller: bool = False,
                extra: tuple = ()) -> dict:
    key = (name, no_controller, extra)
    if key not in _RUNS:
        out = tmp_path_factory.mktemp(f"{name}_{'ol' if no_controller else 'cl'}")
        args = ["run", str(ROOT / "diagrams" / f"{name}.yaml"), "--record", str(out / name),
                "--quiet"] + (["--no-controller"] if no_controller else []) + list(extra)
        r = _cli(*args, cwd=out)
        assert r.returncode in (0, 3), r.stderr       # 3: the robot fell
        scenario = load_scenario(ROOT / "diagrams" / f"{name}.yaml")
        _RUNS[key] = (_check_outputs(out / name, name, scenario.duration_s), out / name)
        # The exit code says whether the robot fell, and only then.
        assert (r.returncode == 3) == _RUNS[key][0]["fell"], r.stderr
    return _RUNS[key]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["wall_push", "contact_switch", "damping", "far_reach"])
def test_full_experiment(tmp_path_factory, name):
    metrics, out = _experiment(name, tmp_path_factory)
    assert metrics["qp_failures"] == 0
    assert metrics["fell"] is False
    if name == "wall_push":
        hand = metrics["normal_force_tracking"]["left_hand"]
        assert hand["desired_max_n"] == pytest.approx(75.0, abs=0.5)
        assert (out / "push_left_hand.png").is_file()
    if name == "contact_switch":
        switched = [(s["effector"], s["enabled"]) for s in metrics["contact_switches"]]
        assert switched == [("right_foot", False), ("right_foot", True)]
    if name == "damping":
        assert metrics["push_count"] == 10 and (out / "imu.png").is_file()
        assert len(metrics["log_decrement_per_push"]) == 10


@pytest.mark.slow
def test_wall_push_acceptance(tmp_path_factory):
    """Fig. 3: with the Controller the hand's normal force follows the 75 N
    plateau within 3 N RMS; without it the error is at least twice as large."""
    cl, _ = _experiment("wall_push", tmp_path_factory)
    ol, _ = _experiment("wall_push", tmp_path_factory, no_controller=True)
    assert cl["push_force_target_n"] == pytest.approx(75.0)
    assert cl["push_force_plateau_s"] > 5.0            # 13.5-20 s of the timeline
    assert cl["push_force_rms_error_n"] <= 3.0
    assert ol["fell"] is False
    assert ol["push_force_rms_error_n"] >= 2.0 * cl["push_force_rms_error_n"]


@pytest.mark.slow
def test_contact_switch_against_open_loop(tmp_path_factory):
    """Fig. 4: with the Controller and the admittance the load transfer is smooth
    (measured 0.5 s slopes of the ReadModel's normal forces) and the foot's touchdown soft;
    the Retargeting alone (no Controller, no admittance: the paper's comparison) transfers
    the load abruptly."""
    cl, _ = _experiment("contact_switch", tmp_path_factory)
    ol, _ = _experiment("contact_switch", tmp_path_factory, no_controller=True,
                        extra=("--set", "pipeline: {use_admittance: false}"))
    assert ol["fell"] is False
    rate = load_scenario(ROOT / "diagrams" / "contact_switch.yaml").pipeline.retargeting \
        .foot_force_rate
    for foot in ("left_foot", "right_foot"):
        assert cl["max_vertical_force_rate_n_per_s_desired"][foot] == pytest.approx(rate, abs=1.0)
        assert (cl["max_vertical_force_rate_n_per_s"][foot]
                < 0.5 * ol["max_vertical_force_rate_n_per_s"][foot])
    assert cl["touchdown_peak_force_n"]["right_foot"] > 20.0   # it did touch down
    assert (cl["touchdown_peak_force_n"]["right_foot"]
            < 0.7 * ol["touchdown_peak_force_n"]["right_foot"])


@pytest.mark.slow
def test_contact_switch_rate_within_60_n_per_s(tmp_path_factory):
    """Fig. 4 acceptance: the MEASURED transfer rate (0.5 s slopes of both feet's
    normal forces while the load moves) stays within 60 N/s. Measured 55 N/s (lambda_d
    at 45 N/s, see diagrams/contact_switch.yaml); 82 N/s with lambda_d at 60 N/s."""
    m, _ = _experiment("contact_switch", tmp_path_factory)
    rates = m["max_vertical_force_rate_n_per_s"]
    assert m["fell"] is False
    assert rates["left_foot"] <= 60.0 and rates["right_foot"] <= 60.0


@pytest.mark.slow
def test_damping_increases_with_kd(tmp_path):
    """Fig. 5 acceptance: the log decrement of the torso's sagittal rate after
    a push strictly increases from Kd = 0 to 0.01 to 0.05 (first 3 pushes of the damping
    scenario each; measured 0.51 / 0.53 / 0.61, and 0.51 / - / 0.38 with the
    reference's 10 Hz lambda_dot_read filter)."""
    deltas = []
    for kd in (0.0, 0.01, 0.05):
        out = tmp_path / f"kd_{kd}"
        r = _cli("run", str(ROOT / "diagrams" / "damping.yaml"), "--record", str(out),
                 "--quiet", "--duration", "15",
                 "--set", f"pipeline: {{controller: {{Kd: {kd}}}}}", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        m = json.loads((out / "metrics.json").read_text())
        assert m["fell"] is False and m["qp_failures"] == 0
        assert len(m["log_decrement_per_push"]) == 3
        deltas.append(m["log_decrement_median"])
    assert deltas[0] < deltas[1] < deltas[2], deltas


@pytest.mark.slow
def test_far_reach_acceptance(tmp_path_factory):
    """Fig. 6: 9 kg unmodelled on the reaching hand, trigger ratio 0.6: no fall
    and every joint at most at 0.65 of its effort with the Controller; without it the
    robot falls."""
    cl, _ = _experiment("far_reach", tmp_path_factory)
    assert cl["fell"] is False
    assert cl["max_torque_ratio"] <= 0.65
    assert cl["hand_reach_m"] > 0.35
    assert cl["controller_min_torque_limit_ratio"] < 1.0   # the law (12) did engage
    ol, _ = _experiment("far_reach", tmp_path_factory, no_controller=True)
    assert ol["fell"] is True


def test_external_push_reaches_the_plant_in_posture_hold():
    """!ExternalPush drives the station's applied_spatial_force input (no pipeline)."""
    from pydrake.systems.analysis import Simulator

    from seiko_drake.run import build_scenario

    def base_velocity_x(push: bool) -> float:
        text = "duration_s: 0.3\n"
        if push:
            text += ("timeline:\n  - !ExternalPush {body: torso_2_link, start_s: 0.05, "
                     "duration_s: 0.1, force: [150, 0, 0]}\n")
        built = build_scenario(load_scenario(ROOT / "diagrams" / "stand.yaml", overrides=text))
        sim = Simulator(built.diagram)
        sim.AdvanceTo(0.15)
        plant = built.station.plant
        ctx = plant.GetMyContextFromRoot(sim.get_context())
        return float(plant.GetBodyByName("base_link").EvalSpatialVelocityInWorld(ctx)
                     .translational()[0])

    # 15 N s on a 90 kg robot: ~0.17 m/s if it were free; the servos and feet hold most.
    assert base_velocity_x(True) - base_velocity_x(False) > 0.01
