"""Contact frames from the touched surface (issue 20, item 2).

docs/decisions.md#contact-frames-from-surfaces.

A point contact (a hand) pushes along the z axis of its contact frame C (paper Sec. III:
the contact force lambda of a point contact lives in a frame whose z is the surface
normal; its friction cone (9k) is built about that z). The robot file's ``contact_rpy``
is only the default of that frame. When a contact is enabled, the Retargeting asks
:class:`ContactSurfaces` for the surface nearest to the effector (the scenario's props
and the ground, :func:`seiko_drake.world.nearest_surface`) and turns the default frame
by the smallest rotation that takes its z onto that surface's outward normal. The
chosen R_WC (in the Retargeting model's world M) is kept in the Retargeting's state,
leaves it on its ``contact_frames`` output and is set on the Controller's and the
ReadModel's models (:func:`apply_contact_frames`), so that the three agree on the rows
of lambda.

A plane contact (a sole) needs no such frame: its wrench is in the sole frame as placed
(the contact target stored at enabling); a sole placed flat on a slope plans its cone
and CoP box in the slope's frame.
"""
from __future__ import annotations

import math

import numpy as np

from seiko_drake import se3
from seiko_drake.errors import ConfigError
from seiko_drake.world import nearest_surface

__all__ = ["ContactSurfaces", "frame_from_normal", "apply_contact_frames",
           "FRAME_SIZE", "SAME_NORMAL_RAD"]

#: Entries per effector of a ``contact_frames`` vector: R_WC row-major.
FRAME_SIZE = 9
#: A surface normal within this angle of the default frame's z keeps the default frame
#: exactly (the scenes' walls are axis-aligned: their normals computed through X_WM
#: differ from the robot file's by rounding only).
SAME_NORMAL_RAD = 1e-9


def frame_from_normal(R_default: np.ndarray, n: np.ndarray) -> np.ndarray:
    """The contact frame whose z is the unit normal ``n``: ``R_default`` turned by the
    smallest rotation taking its z axis onto n (its x, y follow); R_default itself when
    they are within SAME_NORMAL_RAD."""
    z = R_default[:, 2]
    n = np.asarray(n, dtype=float) / np.linalg.norm(n)
    axis = np.cross(z, n)
    s, c = float(np.linalg.norm(axis)), float(z @ n)
    angle = math.atan2(s, c)
    if angle < SAME_NORMAL_RAD:
        return np.array(R_default, dtype=float)
    if s < 1e-12:                       # opposite: any axis normal to z
        axis = R_default[:, 0]
    else:
        axis = axis / s
    return se3.so3_exp(angle * axis) @ R_default


class ContactSurfaces:
    """The surfaces a contact may be enabled on: the scenario's props and the ground.

    Args:
        props: the station's props (seiko_drake.world), in the scene world W.
        X_WM: (4x4) pose in W of the Retargeting model's world M
            (RobotStation.model_world_in_scene).
        max_distance_m: a surface further than this from the effector point (a hand's
            ball centre is one ball radius from what it touches) is not "touched": the
            contact keeps the robot file's default frame.
    """

    def __init__(self, props: list, X_WM=None, max_distance_m: float = 0.15):
        if not (math.isfinite(max_distance_m) and max_distance_m > 0):
            raise ConfigError(f"ContactSurfaces: max_distance_m must be > 0, got "
                              f"{max_distance_m!r}")
        self.props = list(props)
        self.X_WM = np.eye(4) if X_WM is None else np.asarray(X_WM, dtype=float)
        self.max_distance_m = float(max_distance_m)

    def touched(self, p_M) -> tuple[float, np.ndarray, str] | None:
        """(distance, outward normal in M, what) of the surface nearest to p_M (frame
        M), or None beyond max_distance_m."""
        R_WM, p_WM = self.X_WM[:3, :3], self.X_WM[:3, 3]
        d, n_W, what = nearest_surface(self.props, R_WM @ np.asarray(p_M) + p_WM)
        if d > self.max_distance_m:
            return None
        return d, R_WM.T @ n_W, what

    def point_frame(self, R_default: np.ndarray, p_M) -> np.ndarray:
        """R_MC of a point contact enabled at p_M: from the touched surface's normal, or
        ``R_default`` (the robot file's) when no surface is near."""
        hit = self.touched(p_M)
        if hit is None:
            return np.array(R_default, dtype=float)
        return frame_from_normal(R_default, hit[1])


def apply_contact_frames(model, layout, frames) -> None:
    """Sets the point contacts' frames of ``model`` from a ``contact_frames`` vector
    (FRAME_SIZE per effector in layout order; plane entries are ignored)."""
    F = np.asarray(frames, dtype=float).reshape(layout.count, FRAME_SIZE)
    for slot in layout:
        if not slot.is_plane:
            model.set_contact_frame(slot.name, F[slot.index].reshape(3, 3))
