"""QP terms of the two SEIKO QPs: each a small configuration with ``add_to(qp, ctx)``."""
from seiko_drake.terms.base import QpAssembly, QpTerm, assemble
from seiko_drake.terms.controller import (
    BaseRegularization, CommandLimits, CommandOffset, CommandRate, EffortTracking,
    FlexTorqueLimits, FreeEffectorTracking,
)
from seiko_drake.terms.retargeting import (
    BaseTiltTask, ContactStability, EffectorPoseTask, JointRateRegularization, JointStepBounds,
    JointTorqueLimits, JointTorqueTask, MomentumRegularization, PostureTask, RemovalSmoothing,
    SwitchingRateBounds, WrenchTask,
)
from seiko_drake.terms.shared import BaseEquilibrium, FixedContacts, WrenchRateBounds

__all__ = [
    "QpAssembly", "QpTerm", "assemble",
    "BaseEquilibrium", "FixedContacts", "WrenchRateBounds",
    "MomentumRegularization", "JointRateRegularization", "PostureTask", "BaseTiltTask",
    "RemovalSmoothing",
    "EffectorPoseTask",
    "JointTorqueTask", "WrenchTask", "JointStepBounds", "SwitchingRateBounds",
    "JointTorqueLimits", "ContactStability",
    "BaseRegularization", "EffortTracking", "CommandRate", "CommandOffset",
    "FreeEffectorTracking", "CommandLimits", "FlexTorqueLimits",
]
