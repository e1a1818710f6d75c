import pytest

from seiko_drake.robot import load_robot_description


@pytest.fixture(scope="session")
def robot():
    return load_robot_description()
