"""The joint-torque contact-wrench estimator (seiko_drake.wrench_estimator) against the
simulator's contact wrenches: the station's F/T outputs (weld reactions at the sole and
hand frames) are the ground truth here (docs/robots.md#wrench-source)."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from seiko_drake.diagram import add_posture_hold
from seiko_drake.layout import EffectorLayout
from seiko_drake.model import WholeBodyModel
from seiko_drake.station import StationConfig, RobotStation
from seiko_drake.wrench_estimator import JointTorqueWrenchEstimator


def _standing(robot_file: str, t: float = 0.6):
    """A station holding its default posture for ``t`` s: (station, its context, diagram
    context)."""
    station = RobotStation(StationConfig(robot_file=robot_file))
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    add_posture_hold(builder, station, st)
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(t)
    return station, diagram.GetMutableSubsystemContext(st, sim.get_mutable_context())


def _read(station, ctx):
    """(q from the encoders on the true base pose, tau, ground-truth stacked wrench)."""
    robot = station.robot
    model = WholeBodyModel(robot)
    lay = EffectorLayout.from_robot(robot)
    plant = station.plant
    q_plant = station.diagram.GetOutputPort("plant_state").Eval(ctx)[:plant.num_positions()]
    q = q_plant.copy()   # the model's plant and the station's share the URDF joint order
    tau = station.diagram.GetOutputPort("joint_torque").Eval(ctx)
    truth = np.zeros(lay.wrench_size)
    for slot in lay:
        w = station.diagram.GetOutputPort(f"wrench_{slot.name}").Eval(ctx)
        truth[slot.wrench] = w if slot.is_plane else w[3:]  # hands free: ~0
    return model, lay, q, tau, truth


@pytest.mark.parametrize("robot_file, force_tol, torque_tol",
                         [("g1", 1.0, 0.2), ("", 3.0, 1.5)])
def test_static_feet_wrenches_match_the_simulator(robot_file, force_tol, torque_tol):
    """Standing on both feet after 0.6 s of posture hold: the estimate matches the weld
    reactions (docs/robots.md#estimator-accuracy; Talos still sways there, ~0.8 s period,
    and the quasi-static relation drops M qdd)."""
    station, ctx = _standing(robot_file)
    model, lay, q, tau, truth = _read(station, ctx)
    assert model.plant.num_positions() == station.plant.num_positions()
    est = JointTorqueWrenchEstimator(model, lay, [True] * lay.count)
    enabled = np.array([s.is_plane for s in lay])
    lam = est.estimate(q, tau, enabled)
    for slot in lay:
        if slot.is_plane:
            err = lam[slot.wrench] - truth[slot.wrench]
            print(robot_file or "talos", slot.name, np.abs(err).round(3))
            assert np.abs(err[3:]).max() < force_tol, (slot.name, err)
            assert np.abs(err[:3]).max() < torque_tol, (slot.name, err)
            assert truth[slot.normal] > 0.3 * 9.81 * model.total_mass / 2
        else:
            assert np.all(lam[slot.wrench] == 0.0)   # free: not estimated
    # The normal forces carry the weight.
    fz = sum(lam[s.normal] for s in lay if s.is_plane)
    assert fz == pytest.approx(9.81 * model.total_mass, rel=0.01)


def test_known_ft_wrench_is_kept_and_the_rest_estimated():
    """A mixed robot: the left foot by F/T (known), the right foot from the torques."""
    station, ctx = _standing("")
    model, lay, q, tau, truth = _read(station, ctx)
    est = JointTorqueWrenchEstimator(model, lay, [s.name == "right_foot" for s in lay])
    enabled = np.array([s.is_plane for s in lay])
    lam = est.estimate(q, tau, enabled, known=truth)
    left, right = lay.slot("left_foot").wrench, lay.slot("right_foot").wrench
    assert np.array_equal(lam[left], truth[left])
    assert np.abs(lam[right] - truth[right])[3:].max() < 3.0
