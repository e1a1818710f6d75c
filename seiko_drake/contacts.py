"""Contact objects: one per effector, owning the QP rows that depend on its kind.

A :class:`PlaneContact` (a sole: 6-D wrench [torque; force] in the sole frame) and a
:class:`PointContact` (a hand: 3-D force in its contact frame) each know

- their wrench rows in the stacked wrench and their columns in the rate-form decision
  vector x = [u; w] (u: nv model velocities, w: the stacked wrench rates);
- their contact-stability rows C lambda + c >= 0 (paper (9k); seiko_drake.contact_cones),
  written on lambda + dt w;
- their fixed-contact rows (paper (9h) / (11g)): the frame-Jacobian rows that must keep
  the effector at the pose stored when the contact was enabled: all six of a plane
  contact, the three linear ones of a point contact (a point contact may rotate);
- their pose rows for the free-effector tracking costs.

Both SEIKO cores build their contacts from the same layout (seiko_drake.layout).
"""
from __future__ import annotations

import numpy as np

from seiko_drake import se3
from seiko_drake.contact_cones import ConeRows, ContactConeParams, contact_rows
from seiko_drake.layout import EffectorLayout, EffectorSlot

__all__ = ["Contact", "PlaneContact", "PointContact", "make_contacts", "pose_error",
           "pose_row"]

#: The linear rows of a 6-D spatial quantity [angular; linear].
LINEAR = slice(3, 6)


def pose_row(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """A pose stored in a state row (12): row-major R (9), then p (3)."""
    return np.concatenate([np.ravel(R), p])


def pose_error(target: np.ndarray, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """[e_R; e_p] from the pose (R, p) to ``target`` (12: row-major R (9), then p (3))."""
    return se3.pose_error_unchecked(target[:9].reshape(3, 3), target[9:], R, p)


class Contact:
    """The rows of one effector's contact (a plane or a point contact).

    Args:
        slot: the effector in the layout.
        cone: its contact-stability parameters (the normal-force lower bound f_min
            given here is replaced every tick, see :meth:`add_cone_rows`).
        nv: number of model velocities (the w columns start after them).
        dt: the pipeline period (the rows act on lambda + dt w).
    """
    #: Rows of the 6-D frame Jacobian / pose error that a contact keeps fixed.
    fixed: slice = slice(0, 6)

    def __init__(self, slot: EffectorSlot, cone: ContactConeParams, nv: int, dt: float):
        self.slot = slot
        self.name = slot.name
        self.index = slot.index
        self.wrench = slot.wrench                  # rows in the stacked wrench
        self.normal = slot.normal                  # row of the normal force
        self.size = slot.size
        #: Columns of this contact's wrench rate w in x = [u; w].
        self.columns = slice(nv + slot.offset, nv + slot.offset + slot.size)
        self.column_index = np.arange(self.columns.start, self.columns.stop)
        self.normal_column = nv + slot.normal
        self.cone: ConeRows = contact_rows(slot.kind, cone)
        self.cone_size = self.cone.C.shape[0]
        self.fixed_size = self.fixed.stop - self.fixed.start
        self._dt_C = dt * self.cone.C

    def add_cone_rows(self, A_in, lb, row: int, lam: np.ndarray, f_min: float) -> int:
        """Contact stability (9k) on lambda + dt w: (dt C) w >= -(C lambda + c), with
        row 0 (f_z >= f_min) at the given minimum normal force. Fills rows from
        ``row`` (the caller has zeroed them); returns the next free row."""
        C, c = self.cone.C, self.cone.c.copy()
        c[0] = -float(f_min)
        nr = self.cone_size
        A_in[row:row + nr, self.columns] = self._dt_C
        lb[row:row + nr] = -(C @ lam[self.wrench] + c)
        return row + nr

    def add_fixed_rows(self, A_eq, b_eq, row: int, J_W: np.ndarray, err: np.ndarray,
                       dt: float) -> int:
        """Fixed contact (9h)/(11g): J_W[fixed] u = err[fixed] / dt, with ``err`` the
        (unclamped) 6-D error to the stored pose. Returns the next free row."""
        nr = self.fixed_size
        A_eq[row:row + nr, :J_W.shape[1]] = J_W[self.fixed]
        b_eq[row:row + nr] = err[self.fixed] / dt
        return row + nr


class PlaneContact(Contact):
    """A sole: 6-D wrench, CoP box and yaw-torque rows, all six pose rows fixed."""
    fixed = slice(0, 6)


class PointContact(Contact):
    """A hand: 3-D force in a fixed contact frame, position fixed, orientation free."""
    fixed = LINEAR


def make_contacts(layout: EffectorLayout, cone_of, nv: int,
                  dt: float) -> tuple[Contact, ...]:
    """One contact object per effector of ``layout``; ``cone_of(slot)`` gives its
    ContactConeParams."""
    return tuple((PlaneContact if slot.is_plane else PointContact)(
        slot, cone_of(slot), nv, dt) for slot in layout)
