"""Every robot from its robot file, and the Unitree G1's closed-loop scenarios
(diagrams/g1/*.yaml; docs/robots.md). G1 has no F/T sensor: its wrenches come from the
joint torques, so its acceptance is also checked on the simulator's true contact forces
(the station's weld reactions, evaluation only)."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from seiko_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("robot_file, n, mass", [("", 25, 90.27), ("g1", 23, 33.34)])
def test_whole_pipeline_builds_for_each_robot(robot_file, n, mass):
    """One scenario per robot file, the whole SEIKO pipeline built and stepped 0.02 s."""
    from seiko_drake.run import build_scenario
    text = (f"station: {{robot_file: '{robot_file}'}}\n"
            "pipeline: {enabled: true}\nduration_s: 0.02\n")
    built = build_scenario(load_scenario(overrides=text))
    robot = built.station.robot
    assert robot.n == n
    sim = Simulator(built.diagram)
    sim.AdvanceTo(0.02)
    plant = built.station.plant
    ctx = plant.GetMyContextFromRoot(sim.get_context())
    assert plant.CalcTotalMass(ctx) == pytest.approx(mass, abs=0.05)
    read = next(s for s in built.diagram.GetSystems() if s.get_name() == "read_model")
    assert read.uses_joint_torques == (robot_file == "g1")


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "seiko_drake.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=3600)


_RUNS: dict = {}
_OUT: dict = {}


def _run(name: str, tmp_path_factory, *, no_controller: bool = False) -> dict:
    key = (name, no_controller)
    if key not in _RUNS:
        out = tmp_path_factory.mktemp(f"g1_{name}_{'ol' if no_controller else 'cl'}") / name
        r = _cli("run", str(ROOT / "diagrams" / "g1" / f"{name}.yaml"), "--record", str(out),
                 "--quiet", *(["--no-controller"] if no_controller else []), cwd=out.parent)
        assert r.returncode == 0, r.stderr
        m = json.loads((out / "metrics.json").read_text())
        assert m["error"] is None and m["qp_failures"] == 0
        _RUNS[key], _OUT[key] = m, out
    return _RUNS[key]


@pytest.mark.slow
def test_g1_stands(tmp_path_factory):
    """3 s under SEIKO: no fall, the soles carry the weight (measured 327.07 N of
    327.08 N)."""
    m = _run("stand", tmp_path_factory)
    assert m["fell"] is False
    assert m["sole_normal_force_sum_n_mean_2nd_half"] == pytest.approx(
        m["robot_weight_n"], rel=0.01)


@pytest.mark.slow
def test_g1_wall_push_acceptance(tmp_path_factory):
    """40 N plateau: with the Controller <= 3 N RMS (estimate and true force), without
    it at least twice worse (measured: 0.90 / 0.97 N true, open loop 22.4 / 21.9 N)."""
    cl = _run("wall_push", tmp_path_factory)
    ol = _run("wall_push", tmp_path_factory, no_controller=True)
    assert cl["fell"] is False and ol["fell"] is False
    assert cl["push_force_target_n"] == pytest.approx(40.0)
    assert cl["push_force_plateau_s"] > 3.0
    assert cl["push_force_rms_error_n"] <= 3.0
    assert cl["push_force_rms_error_true_n"] <= 3.0
    assert ol["push_force_rms_error_true_n"] >= 2.0 * cl["push_force_rms_error_true_n"]
    assert ol["push_force_rms_error_n"] >= 2.0 * cl["push_force_rms_error_n"]


def _true_rates(name: str, *, enable: bool) -> dict:
    """max_vertical_force_rate_n_per_s_true over the disable (or enable) windows only."""
    from seiko_drake.metrics import contact_switch_metrics
    from seiko_drake.timeline import Contact
    out = _OUT[(name, False)]
    sc = load_scenario(out / "config.yaml")
    sc.timeline = [e for e in sc.timeline if not isinstance(e, Contact) or e.enable == enable]
    logs = dict(np.load(out / "logs.npz"))
    return contact_switch_metrics(sc, logs)["max_vertical_force_rate_n_per_s_true"]


@pytest.mark.slow
def test_g1_contact_switch(tmp_path_factory):
    """Right foot off (30 N/s), lifted 3 cm, put back, right hand on a side wall: no fall,
    both switches, and the TRUE transfer rate of the removal <= 60 N/s (measured 42 / 50
    N/s; the estimate agrees within 1 N/s)."""
    m = _run("contact_switch", tmp_path_factory)
    assert m["fell"] is False
    switched = [(s["effector"], s["enabled"]) for s in m["contact_switches"]]
    assert switched == [("right_foot", False), ("right_foot", True)]
    rates = _true_rates("contact_switch", enable=False)
    assert rates["left_foot"] <= 60.0 and rates["right_foot"] <= 60.0


@pytest.mark.slow
def test_g1_contact_switch_reload_rate_within_60_n_per_s(tmp_path_factory):
    """After the re-enable the TRUE transfer rate of both feet <= 60 N/s (measured 36 /
    37 N/s with the scenario's posture_weight 1; 111 / 146 N/s at the default 10, whose
    fast posture return swung the reloaded foot: docs/decisions.md#g1-contact-switch-
    posture-weight); the estimated rates of both switches, which the metrics report, too
    (measured 42 / 50 N/s, the removal's)."""
    m = _run("contact_switch", tmp_path_factory)
    rates = _true_rates("contact_switch", enable=True)
    assert rates["left_foot"] <= 60.0 and rates["right_foot"] <= 60.0
    assert max(m["max_vertical_force_rate_n_per_s"].values()) <= 60.0


@pytest.mark.slow
def test_g1_far_reach(tmp_path_factory):
    """Right hand 15 cm forward with 1 kg unmodelled: no fall (measured max torque
    ratio 0.42; 20 cm with 2 kg fell)."""
    m = _run("far_reach", tmp_path_factory)
    assert m["fell"] is False
    assert m["hand_reach_m"] > 0.12
