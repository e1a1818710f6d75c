"""The map between a MuJoCo model's state and the Drake plant's of the same robot.

Drake (MultibodyPlant, quaternion floating base): q = [q_WB (w, x, y, z), p_WB, joints],
v = [w_WB, v_WB (both in the world), joints], joints in the plant's order. MuJoCo (free
joint): qpos = [p_WB, q_WB (w, x, y, z), joints], qvel = [v_WB (world), w_WB (in the
body frame B), joints], joints in the model's order. Joints are matched by name.
"""
from __future__ import annotations

import numpy as np

from seiko_drake.errors import ModelError

__all__ = ["StateMap"]


def _rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = quat_wxyz / np.linalg.norm(quat_wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class StateMap:
    """Index maps and conversions between the two states (``model``: an MjModel,
    ``plant``: the finalized Drake plant, ``robot``: its RobotDescription)."""

    def __init__(self, model, plant, robot):
        import mujoco
        self.instance = plant.GetModelInstanceByName(robot.name) \
            if plant.HasModelInstanceNamed(robot.name) else \
            plant.GetBodyByName(robot.base_body).model_instance()
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        base = plant.GetBodyByName(robot.base_body)
        self._bq, self._bv = base.floating_positions_start(), base.floating_velocities_start_in_v()
        free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if len(free) != 1:
            raise ModelError(f"the MuJoCo model has {len(free)} free joints, expected 1")
        self._fq, self._fv = model.jnt_qposadr[free[0]], model.jnt_dofadr[free[0]]
        dq, dv, mq, mv = [], [], [], []
        for j in plant.GetJointIndices():
            joint = plant.get_joint(j)
            if joint.num_positions() != 1:
                continue
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint.name())
            if jid < 0:
                raise ModelError(f"joint {joint.name()!r} of the Drake plant is not in the "
                                 "MuJoCo model")
            dq.append(joint.position_start())
            dv.append(joint.velocity_start())
            mq.append(model.jnt_qposadr[jid])
            mv.append(model.jnt_dofadr[jid])
        if 7 + len(dq) != self._nq or 6 + len(dv) != self._nv:
            raise ModelError("the Drake plant has joints that are neither revolute nor the "
                             "floating base; the MuJoCo station cannot map them")
        self._dq, self._dv = np.array(dq, int), np.array(dv, int)
        self._mq, self._mv = np.array(mq, int), np.array(mv, int)
        mj_of = {plant.get_joint(j).name(): (model.jnt_qposadr[
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, plant.get_joint(j).name())])
            for j in plant.GetJointIndices() if plant.get_joint(j).num_positions() == 1}
        #: qpos (and, by the same offsets, qvel) addresses of the robot's joints, in the
        #: robot description's order.
        self.joint_qpos = np.array([mj_of[name] for name in robot.joint_names], int)
        self.joint_dof = np.array([
            model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]
            for name in robot.joint_names], int)

    def drake_to_mujoco(self, x: np.ndarray, data) -> None:
        """Writes the Drake state ``x`` into ``data.qpos`` / ``data.qvel``."""
        q, v = x[:self._nq], x[self._nq:]
        bq, bv, fq, fv = self._bq, self._bv, self._fq, self._fv
        quat = q[bq:bq + 4] / np.linalg.norm(q[bq:bq + 4])
        data.qpos[fq:fq + 3], data.qpos[fq + 3:fq + 7] = q[bq + 4:bq + 7], quat
        data.qvel[fv:fv + 3] = v[bv + 3:bv + 6]
        data.qvel[fv + 3:fv + 6] = _rotation(quat).T @ v[bv:bv + 3]
        data.qpos[self._mq], data.qvel[self._mv] = q[self._dq], v[self._dv]

    def mujoco_to_drake(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """The Drake state of MuJoCo's ``qpos`` / ``qvel``."""
        q, v = np.zeros(self._nq), np.zeros(self._nv)
        bq, bv, fq, fv = self._bq, self._bv, self._fq, self._fv
        quat = qpos[fq + 3:fq + 7]
        q[bq:bq + 4], q[bq + 4:bq + 7] = quat, qpos[fq:fq + 3]
        v[bv:bv + 3] = _rotation(quat) @ qvel[fv + 3:fv + 6]
        v[bv + 3:bv + 6] = qvel[fv:fv + 3]
        q[self._dq], v[self._dv] = qpos[self._mq], qvel[self._mv]
        return np.concatenate([q, v])
