"""Contact wrenches from measured joint torques and the model (docs/robots.md#wrench-source).

For a robot without F/T sensors (or an effector without one), the quasi-static
equation of motion at the read configuration q,

    g(q) - S tau = sum_i J_i(q)^T lambda_i          (M qdd + C neglected),

is solved in least squares for the wrenches of the enabled contacts whose
``wrench_source`` is ``joint_torques``; the wrenches of enabled contacts measured by
F/T sensors are known and moved to the left. All nv rows are used, the six base rows
(no actuation there: the model's weight and CoM) weighted by ``BASE_ROW_WEIGHT``: where
the joint rows determine the wrenches (a 6-joint leg per sole, an arm per hand) they
decide, so an unmodelled mass (a hand load) shows in the feet's wrenches as it does in
the leg torques; the base rows make the problem determined where the joints do not
(docs/decisions.md#estimator-base-row-weight). Wrenches are in the contact frames of
the stacked layout (plane: [torque; force] in the sole frame, point: force in the fixed
contact frame C).

Free plane contacts (a lifted or touching sole) are estimated too: a sole's six leg
joints determine its wrench, so a free foot reads ~0 in the air and its touchdown force
on the ground (for its admittance, and no jump when it enters or leaves the contact
set; docs/decisions.md#free-feet-estimated). So are free point feet (role foot, a
quadruped's: three leg joints for three force components), unless an enabled effector
shares their point (the front-left foot of models/go1.yaml and its wall contact: one
ball, two contact frames; its force is the enabled one's). Free hands read zero: a
free hand's arm torques would turn an unmodelled hand load into a contact force.
"""
from __future__ import annotations

import numpy as np

from seiko_drake.layout import EffectorLayout
from seiko_drake.model import WholeBodyModel

__all__ = ["JointTorqueWrenchEstimator", "BASE_ROW_WEIGHT"]

#: Weight of the six base rows against the joint rows (docs/decisions.md).
BASE_ROW_WEIGHT = 1e-3


class JointTorqueWrenchEstimator:
    """Least-squares contact wrenches from joint torques (pure math, no LeafSystem).

    ``estimated``: per effector of the layout, True if its wrench comes from the joint
    torques (the others are given, e.g. by F/T sensors).
    """

    def __init__(self, model: WholeBodyModel, layout: EffectorLayout, estimated, *,
                 base_row_weight: float = BASE_ROW_WEIGHT):
        self.model = model
        self._row_w = np.ones(model.nv)
        self._row_w[:6] = base_row_weight
        self.layout = layout
        self.estimated = np.asarray(estimated, dtype=bool)
        if self.estimated.shape != (layout.count,):
            raise ValueError("estimated: one flag per effector of the layout")
        self._S = model.S
        roots = [model.robot.point_root(model.robot.effector(e).frame) for e in layout.names]
        #: shared[i, j]: effectors i != j act at one point (one ball, two contact frames).
        self._shared = np.array([[i != j and a == b for j, b in enumerate(roots)]
                                 for i, a in enumerate(roots)], dtype=bool)

    def estimate(self, q: np.ndarray, tau: np.ndarray, enabled, known=None) -> np.ndarray:
        """The stacked wrench (layout.wrench_size): the estimated effectors' rows solved
        (enabled contacts and free feet), the others' rows copied from ``known`` (zero
        if None); free estimated hands read zero.

        q: the read configuration (nq); tau: measured joint torques (n); enabled: per
        effector; known: stacked wrench of the measured (F/T) effectors.
        """
        lay, m = self.layout, self.model
        enabled = np.asarray(enabled, dtype=bool)
        out = np.zeros(lay.wrench_size) if known is None else np.array(known, dtype=float)
        m.set_configuration(q)
        J = m.contact_jacobians()                        # (wrench_size, nv)
        rhs = m.gravity_vector() - self._S @ np.asarray(tau, dtype=float)
        given = lay.axes(enabled & ~self.estimated)
        if given.any():
            rhs = rhs - J[given].T @ out[given]
        free_feet = lay.is_foot & ~enabled & ~(self._shared & enabled[None, :]).any(axis=1)
        unknown = lay.axes((enabled | free_feet) & self.estimated)
        out[lay.axes(self.estimated)] = 0.0
        if unknown.any():
            w = self._row_w
            out[unknown] = np.linalg.lstsq(w[:, None] * J[unknown].T, w * rhs,
                                           rcond=None)[0]
        return out
