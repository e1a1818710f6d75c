import xml.etree.ElementTree as ET

import pytest
from pydrake.multibody.plant import MultibodyPlant

from seiko_drake.urdf_adapter import add_robot_to_plant, adapted_urdf


@pytest.fixture(scope="module")
def urdf_root(robot):
    return ET.fromstring(adapted_urdf(robot, with_visuals=True))


def test_unsupported_elements_dropped(urdf_root):
    for tag in ("transmission", "gazebo"):
        assert urdf_root.findall(tag) == []
    assert urdf_root.findall(".//collision") == []
    assert urdf_root.findall(".//mimic") == []
    for mesh in urdf_root.findall(".//mesh"):
        fn = mesh.get("filename")
        assert fn.startswith("file://") and fn.endswith(".obj"), fn


def test_joint_set(urdf_root, robot):
    movable = {j.get("name") for j in urdf_root.findall("joint") if j.get("type") != "fixed"}
    assert movable == set(robot.joint_names)
    links = {l.get("name") for l in urdf_root.findall("link")}
    assert "arm_right_6_link" not in links and "gripper_right_base_link" not in links
    assert {"left_hand_frame", "right_hand_frame", "left_sole_link"} <= links
    limits = {j.get("name"): j.find("limit") for j in urdf_root.findall("joint")}
    lim = limits["arm_left_2_joint"]
    # docs/decisions.md#robot-limits-and-geometry: the paper's robot has 100 N*m here
    # (the URDF says 22.32).
    assert float(lim.get("effort")) == 100.0


def test_plant(robot):
    plant = MultibodyPlant(0.0)
    add_robot_to_plant(plant, robot, with_visuals=False)
    plant.Finalize()
    assert plant.num_positions() == 7 + robot.n
    assert plant.num_velocities() == 6 + robot.n
    assert plant.num_actuators() == 0
    mass = plant.CalcTotalMass(plant.CreateDefaultContext())
    # docs/results.md#simulated-robot-measurements: 90.3 kg for this adapted model
    # (URDF minus the right forearm and gripper, plus the 2 kg ball hand).
    assert mass == pytest.approx(90.27, abs=0.05)
    j = plant.GetJointByName("arm_left_4_joint")
    assert j.position_upper_limits()[0] == pytest.approx(-0.6)


def test_missing_urdf_element_is_a_model_error_naming_it():
    from seiko_drake.errors import ModelError
    from seiko_drake.urdf_adapter import _subtree_links
    root = ET.fromstring('<robot><link name="a"/><link name="b"/>'
                         '<joint name="j"><parent link="a"/><child link="b"/></joint></robot>')
    assert _subtree_links(root, "a") == {"a", "b"}
    root = ET.fromstring('<robot><link name="a"/><joint name="j"><parent link="a"/></joint>'
                         '</robot>')
    with pytest.raises(ModelError, match=r"<joint name='j'> has no child/@link"):
        _subtree_links(root, "a")
