"""The simulated robot's sensors: what a real robot gives the controller, and nothing more.

``RobotSensors`` reads the plant's (sampled) output ports and produces:

- ``wrench_<effector>`` (6): the F/T reading of each effector, [torque; force] of the
  environment on the robot, at the effector frame origin, expressed in the effector frame.
  It is the reaction force of the weld that carries the contact link (Drake's F/T sensor
  idiom, docs/decisions.md#ft-sensing), with the contact link's own weight compensated (a tare with
  the link's known mass, as an F/T driver does with its tool mass).
- ``joint_position``, ``joint_velocity`` (n): encoders, in the robot description's order.
- ``joint_torque`` (n): the applied (net) actuation of each joint's servo.
- ``imu_angular_velocity`` (3): gyroscope, angular velocity of the IMU link in its frame.
- ``imu_orientation`` (4): the attitude estimate of the IMU (quaternion w, x, y, z of R_WI).

Each signal can carry Gaussian noise and a constant bias. The noise is a deterministic
function of (seed, time-step index, port), so that runs are reproducible and the system has
no hidden state.
"""

import dataclasses
import typing
import zlib

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from seiko_drake.errors import ConfigError, ModelError
from seiko_drake.robot import RobotDescription


@dataclasses.dataclass
class NoiseConfig:
    std: float = 0.0   # standard deviation, per component, in the signal's unit
    bias: float = 0.0  # constant offset, per component


@dataclasses.dataclass
class SensorConfig:
    seed: int = 0
    ft_force: NoiseConfig = dataclasses.field(default_factory=NoiseConfig)     # N
    ft_torque: NoiseConfig = dataclasses.field(default_factory=NoiseConfig)    # N*m
    joint_position: NoiseConfig = dataclasses.field(default_factory=NoiseConfig)  # rad
    joint_velocity: NoiseConfig = dataclasses.field(default_factory=NoiseConfig)  # rad/s
    joint_torque: NoiseConfig = dataclasses.field(default_factory=NoiseConfig)    # N*m
    gyro: NoiseConfig = dataclasses.field(default_factory=NoiseConfig)            # rad/s

    def validate(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "seed":
                continue
            n = getattr(self, f.name)
            if not (np.isfinite(n.std) and n.std >= 0 and np.isfinite(n.bias)):
                raise ConfigError(f"sensors.{f.name}: std must be >= 0 and bias finite, "
                                  f"got std={n.std!r}, bias={n.bias!r}")


def noisy(seed: int, step: int, value: np.ndarray, noise: NoiseConfig,
          port_tag: str) -> np.ndarray:
    """``value`` with the bias and the Gaussian noise of ``noise``: a deterministic
    function of (seed, time-step index, port tag), so that runs are reproducible."""
    if noise.std == 0.0 and noise.bias == 0.0:
        return value
    out = value + noise.bias
    if noise.std > 0.0:
        rng = np.random.default_rng([seed, step, zlib.crc32(port_tag.encode())])
        out = out + noise.std * rng.standard_normal(value.shape)
    return out


class SensorOutputPorts:
    """The typed getters of a station's sensor outputs (the ports the ReadModel, the
    health monitor and the logs read): :class:`RobotSensors` (Drake station) and
    :class:`~seiko_drake.mujoco_plant.MujocoPlant` declare the same ports under these
    attribute names, so either station feeds the pipeline."""
    _wrench_ports: dict
    _joint_position_port: typing.Any
    _joint_velocity_port: typing.Any
    _joint_torque_port: typing.Any
    _gyro_port: typing.Any
    _imu_orientation_port: typing.Any

    def get_output_port_wrench(self, effector: str):
        """The F/T reading of ``effector`` (6 = [torque; force] in the effector frame)."""
        try:
            return self._wrench_ports[effector]
        except (KeyError, TypeError):
            raise ConfigError(f"unknown effector {effector!r}; known: "
                              f"{list(self._wrench_ports)}") from None

    def get_output_port_joint_position(self):
        return self._joint_position_port

    def get_output_port_joint_velocity(self):
        return self._joint_velocity_port

    def get_output_port_joint_torque(self):
        return self._joint_torque_port

    def get_output_port_imu_angular_velocity(self):
        return self._gyro_port

    def get_output_port_imu_orientation(self):
        return self._imu_orientation_port


class RobotSensors(SensorOutputPorts, LeafSystem):
    """Encoders, joint torque sensors, F/T sensors and IMU of the simulated robot.

    .. pydrake_system::

        name: RobotSensors
        input_ports:
        - plant_state
        - reaction_forces
        - net_actuation
        - body_poses
        - body_spatial_velocities
        output_ports:
        - wrench_left_foot
        - wrench_right_foot
        - wrench_left_hand
        - wrench_right_hand
        - joint_position
        - joint_velocity
        - joint_torque
        - imu_angular_velocity
        - imu_orientation
    """

    def __init__(self, plant, robot: RobotDescription, *, config: SensorConfig | None = None,
                 period: float):
        super().__init__()
        self._config = config or SensorConfig()
        self._config.validate()
        self._period = float(period)
        n = robot.n
        self._q_idx = np.array([plant.GetJointByName(j).position_start()
                                for j in robot.joint_names])
        self._v_idx = np.array([plant.num_positions() + plant.GetJointByName(j).velocity_start()
                                for j in robot.joint_names])
        # Actuators were added in joint order, so net actuation is already in joint order;
        # keep an explicit map anyway (cheap, and robust to other actuators).
        act_of_joint = {plant.get_joint_actuator(a).joint().name(): int(a)
                        for a in plant.GetJointActuatorIndices()}
        self._u_idx = np.array([act_of_joint[j] for j in robot.joint_names])
        self._ft = self._ft_sensors(plant, robot)
        self._imu_index = int(plant.GetBodyByName(robot.imu_body).index())
        self._declare_inputs(plant)
        self._declare_outputs(n)

    @staticmethod
    def _ft_sensors(plant, robot: RobotDescription) -> list:
        """Per effector: (name, sensor joint index, child body index, its mass, its CoM in
        the effector frame, gravity); the weld must carry exactly the effector frame."""
        gravity = plant.gravity_field().gravity_vector()
        tmp_ctx = plant.CreateDefaultContext()
        ft = []
        for eff in robot.effectors:
            joint = plant.GetJointByName(eff.sensor_joint)
            child = joint.child_body()
            if child.name() != eff.frame:
                raise ModelError(f"sensor joint {eff.sensor_joint!r} carries {child.name()!r}, "
                                 f"not the effector frame {eff.frame!r}")
            X_CJc = joint.frame_on_child().GetFixedPoseInBodyFrame()
            if not X_CJc.IsNearlyIdentity(1e-12):
                raise ModelError(f"sensor joint {eff.sensor_joint!r}: child frame is not "
                                 "the effector frame")
            mass = child.default_mass()
            p_EEcm = child.CalcCenterOfMassInBodyFrame(tmp_ctx) if mass > 0 else np.zeros(3)
            ft.append((eff.name, int(joint.index()), int(child.index()), mass,
                       np.asarray(p_EEcm), gravity))
        return ft

    def _declare_inputs(self, plant) -> None:
        self._state_port = self.DeclareVectorInputPort(
            "plant_state", plant.num_positions() + plant.num_velocities())
        self._reaction_port = self.DeclareAbstractInputPort(
            "reaction_forces", Value([SpatialForce()]))
        self._actuation_port = self.DeclareVectorInputPort(
            "net_actuation", plant.num_actuated_dofs())
        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", Value([RigidTransform()]))
        self._velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities", Value([SpatialVelocity()]))

    def _declare_outputs(self, n: int) -> None:
        # Every F/T wrench and the IMU from ONE evaluation of the plant's reaction forces,
        # body poses and velocities (each input Eval converts a list of ~60 Drake values
        # to Python, ~20 us): [wrench k (6) for k in effectors; w_I (3); quaternion (4)].
        nw = 6 * len(self._ft)
        self._raw_gyro, self._raw_quat = slice(nw, nw + 3), slice(nw + 3, nw + 7)
        self._raw = self.DeclareCacheEntry(
            description="raw_ft_and_imu",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(BasicVector(nw + 7)),
                calc=self._calc_raw),
            prerequisites_of_calc={self._reaction_port.ticket(), self._poses_port.ticket(),
                                   self._velocities_port.ticket()})
        self._wrench_ports = {
            name: self.DeclareVectorOutputPort(
                f"wrench_{name}", 6, lambda ctx, out, k=k: self._calc_wrench(ctx, out, k),
                prerequisites_of_calc={self._raw.ticket()})
            for k, (name, *_rest) in enumerate(self._ft)}
        self._joint_position_port = self.DeclareVectorOutputPort(
            "joint_position", n, self._calc_joint_position)
        self._joint_velocity_port = self.DeclareVectorOutputPort(
            "joint_velocity", n, self._calc_joint_velocity)
        self._joint_torque_port = self.DeclareVectorOutputPort(
            "joint_torque", n, self._calc_joint_torque)
        self._gyro_port = self.DeclareVectorOutputPort(
            "imu_angular_velocity", 3, self._calc_gyro,
            prerequisites_of_calc={self._raw.ticket()})
        self._imu_orientation_port = self.DeclareVectorOutputPort(
            "imu_orientation", 4, self._calc_imu_orientation,
            prerequisites_of_calc={self._raw.ticket()})

    # -- typed port getters (the rule: seiko_drake.systems) ------------------------------
    def get_input_port_plant_state(self):
        return self._state_port

    def get_input_port_reaction_forces(self):
        return self._reaction_port

    def get_input_port_net_actuation(self):
        return self._actuation_port

    def get_input_port_body_poses(self):
        return self._poses_port

    def get_input_port_body_spatial_velocities(self):
        return self._velocities_port

    # ------------------------------------------------------------------------------
    def _noisy(self, ctx, value: np.ndarray, noise: NoiseConfig, port_tag: str) -> np.ndarray:
        return noisy(self._config.seed, int(round(ctx.get_time() / self._period)), value,
                     noise, port_tag)

    def _calc_raw(self, ctx, value) -> None:
        """The noise-free wrenches and IMU signals (see the cache entry above)."""
        reaction = self._reaction_port.Eval(ctx)
        poses = self._poses_port.Eval(ctx)
        raw = np.empty(6 * len(self._ft) + 7)
        for k, (_name, joint_index, body_index, mass, p_EEcm, gravity) in enumerate(self._ft):
            F_CJc = reaction[joint_index]
            torque = -F_CJc.rotational()
            force = -F_CJc.translational()
            if mass > 0.0:
                # The link's own weight (at its CoM) is tared, as a real F/T sensor's is.
                f = poses[body_index].rotation().inverse().multiply(mass * gravity)
                force = force - f
                p = p_EEcm
                torque = torque - np.array([p[1] * f[2] - p[2] * f[1],
                                            p[2] * f[0] - p[0] * f[2],
                                            p[0] * f[1] - p[1] * f[0]])
            raw[6 * k:6 * k + 3] = torque
            raw[6 * k + 3:6 * k + 6] = force
        V_WI = self._velocities_port.Eval(ctx)[self._imu_index]
        R_WI = poses[self._imu_index].rotation()
        raw[self._raw_gyro] = R_WI.inverse().multiply(V_WI.rotational())
        q = R_WI.ToQuaternion()
        raw[self._raw_quat] = (q.w(), q.x(), q.y(), q.z())
        value.get_mutable_value().SetFromVector(raw)

    def _raw_values(self, ctx) -> np.ndarray:
        return self._raw.Eval(ctx).get_value()

    def _calc_wrench(self, ctx, out, k):
        raw = self._raw_values(ctx)[6 * k:6 * k + 6]
        name = self._ft[k][0]
        torque = self._noisy(ctx, raw[:3], self._config.ft_torque, f"{name}_torque")
        force = self._noisy(ctx, raw[3:], self._config.ft_force, f"{name}_force")
        out.SetFromVector(np.concatenate([torque, force]))

    def _calc_joint_position(self, ctx, out):
        x = self._state_port.Eval(ctx)
        out.SetFromVector(self._noisy(ctx, x[self._q_idx], self._config.joint_position, "q"))

    def _calc_joint_velocity(self, ctx, out):
        x = self._state_port.Eval(ctx)
        out.SetFromVector(self._noisy(ctx, x[self._v_idx], self._config.joint_velocity, "v"))

    def _calc_joint_torque(self, ctx, out):
        u = self._actuation_port.Eval(ctx)
        out.SetFromVector(self._noisy(ctx, u[self._u_idx], self._config.joint_torque, "tau"))

    def _calc_gyro(self, ctx, out):
        w_I = self._raw_values(ctx)[self._raw_gyro]
        out.SetFromVector(self._noisy(ctx, w_I, self._config.gyro, "gyro"))

    def _calc_imu_orientation(self, ctx, out):
        out.SetFromVector(self._raw_values(ctx)[self._raw_quat])
