import numpy as np
import pytest

from seiko_drake.errors import ConfigError
from seiko_drake.robot import load_robot_description


def test_paper_joint_set(robot):
    # docs/algorithm.md#robot-model: n = 25 = 12 leg + 2 torso + 7 left arm + 4 right arm.
    assert robot.n == 25
    names = robot.joint_names
    assert sum(n.startswith("leg_") for n in names) == 12
    assert sum(n.startswith("torso_") for n in names) == 2
    assert sum(n.startswith("arm_left_") for n in names) == 7
    assert sum(n.startswith("arm_right_") for n in names) == 4


def test_reduced_limits_match_reference_table(robot):
    # The Retargeting's reduced ranges (docs/algorithm.md#retargeting-constraints).
    expected = {"torso_1_joint": (-0.9948, 0.9948), "torso_2_joint": (-0.0436, 0.5498),
                "arm_left_4_joint": (-1.9722, -0.8618), "leg_left_4_joint": (0.2618, 2.3562),
                "leg_right_1_joint": (-1.3090, 0.0873)}
    lo, hi = robot.reduced_lower, robot.reduced_upper
    for name, (el, eh) in expected.items():
        i = robot.joint_names.index(name)
        assert lo[i] == pytest.approx(el, abs=2e-4)
        assert hi[i] == pytest.approx(eh, abs=2e-4)


def test_default_posture_inside_reduced_limits(robot):
    q = robot.default_posture
    assert np.all(q >= robot.reduced_lower) and np.all(q <= robot.reduced_upper)


def test_effectors(robot):
    assert robot.effector_names == ["left_foot", "right_foot", "left_hand", "right_hand"]
    assert robot.effector("left_foot").wrench_size == 6
    assert robot.effector("right_hand").wrench_size == 3
    with pytest.raises(ConfigError, match="unknown effector 'nose'"):
        robot.effector("nose")


def _write(tmp_path, text):
    p = tmp_path / "robot.yaml"
    p.write_text(text)
    return p


def test_bad_description_names_the_field(tmp_path):
    from seiko_drake.robot import default_robot_file
    good = default_robot_file().read_text()
    bad = good.replace("K: 10000, default: 0.0}", "K: -1, default: 0.0}", 1)
    with pytest.raises(ConfigError, match="torso_1_joint"):
        load_robot_description(_write(tmp_path, bad))
    bad = good.replace("servo_damping_s:", "servo_dampin_s:")
    with pytest.raises(ConfigError, match="servo_damping_s|servo_dampin_s"):
        load_robot_description(_write(tmp_path, bad))
    bad = good.replace("hydroelastic_modulus: 5.0e6", "hydroelastic_modulus: soft", 1)
    with pytest.raises(ConfigError, match="hydroelastic_modulus"):
        load_robot_description(_write(tmp_path, bad))
    with pytest.raises(ConfigError, match="not found"):
        load_robot_description(tmp_path / "missing.yaml")
