"""The simulated robot on MuJoCo: the same station, ports and props, another engine.

:class:`MujocoStation` is a :class:`~seiko_drake.station.RobotStation` whose physics is
a MuJoCo model (seiko_drake.mujoco_model) stepped at the station's time step (1 ms) by
:class:`~seiko_drake.mujoco_plant.MujocoPlant`, selected in a scenario by
``station: {engine: mujoco}``. It keeps a Drake MultibodyPlant of the same robot, props
and loads, never stepped: its layout is the one of the ``plant_state`` port, and it gives
the kinematics of evaluation (base height and tilt, the logged effector poses) and the
geometry that draws the MuJoCo state in Meshcat. Its exported ports are RobotStation's;
``contact_results`` carries MuJoCo's contact wrenches (6 per effector, see
seiko_drake.mujoco_plant) instead of Drake's ContactResults.
"""
from __future__ import annotations

from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role, SceneGraph
from pydrake.multibody.plant import DiscreteContactApproximation, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from seiko_drake.mujoco_model import build_mujoco_model
from seiko_drake.mujoco_plant import MujocoPlant
from seiko_drake.robot import RobotDescription, load_robot_description
from seiko_drake.station import RobotStation, StationConfig

__all__ = ["MujocoStation"]


class MujocoStation(RobotStation):
    """Builds the MuJoCo station Diagram (``self.diagram``, the ports of RobotStation)
    and keeps ``self.model`` (the MjModel) and ``self.mujoco_plant`` (its system)."""

    def __init__(self, config: StationConfig | None = None, *, meshcat=None,
                 robot: RobotDescription | None = None):
        self.config = cfg = config or StationConfig(engine="mujoco")
        self.robot = robot = robot or load_robot_description(cfg.robot_file or None)
        cfg.validate(robot)
        self._build_drake_plant(with_visuals=meshcat is not None)
        self.model = build_mujoco_model(self, cfg.mujoco)
        plant = self.plant
        x0 = plant.GetPositionsAndVelocities(plant.CreateDefaultContext())
        builder = DiagramBuilder()
        mj = builder.AddSystem(MujocoPlant(self.model, plant, robot, x0=x0,
                                           period=cfg.time_step, sensors=cfg.sensors))
        mj.set_name("mujoco_plant")
        self.mujoco_plant = self.sensors = mj
        self._scratch = plant.CreateDefaultContext()
        self.servo_faults = self._add_servo_faults(
            builder, mj.get_input_port_desired_state(), mj.get_output_port_plant_state())
        builder.ExportInput(mj.get_input_port_applied_spatial_force(), "applied_spatial_force")
        self._export_readings(
            builder, [mj.get_output_port_wrench(e) for e in robot.effector_names] + [
                mj.get_output_port_joint_position(), mj.get_output_port_joint_velocity(),
                mj.get_output_port_joint_torque(), mj.get_output_port_imu_angular_velocity(),
                mj.get_output_port_imu_orientation()])
        builder.ExportOutput(mj.get_output_port_plant_state(), "plant_state")
        builder.ExportOutput(mj.get_output_port_contact_results(), "contact_results")
        builder.ExportOutput(mj.get_output_port_body_poses(), "body_poses")
        if meshcat is not None:
            self._add_meshcat(builder, meshcat)
        self.diagram = builder.Build()
        self.diagram.set_name("robot_station")

    def _build_drake_plant(self, *, with_visuals: bool) -> None:
        """The Drake plant of the robot, props and loads (not in the diagram)."""
        cfg = self.config
        self.plant = plant = MultibodyPlant(cfg.time_step)
        plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
        self.scene_graph = SceneGraph()
        plant.RegisterAsSourceForSceneGraph(self.scene_graph)
        self._populate_plant(with_visuals=with_visuals)

    def _add_meshcat(self, builder, meshcat) -> None:
        """The MuJoCo state drawn through the Drake plant's geometry."""
        scene_graph = builder.AddSystem(self.scene_graph)
        to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(
            self.plant, input_multibody_state=True))
        to_pose.set_name("mujoco_state_to_pose")
        builder.Connect(self.mujoco_plant.get_output_port_plant_state(),
                        to_pose.get_input_port())
        builder.Connect(to_pose.get_output_port(),
                        scene_graph.get_source_pose_port(self.plant.get_source_id()))
        MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, prefix="visual"))

    # -- run-time helpers (RobotStation's, on the MuJoCo state) ---------------------------
    def plant_context(self, root_context):
        """A Drake plant context at the MuJoCo station's current state (a scratch context
        of this station, refreshed at each call; it keeps the loads attached to it)."""
        mj = self.mujoco_plant
        x = mj.get_output_port_plant_state().Eval(mj.GetMyContextFromRoot(root_context))
        self.plant.SetPositionsAndVelocities(self._scratch, x)
        return self._scratch

    def attach_load(self, plant_context, body, mass: float) -> None:
        """Gives a load body its mass, in MuJoCo's model and in ``plant_context``."""
        super().attach_load(plant_context, body, mass)
        self.mujoco_plant.set_body_mass(body.name(), mass)
