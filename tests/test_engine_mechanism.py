"""examples/engine_mechanism.py: the numbers it reads off a run (first saturation, the CoP
at which the sole lifts) and off the two grids (what the full variant did where the
no_torque_limits one failed saturated), on inputs whose answers are known."""
import csv
import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def mech():
    spec = importlib.util.spec_from_file_location("engine_mechanism",
                                                  ROOT / "examples" / "engine_mechanism.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_account_finds_the_saturation_and_the_cop_at_each_lift(mech):
    t = np.arange(0.0, 10.0, 0.01)
    ratio = np.where(t >= 6.0, 1.0, 0.5)
    cop = 0.01 * t                      # 1 cm/s forward
    lift = np.clip(t - 7.0, 0.0, None) * 1e-2   # rises 10 mm/s from 7 s
    run = {"time": t, "max_torque_ratio": ratio, "cop_x_m": cop, "sole_lift_m": lift,
           "fell_at_s": 9.5}
    a = mech.account(run)
    assert a["first_saturation_s"] == pytest.approx(6.0)
    assert a["max_torque_ratio"] == 1.0
    assert a["time_s_at_2mm_lift"] == pytest.approx(7.2, abs=0.011)
    assert a["cop_x_m_at_2mm_lift"] == pytest.approx(0.072, abs=1e-4)
    assert a["cop_x_m_at_10mm_lift"] == pytest.approx(0.08, abs=1e-4)
    assert a["max_cop_x_m_sole_down"] == pytest.approx(0.0705, abs=1e-4)
    # a CoP moving at constant speed is its own 1 s mean: no sway
    assert a["max_cop_x_m_1s_mean_sole_down"] == pytest.approx(0.0705, abs=1e-4)
    assert a["cop_sway_std_m"] == pytest.approx(0.0, abs=1e-9)


def test_the_sway_is_the_cop_about_its_1s_mean(mech):
    t = np.arange(0.0, 20.0, 0.01)
    cop = 0.05 + 0.02 * np.sin(2 * np.pi * 1.0 * t)     # a 1 Hz sway of 2 cm
    run = {"time": t, "max_torque_ratio": np.zeros_like(t), "cop_x_m": cop,
           "sole_lift_m": np.zeros_like(t), "fell_at_s": None}
    a = mech.account(run)
    assert a["cop_sway_std_m"] == pytest.approx(0.02 / np.sqrt(2), rel=0.02)
    assert a["max_cop_x_m_1s_mean_sole_down"] == pytest.approx(0.05, abs=1e-3)
    assert a["max_cop_x_m_sole_down"] == pytest.approx(0.07, abs=1e-5)
    assert a["cop_x_m_at_0.5mm_lift"] is None and a["first_saturation_s"] is None


def _row(variant, trial, success, ratio):
    return {"variant": variant, "velocity_cm_s": "2.0", "mass_kg": "12.0", "trial": trial,
            "success": success, "max_torque_ratio": ratio}


def test_grid_pairs_counts_what_full_did_where_no_torque_limits_failed_saturated(
        mech, tmp_path):
    rows = [_row("no_torque_limits", "0", "0", "1.0"), _row("full", "0", "1", "0.8"),
            _row("no_torque_limits", "1", "0", "1.0"), _row("full", "1", "0", "0.85"),
            _row("no_torque_limits", "2", "0", "1.0"), _row("full", "2", "0", "1.0"),
            _row("no_torque_limits", "3", "0", "0.9"), _row("full", "3", "0", "0.8"),
            _row("no_torque_limits", "4", "1", "1.0"), _row("full", "4", "1", "0.8"),
            _row("no_torque_limits", "5", "0", "1.0")]     # no full run: not a pair
    with open(tmp_path / "trials.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    g = mech.grid_pairs(tmp_path)
    assert g == {"pairs": 5, "ntl_failed_saturated": 3, "full_saturated": 1,
                 "full_saturated_stood": 0, "full_below_limit": 2,
                 "full_below_limit_stood": 1}


def test_series_reads_the_left_sole_cop_and_lift_from_run_logs(mech):
    t = np.array([0.0, 2.0, 3.0])
    lam = np.zeros((3, 18))
    lam[:, 5] = 400.0
    lam[:, 1] = [0.0, -8.0, -20.0]      # tau_y = -f_z cop_x
    ep = np.zeros((3, 12))
    ep[:, 2] = [0.001, 0.001, 0.004]
    logs = {"time": t, "joint_torque": np.array([[1.0, -4.0]] * 3), "lambda_read": lam,
            "effector_position": ep}
    s = mech.series(logs, np.array([2.0, 8.0]))
    assert s["max_torque_ratio"] == [0.5, 0.5, 0.5]
    assert s["cop_x_m"] == pytest.approx([0.0, 0.02, 0.05])
    assert s["sole_lift_m"] == pytest.approx([0.0, 0.0, 0.003])


def test_the_sole_modulus_probe_changes_the_soles_only(mech, tmp_path):
    from seiko_drake.robot import load_robot_description
    stock = load_robot_description()
    probe = load_robot_description(mech.robot_with_sole_modulus(5e7, tmp_path))
    assert probe.contact.hydroelastic_modulus == 5e7
    assert stock.contact.hydroelastic_modulus == 5e6
    assert probe.contact.hand_hydroelastic_modulus == stock.contact.hand_hydroelastic_modulus
    assert probe.joint_names == stock.joint_names
