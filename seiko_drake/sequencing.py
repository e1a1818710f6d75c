"""State-sequenced operator events: pose targets (!MoveTo) and conditional contacts.

Pure functions behind :class:`seiko_drake.timeline.CommandTimeline`
(docs/scenarios.md). A ``!MoveTo`` is latched (its start pose read from q_d) at the
first tick at or after ``start_s`` where its effector is free; from then on its pose
command moves on a straight line (rotation: on the geodesic) from that start pose to the
target at ``max_speed`` / ``max_angular_speed`` and then holds the target, so the
Retargeting's command filters end exactly there. A conditional ``!Contact`` (``when:``)
fires at the first tick at or after ``time_s`` where its conditions hold and is then
latched. Every pose here is in the Retargeting model's world frame M; X_WM maps it to
the scene world W (the props' frame).
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.math import RollPitchYaw

from seiko_drake import se3
from seiko_drake.world import nearest_surface, surface_under

__all__ = ["pose_from_list", "move_target", "move_duration", "move_pose_at", "surface_pose"]

#: Entries of one latched !MoveTo in the timeline's state: t_latch, R0 (9), p0 (3) and
#: the settling offset (3).
MOVE_STATE_SIZE = 16
#: Once the straight line has reached the target, the commanded position is the target
#: plus an integral of the effector's remaining error in q_d at this gain (1/s), its
#: norm clamped to SETTLE_LIMIT_M: the Retargeting's pose cost is soft and leaves a
#: static error of a few mm against the posture and torque costs, which this removes
#: (docs/decisions.md#movetos-settling-integral).
SETTLE_GAIN_PER_S = 2.0
SETTLE_LIMIT_M = 0.02


def pose_from_list(values) -> np.ndarray:
    """4x4 pose of [x y z] or [x y z roll pitch yaw] (rad); no rpy = identity rotation."""
    X = np.eye(4)
    X[:3, 3] = values[:3]
    if len(values) == 6:
        X[:3, :3] = RollPitchYaw(np.asarray(values[3:], dtype=float)).ToRotationMatrix().matrix()
    return X


def surface_pose(props: list, x: float, y: float, height: float,
                 R_W0: np.ndarray) -> np.ndarray:
    """The 4x4 pose (frame W) on the surface under (x, y) (world.surface_under), ``height``
    above it along its outward normal n (world.nearest_surface), z along n, x the start
    orientation's x projected onto the surface (the heading kept)."""
    z_s, _ = surface_under(props, x, y)
    n = nearest_surface(props, [x, y, z_s + 1e-6])[1]
    x_axis = R_W0[:, 0] - (R_W0[:, 0] @ n) * n
    if np.linalg.norm(x_axis) < 1e-9:       # started pointing along the normal
        x_axis = np.cross(R_W0[:, 1], n)
    x_axis /= np.linalg.norm(x_axis)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x_axis, np.cross(n, x_axis), n])
    X[:3, 3] = np.array([x, y, z_s]) + height * n
    return X


def move_target(ev, X_M0: np.ndarray, X_WM: np.ndarray, props=None) -> np.ndarray:
    """The target pose (frame M) of a MoveTo event that started at X_M0.

    ``frame: world``: ``pose`` is absolute in W (without rpy the start orientation is
    kept); ``offset`` translates along W's axes and rotates about them (rpy, left
    multiplication). ``frame: current``: ``pose`` or ``offset`` is relative to the
    effector's start frame (X_M0 X_offset). ``onto_surface``: :func:`surface_pose` of
    ``props`` (the scene)."""
    if getattr(ev, "onto_surface", False):
        X_W0 = X_WM @ X_M0
        x, y, h = ev.pose
        return np.linalg.inv(X_WM) @ surface_pose(props or [], x, y, h, X_W0[:3, :3])
    values = ev.pose if ev.pose else ev.offset
    X_rel = pose_from_list(values)
    if ev.frame == "current":
        return X_M0 @ X_rel
    X_MW = np.linalg.inv(X_WM)
    X_W0 = X_WM @ X_M0
    X_W1 = np.eye(4)
    if ev.pose:
        X_W1[:3, 3] = X_rel[:3, 3]
        X_W1[:3, :3] = X_rel[:3, :3] if len(values) == 6 else X_W0[:3, :3]
    else:
        X_W1[:3, 3] = X_W0[:3, 3] + X_rel[:3, 3]
        X_W1[:3, :3] = X_rel[:3, :3] @ X_W0[:3, :3]
    return X_MW @ X_W1


def move_duration(ev, X_0: np.ndarray, X_1: np.ndarray) -> float:
    """Time (s) of the straight-line motion X_0 -> X_1 at the event's speed limits."""
    dp = float(np.linalg.norm(X_1[:3, 3] - X_0[:3, 3]))
    dr = float(np.linalg.norm(se3.so3_log(X_1[:3, :3] @ X_0[:3, :3].T)))
    return max(dp / ev.max_speed, dr / ev.max_angular_speed)


def move_pose_at(ev, t: float, t_latch: float, X_0: np.ndarray, X_1: np.ndarray
                 ) -> np.ndarray:
    """The commanded pose at time t of a MoveTo latched at t_latch from X_0 to X_1."""
    T = move_duration(ev, X_0, X_1)
    s = 1.0 if T <= 0.0 else min(1.0, max(0.0, (t - t_latch) / T))
    X = np.eye(4)
    X[:3, 3] = X_0[:3, 3] + s * (X_1[:3, 3] - X_0[:3, 3])
    w = se3.so3_log(X_1[:3, :3] @ X_0[:3, :3].T)
    X[:3, :3] = se3.so3_exp(s * w) @ X_0[:3, :3]
    return X


def pose_to_vector(X: np.ndarray) -> np.ndarray:
    """[qw qx qy qz x y z] of a 4x4 pose (the Retargeting's pose_command layout)."""
    return np.concatenate([se3.rotation_to_quat(X[:3, :3]), X[:3, 3]])


def unpack_move_state(x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(t_latch, X_0, settling offset) of one MoveTo's state entries (t_latch < 0: not
    latched)."""
    X = np.eye(4)
    X[:3, :3] = np.asarray(x[1:10]).reshape(3, 3)
    X[:3, 3] = x[10:13]
    return float(x[0]), X, np.array(x[13:16])


def pack_move_state(t_latch: float, X_0: np.ndarray, offset=None) -> np.ndarray:
    offset = np.zeros(3) if offset is None else offset
    return np.concatenate([[t_latch], X_0[:3, :3].ravel(), X_0[:3, 3], offset])


def settle_step(offset: np.ndarray, error: np.ndarray, dt: float) -> np.ndarray:
    """One tick of the settling integral: offset + gain dt error, clamped."""
    return se3.clamp_norm(offset + SETTLE_GAIN_PER_S * dt * error, SETTLE_LIMIT_M)


def finite_or_none(v) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)
                         and math.isfinite(v))
