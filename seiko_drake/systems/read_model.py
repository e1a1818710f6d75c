"""The "read" model: raw sensor readings -> contact wrenches (docs/algorithm.md#read-model).

The F/T sensors give [torque; force] at each effector frame, in that frame. SEIKO wants
plane-contact wrenches in the sole frame (unchanged) and point-contact forces in the fixed
contact frame C (f_C = R_WC^T R_WE f_E), plus world-frame wrenches for the admittance of
free effectors. The effector rotations come from a model posed with the *measured* joint
angles, its floating base placed so that the support sole (left if enabled, else right)
coincides with that sole in the goal model q_d.

An effector whose ``wrench_source`` (robot file) is ``joint_torques`` has no F/T input:
its wrench (an enabled contact's, or a free foot's) is estimated from the measured joint
torques and the model posed at that read configuration
(:class:`seiko_drake.wrench_estimator.JointTorqueWrenchEstimator`); a free hand
reads zero.
"""
from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, OutputPort, ValueProducer

from seiko_drake import se3
from seiko_drake.errors import ConfigError
from seiko_drake.layout import EffectorLayout
from seiko_drake.model import WholeBodyModel
from seiko_drake.surfaces import apply_contact_frames
from seiko_drake.wrench_estimator import JointTorqueWrenchEstimator


class ReadModel(LeafSystem):
    """Converts the raw F/T readings into the wrenches SEIKO's systems consume.

    .. pydrake_system::

        name: ReadModel
        input_ports:
        - joint_position
        - q_d
        - contact_state
        - wrench_left_foot
        - wrench_right_foot
        - wrench_left_hand
        - wrench_right_hand
        - joint_torque
        - contact_frames (optional)
        output_ports:
        - wrench_left_foot
        - wrench_right_foot
        - wrench_left_hand
        - wrench_right_hand
        - wrench_left_foot_W
        - wrench_right_foot_W
        - wrench_left_hand_W
        - wrench_right_hand_W

    One raw input per F/T effector and two outputs per effector of the layout (the ports
    above: four F/T effectors). Inputs: measured joint angles (n), the Retargeting's q_d
    (nq) and contact_state (3 ne), the raw 6-D F/T readings of the effectors whose
    wrench_source is ``ft``, the measured joint torques (n, read only for the
    ``joint_torques`` effectors), the Retargeting's contact_frames (9 ne: the point
    contacts' frames chosen at enabling; unconnected: the robot file's). Outputs: plane
    contacts [torque; force] in the sole frame (6), point-contact forces in their contact
    frames (3), and the same in world orientation (``_W``; planes: torque about the sole
    origin). Stateless.
    """

    def __init__(self, *, model: WholeBodyModel | None = None):
        super().__init__()
        self._model = model if model is not None else WholeBodyModel()
        m = self._model
        # Only effector poses are needed (of q_d and of the read configuration): the
        # model's poses-only path (WholeBodyModel.effector_poses_at), no full
        # forward-kinematics pass.
        self.layout = lay = EffectorLayout.from_robot(m.robot)
        self._plane_ids = np.flatnonzero(lay.is_plane)
        self._is_plane = list(lay.is_plane)
        self._foot_ids = np.flatnonzero(lay.is_foot)
        if not len(self._foot_ids):
            raise ConfigError("ReadModel: the robot needs a foot (a plane contact or a "
                              "point of role foot) to place the read model")
        self._q_port = self.DeclareVectorInputPort("joint_position", m.n)
        self._qd_port = self.DeclareVectorInputPort("q_d", m.nq)
        self._cs_port = self.DeclareVectorInputPort("contact_state", 3 * lay.count)
        # F/T effectors have a raw 6-D input; joint-torque effectors none: they read the
        # joint_torque input (n; unused, and may stay unconnected, without them).
        self.sources = [m.robot.effector_wrench_source(e) for e in lay.names]
        self._raw = [self.DeclareVectorInputPort(f"wrench_{e}", 6) if src == "ft" else None
                     for e, src in zip(lay.names, self.sources)]
        estimated = [src == "joint_torques" for src in self.sources]
        self._estimator = None
        self._tau_port = self.DeclareVectorInputPort("joint_torque", m.n)
        self._frames_port = self.DeclareVectorInputPort("contact_frames", 9 * lay.count)
        inputs = [self._q_port, self._qd_port, self._cs_port, self._frames_port,
                  *[p for p in self._raw if p is not None]]
        if any(estimated):
            self._estimator = JointTorqueWrenchEstimator(m, lay, estimated)
            inputs.append(self._tau_port)
        self._R_WC = [None if slot.is_plane else m.contact_frame_rotation(slot.name)
                      for slot in lay]
        # All outputs from one cached evaluation per tick (one poses-only kinematics
        # pass, each input read once): [contact frames | world] x effectors.
        sizes = [slot.size for slot in lay]
        self._slices = [slot.wrench for slot in lay]
        self._half = lay.wrench_size
        self._cache = self.DeclareCacheEntry(
            description="read_wrenches",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(BasicVector(2 * self._half)),
                calc=self._calc_all),
            prerequisites_of_calc={p.ticket() for p in inputs})
        self._out: list[OutputPort] = []      # wrench_<e>, per effector in layout order
        self._out_W: list[OutputPort] = []    # wrench_<e>_W, same order
        for k, e in enumerate(lay.names):
            for world, suffix in ((False, ""), (True, "_W")):
                sl = self._slices[k]
                if world:
                    sl = slice(sl.start + self._half, sl.stop + self._half)
                ports = self._out_W if world else self._out
                ports.append(self.DeclareVectorOutputPort(
                    f"wrench_{e}{suffix}", sizes[k],
                    lambda ctx, out, sl=sl: out.SetFromVector(
                        self._cache.Eval(ctx).get_value()[sl]),
                    prerequisites_of_calc={self._cache.ticket()}))

    # Typed port getters (the rule: seiko_drake.systems).
    def get_input_port_joint_position(self):
        return self._q_port

    def get_input_port_q_d(self):
        return self._qd_port

    def get_input_port_contact_state(self):
        return self._cs_port

    def get_input_port_contact_frames(self):
        return self._frames_port

    def get_input_port_wrench(self, effector: str):
        """The raw F/T reading input of ``effector`` (only for wrench_source ``ft``)."""
        port = self._raw[self.layout.index(effector)]
        if port is None:
            raise ConfigError(f"ReadModel: effector {effector!r} has wrench_source "
                              "'joint_torques' (no F/T input)")
        return port

    def has_input_port_wrench(self, effector: str) -> bool:
        return self._raw[self.layout.index(effector)] is not None

    def get_input_port_joint_torque(self):
        """Measured joint torques (n); read only when an effector's wrench_source is
        ``joint_torques`` (:attr:`uses_joint_torques`)."""
        return self._tau_port

    @property
    def uses_joint_torques(self) -> bool:
        return self._estimator is not None

    def get_output_port_wrench(self, effector: str):
        """The wrench of ``effector`` in its contact frame (planes: the sole frame)."""
        return self._out[self.layout.index(effector)]

    def get_output_port_wrench_W(self, effector: str):
        """The wrench of ``effector`` in world orientation."""
        return self._out_W[self.layout.index(effector)]

    def support(self, enabled) -> str:
        """The support: the first enabled plane contact, else the first enabled foot
        (the first foot when none is enabled)."""
        on = [k for k in self._plane_ids if enabled[k]] or \
            [k for k in self._foot_ids if enabled[k]]
        return self.layout.names[on[0] if on else self._foot_ids[0]]

    def _correction(self, theta, q_d, enabled):
        """The rigid correction of the whole body from q_d's base with the measured
        joints (read) to the read configuration: (R_c, a_goal, a_read, R_read) with
        x = a_goal + R_c (x_read - a_read). A plane support: its sole frame as in q_d.
        Point feet only: the best-fit rigid motion (Kabsch) of the enabled feet onto
        their q_d positions (3 or more; fewer: translation of the support only)."""
        m = self._model
        k = self.layout.index(self.support(enabled))
        R_goal, p_goal = m.effector_poses_at(q_d)
        q = np.array(q_d, dtype=float)
        q[m.q_index] = theta
        R_read, p_read = m.effector_poses_at(q)      # with q_d's base
        if self._is_plane[k]:
            return R_goal[k] @ R_read[k].T, p_goal[k], p_read[k], R_read
        feet = [j for j in self._foot_ids if enabled[j]] or [k]
        if len(feet) < 3:
            return np.eye(3), p_goal[k], p_read[k], R_read
        a_goal, a_read = p_goal[feet].mean(axis=0), p_read[feet].mean(axis=0)
        H = (p_read[feet] - a_read).T @ (p_goal[feet] - a_goal)
        U, _, Vt = np.linalg.svd(H)
        D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
        return Vt.T @ D @ U.T, a_goal, a_read, R_read

    def read_configuration(self, theta, q_d, enabled) -> np.ndarray:
        """q_read: measured joints, base placed so the support is where it is in q_d."""
        m = self._model
        R_c, a_goal, a_read, _ = self._correction(theta, q_d, enabled)
        q = np.array(q_d, dtype=float)
        q[m.q_index] = theta
        R_WB = R_c @ se3.quat_to_rotation(q_d[0:4])
        q[0:4] = se3.rotation_to_quat(R_WB)
        q[4:7] = a_goal + R_c @ (q_d[4:7] - a_read)
        return q

    def _read_rotations(self, theta, q_d, enabled) -> np.ndarray:
        """R_WE of the effectors in the read model from two poses-only evaluations (of
        q_d for the support, of the measured joints on q_d's base)."""
        R_c, _, _, R_read = self._correction(theta, q_d, enabled)
        return R_c @ R_read

    def _estimated_wrenches(self, ctx, theta, q_d, enabled, R) -> np.ndarray:
        """The stacked contact-frame wrench: F/T effectors converted, joint-torque
        effectors estimated at the read configuration."""
        known = np.zeros(self._half)
        for k, port in enumerate(self._raw):
            if port is None:
                continue
            raw = port.Eval(ctx)
            if self._is_plane[k]:
                known[self._slices[k]] = raw
            else:
                R_WC = self._R_WC[k]
                assert R_WC is not None   # a point contact has a contact frame
                known[self._slices[k]] = R_WC.T @ (R[k] @ raw[3:])
        q_read = self.read_configuration(theta, q_d, enabled)
        assert self._estimator is not None
        return self._estimator.estimate(q_read, self._tau_port.Eval(ctx), enabled, known)

    def _update_frames(self, ctx) -> None:
        """The point contacts' R_WC from the contact_frames input (and on the model, for
        the joint-torque estimator)."""
        if not self._frames_port.HasValue(ctx):
            return
        F = self._frames_port.Eval(ctx).reshape(self.layout.count, 9)
        for k, slot in enumerate(self.layout):
            if not slot.is_plane:
                self._R_WC[k] = F[k].reshape(3, 3).copy()
        apply_contact_frames(self._model, self.layout, F)

    def _calc_all(self, ctx, value) -> None:
        self._update_frames(ctx)
        theta = self._q_port.Eval(ctx)
        q_d = self._qd_port.Eval(ctx)
        enabled = self._cs_port.Eval(ctx)[:self.layout.count] > 0.5
        R = self._read_rotations(theta, q_d, enabled)
        out = np.empty(2 * self._half)
        if self._estimator is not None:
            lam = self._estimated_wrenches(ctx, theta, q_d, enabled, R)
            for k in range(self.layout.count):
                sl, h = self._slices[k], self._half
                out[sl] = lam[sl]
                if self._is_plane[k]:
                    out[sl.start + h:sl.stop + h] = np.concatenate(
                        [R[k] @ lam[sl][:3], R[k] @ lam[sl][3:]])
                else:
                    R_WC = self._R_WC[k]
                    assert R_WC is not None
                    out[sl.start + h:sl.stop + h] = R_WC @ lam[sl]
            value.get_mutable_value().SetFromVector(out)
            return
        for k in range(self.layout.count):
            port = self._raw[k]
            assert port is not None   # no estimator: every effector has an F/T input
            raw = port.Eval(ctx)
            sl, h = self._slices[k], self._half
            R_WE = R[k]
            if self._is_plane[k]:
                out[sl] = raw
                out[sl.start + h:sl.stop + h] = np.concatenate([R_WE @ raw[:3], R_WE @ raw[3:]])
            else:
                f_W = R_WE @ raw[3:]
                R_WC = self._R_WC[k]
                assert R_WC is not None   # a point contact has a contact frame
                out[sl] = R_WC.T @ f_W
                out[sl.start + h:sl.stop + h] = f_W
        value.get_mutable_value().SetFromVector(out)
