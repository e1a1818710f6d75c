"""A MuJoCo model stepped as a Drake LeafSystem, with the Drake station's sensor ports.

:class:`MujocoPlant` holds MuJoCo's state (qpos, qvel and the solver's warm start, for
reproducible runs) in its discrete state and advances it by one ``mj_step`` per period
(1 ms). Its readings (docs/decisions.md#mujoco-station), stored in a second discrete
state group at each step, are those of :class:`seiko_drake.sensors.RobotSensors`:

- ``wrench_<effector>``: MuJoCo's force/torque sensors at the effector frame (the force
  the welded effector link carries, as the Drake station's weld reaction), negated to
  the environment's wrench on the robot, [torque; force] in the effector frame, with the
  effector link's own weight tared; the forces of the last step;
- ``joint_position`` / ``joint_velocity``: encoders (the state); ``joint_torque``: the
  servos' (clamped) actuator forces of the last step;
- ``imu_angular_velocity`` / ``imu_orientation``: the IMU body's angular velocity in
  its frame and its attitude (w, x, y, z), at the state;

each with the same noise as RobotSensors (seiko_drake.sensors.noisy). Ground truth
(evaluation and visualisation only): ``plant_state`` (the state in the Drake plant's
layout, so that the Drake plant's geometry draws it), ``body_poses`` (the Drake plant's
bodies) and ``contact_results`` (6 per effector: the sum of MuJoCo's contact forces on its
contact geom, [torque; force] on the robot at the effector frame origin, in the world).
"""
from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem

from seiko_drake.mujoco_model import import_mujoco, set_load_inertia
from seiko_drake.mujoco_state import StateMap
from seiko_drake.sensors import NoiseConfig, SensorConfig, SensorOutputPorts, noisy

__all__ = ["MujocoPlant"]


class MujocoPlant(SensorOutputPorts, LeafSystem):
    """Steps ``model`` (an ``mujoco.MjModel`` of :func:`~seiko_drake.mujoco_model.
    build_mujoco_model`) every ``period`` s; ``plant`` is the Drake plant of the same robot
    (its state layout and bodies), ``x0`` its initial state.

    .. pydrake_system::

        name: MujocoPlant
        input_ports:
        - desired_state
        - applied_spatial_force
        output_ports:
        - wrench_<effector> (each)
        - joint_position
        - joint_velocity
        - joint_torque
        - imu_angular_velocity
        - imu_orientation
        - plant_state
        - body_poses
        - contact_results
    """

    def __init__(self, model, plant, robot, *, x0: np.ndarray, period: float,
                 sensors: SensorConfig | None = None):
        super().__init__()
        self._mujoco = mujoco = import_mujoco()
        self._model, self._data = model, mujoco.MjData(model)
        self._plant, self._plant_ctx = plant, plant.CreateDefaultContext()
        self._config = sensors or SensorConfig()
        self._period = float(period)
        self._map = StateMap(model, plant, robot)
        self._n, self._effectors = robot.n, list(robot.effector_names)
        self._init_ids(robot)
        self._declare_state(x0)
        self._declare_ports(robot)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._step)

    # -- construction --------------------------------------------------------------
    def _init_ids(self, robot) -> None:
        mj, m = self._mujoco, self._model
        body = lambda name: mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, name)  # noqa: E731
        self._imu = body(robot.imu_body)
        self._eff_body = [body(e.frame) for e in robot.effectors]
        self._eff_geom = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, f"{e.name}_contact")
                          for e in robot.effectors]
        sens = [(m.sensor_adr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_SENSOR, f"{e}_torque")],
                 m.sensor_adr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_SENSOR, f"{e}_force")])
                for e in self._effectors]
        self._sensor_adr = np.array(sens, dtype=int)
        self._actuator = np.array([mj.mj_name2id(m, mj.mjtObj.mjOBJ_ACTUATOR, f"{j}_servo")
                                   for j in robot.joint_names])
        # Drake body index -> MuJoCo body id (the world is body 0 in both).
        self._body_of = {int(i): body(self._plant.get_body(i).name()) if int(i) else 0
                         for i in self._plant.GetBodyIndices(self._map.instance)}
        self._body_of[0] = 0

    def _declare_state(self, x0: np.ndarray) -> None:
        m, d = self._model, self._data
        self._map.drake_to_mujoco(x0, d)
        d.qacc_warmstart[:] = 0.0
        ne = len(self._effectors)
        self._nq, self._nv = m.nq, m.nv
        self._xs = self.DeclareDiscreteState(
            np.concatenate([d.qpos, d.qvel, d.qacc_warmstart]))
        # readings: F/T (6 ne) | joint torque (n) | gyro (3) | quaternion (4) | contact (6 ne)
        self._r_ft = slice(0, 6 * ne)
        self._r_tau = slice(6 * ne, 6 * ne + self._n)
        k = 6 * ne + self._n
        self._r_gyro, self._r_quat = slice(k, k + 3), slice(k + 3, k + 7)
        self._r_contact = slice(k + 7, k + 7 + 6 * ne)
        readings = np.zeros(k + 7 + 6 * ne)
        self._mujoco.mj_forward(m, d)
        readings[self._r_gyro], readings[self._r_quat] = self._imu_reading()
        self._xr = self.DeclareDiscreteState(readings)

    def _declare_ports(self, robot) -> None:
        n, deps = self._n, {self.xd_ticket()}
        nx = self._plant.num_positions() + self._plant.num_velocities()
        self._desired = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._forces = self.DeclareAbstractInputPort(
            "applied_spatial_force", Value([ExternallyAppliedSpatialForce()]))
        self._wrench_ports = {
            e: self.DeclareVectorOutputPort(
                f"wrench_{e}", 6, lambda c, o, k=k: self._calc_wrench(c, o, k),
                prerequisites_of_calc=deps)
            for k, e in enumerate(self._effectors)}

        def out(name, size, calc):
            return self.DeclareVectorOutputPort(name, size, calc, prerequisites_of_calc=deps)

        self._joint_position_port = out("joint_position", n, self._calc_q)
        self._joint_velocity_port = out("joint_velocity", n, self._calc_v)
        self._joint_torque_port = out("joint_torque", n, self._calc_tau)
        self._gyro_port = out("imu_angular_velocity", 3, self._calc_gyro)
        self._imu_orientation_port = out("imu_orientation", 4, self._calc_quat)
        self._state_port = out("plant_state", nx, self._calc_state)
        self._poses_port = self.DeclareAbstractOutputPort(
            "body_poses", lambda: AbstractValue.Make([RigidTransform()]), self._calc_poses,
            prerequisites_of_calc=deps)
        self._contact_port = out("contact_results", 6 * len(self._effectors),
                                 self._calc_contact)

    # -- typed port getters ---------------------------------------------------------
    def get_input_port_desired_state(self):
        return self._desired

    def get_input_port_applied_spatial_force(self):
        return self._forces

    def get_output_port_plant_state(self):
        return self._state_port

    def get_output_port_body_poses(self):
        return self._poses_port

    def get_output_port_contact_results(self):
        return self._contact_port

    # -- the step ---------------------------------------------------------------------
    def _step(self, ctx, discrete_state) -> None:
        mj, m, d = self._mujoco, self._model, self._data
        x = ctx.get_discrete_state(self._xs).get_value()
        nq, nv = self._nq, self._nv
        d.qpos[:], d.qvel[:], d.qacc_warmstart[:] = x[:nq], x[nq:nq + nv], x[nq + nv:]
        u = self._desired.Eval(ctx)
        n, actuator = self._n, self._actuator
        K_gain, D_gain = -m.actuator_biasprm[actuator, 1], -m.actuator_biasprm[actuator, 2]
        # force = K theta_cmd + d rate_cmd - K theta - d theta_dot (the bias terms in MuJoCo)
        d.ctrl[actuator] = K_gain * u[:n] + D_gain * u[n:]
        self._apply_forces(ctx)
        mj.mj_step(m, d)
        r = np.empty(ctx.get_discrete_state(self._xr).size())
        r[self._r_ft] = self._ft_reading()
        r[self._r_tau] = d.actuator_force[actuator]
        r[self._r_contact] = self._contact_reading()
        mj.mj_kinematics(m, d)    # the IMU at the new state
        mj.mj_comPos(m, d)
        mj.mj_comVel(m, d)
        r[self._r_gyro], r[self._r_quat] = self._imu_reading()
        discrete_state.get_mutable_vector(self._xs).SetFromVector(
            np.concatenate([d.qpos, d.qvel, d.qacc_warmstart]))
        discrete_state.get_mutable_vector(self._xr).SetFromVector(r)

    def _apply_forces(self, ctx) -> None:
        """External pushes (Drake's ExternallyAppliedSpatialForce, F at the point Bq of a
        body B) as MuJoCo's xfrc_applied (force and torque at the body's CoM, world)."""
        d = self._data
        d.xfrc_applied[:] = 0.0
        if not self._forces.HasValue(ctx):
            return
        pushes = self._forces.Eval(ctx)
        if not pushes:
            return
        self._mujoco.mj_kinematics(self._model, d)
        for push in pushes:
            b = self._body_of[int(push.body_index)]
            f = push.F_Bq_W.translational()
            p_WBq = d.xpos[b] + d.xmat[b].reshape(3, 3) @ push.p_BoBq_B
            d.xfrc_applied[b, :3] += f
            d.xfrc_applied[b, 3:] += push.F_Bq_W.rotational() + np.cross(p_WBq - d.xipos[b], f)

    def _ft_reading(self) -> np.ndarray:
        """[torque; force] of the environment on each effector, in its frame, tared."""
        m, d = self._model, self._data
        out = np.empty(6 * len(self._effectors))
        for k, (b, (ta, fa)) in enumerate(zip(self._eff_body, self._sensor_adr)):
            # The sensors read the force the parent applies to the effector link; the
            # environment's is its negative less the link's weight (static, as Drake's).
            w_E = d.xmat[b].reshape(3, 3).T @ (m.body_mass[b] * m.opt.gravity)
            force = -d.sensordata[fa:fa + 3] - w_E
            torque = -d.sensordata[ta:ta + 3] - np.cross(m.body_ipos[b], w_E)
            out[6 * k:6 * k + 3], out[6 * k + 3:6 * k + 6] = torque, force
        return out

    def _contact_reading(self) -> np.ndarray:
        """Per effector, MuJoCo's contact forces on its contact geom summed as a wrench
        [torque; force] on the robot at the effector frame origin, in the world frame."""
        mj, m, d = self._mujoco, self._model, self._data
        out = np.zeros(6 * len(self._effectors))
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            for k, g in enumerate(self._eff_geom):
                if g not in (c.geom1, c.geom2):
                    continue
                mj.mj_contactForce(m, d, i, f6)
                # f6[:3] in the contact frame (rows: normal, tangents), on geom2 from geom1.
                f = c.frame.reshape(3, 3).T @ f6[:3] * (1.0 if c.geom2 == g else -1.0)
                p = c.pos - d.xpos[self._eff_body[k]]
                out[6 * k:6 * k + 3] += np.cross(p, f)
                out[6 * k + 3:6 * k + 6] += f
        return out

    def _imu_reading(self) -> tuple[np.ndarray, np.ndarray]:
        d, b = self._data, self._imu
        R_WI = d.xmat[b].reshape(3, 3)
        q = d.xquat[b].copy()
        return R_WI.T @ d.cvel[b, :3], q if q[0] >= 0 else -q

    # -- loads ----------------------------------------------------------------------
    def set_body_mass(self, name: str, mass: float) -> None:
        """Gives a (welded) load body its mass in the MuJoCo model, during a run."""
        body = self._model.body(name)
        set_load_inertia(body, mass)

    # -- outputs ----------------------------------------------------------------------
    def _readings(self, ctx) -> np.ndarray:
        return ctx.get_discrete_state(self._xr).get_value()

    def _noisy(self, ctx, value, noise: NoiseConfig, tag: str) -> np.ndarray:
        step = int(round(ctx.get_time() / self._period))
        return noisy(self._config.seed, step, value, noise, tag)

    def _calc_wrench(self, ctx, out, k: int) -> None:
        raw = self._readings(ctx)[self._r_ft][6 * k:6 * k + 6]
        name, c = self._effectors[k], self._config
        out.SetFromVector(np.concatenate([
            self._noisy(ctx, raw[:3], c.ft_torque, f"{name}_torque"),
            self._noisy(ctx, raw[3:], c.ft_force, f"{name}_force")]))

    def _mj_state(self, ctx) -> np.ndarray:
        return ctx.get_discrete_state(self._xs).get_value()

    def _calc_q(self, ctx, out) -> None:
        q = self._mj_state(ctx)[self._map.joint_qpos]
        out.SetFromVector(self._noisy(ctx, q, self._config.joint_position, "q"))

    def _calc_v(self, ctx, out) -> None:
        v = self._mj_state(ctx)[self._nq + self._map.joint_dof]
        out.SetFromVector(self._noisy(ctx, v, self._config.joint_velocity, "v"))

    def _calc_tau(self, ctx, out) -> None:
        tau = self._readings(ctx)[self._r_tau]
        out.SetFromVector(self._noisy(ctx, tau, self._config.joint_torque, "tau"))

    def _calc_gyro(self, ctx, out) -> None:
        w = self._readings(ctx)[self._r_gyro]
        out.SetFromVector(self._noisy(ctx, w, self._config.gyro, "gyro"))

    def _calc_quat(self, ctx, out) -> None:
        out.SetFromVector(self._readings(ctx)[self._r_quat])

    def _calc_state(self, ctx, out: BasicVector) -> None:
        x = self._mj_state(ctx)
        out.SetFromVector(self._map.mujoco_to_drake(x[:self._nq], x[self._nq:self._nq + self._nv]))

    def _calc_poses(self, ctx, value) -> None:
        x = self._state_port.Eval(ctx)
        self._plant.SetPositionsAndVelocities(self._plant_ctx, x)
        value.set_value(list(self._plant.get_body_poses_output_port().Eval(self._plant_ctx)))

    def _calc_contact(self, ctx, out) -> None:
        out.SetFromVector(self._readings(ctx)[self._r_contact])
