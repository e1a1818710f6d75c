"""The robot's start pose in a scenario: ``station.start``
(docs/scenarios.md#a-start-pose-stationstart).

A start is a posture (joint angles over the robot file's default posture) and a base
pose: its orientation (roll, pitch, yaw), its height, or neither (the height "settled":
the lowest at which no sole corner is inside the surface under it). Every sole must
then stand on the surface under it: each of its four corners within
:data:`START_TOLERANCE_M` of that surface (a prop's top or the ground,
:func:`seiko_drake.world.surface_under`), else a :class:`ConfigError` naming the sole,
the corner's gap and the prop; so a sole placed flat over a slope, a sole inside a step
or one hanging over an edge are refused.

The Retargeting's world M stays gravity-aligned: its origin is the support (first)
sole's frame at the start and its orientation that sole's heading (yaw) only; the
sole's roll and pitch are R_MS (:func:`support_rotation`), handed to
``WholeBodyModel.default_configuration`` (seiko_drake.model).
"""

import dataclasses
import math
import typing

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from seiko_drake.errors import ConfigError
from seiko_drake.world import surface_under

__all__ = ["StartPose", "START_TOLERANCE_M", "start_posture", "place_start",
           "support_rotation"]

#: A sole corner this far (m) above or below the surface it starts on is "on" it.
START_TOLERANCE_M = 1e-3


@dataclasses.dataclass
class StartPose:
    """``station.start``: the robot's start pose."""
    # Joint angles (rad) replacing the robot file's default posture, by joint name.
    posture: typing.Dict[str, float] = dataclasses.field(default_factory=dict)
    # Base orientation in the scene world (deg); empty: the first sole level, heading +x.
    base_rpy_deg: typing.List[float] = dataclasses.field(default_factory=list)
    # Base height (m) in the scene world; null: settled onto the surfaces under the soles.
    base_height_m: typing.Optional[float] = None
    # The soles' midpoint (x, y) in the scene world (m).
    soles_xy_m: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])

    def validate(self, robot) -> None:
        names = list(robot.joint_names)
        for name, angle in self.posture.items():
            if name not in names:
                raise ConfigError(f"station.start.posture.{name}: not a joint of the robot "
                                  f"({robot.name}); joints: {', '.join(names)}")
            k = names.index(name)
            lo, hi = robot.reduced_lower[k], robot.reduced_upper[k]
            if not (math.isfinite(angle) and lo <= angle <= hi):
                raise ConfigError(
                    f"station.start.posture.{name} = {angle!r} rad is outside the joint's "
                    f"range with its position margin [{lo:.4f}, {hi:.4f}] (the robot file)")
        if self.base_rpy_deg and (
                len(self.base_rpy_deg) != 3 or not np.all(np.isfinite(self.base_rpy_deg))):
            raise ConfigError(f"station.start.base_rpy_deg must be 3 finite angles (deg), "
                              f"got {self.base_rpy_deg!r}")
        if self.base_height_m is not None and not (
                math.isfinite(self.base_height_m) and self.base_height_m > 0):
            raise ConfigError(f"station.start.base_height_m must be > 0, got "
                              f"{self.base_height_m!r}")
        if len(self.soles_xy_m) != 2 or not np.all(np.isfinite(self.soles_xy_m)):
            raise ConfigError(f"station.start.soles_xy_m must be 2 finite numbers, got "
                              f"{self.soles_xy_m!r}")


def start_posture(robot, start: StartPose | None) -> np.ndarray:
    """The start joint angles (description order)."""
    theta = np.array(robot.default_posture, dtype=float)
    for name, angle in (start.posture.items() if start is not None else ()):
        theta[list(robot.joint_names).index(name)] = angle
    return theta


def _corners(robot, X_WS: RigidTransform) -> list[np.ndarray]:
    hx, hy = np.asarray(robot.contact.sole_size[:2], dtype=float) / 2
    return [X_WS.multiply([cx, cy, 0.0]) for cx in (-hx, hx) for cy in (-hy, hy)]


def _gaps(props, robot, X_WS: list) -> list[list[tuple[float, str]]]:
    """Per sole, per corner: (height above the surface under it, what that surface is)."""
    out = []
    for X in X_WS:
        row = []
        for c in _corners(robot, X):
            z, what = surface_under(props, float(c[0]), float(c[1]))
            row.append((float(c[2]) - z, what))
        out.append(row)
    return out


def place_start(props, robot, start: StartPose, X_BS: list, soles: list) -> RigidTransform:
    """X_WB of the start: the base orientation and height of ``start``, the soles'
    midpoint at soles_xy_m, each sole on the surface under it (ConfigError otherwise).
    ``X_BS``: the soles' poses in the base frame at the start posture."""
    if not start.base_rpy_deg:
        R_WB = X_BS[0].rotation().inverse()
    else:
        R_WB = RotationMatrix(RollPitchYaw(np.radians(start.base_rpy_deg)))
    mid_W = R_WB.multiply(sum(X.translation() for X in X_BS) / len(X_BS))
    xy = np.asarray(start.soles_xy_m, dtype=float)
    X_WB = RigidTransform(R_WB, [xy[0] - mid_W[0], xy[1] - mid_W[1], -mid_W[2]])
    gaps = _gaps(props, robot, [X_WB.multiply(X) for X in X_BS])
    if start.base_height_m is None:
        lift = -min(g for row in gaps for g, _ in row)    # the deepest corner touches
    else:
        lift = start.base_height_m - X_WB.translation()[2]
    X_WB = RigidTransform(R_WB, X_WB.translation() + [0.0, 0.0, lift])
    for name, row in zip(soles, gaps):
        for i, (g, what) in enumerate(row):
            g += lift
            if abs(g) > START_TOLERANCE_M:
                state = "inside" if g < 0 else "above"
                raise ConfigError(
                    f"station.start: the {name} sole's corner {i} would be {abs(g):.4f} m "
                    f"{state} the surface under it ({what}); every sole corner must be "
                    f"within {START_TOLERANCE_M} m of its surface (set the posture, "
                    "base_rpy_deg or base_height_m so that the soles lie on the props)")
    return X_WB


def support_rotation(R_WS: RotationMatrix) -> np.ndarray:
    """R_MS: the support sole's orientation in the gravity-aligned world M of the
    Retargeting (M's axes: W's turned by the sole's yaw)."""
    R = R_WS.matrix()
    yaw = math.atan2(R[1, 0], R[0, 0])
    R_WM = RotationMatrix(RollPitchYaw(0.0, 0.0, yaw)).matrix()
    return R_WM.T @ R
