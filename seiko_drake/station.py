"""The simulated, position-controlled robot ("station"): plant, contact, servos, sensors.

This is the stand-in for the real robot. The controller side of seiko-drake only ever
talks to it through the ports listed in :class:`RobotStation` (joint commands in; encoder,
torque, F/T and IMU readings out). Ground-truth ports (``plant_state``, ``contact_results``)
are exported for evaluation and visualisation only, never for control.

Physics (docs/algorithm.md#simulated-robot, docs/decisions.md#contact-model):
- discrete MultibodyPlant (1 ms default) with the SAP solver;
- each controlled joint is a JointActuator with PdControllerGains (p = K of
  the robot file = the joint flexibility model of SEIKO, d = servo_damping_s * K) and
  the robot's effort limit; driven through the plant's desired-state input port;
- compliant-hydroelastic box soles and ball hands against rigid world geometry.
"""

import dataclasses
import math
import typing

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties, Box, MeshcatVisualizer, MeshcatVisualizerParams,
    ProximityProperties, Role, Sphere,
)
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig,
)
from pydrake.multibody.tree import PdControllerGains, SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from seiko_drake.errors import ConfigError
from seiko_drake.layout import EffectorLayout
from seiko_drake.faults import (
    SENSOR_FAULTS, SERVO_FAULTS, Fault, SensorFaults, ServoFaults, validate_faults,
)
from seiko_drake.mujoco_model import MujocoConfig
from seiko_drake.robot import RobotDescription, load_robot_description
from seiko_drake.sensors import SensorConfig, RobotSensors
from seiko_drake.start import (
    START_TOLERANCE_M, StartPose, place_start, start_posture, support_rotation,
)
from seiko_drake.urdf_adapter import add_robot_to_plant
from seiko_drake.world import (
    Handrail, SideWall, Slope, Stairs, Table, Wall, add_world, surface_under,
)

__all__ = ["HandLoad", "ModelErrors", "StationConfig", "RobotStation", "make_station",
           "ENGINES"]

#: The physics engines a station can run on (``station.engine``).
ENGINES = ("drake", "mujoco")

#: A sole corner this far (m) above or below the surface it starts on is "on" it.
_START_TOLERANCE_M = START_TOLERANCE_M

PropConfig = typing.Union[Wall, SideWall, Stairs, Slope, Table, Handrail]


@dataclasses.dataclass
class HandLoad:
    """An unmodelled load carried by a hand, upstream of its F/T sensor, so the hand's
    contact sensor does not see it, as with the paper's load on the ball hand.

    ``at``: ``"hand"`` puts it at the hand's sensor frame (the effector's point, e.g.
    0.2425 m below the left wrist flange arm_left_7_link); ``"wrist"`` at the origin of
    the last moving link before the hand (on the last wrist joint's axis), so that the
    wrist joints do not carry its moment and the load acts on the elbow and shoulder.
    The left wrist's last two joints have 8 N m effort limits: at ``"hand"`` a 3 kg load
    already saturates arm_left_7_joint (measured: at 100 % from 0.03 s after the load is
    attached, for the rest of a robustness-grid trial).
    """
    effector: str = "right_hand"
    mass_kg: float = 0.0
    time_s: float = 0.0  # when it is attached (0: from the start)
    at: str = "hand"


@dataclasses.dataclass
class ModelErrors:
    """What the simulated robot has that the controller's model does not know."""
    torso_extra_mass_kg: float = 0.0           # paper: +6.3 kg on the real robot
    torso_mass_offset_m: typing.List[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 0.1])  # in the torso link frame
    hand_loads: typing.List[HandLoad] = dataclasses.field(default_factory=list)
    stiffness_scale: float = 1.0               # simulated K = scale * model K
    friction: float = 0.8                      # Coulomb friction of every contact surface


@dataclasses.dataclass
class StationConfig:
    # The physics engine: "drake" (RobotStation) or "mujoco" (seiko_drake.mujoco_station).
    engine: str = "drake"
    time_step: float = 0.001                   # s, plant step
    discrete_contact_approximation: str = "sap"
    robot_file: str = ""                       # robot file or packaged name; empty: default
    props: typing.List[PropConfig] = dataclasses.field(default_factory=list)
    model_errors: ModelErrors = dataclasses.field(default_factory=ModelErrors)
    sensors: SensorConfig = dataclasses.field(default_factory=SensorConfig)
    # False: the soles start on the ground (z = 0) and a prop above the ground under a
    # sole is an error; True: the robot is raised so that its soles stand on the (flat,
    # common) surface under them, e.g. a stairs' step or a table top.
    start_on_props: bool = False
    # A start pose (posture, base orientation and height) instead of the default posture
    # with level soles (seiko_drake.start, docs/scenarios.md#a-start-pose-stationstart).
    start: typing.Optional[StartPose] = None
    # Injected sensor and servo faults (seiko_drake.faults, docs/scenarios.md#faults-stationfaults).
    faults: typing.List[Fault] = dataclasses.field(default_factory=list)
    # MuJoCo's contact and solver parameters (engine: mujoco only).
    mujoco: MujocoConfig = dataclasses.field(default_factory=MujocoConfig)

    def validate(self, robot: RobotDescription) -> None:
        if self.engine not in ENGINES:
            raise ConfigError(f"station.engine must be one of {list(ENGINES)}, "
                              f"got {self.engine!r}")
        self.mujoco.validate()
        if not (math.isfinite(self.time_step) and 0 < self.time_step <= 0.01):
            raise ConfigError(f"station.time_step must be in (0, 0.01] s, got {self.time_step!r}")
        if self.discrete_contact_approximation not in ("sap", "lagged", "similar"):
            raise ConfigError(
                "station.discrete_contact_approximation must be 'sap', 'lagged' or 'similar' "
                f"(PD actuators need a SAP-based solver), got "
                f"{self.discrete_contact_approximation!r}")
        e = self.model_errors
        if not (math.isfinite(e.torso_extra_mass_kg) and e.torso_extra_mass_kg >= 0):
            raise ConfigError("model_errors.torso_extra_mass_kg must be >= 0, "
                              f"got {e.torso_extra_mass_kg!r}")
        if len(e.torso_mass_offset_m) != 3:
            raise ConfigError("model_errors.torso_mass_offset_m must have 3 components")
        if not (math.isfinite(e.stiffness_scale) and e.stiffness_scale > 0):
            raise ConfigError(
                f"model_errors.stiffness_scale must be > 0, got {e.stiffness_scale!r}")
        for i, load in enumerate(e.hand_loads):
            if load.effector not in robot.effector_names or "hand" not in load.effector:
                raise ConfigError(f"model_errors.hand_loads[{i}].effector = {load.effector!r} "
                                  "is not a hand effector")
            if not (math.isfinite(load.mass_kg) and load.mass_kg >= 0):
                raise ConfigError(f"model_errors.hand_loads[{i}].mass_kg must be >= 0")
            if not (math.isfinite(load.time_s) and load.time_s >= 0):
                raise ConfigError(f"model_errors.hand_loads[{i}].time_s must be >= 0")
            if load.at not in ("hand", "wrist"):
                raise ConfigError(f"model_errors.hand_loads[{i}].at = {load.at!r}: expected "
                                  "'hand' or 'wrist'")
        if self.start is not None:
            if self.start_on_props:
                raise ConfigError("station.start and station.start_on_props: a start pose "
                                  "settles on the props itself (base_height_m: null); drop "
                                  "start_on_props")
            self.start.validate(robot)
        self.sensors.validate()
        validate_faults(self.faults, robot.effector_names, robot.joint_names)


def _compliant(modulus: float, dissipation: float, margin: float, friction: float,
               resolution_hint: float) -> ProximityProperties:
    props = ProximityProperties()
    AddCompliantHydroelasticProperties(resolution_hint, modulus, props)
    props.AddProperty("hydroelastic", "hunt_crossley_dissipation", dissipation)
    props.AddProperty("hydroelastic", "margin", margin)
    props.AddProperty("material", "coulomb_friction", CoulombFriction(friction, friction))
    return props


def _last_moving_link(plant, body):
    """The nearest body at or above ``body`` whose inboard joint moves (the composite of
    welded links it belongs to): for a hand, the link after the last wrist joint."""
    while True:
        joint = next((plant.get_joint(j) for j in plant.GetJointIndices(body.model_instance())
                      if plant.get_joint(j).child_body().index() == body.index()), None)
        if joint is None or joint.num_velocities() > 0:
            return body
        body = joint.parent_body()


def _load_inertia(mass: float) -> SpatialInertia:
    """A compact load (a 5 cm solid sphere) of the given mass; zero for no load."""
    if mass <= 0.0:
        return SpatialInertia.Zero()
    return SpatialInertia.SolidSphereWithMass(mass, 0.05)


class RobotStation:
    """Builds the station Diagram and keeps handles on its parts.

    Exported ports of ``self.diagram``:

    - inputs: ``desired_state`` (2n: theta_cmd then its rate, joint order of the robot
      description == actuator order), ``applied_spatial_force`` (external pushes);
    - sensor outputs: ``wrench_<effector>`` (6 each), ``joint_position``,
      ``joint_velocity``, ``joint_torque`` (n each), ``imu_angular_velocity`` (3),
      ``imu_orientation`` (4);
    - ground truth (evaluation only): ``plant_state``, ``contact_results``, ``body_poses``.
    """

    def __init__(self, config: StationConfig | None = None, *, meshcat=None,
                 robot: RobotDescription | None = None):
        self.config = config or StationConfig()
        self.robot = robot or load_robot_description(self.config.robot_file or None)
        self.config.validate(self.robot)
        robot = self.robot
        cfg = self.config
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(
                time_step=cfg.time_step,
                discrete_contact_approximation=cfg.discrete_contact_approximation,
                contact_model="hydroelastic_with_fallback"),
            builder)
        self.plant, self.scene_graph = plant, scene_graph
        self._populate_plant(with_visuals=meshcat is not None)

        sensors = builder.AddSystem(RobotSensors(plant, robot, config=cfg.sensors,
                                                 period=cfg.time_step))
        sensors.set_name("sensors")
        builder.Connect(plant.get_state_output_port(), sensors.GetInputPort("plant_state"))
        builder.Connect(plant.get_reaction_forces_output_port(),
                        sensors.GetInputPort("reaction_forces"))
        builder.Connect(plant.get_net_actuation_output_port(),
                        sensors.GetInputPort("net_actuation"))
        builder.Connect(plant.get_body_poses_output_port(), sensors.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        sensors.GetInputPort("body_spatial_velocities"))
        self.sensors = sensors

        self.servo_faults = self._add_servo_faults(
            builder, plant.get_desired_state_input_port(self.instance),
            plant.get_state_output_port())
        builder.ExportInput(plant.get_applied_spatial_force_input_port(),
                            "applied_spatial_force")
        self._export_readings(
            builder, [sensors.get_output_port(i) for i in range(sensors.num_output_ports())])
        builder.ExportOutput(plant.get_state_output_port(), "plant_state")
        builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
        builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")

        if meshcat is not None:
            MeshcatVisualizer.AddToBuilder(
                builder, scene_graph, meshcat,
                MeshcatVisualizerParams(role=Role.kIllustration, prefix="visual"))
        self.diagram = builder.Build()
        self.diagram.set_name("robot_station")

    # -- construction helpers ---------------------------------------------------------
    def _populate_plant(self, *, with_visuals: bool) -> None:
        """The robot, props, contact geometry, servos and loads in ``self.plant``, then
        Finalize and the default pose (the Drake station's and the MuJoCo station's plant)."""
        plant = self.plant
        self.instance = add_robot_to_plant(plant, self.robot, with_visuals=with_visuals)
        add_world(plant, self.config.props, self.config.model_errors.friction)
        self._add_contact_geometry()
        self._add_actuators()
        self._add_loads()
        plant.Finalize()
        self._set_default_pose()

    def _export_readings(self, builder, readings: list) -> None:
        """Exports the sensor ``readings`` (output ports), through SensorFaults if the
        config has sensor faults (kept as ``self.sensor_faults``, else None)."""
        cfg = self.config
        self.sensor_faults = None
        if any(isinstance(f, SENSOR_FAULTS) for f in cfg.faults):
            # What the controller side reads goes through the injected sensor faults.
            self.sensor_faults = builder.AddSystem(SensorFaults(
                [(p.get_name(), p.size()) for p in readings], cfg.faults,
                self.robot.joint_names))
            self.sensor_faults.set_name("sensor_faults")
            for p in readings:
                builder.Connect(p, self.sensor_faults.GetInputPort(p.get_name()))
            readings = [self.sensor_faults.GetOutputPort(p.get_name())
                        for p in readings]
        for port in readings:
            builder.ExportOutput(port, port.get_name())

    def _add_servo_faults(self, builder, desired, plant_state):
        """Exports ``desired_state``: to the servos' ``desired`` input port, through
        ServoFaults (reading the ``plant_state`` output port) if the config has servo
        faults (returns it, else None)."""
        plant, robot = self.plant, self.robot
        if not any(isinstance(f, SERVO_FAULTS) for f in self.config.faults):
            builder.ExportInput(desired, "desired_state")
            return None
        scale = self.config.model_errors.stiffness_scale
        joints = [plant.GetJointByName(j, self.instance) for j in robot.joint_names]
        servo = builder.AddSystem(ServoFaults(
            self.config.faults, joint_names=robot.joint_names,
            q_index=[j.position_start() for j in joints],
            v_index=[plant.num_positions() + j.velocity_start() for j in joints],
            K=scale * np.asarray(robot.K), D=scale * np.asarray(robot.damping),
            effort=[j.effort for j in robot.joints],
            num_states=plant.num_positions() + plant.num_velocities()))
        servo.set_name("servo_faults")
        builder.ExportInput(servo.get_input_port_desired_state(), "desired_state")
        builder.Connect(servo.get_output_port_servo_desired_state(), desired)
        builder.Connect(plant_state, servo.get_input_port_plant_state())
        return servo

    def _add_contact_geometry(self):
        plant, robot, c = self.plant, self.robot, self.robot.contact
        mu = self.config.model_errors.friction
        sole = c.sole_size
        for eff in robot.effectors:
            body = plant.GetBodyByName(eff.frame, self.instance)
            if eff.type == "plane":
                # Box with its bottom face on the sole frame (z up).
                X_SG = RigidTransform([0.0, 0.0, sole[2] / 2])
                shape = Box(*sole)
                props = _compliant(c.hydroelastic_modulus, c.hunt_crossley_dissipation,
                                   c.margin, mu, resolution_hint=sole[2])
            elif not robot.has_own_ball(eff.frame):
                continue      # its ball is another effector's (one ball, two frames)
            else:
                radius = robot.ball_radius(eff.frame)
                X_SG = RigidTransform()
                shape = Sphere(radius)
                props = _compliant(c.hand_hydroelastic_modulus, c.hunt_crossley_dissipation,
                                   c.margin, mu, resolution_hint=radius / 2)
            plant.RegisterCollisionGeometry(body, X_SG, shape, f"{eff.name}_contact", props)
            if plant.geometry_source_is_registered() and eff.type == "plane":
                plant.RegisterVisualGeometry(body, X_SG, shape, f"{eff.name}_sole_visual",
                                             np.array([0.2, 0.2, 0.25, 0.6]))

    def _add_actuators(self):
        plant, robot = self.plant, self.robot
        scale = self.config.model_errors.stiffness_scale
        for spec, K, d in zip(robot.joints, robot.K, robot.damping):
            joint = plant.GetJointByName(spec.name, self.instance)
            actuator = plant.AddJointActuator(f"{spec.name}_servo", joint,
                                              effort_limit=spec.effort)
            actuator.set_controller_gains(PdControllerGains(p=scale * K, d=scale * d))

    def _add_loads(self):
        plant, e = self.plant, self.config.model_errors
        torso = plant.GetBodyByName(self.robot.torso_body, self.instance)
        body = plant.AddRigidBody(
            "torso_load", self.instance,
            _load_inertia(e.torso_extra_mass_kg))
        plant.WeldFrames(torso.body_frame(), body.body_frame(),
                         RigidTransform(np.asarray(e.torso_mass_offset_m, dtype=float)))
        self.hand_load_bodies = []
        for i, load in enumerate(e.hand_loads):
            eff = self.robot.effector(load.effector)
            joint = plant.GetJointByName(eff.sensor_joint, self.instance)
            parent = joint.frame_on_parent()
            if load.at == "wrist":
                parent = _last_moving_link(plant, parent.body()).body_frame()
            mass0 = load.mass_kg if load.time_s == 0.0 else 0.0
            body = plant.AddRigidBody(
                f"{load.effector}_load_{i}", self.instance,
                _load_inertia(mass0))
            plant.WeldFrames(parent, body.body_frame(), RigidTransform())
            self.hand_load_bodies.append((load, body))

    def _set_default_pose(self):
        """Default posture, feet on the ground, their midpoint at the world origin: the
        plane contacts (soles) flat, or, with point feet only, the base level and the
        balls' lowest points on the ground (they must be level at the default posture);
        or the scenario's start pose (seiko_drake.start)."""
        plant, robot = self.plant, self.robot
        start = self.config.start
        #: The start joint angles, and R_MS of the Retargeting's world (None: identity).
        self.start_posture = start_posture(robot, start)
        self.support_R_MS: np.ndarray | None = None
        for name, angle in zip(robot.joint_names, self.start_posture):
            plant.GetJointByName(name, self.instance).set_default_angle(angle)
        ctx = plant.CreateDefaultContext()
        base = plant.GetBodyByName(robot.base_body, self.instance)
        plant.SetFreeBodyPose(ctx, base, RigidTransform())
        feet = self._feet()
        # The feet in the base frame: the first sole sets the orientation (else level).
        X_BS = [plant.GetBodyByName(e.frame).EvalPoseInWorld(ctx) for e in feet]
        if start is not None:
            if feet[0].type != "plane":
                raise ConfigError(
                    f"station.start: a start pose needs plane-contact feet (soles); the "
                    f"feet of {robot.name} are points (use start_on_props or none)")
            X_WB = place_start(self.config.props, robot, start, X_BS, [e.name for e in feet])
            plant.SetDefaultFloatingBaseBodyPose(base, X_WB)
            self.X_WB_default = X_WB
            self.support_R_MS = support_rotation(X_WB.rotation().multiply(X_BS[0].rotation()))
            return
        R_WB = X_BS[0].rotation().inverse() if feet[0].type == "plane" \
            else RotationMatrix()
        lowest = [[0.0, 0.0, 0.0 if e.type == "plane" else -robot.ball_radius(e.frame)]
                  for e in feet]
        p_mid_B = sum(X.translation() for X in X_BS) / len(X_BS)
        X_WB = RigidTransform(R_WB, -R_WB.multiply(p_mid_B))
        X_WS = [X_WB.multiply(X) for X in X_BS]
        if feet[0].type == "point":
            X_WS = [RigidTransform(X.translation() + low) for X, low in zip(X_WS, lowest)]
            z = [X.translation()[2] for X in X_WS]
            if max(z) - min(z) > _START_TOLERANCE_M:
                raise ConfigError(
                    f"{robot.name}: the point feet are not level at the default posture "
                    f"(their lowest points {min(z):.4f} to {max(z):.4f} m with the base "
                    "level); adjust the joints' default angles in the robot file")
        h = self._start_height([e.name for e in feet], X_WS) - X_WS[0].translation()[2]
        X_WB = RigidTransform(R_WB, X_WB.translation() + [0.0, 0.0, h])
        plant.SetDefaultFloatingBaseBodyPose(base, X_WB)
        self.X_WB_default = X_WB

    def _feet(self) -> list:
        """The support effectors the robot starts on: its plane contacts if it has any
        (their order), else its point feet (role foot)."""
        planes = [e for e in self.robot.effectors if e.type == "plane"]
        return planes or [e for e in self.robot.effectors if e.contact_role == "foot"]

    def _start_height(self, names: list, X_WS: list) -> float:
        """The height the feet start at (0 on the ground; with ``start_on_props`` the
        flat surface under them). ConfigError for a foot inside a prop, or (settling) a
        sole over a slope or an edge, or feet over surfaces of different heights. A
        sole is checked at its four corners, a point foot at its lowest point."""
        hx, hy = np.asarray(self.robot.contact.sole_size[:2], dtype=float) / 2
        heights = []
        for name, X in zip(names, X_WS):
            plane = self.robot.effector(name).type == "plane"
            kind = "sole" if plane else "foot"
            corners = [(cx, cy) for cx in (-hx, hx) for cy in (-hy, hy)] if plane \
                else [(0.0, 0.0)]
            under = [surface_under(self.config.props, *X.multiply([cx, cy, 0.0])[:2])
                     for cx, cy in corners]
            top, what = max(under)
            low = min(z for z, _ in under)
            where = f"the {name} {kind} at the start (x {X.translation()[0]:.3f}, " \
                    f"y {X.translation()[1]:.3f} m)"
            if not self.config.start_on_props and top > _START_TOLERANCE_M:
                raise ConfigError(
                    f"station.{what}: {where} would be inside it (its top is {top:.3f} m "
                    "above the ground there); move the prop or set "
                    "station.start_on_props: true")
            if top - low > _START_TOLERANCE_M:
                raise ConfigError(
                    f"station.start_on_props: {where} is not on a flat surface ({what}: "
                    f"{low:.3f} to {top:.3f} m under its corners); with level soles; "
                    "for a start on a slope give a start pose (station.start: the posture "
                    "and base_rpy_deg that lay the soles on it)")
            heights.append((top, what, name))
        if max(heights)[0] - min(heights)[0] > _START_TOLERANCE_M:
            raise ConfigError(
                "station.start_on_props: the soles are over surfaces of different heights "
                f"({', '.join(f'{n} {z:.3f} m on {w}' for z, w, n in heights)}); a start "
                "with one foot up needs a start pose (station.start.posture)")
        return float(heights[0][0])

    def model_world_in_scene(self, model) -> np.ndarray:
        """X_WM (4x4): the pose in the scene world W (the props' frame) of the world M of
        a WholeBodyModel of the robot, whose origin is its first plane contact's frame at
        the start (WholeBodyModel.default_configuration)."""
        support = EffectorLayout.from_robot(self.robot).support_name()
        q = model.default_configuration(support, self.start_posture, self.support_R_MS)
        X_MB = RigidTransform(Quaternion(q[0:4] / np.linalg.norm(q[0:4])), q[4:7])
        return self.X_WB_default.multiply(X_MB.inverse()).GetAsMatrix4()

    # -- run-time helpers ---------------------------------------------------------------
    def plant_context(self, root_context):
        """The Drake plant's context, at the station's current state, in the root context
        of a diagram that holds the station (for base_height, attach_load, ...)."""
        return self.plant.GetMyContextFromRoot(root_context)

    def pending_load_events(self) -> list[tuple[float, object, float]]:
        """(time, body, mass) of the hand loads attached after t = 0."""
        return sorted([(load.time_s, body, load.mass_kg)
                       for load, body in self.hand_load_bodies if load.time_s > 0.0],
                      key=lambda e: e[0])

    def attach_load(self, plant_context, body, mass: float) -> None:
        """Gives a (welded, massless) load body its mass, during a simulation."""
        body.SetSpatialInertiaInBodyFrame(plant_context, _load_inertia(mass))

    def base_height(self, plant_context) -> float:
        base = self.plant.GetBodyByName(self.robot.base_body, self.instance)
        return float(base.EvalPoseInWorld(plant_context).translation()[2])

    def base_tilt(self, plant_context) -> float:
        """Angle (rad) between the base z axis and the world z axis."""
        base = self.plant.GetBodyByName(self.robot.base_body, self.instance)
        z = base.EvalPoseInWorld(plant_context).rotation().col(2)
        return float(math.acos(max(-1.0, min(1.0, z[2]))))

    def default_desired_state(self) -> np.ndarray:
        return np.concatenate([self.start_posture, np.zeros(self.robot.n)])


def make_station(config: StationConfig | None = None, *, meshcat=None,
                 robot: RobotDescription | None = None) -> RobotStation:
    """The station of ``config.engine``: a RobotStation (Drake) or a MujocoStation."""
    config = config or StationConfig()
    if config.engine == "mujoco":
        from seiko_drake.mujoco_station import MujocoStation
        return MujocoStation(config, meshcat=meshcat, robot=robot)
    return RobotStation(config, meshcat=meshcat, robot=robot)
