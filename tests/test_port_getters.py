"""One rule for every LeafSystem of the package (seiko_drake.systems docstring): each
port has a typed getter, get_input_port_<name>() / get_output_port_<name>(), and the
per-effector ports one getter taking the effector name."""
import ast
import inspect
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import InputPort, LeafSystem, OutputPort

import seiko_drake
from seiko_drake.errors import ConfigError
from seiko_drake.station import RobotStation
from seiko_drake.systems.admittance import EffectorAdmittance
from seiko_drake.systems.controller import SeikoController
from seiko_drake.systems.read_model import ReadModel
from seiko_drake.systems.retargeting import SeikoRetargeting
from seiko_drake.systems.wrench_filter import ComplementaryWrenchFilter
from seiko_drake.model import WholeBodyModel
from seiko_drake.systems.operator import MeshcatOperator
from seiko_drake.timeline import CommandTimeline

_BUILDERS = {
    "SeikoRetargeting": SeikoRetargeting,
    "SeikoController": SeikoController,
    "ReadModel": ReadModel,
    "ComplementaryWrenchFilter": ComplementaryWrenchFilter,
    "EffectorAdmittance": EffectorAdmittance,
    "CommandTimeline": lambda: CommandTimeline([], model=WholeBodyModel()),
    "MeshcatOperator": lambda: MeshcatOperator(),
    "RobotSensors": None,   # built by the station (it needs the plant)
    "SeikoViews": None,     # built on the station, with the pipeline's inputs
    "SensorFaults": None,   # built by the station, with sensor faults
    "ServoFaults": None,    # built by the station, with servo faults
    "MujocoPlant": None,    # built by the MuJoCo station (it needs the model)
}


@pytest.fixture(scope="module")
def station():
    return RobotStation()


def _system_and_effectors(name, station):
    if name == "RobotSensors":
        return station.sensors, station.robot.effector_names
    if name in ("SensorFaults", "ServoFaults"):
        from seiko_drake.faults import FtDropout, ServoStuck
        from seiko_drake.station import StationConfig
        faulty = RobotStation(StationConfig(faults=[FtDropout(), ServoStuck()]))
        system = faulty.sensor_faults if name == "SensorFaults" else faulty.servo_faults
        return system, faulty.robot.effector_names
    if name == "MujocoPlant":
        from seiko_drake.station import StationConfig, make_station
        mj = make_station(StationConfig(engine="mujoco"))
        return mj.mujoco_plant, mj.robot.effector_names
    if name == "SeikoViews":
        from seiko_drake.views import SeikoViews
        hands = {e.name: np.eye(3) for e in station.robot.effectors if e.type == "point"}
        views = SeikoViews(station, None, period=0.1, pipeline=True,
                           contact_rotations=hands)
        return views, views.layout.names
    system = _BUILDERS[name]()
    return system, system.layout.names


def _getters(system):
    """(kind, name, method) of the typed getters of ``system``'s class."""
    base = set(dir(LeafSystem))
    out = []
    for attr in dir(type(system)):
        if attr in base:
            continue
        for kind in ("input", "output"):
            prefix = f"get_{kind}_port_"
            if attr.startswith(prefix):
                out.append((kind, attr[len(prefix):], getattr(system, attr)))
    return out


def _per_effector_name(base: str, effector: str) -> str:
    """The port name of a per-effector getter: wrench -> wrench_<e>, wrench_W -> wrench_<e>_W."""
    head, _, tail = base.partition("_")
    return f"{head}_{effector}" + (f"_{tail}" if tail else "")


def test_every_leaf_system_of_the_package_is_covered():
    found = set()
    for path in Path(seiko_drake.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and any(
                    getattr(b, "id", getattr(b, "attr", None)) == "LeafSystem"
                    for b in node.bases):
                found.add(node.name)
    assert found == set(_BUILDERS)


@pytest.mark.parametrize("name", list(_BUILDERS))
def test_typed_getter_for_every_port(name, station):
    system, effectors = _system_and_effectors(name, station)
    covered = {"input": set(), "output": set()}
    for kind, base, getter in _getters(system):
        per_effector = len(inspect.signature(getter).parameters) == 1
        calls = ([(e, _per_effector_name(base, e)) for e in effectors] if per_effector
                 else [(None, base)])
        for effector, port_name in calls:
            port = getter(effector) if per_effector else getter()
            assert isinstance(port, InputPort if kind == "input" else OutputPort), \
                (name, base, effector)
            expected = (system.GetInputPort if kind == "input"
                        else system.GetOutputPort)(port_name)
            assert port.get_index() == expected.get_index(), (name, base, effector)
            assert port.get_name() == port_name
            assert port.get_system() is system
            covered[kind].add(int(port.get_index()))
        if per_effector:
            with pytest.raises(ConfigError):
                getter("no_such_effector")
    assert covered["input"] == set(range(system.num_input_ports())), name
    assert covered["output"] == set(range(system.num_output_ports())), name
