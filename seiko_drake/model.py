"""The controller-side whole-body model of SEIKO (pure math, no LeafSystems).

:class:`WholeBodyModel` owns a continuous ``MultibodyPlant`` (time_step 0, no
SceneGraph) built from the same :class:`~seiko_drake.robot.RobotDescription` as the
simulated station, and computes the quantities both SEIKO QPs need
(docs/algorithm.md#whole-body-model):

- g(q), with the PAPER sign: ``M qdd + C + g = S tau + J^T lambda``
  (Drake's ``CalcGravityGeneralizedForces`` returns -g);
- effector poses X_WE, world frame Jacobians (rows [w_W; v_W] at the frame origin),
  contact Jacobians (plane: body Jacobian of the sole expressed in the sole frame,
  rows [angular; linear]; point: C^T J_lin,W with the fixed contact frame C);
- the centroidal momentum matrix A_G (rows [angular; linear] about the CoM, world);
- the equilibrium residual ``r = g(q) - S tau - sum_i J_i^T lambda_i`` and its
  derivative ``D = d/dv [g(q) - sum_i J_i(q)^T lambda_i]`` with each lambda_i held
  fixed in its contact frame, in closed form (see :meth:`equilibrium_derivative`);
- the flexible-equilibrium blocks T, t of paper eq. (5) and the command change of
  paper eq. (7) (docs/algorithm.md#flexible-equilibrium).

Coordinates are Drake's: ``q = [qw qx qy qz x y z | joints]``, ``v = [w_W v_W | joints]``
(both base velocities in world), with the controlled joints at the plant's positions
``q_index`` / ``v_index`` (mapped by name; the plant order is not the YAML order).
Every derivative column is w.r.t. a tangent perturbation ``q ⊕ dv`` as implemented
by :func:`seiko_drake.se3.integrate` (which matches ``MapVelocityToQDot``).

Wrenches are [torque; force]. Plane contact lambda = [tau_x, tau_y, tau_z, f_x, f_y,
f_z]: the wrench of the environment on the robot at the sole origin, in the sole frame
(it moves with the foot). Point contact lambda = [f_x, f_y, f_z] in the world-fixed
contact frame C. Stacked wrench vectors follow the order of the ``contacts`` argument.

Usage (model/data split: one forward-kinematics pass per configuration)::

    model = WholeBodyModel()
    model.set_configuration(q)
    D = model.equilibrium_derivative(["left_foot", "right_foot"], lambda_)
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, JointIndex

from seiko_drake import compiled as compiled_kernels
from seiko_drake import se3
from seiko_drake.errors import ConfigError, ModelError
from seiko_drake.robot import EffectorSpec, RobotDescription, load_robot_description
from seiko_drake.urdf_adapter import add_robot_to_plant

_I3 = np.eye(3)
# a x b = [a1 b2, a2 b0, a0 b1] - [a2 b1, a0 b2, a1 b0]
_CROSS_A = np.array([1, 2, 0, 2, 0, 1])
_CROSS_B = np.array([2, 0, 1, 1, 2, 0])
# Entries of [p]_x^T (row i = p x e_i): B[r, c] = sign * p[src].
_SKEW_ROWS = np.array([0, 0, 1, 1, 2, 2])
_SKEW_COLS = np.array([1, 2, 0, 2, 0, 1])
_SKEW_SRC = np.array([2, 1, 2, 0, 1, 0])
_SKEW_SIGN = np.array([1.0, -1.0, -1.0, 1.0, 1.0, -1.0])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product along the last axis of (..., 3) arrays, broadcasting (faster than
    np.cross for small arrays): the six products a_i b_j at once, then the differences."""
    ab = a.take(_CROSS_A, axis=-1) * b.take(_CROSS_B, axis=-1)
    return ab[..., :3] - ab[..., 3:]


def _skew_stack(p: np.ndarray) -> np.ndarray:
    """[p_i]x for each row of p (k, 3): (k, 3, 3)."""
    S = np.zeros((p.shape[0], 3, 3))
    S[:, _SKEW_ROWS, _SKEW_COLS] = p[:, _SKEW_SRC] * _SKEW_SIGN
    return S.transpose(0, 2, 1)


def _read_only(a: np.ndarray) -> np.ndarray:
    """A non-writeable view (callers cannot corrupt a cache through it)."""
    v = a.view()
    v.flags.writeable = False
    return v


@dataclasses.dataclass(frozen=True)
class ContactLayout:
    """Pre-resolved data of one ordered list of enabled contacts (see contact_layout).

    ``slices[i]`` is the part of the stacked lambda that belongs to ``names[i]``.
    """
    names: tuple[str, ...]
    slices: tuple[slice, ...]
    size: int
    effector_ids: np.ndarray       # index into WholeBodyModel.effector_names
    plane: tuple[int, ...]         # positions in `names` of plane contacts
    point: tuple[int, ...]         # positions in `names` of point contacts
    plane_eff: np.ndarray          # effector ids of the plane contacts
    point_eff: np.ndarray
    plane_idx: np.ndarray          # (k, 3, 2) lambda indices: [..., 0] torque, [..., 1] force
    plane_mem: np.ndarray          # (nv, k) 1 where the plane contact moves with DOF j
    point_map: np.ndarray          # (3k, m) lambda -> stacked world forces C f_C
    point_mem: np.ndarray          # (nv, k)


class WholeBodyModel:
    """The controller's whole-body model of the robot (docs/algorithm.md#whole-body-model).

    Attributes (all in the description's joint order unless said otherwise):
        robot: the RobotDescription.
        plant: the continuous MultibodyPlant (finalized, never mutated).
        n, nq, nv: number of controlled joints (25), positions (32), velocities (31).
        q_index, v_index: (n,) int arrays, the plant position / velocity index of each
            controlled joint.
        S: (nv, n) selection matrix; the generalized actuation is ``S @ tau``.
        K: (n,) joint stiffness (N m/rad). lower, upper: URDF limits.
        reduced_lower, reduced_upper: the Retargeting's margin-reduced limits
            (docs/algorithm.md#robot-model).
        effort, velocity_limit: URDF effort (N m) and velocity (rad/s) limits.
        effector_names: the effectors of the description.
        total_mass: kg. gravity_W: (3,) gravity acceleration in world.
        default_q: default posture, base placed so that left_sole_link is at the world
            origin with identity orientation (docs/algorithm.md#start-up).
    """

    def __init__(self, robot: RobotDescription | None = None, *, compiled: bool = True):
        """compiled: use the numba kernels of :mod:`seiko_drake.compiled` for the math
        after Drake's forward kinematics (the default, ~7x faster there); False runs the
        numpy formulas of this class (the readable reference the kernels are tested
        against, to rounding)."""
        self.robot = robot if robot is not None else load_robot_description()
        self.compiled = bool(compiled)
        plant = MultibodyPlant(0.0)
        instance = add_robot_to_plant(plant, self.robot, with_visuals=False)
        plant.Finalize()
        self.plant = plant
        self._instance = instance
        self._context = plant.CreateDefaultContext()
        self.nq = plant.num_positions()
        self.nv = plant.num_velocities()
        self.n = self.robot.n
        self._build_indices()
        self._build_tree()
        self._build_effectors()
        self.gravity_W = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
        # Constant per-DOF subtree masses and gravity forces.
        self._m_sub = self._mem @ self._m_r
        self._F_grav = self._m_sub[:, None] * self.gravity_W[None, :]
        self.total_mass = float(self._m_r.sum())
        expected = self.robot.expected_mass_kg
        if expected is not None and abs(self.total_mass - expected) > 0.01 * expected:
            raise ModelError(f"robot {self.robot.name!r}: the adapted model weighs "
                             f"{self.total_mass:.3f} kg, its robot file expects "
                             f"expected_mass_kg {expected} (more than 1 % apart)")
        # Lazily built AutoDiff reference.
        self._plant_ad = None
        # None only until set_configuration(default_q) below (default_configuration reads it)
        self._q: np.ndarray = None  # type: ignore[assignment]
        self._q_in: bytes | None = None
        self._kernel_arrays()
        ne = len(self.robot.effectors)
        # The layout of compiled.post_fk_packed: R, p, com, R_E, p_E, A, B, mc_sub.
        self._fk_shapes = ((self._nb, 3, 3), (self._nb, 3), (self._nb, 3), (ne, 3, 3),
                           (ne, 3), (self.nv, 3), (self.nv, 3), (self.nv, 3))
        self.default_q = self.default_configuration()
        self.set_configuration(self.default_q)
        if self.compiled:
            # Compile or load every model kernel now, never inside a control tick.
            compiled_kernels.warm_up()
            if self._k_fk:
                compiled_kernels.effector_poses_packed(
                    self._body_poses(self._q, self._pose_context), self._k_Y_eff,
                    self._k_eff_root)
            self.gravity_vector()
            self.contact_jacobians()
            self.centroidal_momentum_matrix()
            self._derivative(self.contact_layout(self.effector_names),
                             np.zeros(self._m_all))
            q = self.default_q.copy()
            q[6] += 1.0
            self.effector_poses_at(q)

    # ------------------------------------------------------------------ construction
    def _kernel_arrays(self):
        """The constant arrays the compiled kernels take (contiguous, fixed dtypes)."""
        c = np.ascontiguousarray
        self._k_eff_mem_T = c(self._eff_mem_T[:, 0, :], dtype=float)
        self._k_R_WC = c(np.nan_to_num(self._R_WC), dtype=float)   # planes: unused
        self._k_is_plane = c(self._eff_is_plane, dtype=np.bool_)
        self._k_anc = c(self._neg_anc_f != 0.0)
        self._k_strict = c(self._neg_strict_f != 0.0)
        self._k_eff_root = c(self._eff_root, dtype=np.int64)
        self._k_contact_rows = c(self._contact_rows, dtype=np.int64)
        self._k_Y_eff = c(self._Y_eff, dtype=float)
        # Forward kinematics (compiled.forward_kinematics): per mobilized body r >= 1,
        # T_r = X_{R P} X_PF (its parent composite R to the joint's frame F, through
        # welded bodies), U_r = X_MC, the unit axis in F and the joint's q index.
        plant, ctx, nb = self.plant, self.plant.CreateDefaultContext(), self._nb
        X_WR = [plant.EvalBodyPoseInWorld(ctx, b) for b in self._mob_bodies]
        T, U = np.zeros((nb, 3, 4)), np.zeros((nb, 3, 4))
        axis, q_joint = np.zeros((nb, 3)), np.zeros(nb, dtype=np.int64)
        fj = self._floating_joint
        self._k_fk = bool(np.all(self._parent[1:] < np.arange(1, nb))) and all(
            np.array_equal(f.GetFixedPoseInBodyFrame().GetAsMatrix4(), np.eye(4))
            for f in (fj.frame_on_parent(), fj.frame_on_child()))
        for r in range(1, nb):
            j = self._revolute_by_dof[r + 5]
            X_RP = X_WR[self._parent[r]].inverse().multiply(
                plant.EvalBodyPoseInWorld(ctx, j.parent_body()))
            T[r] = X_RP.multiply(j.frame_on_parent().GetFixedPoseInBodyFrame()).GetAsMatrix34()
            U[r] = j.frame_on_child().GetFixedPoseInBodyFrame().inverse().GetAsMatrix34()
            axis[r] = j.revolute_axis()
            q_joint[r] = j.position_start()
        self._k_T, self._k_U, self._k_axis, self._k_q_joint = T, U, axis, q_joint
        self._k_parent = c(self._parent, dtype=np.int64)

    def _body_poses(self, q: np.ndarray, ctx) -> np.ndarray:
        """X_WB (nb, 3, 4) of the mobilized bodies at q: the compiled kernel (~3 us,
        matches Drake to ~1e-15, tests/test_compiled.py), or Drake's EvalBodyPoseInWorld
        body by body on ``ctx`` (~35 us: one Python call per body).

        The compiled path leaves ``ctx`` alone (a pybind SetPositions is ~10-20 us, more
        than the kinematics): the model's own context is brought to q only when a Drake
        evaluation needs it (:meth:`_synced_context`)."""
        if self.compiled and self._k_fk:
            return compiled_kernels.forward_kinematics(q, self._k_q_joint, self._k_parent,
                                                       self._k_T, self._k_U, self._k_axis)
        plant = self.plant
        plant.SetPositions(ctx, q)
        return np.array([plant.EvalBodyPoseInWorld(ctx, b).GetAsMatrix34()
                         for b in self._mob_bodies])

    def _synced_context(self):
        """The model's Drake context at the current q (set here if the compiled
        kinematics skipped it)."""
        if self._q is not None:
            self.plant.SetPositions(self._context, self._q)
        return self._context

    def _build_indices(self):
        plant, robot = self.plant, self.robot
        floating = [plant.get_joint(JointIndex(i)) for i in range(plant.num_joints())
                    if plant.get_joint(JointIndex(i)).type_name() == "quaternion_floating"]
        if len(floating) != 1:
            raise ModelError(f"expected one quaternion floating joint, found {len(floating)}")
        fj = floating[0]
        if fj.position_start() != 0 or fj.velocity_start() != 0:
            raise ModelError("the floating base must be at q[0:7], v[0:6]; got "
                             f"q[{fj.position_start()}], v[{fj.velocity_start()}]")
        self._base_body = fj.child_body()
        if self._base_body.name() != robot.base_body:
            raise ModelError(f"floating body is {self._base_body.name()!r}, the description "
                             f"says base_body {robot.base_body!r}")
        q_index = np.empty(self.n, dtype=int)
        v_index = np.empty(self.n, dtype=int)
        self._joints = []
        for i, name in enumerate(robot.joint_names):
            if not plant.HasJointNamed(name, self._instance):
                raise ModelError(f"joint {name!r} not in the plant")
            j = plant.GetJointByName(name, self._instance)
            if j.type_name() != "revolute":
                raise ModelError(f"joint {name!r} is {j.type_name()!r}, expected revolute")
            q_index[i] = j.position_start()
            v_index[i] = j.velocity_start()
            self._joints.append(j)
        moving = {plant.get_joint(JointIndex(i)).name()
                  for i in range(plant.num_joints())
                  if plant.get_joint(JointIndex(i)).num_velocities() > 0}
        extra = moving - set(robot.joint_names) - {fj.name()}
        if extra:
            raise ModelError(f"the plant has uncontrolled moving joints {sorted(extra)}")
        if self.nv != 6 + self.n or self.nq != 7 + self.n:
            raise ModelError(f"unexpected sizes nq={self.nq}, nv={self.nv} for n={self.n}")
        if sorted(v_index) != list(range(6, self.nv)) or np.any(q_index != v_index + 1):
            # se3.integrate assumes q[7 + i] <-> v[6 + i] for the joint block.
            raise ModelError("joint position/velocity indices are not aligned "
                             "(q_index must equal v_index + 1)")
        self.q_index = q_index
        self.v_index = v_index
        self.S = np.zeros((self.nv, self.n))
        self.S[v_index, np.arange(self.n)] = 1.0
        self.joint_names = list(robot.joint_names)
        self.K = robot.K
        self.lower = robot.lower
        self.upper = robot.upper
        self.reduced_lower = robot.reduced_lower
        self.reduced_upper = robot.reduced_upper
        self.effort = robot.effort
        self.velocity_limit = robot.velocity_limit
        self._floating_joint = fj

    def _build_tree(self):
        """Composite (welded) bodies, the mobilizer tree and the DOF ancestry masks.

        Mobilized body r = 0 is the floating base (DOFs 0..5); body r >= 1 is the child of
        the revolute joint at velocity index r + 5. Welded bodies are merged into the
        composite of their nearest mobilized ancestor.
        """
        self._build_mobilized_bodies()
        self._build_ancestry()
        self._build_composite_inertias()
        self._build_joint_axes()
        nv, nb = self.nv, self._nb
        self._Y_r = np.stack([self._axis_C, self._p_CM, self._c_r, np.zeros((nb, 3))],
                             axis=2)  # (nb, 3, 4)
        self._A_buf = np.zeros((nv, 3))
        self._A_buf[0:3] = _I3
        self._B_buf = np.zeros((nv, 3))
        self._B_buf[3:6] = _I3
        self._neg_anc_f = -self._anc.astype(float)
        self._neg_strict_f = -self._strict.astype(float)

    def _build_mobilized_bodies(self):
        """Mobilized bodies (base, one per revolute DOF); _root_of: body -> its composite."""
        plant, nv = self.plant, self.nv
        inboard = {}
        for i in range(plant.num_joints()):
            j = plant.get_joint(JointIndex(i))
            inboard[int(j.child_body().index())] = j
        mob = [self._base_body]
        self._revolute_by_dof = [None] * nv
        for j in self._joints:
            self._revolute_by_dof[j.velocity_start()] = j
        for dof in range(6, nv):
            mob.append(self._revolute_by_dof[dof].child_body())
        self._mob_bodies = mob
        self._nb = len(mob)
        mob_id = {int(b.index()): r for r, b in enumerate(mob)}

        def root_of(body):
            b = body
            while int(b.index()) not in mob_id:
                j = inboard.get(int(b.index()))
                if j is None or j.type_name() != "weld":
                    raise ModelError(f"body {b.name()!r} is neither mobilized nor welded")
                b = j.parent_body()
            return mob_id[int(b.index())]

        self._root_of = root_of

    def _build_ancestry(self):
        """Parent composites, DOF subtrees (_mem) and the DOF ancestry masks of the derivative."""
        nv, nb = self.nv, self._nb
        # Parent composite of each mobilized body (-1 for the base).
        parent = np.full(nb, -1, dtype=int)
        for r in range(1, nb):
            parent[r] = self._root_of(self._revolute_by_dof[r + 5].parent_body())
        anc_b = np.zeros((nb, nb), dtype=bool)  # anc_b[a, b]: a is ancestor-or-self of b
        for r in range(nb):
            a = r
            while a >= 0:
                anc_b[a, r] = True
                a = parent[a]
        self._parent = parent
        # DOF -> mobilized body.
        dof_body = np.array([0] * 6 + list(range(1, nb)))
        # _mem[j, r]: body r moves with DOF j (r in the subtree of DOF j).
        self._mem = anc_b[dof_body][:, :].astype(float)
        # Ancestry of DOFs for the derivative (see equilibrium_derivative):
        # anc[k, j] = "j at or below k": the screw of k does not move when j moves.
        anc = np.zeros((nv, nv), dtype=bool)
        anc[6:, 6:] = anc_b[np.ix_(dof_body[6:], dof_body[6:])]
        anc[0:6, 6:] = True
        anc[3:6, 0:6] = True          # base translations: above everything
        anc[0:3, 0:3] = True          # base rotations about world axes through p_WB
        self._anc = anc
        self._strict = anc.T & ~anc   # j strictly above k (moves the axis of k)

    def _build_composite_inertias(self):
        """Mass, CoM and CoM inertia of each composite, constant in its mobilized body frame."""
        plant, nb, mob = self.plant, self._nb, self._mob_bodies
        ctx = plant.CreateDefaultContext()
        m_r = np.zeros(nb)
        mc_r = np.zeros((nb, 3))
        Ic_list = [[] for _ in range(nb)]
        X_WR = [plant.EvalBodyPoseInWorld(ctx, b) for b in mob]
        for bi in plant.GetBodyIndices(self._instance):
            body = plant.get_body(bi)
            r = self._root_of(body)
            X_RB = X_WR[r].inverse().multiply(plant.EvalBodyPoseInWorld(ctx, body))
            M = body.default_spatial_inertia()
            m = M.get_mass()
            if m == 0.0:
                continue
            c_B = np.asarray(M.get_com())
            I_Bo = M.CalcRotationalInertia().CopyToFullMatrix3()
            I_Bcm = I_Bo - m * (c_B @ c_B * _I3 - np.outer(c_B, c_B))
            R_RB = X_RB.rotation().matrix()
            c_R = X_RB.translation() + R_RB @ c_B
            Ic_list[r].append((m, c_R, R_RB @ I_Bcm @ R_RB.T))
            m_r[r] += m
            mc_r[r] += m * c_R
        c_r = np.zeros((nb, 3))
        I_r = np.zeros((nb, 3, 3))
        for r in range(nb):
            if m_r[r] > 0:
                c_r[r] = mc_r[r] / m_r[r]
            for m, c, Icm in Ic_list[r]:
                d = c - c_r[r]
                I_r[r] += Icm + m * (d @ d * _I3 - np.outer(d, d))
        self._m_r = m_r
        self._c_r = c_r
        self._I_r = I_r

    def _build_joint_axes(self):
        """Axis and origin of each revolute joint in its child frame (constant joint screws)."""
        nb = self._nb
        axis_C = np.zeros((nb, 3))
        p_CM = np.zeros((nb, 3))
        for r in range(1, nb):
            j = self._revolute_by_dof[r + 5]
            X_CM = j.frame_on_child().GetFixedPoseInBodyFrame()
            axis_C[r] = X_CM.rotation().matrix() @ np.asarray(j.revolute_axis())
            p_CM[r] = X_CM.translation()
        self._axis_C = axis_C
        self._p_CM = p_CM

    def _build_effectors(self):
        plant, robot = self.plant, self.robot
        ctx = plant.CreateDefaultContext()
        self.effector_names = list(robot.effector_names)
        ne = len(self.effector_names)
        self._eff_root = np.zeros(ne, dtype=int)
        self._R_RE = np.zeros((ne, 3, 3))
        self._p_RE = np.zeros((ne, 3))
        self._eff_is_plane = np.zeros(ne, dtype=bool)
        self._R_WC = np.zeros((ne, 3, 3))
        self._eff_id = {}
        for e, spec in enumerate(robot.effectors):
            if not plant.HasFrameNamed(spec.frame, self._instance):
                raise ModelError(f"effector {spec.name!r}: no frame {spec.frame!r}")
            frame = plant.GetFrameByName(spec.frame, self._instance)
            r = self._root_of(frame.body())
            X_WR = plant.EvalBodyPoseInWorld(ctx, self._mob_bodies[r])
            X_RE = X_WR.inverse().multiply(frame.CalcPoseInWorld(ctx))
            self._eff_root[e] = r
            self._R_RE[e] = X_RE.rotation().matrix()
            self._p_RE[e] = X_RE.translation()
            self._eff_is_plane[e] = spec.type == "plane"
            if spec.type == "point":
                self._R_WC[e] = RotationMatrix(RollPitchYaw(spec.contact_rpy)).matrix()
            else:
                self._R_WC[e] = np.nan
            self._eff_id[spec.name] = e
        self._eff_mem = self._mem[:, self._eff_root]          # (nv, ne)
        # Batched product in set_configuration: rows 0..nb-1 are the mobilized bodies
        # (columns: joint axis, joint origin, composite CoM, in the body frame), rows
        # nb.. the effectors (columns: R_RE, p_RE in their composite's frame).
        Y_eff = np.concatenate([self._R_RE, self._p_RE[:, :, None]], axis=2)
        self._Y_ext = np.concatenate([self._Y_r, Y_eff])
        self._ext_idx = np.r_[np.arange(self._nb), self._eff_root]
        self._Y_eff = Y_eff
        self._eff_bodies = [self._mob_bodies[r] for r in self._eff_root]
        self._pose_context = plant.CreateDefaultContext()   # for effector_poses_at
        # Rows of each effector in the stacked wrench / contact-Jacobian layout of all
        # effectors in order ([left_foot 6, right_foot 6, left_hand 3, right_hand 3]).
        sizes = np.where(self._eff_is_plane, 6, 3)
        self._eff_rows = [slice(int(a), int(b)) for a, b in
                          zip(np.r_[0, np.cumsum(sizes)[:-1]], np.cumsum(sizes))]
        self._m_all = int(sizes.sum())
        # Rows of the contact Jacobians in the (ne x 6) stack of rotated frame-Jacobian
        # rows: all six of a plane contact, the three linear ones of a point contact.
        self._contact_rows = np.concatenate([
            np.arange(6 * e, 6 * e + 6) if self._eff_is_plane[e] else
            np.arange(6 * e + 3, 6 * e + 6) for e in range(ne)])
        self._eff_mem_T = self._eff_mem.T[:, None, :].copy()         # (ne, 1, nv)
        self._layouts: dict[tuple[str, ...], ContactLayout] = {}
        self._all_effectors = tuple(self.effector_names)

    # ------------------------------------------------------------------ small helpers
    def effector(self, name: str) -> EffectorSpec:
        """The effector spec (raises ConfigError naming ``name`` if unknown)."""
        return self.robot.effector(name)

    def _eid(self, name) -> int:
        try:
            return self._eff_id[name]
        except (KeyError, TypeError):
            raise ConfigError(f"effector: unknown effector {name!r}; known: "
                              f"{self.effector_names}") from None

    def wrench_size(self, name: str) -> int:
        """6 for a plane contact, 3 for a point contact."""
        return 6 if self._eff_is_plane[self._eid(name)] else 3

    def contact_frame_rotation(self, name: str) -> np.ndarray:
        """R_WC, the fixed contact frame of a point contact (z = normal into the robot)."""
        e = self._eid(name)
        if self._eff_is_plane[e]:
            raise ConfigError(f"effector {name!r} is a plane contact; its contact frame is "
                              "the moving sole frame (use effector_pose)")
        return self._R_WC[e].copy()

    def robot_contact_frame(self, name: str) -> np.ndarray:
        """The robot file's default contact frame of a point contact (contact_rpy)."""
        spec = self.effector(name)
        if spec.type == "plane":
            raise ConfigError(f"effector {name!r} is a plane contact: no contact_rpy")
        return RotationMatrix(RollPitchYaw(spec.contact_rpy)).matrix()

    def set_contact_frame(self, name: str, R_WC) -> None:
        """Sets R_WC, the contact frame of a point contact (z = the normal into the robot),
        e.g. the one the Retargeting chose from the touched surface at enabling
        (docs/decisions.md#contact-frames-from-surfaces). The contact Jacobians and
        every cached layout follow; a no-op when R_WC is (bitwise) the current frame."""
        e = self._eid(name)
        if self._eff_is_plane[e]:
            raise ConfigError(f"effector {name!r} is a plane contact; its contact frame is "
                              "the moving sole frame")
        R = np.asarray(R_WC, dtype=float).reshape(3, 3)
        # The current frame (the Retargeting sets it every tick) was checked when set:
        # the bitwise test first (the rotation check is ~30 us, issue #24).
        if R.tobytes() == self._R_WC[e].tobytes():
            return
        if not np.isfinite(R).all() or not np.allclose(R.T @ R, np.eye(3), atol=1e-6) \
                or np.linalg.det(R) < 0.0:
            raise ConfigError(f"effector {name!r}: contact frame is not a rotation: {R!r}")
        self._R_WC[e] = R
        self._k_R_WC[e] = R
        self._JC: np.ndarray | None = None   # the contact Jacobians follow the frame
        for lay in self._layouts.values():
            for i, p_eff in enumerate(lay.point_eff):
                if p_eff == e:
                    cols = lay.slices[lay.point[i]]
                    lay.point_map[3 * i:3 * i + 3, cols] = R

    def contact_layout(self, contacts: Sequence[str]) -> ContactLayout:
        """Resolves (and caches) an ordered list of enabled contacts."""
        try:
            key = tuple(contacts) if not isinstance(contacts, str) else None
            lay = self._layouts.get(key) if key is not None else None
        except TypeError:
            key = None
        if key is None:
            raise ConfigError(f"contacts: expected a sequence of effector names, got "
                              f"{contacts!r}")
        if lay is not None:
            return lay
        if len(set(key)) != len(key):
            raise ConfigError(f"contacts: duplicate effector names in {list(key)!r}")
        ids, slices, start = [], [], 0
        plane, point, plane_cols, point_cols = [], [], [], []
        for i, name in enumerate(key):
            e = self._eid(name)
            size = 6 if self._eff_is_plane[e] else 3
            ids.append(e)
            slices.append(slice(start, start + size))
            if size == 6:
                plane.append(i)
                plane_cols.append(np.arange(start, start + 6))
            else:
                point.append(i)
                point_cols.append(np.arange(start, start + 3))
            start += size
        id_arr = np.array(ids, dtype=int)
        plane_eff = id_arr[list(plane)] if plane else np.zeros(0, dtype=int)
        point_eff = id_arr[list(point)] if point else np.zeros(0, dtype=int)
        plane_col_arr = np.array(plane_cols, dtype=int).reshape(-1, 6)
        point_map = np.zeros((3 * len(point), start))
        for i, (e, cols) in enumerate(zip(point_eff, point_cols)):
            point_map[3 * i:3 * i + 3, cols] = self._R_WC[e]
        lay = ContactLayout(
            names=key, slices=tuple(slices), size=start, effector_ids=id_arr,
            plane=tuple(plane), point=tuple(point),
            plane_eff=plane_eff, point_eff=point_eff,
            plane_idx=plane_col_arr.reshape(-1, 2, 3).transpose(0, 2, 1).copy(),
            plane_mem=self._eff_mem[:, plane_eff].copy(),
            point_map=point_map,
            point_mem=self._eff_mem[:, point_eff].copy())
        self._layouts[key] = lay
        return lay

    def _lambda(self, lay: ContactLayout, lambda_) -> np.ndarray:
        try:
            # contiguous writeable float64: the compiled kernels' signature (a read-only or
            # strided lambda would otherwise compile another version of them)
            lam = np.require(lambda_, dtype=float, requirements=["C", "W"])
        except (TypeError, ValueError) as e:
            raise ConfigError(f"lambda_: expected a float vector, got {lambda_!r}") from e
        if lam.shape != (lay.size,):
            raise ConfigError(f"lambda_: expected shape ({lay.size},) for contacts "
                              f"{list(lay.names)}, got {lam.shape}")
        if not math.isfinite(lam.sum()) and not np.all(np.isfinite(lam)):
            raise ConfigError(f"lambda_: contains non-finite values: {lam!r}")
        return lam

    def _vec(self, x, size: int, name: str) -> np.ndarray:
        try:
            a = np.asarray(x, dtype=float)
        except (TypeError, ValueError) as e:
            raise ConfigError(f"{name}: expected a float vector, got {x!r}") from e
        if a.shape != (size,):
            raise ConfigError(f"{name}: expected shape ({size},), got {a.shape}")
        # One sum is finite iff every entry is (barring an overflow, which the exact
        # test then clears): several times cheaper than np.isfinite on the hot path.
        if not math.isfinite(a.sum()) and not np.all(np.isfinite(a)):
            raise ConfigError(f"{name}: contains non-finite values: {a!r}")
        return a

    def joint_positions(self, q=None) -> np.ndarray:
        """theta (n,), the controlled joint angles of q (default: the current q)."""
        q = self._q if q is None else self._vec(q, self.nq, "q")
        return q[self.q_index].copy()

    def with_joint_positions(self, q, theta) -> np.ndarray:
        """Copy of q with the controlled joints set to theta (description order)."""
        q = self._vec(q, self.nq, "q").copy()
        q[self.q_index] = self._vec(theta, self.n, "theta")
        return q

    def integrate(self, q, v, dt: float = 1.0) -> np.ndarray:
        """q ⊕ v dt (seiko_drake.se3.integrate), with size checks."""
        self._vec(q, self.nq, "q")
        self._vec(v, self.nv, "v")
        return se3.integrate(q, v, dt)

    def difference(self, q1, q0) -> np.ndarray:
        """v with q0 ⊕ v = q1 (seiko_drake.se3.difference), with size checks."""
        self._vec(q1, self.nq, "q1")
        self._vec(q0, self.nq, "q0")
        return se3.difference(q1, q0)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A random q for tests and benchmarks: joints uniform within their URDF limits,
        a uniformly random base orientation, base position ~ N(0, 1) m."""
        q = self.default_q.copy()
        q[self.q_index] = rng.uniform(self.lower, self.upper)
        Q = rng.normal(size=4)
        q[0:4] = Q / np.linalg.norm(Q)
        q[4:7] = rng.normal(size=3)
        return q

    def default_configuration(self, support: str | None = None, theta=None,
                              R_WS=None) -> np.ndarray:
        """Default posture (or ``theta``), base placed so that the ``support`` effector
        frame is at the world origin with identity orientation, or the orientation
        ``R_WS`` (a start on a slope, seiko_drake.start) (docs/algorithm.md#start-up).

        A point support (a quadruped's foot) has no orientation of its own: the base is
        level (identity orientation) and the support point at the world origin.
        ``support`` defaults to the robot's first foot."""
        if support is None:
            support = next(e.name for e in self.robot.effectors if e.contact_role == "foot")
        e = self._eid(support)
        theta = self.robot.default_posture if theta is None else \
            self._vec(theta, self.n, "theta")
        q = np.zeros(self.nq)
        q[0] = 1.0
        q[self.q_index] = theta
        previous = self._q
        self.set_configuration(q)
        R_WE, p_WE = self._R_E[e].copy(), self._p_E[e].copy()
        if previous is not None:
            self.set_configuration(previous)
        if not self._eff_is_plane[e]:
            R_WE = np.eye(3)   # a point: only its position; the base stays level
        # Base at identity gives X_WE = X_BE; the base pose X_WB = X_BE^-1 puts E at
        # the world origin with identity orientation: R = R_WE^T, p = -R_WE^T p_WE.
        if R_WS is None:
            q[0:4] = se3.rotation_to_quat(R_WE.T)
            q[4:7] = -R_WE.T @ p_WE
            return q
        R_WB = np.asarray(R_WS, dtype=float) @ R_WE.T      # X_WB = X_WS X_BS^-1
        q[0:4] = se3.rotation_to_quat(R_WB)
        q[4:7] = -R_WB @ p_WE
        return q

    # ------------------------------------------------------------------ kinematics
    def set_configuration(self, q) -> None:
        """Sets q and runs ONE forward-kinematics pass; caches what later calls need.

        q must have a (nearly) unit base quaternion; it is renormalised.
        """
        # Same q as last time (exactly): everything cached is still valid. This makes the
        # many `q=` arguments of the accessors cheap when callers pass the same state.
        # Compared as bytes (the cheapest exact test; a NaN q is refused before it can
        # be cached).
        if self._is_current(q):
            return
        q_in = self._vec(q, self.nq, "q")
        key = q_in.tobytes()
        if key == self._q_in:
            return
        q = self._unit_quaternion(q_in)
        self._q_in = key
        self._q = q
        X = self._body_poses(q, self._context)
        # Per-configuration caches, computed on first use.
        self._JW: np.ndarray | None = None  # frame Jacobians of all effectors, (ne, 6, nv)
        self._JC = None  # contact Jacobians, in effector order (m, nv)
        self._g: np.ndarray | None = None
        self._cmm: np.ndarray | None = None
        if self.compiled:
            (self._R, self._p, self._com, self._R_E, self._p_E, self._A, self._B,
             self._mc_sub) = compiled_kernels.unpack(compiled_kernels.post_fk_packed(
                 X, self._Y_ext, self._k_eff_root, self._mem, self._m_r), self._fk_shapes)
            return
        R = X[:, :, :3]
        p = X[:, :, 3]
        self._R = R
        self._p = p
        # One batched product for the joint axes a_k, joint origins o_k, composite CoMs
        # and effector poses (see _Y_ext).
        nb = self._nb
        RY = R[self._ext_idx] @ self._Y_ext
        a_J = RY[1:nb, :, 0]
        o_J = p[1:] + RY[1:nb, :, 1]
        self._com = p + RY[:nb, :, 2]
        self._R_E = RY[nb:, :, :3]
        self._p_E = p[self._eff_root] + RY[nb:, :, 3]
        # World screws S_k = [a_k; b_k], b_k = o_k x a_k (velocity of the point at the
        # world origin); the base w-DOFs have axes e_i through p_WB: b = p_WB x e_i.
        A = self._A_buf.copy()
        B = self._B_buf.copy()
        A[6:] = a_J
        B[6:] = _cross(o_J, a_J)
        # p x e_x = (0, z, -y), p x e_y = (-z, 0, x), p x e_z = (y, -x, 0)
        B[_SKEW_ROWS, _SKEW_COLS] = p[0, _SKEW_SRC] * _SKEW_SIGN
        self._A = A
        self._B = B
        # Per-DOF subtree first moments sum_b m_b c_b.
        self._mc_sub = self._mem @ (self._m_r[:, None] * self._com)

    def _is_current(self, q) -> bool:
        """True if q is (bitwise) the configuration of the caches."""
        return (self._q_in is not None and type(q) is np.ndarray and q.dtype == np.float64
                and q.shape == (self.nq,) and q.tobytes() == self._q_in)

    def _unit_quaternion(self, q: np.ndarray) -> np.ndarray:
        """Copy of a validated q with its base quaternion renormalised (norm within 1e-3
        of 1 required)."""
        q = q.copy()
        n2 = float(q[0:4] @ q[0:4])
        if abs(n2 - 1.0) > 2e-3:
            raise ConfigError(f"q: base quaternion norm {math.sqrt(n2)!r} is not 1 "
                              "(within 1e-3)")
        if n2 != 1.0:
            q[0:4] *= 1.0 / math.sqrt(n2)
        return q

    def effector_poses_at(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(R_WE (ne, 3, 3), p_WE (ne, 3)) of all effectors at q (new arrays), WITHOUT
        changing the current configuration or its caches.

        For callers that only need poses (a goal model, a read model): the compiled
        forward kinematics then only the effector products (or, with compiled=False,
        Drake evaluates the bodies of the effectors only), on a context of its own, a
        fraction of the cost of :meth:`set_configuration`. Same formulas, same values.
        """
        if self._is_current(q):
            return self._R_E.copy(), self._p_E.copy()
        q = self._unit_quaternion(self._vec(q, self.nq, "q"))
        if self.compiled and self._k_fk:
            return tuple(compiled_kernels.unpack(compiled_kernels.effector_poses_packed(
                self._body_poses(q, self._pose_context), self._k_Y_eff, self._k_eff_root),
                self._fk_shapes[3:5]))
        plant, ctx = self.plant, self._pose_context
        plant.SetPositions(ctx, q)
        X = np.array([plant.EvalBodyPoseInWorld(ctx, b).GetAsMatrix34()
                      for b in self._eff_bodies])
        RY = X[:, :, :3] @ self._Y_eff
        return RY[:, :, :3], X[:, :, 3] + RY[:, :, 3]

    @property
    def q(self) -> np.ndarray:
        """The configuration set by :meth:`set_configuration` (copy)."""
        return self._q.copy()

    def _maybe_set(self, q):
        if q is not None:
            self.set_configuration(q)

    def gravity_vector(self, q=None) -> np.ndarray:
        """g(q) (nv,), paper sign (= -CalcGravityGeneralizedForces).

        g_k = -S_k . W_k with W_k = [c_k x m_k g; m_k g] the gravity wrench (about the
        world origin) of the subtree of DOF k (mass m_k, CoM c_k).
        """
        self._maybe_set(q)
        if self._g is None and self.compiled:
            self._g = compiled_kernels.gravity(self._A, self._B, self._mc_sub,
                                               self.gravity_W, self._m_sub)
        elif self._g is None:
            gv = self.gravity_W
            mc = self._mc_sub
            n_grav = _cross(mc, gv)
            self._g = -(np.einsum("ki,ki->k", self._A, n_grav)
                        + self._B @ gv * self._m_sub)
        return self._g.copy()

    def com_position(self, q=None) -> np.ndarray:
        """p_WG, the centre of mass in world."""
        self._maybe_set(q)
        return self._mc_sub[3] / self.total_mass

    def effector_pose(self, name: str, q=None) -> tuple[np.ndarray, np.ndarray]:
        """(R_WE, p_WE) of an effector frame (copies)."""
        self._maybe_set(q)
        e = self._eid(name)
        return self._R_E[e].copy(), self._p_E[e].copy()

    def X_WE(self, name: str, q=None) -> RigidTransform:
        """X_WE of an effector frame as a RigidTransform."""
        R, p = self.effector_pose(name, q)
        return RigidTransform(RotationMatrix(R), p)

    def effector_poses(self, q=None) -> tuple[np.ndarray, np.ndarray]:
        """(R_WE (ne, 3, 3), p_WE (ne, 3)) of all effectors, in effector order.

        Read-only views of the cache (no copy; valid until the configuration changes).
        """
        self._maybe_set(q)
        return _read_only(self._R_E), _read_only(self._p_E)

    def frame_jacobian(self, name: str, q=None) -> np.ndarray:
        """J_W (6, nv): world-frame frame Jacobian at the effector origin, rows [w_W; v_W].

        Column k of DOF k (screw [a_k; b_k]) is [a_k; b_k + a_k x p_WE] if the effector
        is in the subtree of k, else 0.
        """
        self._maybe_set(q)
        return self._frame_jacobians()[self._eid(name)].copy()

    def frame_jacobians(self, q=None) -> np.ndarray:
        """J_W of all effectors (ne, 6, nv), in effector order (see :meth:`frame_jacobian`).

        A read-only view of the cache (no copy; valid until the configuration changes).
        """
        self._maybe_set(q)
        return _read_only(self._frame_jacobians())

    def _frame_jacobians(self) -> np.ndarray:
        """All effectors at once, computed once per configuration."""
        if self._JW is None and self.compiled:
            self._JW = compiled_kernels.frame_jac(self._A, self._B, self._p_E,
                                                  self._k_eff_mem_T)
        elif self._JW is None:
            mask = self._eff_mem_T                                       # (ne, 1, nv)
            J = np.empty((len(self.effector_names), 6, self.nv))
            # Angular rows a_k; linear rows b_k + a_k x p_WE = b_k - [p_WE]x a_k.
            J[:, :3] = self._A.T * mask
            J[:, 3:] = (self._B.T - _skew_stack(self._p_E) @ self._A.T) * mask
            self._JW = J
        return self._JW

    def contact_jacobian(self, name: str, q=None) -> np.ndarray:
        """Contact Jacobian of an effector (docs/algorithm.md#stacked-wrench-layout): J such
        that J^T lambda is the generalized force of its contact wrench lambda.

        plane: (6, nv) body Jacobian of the sole frame expressed in the sole frame, rows
        [angular; linear] = blockdiag(R_WS^T, R_WS^T) J_W.
        point: (3, nv) C^T J_lin,W (C = the fixed contact frame R_WC).
        """
        self._maybe_set(q)
        e = self._eid(name)
        return self._contact_jacobian(e).copy()

    def _contact_jacobian(self, e: int) -> np.ndarray:
        return self._contact_jacobians()[self._eff_rows[e]]

    def contact_jacobians(self, q=None) -> np.ndarray:
        """The contact Jacobians of ALL effectors stacked in effector order (m, nv), i.e.
        ``stacked_contact_jacobian(effector_names)``.

        A read-only view of the cache (no copy; valid until the configuration changes).
        """
        self._maybe_set(q)
        return _read_only(self._contact_jacobians())

    def _contact_jacobians(self) -> np.ndarray:
        """Computed once per configuration, all effectors in one batched product: the
        frame Jacobian's angular and linear blocks rotated into the contact frame (the
        sole frame R_WS of a plane contact; the fixed frame C of a point contact, whose
        angular block is then dropped)."""
        if self._JC is None and self.compiled:
            self._JC = compiled_kernels.contact_jac(
                self._frame_jacobians(), self._R_E, self._k_R_WC, self._k_is_plane,
                self._k_contact_rows)
        elif self._JC is None:
            R_C = np.where(self._eff_is_plane[:, None, None], self._R_E, self._R_WC)
            JW = self._frame_jacobians().reshape(-1, 2, 3, self.nv)     # (ne, 2, 3, nv)
            rotated = R_C.transpose(0, 2, 1)[:, None] @ JW
            self._JC = rotated.reshape(-1, self.nv)[self._contact_rows]
        return self._JC

    def stacked_contact_jacobian(self, contacts: Sequence[str], q=None) -> np.ndarray:
        """J (m, nv): the contact Jacobians of ``contacts`` stacked in that order."""
        self._maybe_set(q)
        return self._stacked_contact_jacobian(self.contact_layout(contacts)).copy()

    def _stacked_contact_jacobian(self, lay: ContactLayout) -> np.ndarray:
        """The stacked contact Jacobian of a layout; the cache itself (no copy) when the
        layout is all effectors in order (the SEIKO systems' case)."""
        if lay.names == self._all_effectors:
            return self._contact_jacobians()
        J = np.zeros((lay.size, self.nv))
        for e, sl in zip(lay.effector_ids, lay.slices):
            J[sl] = self._contact_jacobian(int(e))
        return J

    def centroidal_momentum_matrix(self, q=None) -> np.ndarray:
        """A_G (6, nv): h_G = A_G v, rows [angular; linear], about the CoM, world frame.

        Built from composite inertias: for DOF k with screw [a_k; b_k] and subtree mass
        m_k, first moment mc_k and rotational inertia about the world origin J_k,
        L_k = m_k b_k + a_k x mc_k, H_O,k = J_k a_k + mc_k x b_k, H_G,k = H_O,k - p_G x L_k.
        """
        self._maybe_set(q)
        if self._cmm is None and self.compiled:
            self._cmm = compiled_kernels.cmm(self._R, self._com, self._m_r, self._I_r,
                                             self._mem, self._A, self._B, self._mc_sub,
                                             self._m_sub, self.total_mass)
        elif self._cmm is None:
            R, com, m = self._R, self._com, self._m_r
            I_W = R @ self._I_r @ R.transpose(0, 2, 1)
            cc = np.einsum("ri,rj->rij", com, com)
            J_O = I_W + m[:, None, None] * (np.einsum("rii->r", cc)[:, None, None] * _I3 - cc)
            J_sub = (self._mem @ J_O.reshape(self._nb, 9)).reshape(self.nv, 3, 3)
            A, B, mc = self._A, self._B, self._mc_sub
            L = self._m_sub[:, None] * B + _cross(A, mc)
            H = np.einsum("kij,kj->ki", J_sub, A) + _cross(mc, B)
            p_G = mc[3] / self.total_mass
            H -= _cross(p_G, L)
            self._cmm = np.vstack([H.T, L.T])
        return self._cmm.copy()

    # ------------------------------------------------------------------ equilibrium
    def contact_generalized_force(self, contacts: Sequence[str], lambda_,
                                  q=None) -> np.ndarray:
        """sum_i J_i^T lambda_i (nv,)."""
        self._maybe_set(q)
        lay = self.contact_layout(contacts)
        lam = self._lambda(lay, lambda_)
        return self._stacked_contact_jacobian(lay).T @ lam

    def equilibrium_residual(self, tau, contacts: Sequence[str], lambda_,
                             q=None) -> np.ndarray:
        """r = g(q) - S tau - sum_i J_i^T lambda_i (nv,) (quasi-static paper eq. (2))."""
        self._maybe_set(q)
        tau = self._vec(tau, self.n, "tau")
        r = self.gravity_vector() - self.contact_generalized_force(contacts, lambda_)
        r[self.v_index] -= tau
        return r

    def equilibrium_derivative(self, contacts: Sequence[str], lambda_, q=None) -> np.ndarray:
        """D = d/dv [g(q) - sum_i J_i(q)^T lambda_i] (nv, nv), closed form.

        lambda_i is held fixed in its contact frame: a plane wrench is fixed in the moving
        sole frame, a point force is fixed in world (through the fixed frame C). Columns
        are w.r.t. Drake's velocity coordinates (tangent perturbation q ⊕ dv). This is
        A_q of docs/algorithm.md#retargeting-variables and the first block of T of paper eq. (5).

        Derivation ("geometric stiffness" over the kinematic tree). Every term is a sum of
        wrenches applied along the tree: gravity is a world-fixed force m_b g at each
        (composite) body CoM, a hand force a world-fixed force at a moving point, a sole
        wrench a wrench fixed in the moving sole frame. With W_k = [n_k; f_k] the total
        world wrench (about the world origin) of the sources in the subtree of DOF k and
        S_k = [a_k; b_k] its world screw (b_k = o_k x a_k), the generalized force is
        G_k = S_k . W_k and F = g - J^T lambda = -G. A DOF j moves its subtree with the
        twist S_j = [a_j; b_j]; the sources then change by
          body-fixed wrench W:           dW = S_j x* W = [a x n + b x f; a x f]
          world force f at point p:      dW = [(b + a x p) x f; 0]
        Aggregating per subtree (world-fixed force sum F_j, first moment M_j = sum p f^T,
        body-fixed wrench sum Wbf_j = [nbf; fbf]):
          Delta_j = [P_j + a_j x nbf_j + b_j x fbf_j;  a_j x fbf_j],
          P_j     = M_j a_j - tr(M_j) a_j + b_j x F_j.
        Then, for DOF k:
          j at or below k (the axis of k does not move):  dG_kj = S_k . Delta_j
          j strictly above k (the axis moves, by a_j x):  dG_kj = P_k . a_j
        (a rigid motion of the axis together with body-fixed wrenches leaves S_k . W
        unchanged; only world-fixed forces turn relative to it), and dG_kj = 0 for j in
        another branch. The floating base contributes six DOFs with world screws for
        Drake's v = [w_W, v_W]: rotations [e_i; p_WB x e_i] (mutually "at or below",
        their axes stay put) and translations [0; e_i] (above everything). D = -dG.
        """
        self._maybe_set(q)
        lay = self.contact_layout(contacts)
        lam = self._lambda(lay, lambda_)
        return self._derivative(lay, lam)

    def _derivative(self, lay: ContactLayout, lam: np.ndarray) -> np.ndarray:
        if self.compiled:
            return compiled_kernels.derivative(
                self._A, self._B, self.gravity_W, self._mc_sub, self._F_grav, self._p_E,
                self._R_E, lam, lay.point_map, lay.point_eff, lay.point_mem,
                lay.plane_eff, lay.plane_idx, lay.plane_mem, self._k_anc, self._k_strict)
        A, B = self._A, self._B
        gv = self.gravity_W
        mc = self._mc_sub
        # World-fixed forces (gravity + point contacts): force sum F_j, first moment
        # M_j = sum p f^T; we only need M_j a_j and tr(M_j). Gravity: M = mc g^T.
        F = self._F_grav
        Ma = mc * (A @ gv)[:, None]
        trM = mc @ gv
        nv = self.nv
        if lay.point:
            f_W = (lay.point_map @ lam).reshape(-1, 3)                           # (k, 3)
            p_H = self._p_E[lay.point_eff]
            Em = lay.point_mem                                                   # (nv, k)
            F = F + Em @ f_W
            # sum_h E_jh p_h (f_h . a_j) and sum_h E_jh (p_h . f_h)
            Ma = Ma + ((A @ f_W.T) * Em) @ p_H
            trM = trM + Em @ (p_H * f_W).sum(axis=1)
        if lay.plane:
            pe = lay.plane_eff
            tf_W = self._R_E[pe] @ lam[lay.plane_idx]                            # (k, 3, 2)
            f_W = tf_W[:, :, 1]
            n_W = tf_W[:, :, 0] + _cross(self._p_E[pe], f_W)
            Em = lay.plane_mem
            nbf = Em @ n_W
            fbf = Em @ f_W
            # One stacked cross product for b x F, a x nbf, b x fbf, a x fbf.
            c = _cross(np.concatenate([B, A, B, A]), np.concatenate([F, nbf, fbf, fbf]))
            P = Ma - trM[:, None] * A + c[:nv]
            SD = A @ (P + c[nv:2 * nv] + c[2 * nv:3 * nv]).T + B @ c[3 * nv:].T
        else:
            P = Ma - trM[:, None] * A + _cross(B, F)
            SD = A @ P.T
        # dG_kj = S_k . Delta_j if j is at or below k, P_k . a_j if j is strictly above k;
        # D = -dG (the masks are stored negated: one pass less).
        D = SD * self._neg_anc_f
        D += (P @ A.T) * self._neg_strict_f
        return D

    # ------------------------------------------------------------------ AutoDiff reference
    def _ad(self):
        if self._plant_ad is None:
            plant_ad = self.plant.ToAutoDiffXd()
            self._plant_ad = plant_ad
            self._context_ad = plant_ad.CreateDefaultContext()
            self._frames_ad = [plant_ad.GetFrameByName(spec.frame, self._instance)
                               for spec in self.robot.effectors]
        return self._plant_ad

    def velocity_to_qdot_map(self, q=None) -> np.ndarray:
        """N(q) (nq, nv) with qdot = N(q) v, from Drake's MapVelocityToQDot."""
        self._maybe_set(q)
        N = np.empty((self.nq, self.nv))
        eye = np.eye(self.nv)
        ctx = self._synced_context()
        for i in range(self.nv):
            N[:, i] = self.plant.MapVelocityToQDot(ctx, eye[i])
        return N

    def equilibrium_derivative_autodiff(self, contacts: Sequence[str], lambda_,
                                        q=None) -> np.ndarray:
        """Slow reference for :meth:`equilibrium_derivative` via Drake AutoDiffXd.

        q is seeded with dq = N(q) dv, so derivatives are w.r.t. v. F = -tau_g(q) -
        sum_i J_i(q)^T lambda_i, with the plane Jacobian expressed in the (moving) sole
        frame and the point Jacobian J_lin,W pre-multiplied by the constant C^T.
        About 3-4 ms per call (tests and benchmarks only).
        """
        from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff

        self._maybe_set(q)
        lay = self.contact_layout(contacts)
        lam = self._lambda(lay, lambda_)
        plant_ad = self._ad()
        ctx = self._context_ad
        q_ad = InitializeAutoDiff(self._q.reshape(-1, 1),
                                  self.velocity_to_qdot_map()).reshape(-1)
        plant_ad.SetPositions(ctx, q_ad)
        F = -np.asarray(plant_ad.CalcGravityGeneralizedForces(ctx)).reshape(-1)
        world = plant_ad.world_frame()
        zero = np.zeros(3)
        for e, sl in zip(lay.effector_ids, lay.slices):
            frame = self._frames_ad[int(e)]
            if self._eff_is_plane[e]:
                J = plant_ad.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame,
                                                         zero, world, frame)
                F = F - J.T @ lam[sl]
            else:
                J = plant_ad.CalcJacobianTranslationalVelocity(
                    ctx, JacobianWrtVariable.kV, frame, zero, world, world)
                F = F - J.T @ (self._R_WC[e] @ lam[sl])
        return ExtractGradient(F)

    # ------------------------------------------------------------------ flexible model
    def joint_torques_from_command(self, theta_cmd, q=None) -> np.ndarray:
        """tau_f = K (theta_cmd - theta) (paper eq. (4)), description order."""
        self._maybe_set(q)
        theta_cmd = self._vec(theta_cmd, self.n, "theta_cmd")
        return self.K * (theta_cmd - self._q[self.q_index])

    def flexible_equilibrium(self, theta_cmd, contacts: Sequence[str], lambda_,
                             q=None) -> tuple[np.ndarray, np.ndarray]:
        """T (nv, nv + m) and t (nv,) of paper eq. (5) (docs/algorithm.md#flexible-equilibrium).

        S K dtheta_cmd = T [dq; dlambda] + t, with
          T = [dg/dq - sum_i d(J_i^T lambda_i)/dq + S K S^T | -J^T],
          t = g(q) - S tau_f - J^T lambda,   tau_f = K (theta_cmd - theta).

        Sign of S K S^T (derived; the paper prints "-"): the flexible equilibrium is
        Phi(q, lambda, theta_cmd) = g(q) - S K (theta_cmd - S^T q) - J(q)^T lambda = 0
        (paper eqs. (2) + (4), theta = S^T q in tangent coordinates). Linearising,
        Phi + dPhi/dq dq + dPhi/dlambda dlambda + dPhi/dtheta_cmd dtheta_cmd = 0 with
        dPhi/dq = D + S K S^T (tau_f DEcreases when theta increases, so -S tau_f
        INcreases: "+"), dPhi/dlambda = -J^T and dPhi/dtheta_cmd = -S K. Hence
        S K dtheta_cmd = (D + S K S^T) dq - J^T dlambda + Phi, i.e. "+ S K S^T"
        (docs/decisions.md#stiffness-sign-in-eq-5; the authors' code adds +K on the joint block).
        Columns of the q block are Drake tangent coordinates v.
        """
        self._maybe_set(q)
        lay = self.contact_layout(contacts)
        lam = self._lambda(lay, lambda_)
        tau_f = self.joint_torques_from_command(theta_cmd)
        J = self._stacked_contact_jacobian(lay)
        nv = self.nv
        T = np.empty((nv, nv + lay.size))
        T[:, :nv] = self._derivative(lay, lam)
        T[self.v_index, self.v_index] += self.K
        T[:, nv:] = -J.T
        t = self.gravity_vector() - J.T @ lam
        t[self.v_index] -= tau_f
        return T, t

    def joint_rows(self, T, t) -> tuple[np.ndarray, np.ndarray]:
        """(T_J, t_J): the joint rows of T, t in the description's joint order."""
        return np.asarray(T)[self.v_index], np.asarray(t)[self.v_index]

    def base_rows(self, T, t) -> tuple[np.ndarray, np.ndarray]:
        """(T_B, t_B): the six floating-base rows of T, t."""
        return np.asarray(T)[:6], np.asarray(t)[:6]

    def command_change(self, T_J, t_J, delta) -> np.ndarray:
        """dtheta_cmd = K^-1 (T_J delta + t_J) (paper eq. (7)), delta = [dq; dlambda].

        T_J, t_J are the joint rows (description order) of :meth:`flexible_equilibrium`.
        """
        T_J = np.asarray(T_J, dtype=float)
        if T_J.ndim != 2 or T_J.shape[0] != self.n:
            raise ConfigError(f"T_J: expected shape ({self.n}, nv + m), got {T_J.shape}")
        t_J = self._vec(t_J, self.n, "t_J")
        delta = self._vec(delta, T_J.shape[1], "delta")
        return (T_J @ delta + t_J) / self.K
