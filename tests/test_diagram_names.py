"""Every system of a scenario's Diagram has a name of its own, so that
``seiko-drake graph`` draws a readable picture (no ``drake/systems/VectorLogSink@...``)."""
import pytest

from seiko_drake.run import build_scenario
from seiko_drake.scenario import load_scenario

from test_scenario_cli import DIAGRAMS


def _systems(diagram, prefix=""):
    for system in diagram.GetSystems():
        path = f"{prefix}/{system.get_name()}"
        yield path, system
        if hasattr(system, "GetSystems"):
            yield from _systems(system, path)


def _unnamed(diagram):
    return [(path, type(s).__name__) for path, s in _systems(diagram)
            # Drake's default name is the memory object name, "drake/systems/Type@<address>".
            if not s.get_name() or "@" in s.get_name()]


@pytest.mark.parametrize("path", DIAGRAMS, ids=[p.stem for p in DIAGRAMS])
def test_every_system_has_a_name(path):
    built = build_scenario(load_scenario(path))
    assert _unnamed(built.diagram) == []
    names = [p for p, _ in _systems(built.diagram)]
    assert len(names) == len(set(names))
    for signal, sink in built.loggers.items():
        assert sink.get_name() == f"log_{signal}"


def test_every_system_has_a_name_with_the_views():
    from pydrake.geometry import Meshcat, MeshcatParams
    meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
    built = build_scenario(load_scenario(DIAGRAMS[0].parent / "wall_push.yaml"),
                           meshcat=meshcat)
    assert _unnamed(built.diagram) == []
