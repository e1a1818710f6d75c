"""The effector layout: a robot's effectors, their contact kind, and where each one's
wrench sits in the stacked wrench vectors (lambda_d, lambda_flex, lambda_read, ...).

It is built from the robot description (models/<robot>.yaml, in its ``effectors``
order), and it is the one place that knows how many effectors there are and what kind
each is: every other module takes the layout from here.

A plane contact (a sole) carries a 6-D wrench ``[torque; force]`` in its effector frame;
a point contact (a hand) a 3-D force in its contact frame (z = the surface normal into
the robot). In both the normal force is the last entry of the effector's slice.

Each effector also has a role: a **foot** (a support: the Retargeting's foot limits and
weights; the initial contacts and the support of the model's world) or a **hand**. A
plane contact is a foot and a point contact a hand unless the robot file says otherwise
(a quadruped's point feet, docs/robots.md#schema).
"""
from __future__ import annotations

import dataclasses
import functools
from collections.abc import Iterator, Sequence

import numpy as np

from seiko_drake.errors import ConfigError

__all__ = ["PLANE", "POINT", "FOOT", "HAND", "EffectorSlot", "EffectorLayout",
           "default_layout"]

PLANE = "plane"
POINT = "point"
FOOT = "foot"
HAND = "hand"
_WRENCH_SIZE = {PLANE: 6, POINT: 3}


@dataclasses.dataclass(frozen=True)
class EffectorSlot:
    """One effector of the layout: its name, kind, index and wrench rows."""
    name: str
    kind: str        # PLANE or POINT
    index: int       # position in the layout (per-effector arrays)
    offset: int      # first row of its wrench in the stacked wrench
    role: str = ""   # FOOT or HAND; empty: by kind (plane: foot, point: hand)

    def __post_init__(self):
        if not self.role:
            object.__setattr__(self, "role", FOOT if self.kind == PLANE else HAND)
        if self.role not in (FOOT, HAND):
            raise ConfigError(f"effector {self.name!r}: role {self.role!r} is not "
                              f"{FOOT!r} or {HAND!r}")

    @property
    def is_foot(self) -> bool:
        return self.role == FOOT

    @property
    def size(self) -> int:
        """6 for a plane contact, 3 for a point contact."""
        return _WRENCH_SIZE[self.kind]

    @property
    def is_plane(self) -> bool:
        return self.kind == PLANE

    @property
    def wrench(self) -> slice:
        """Rows of this effector's wrench in the stacked wrench."""
        return slice(self.offset, self.offset + self.size)

    @property
    def force(self) -> slice:
        """Rows of this effector's force [f_x f_y f_z] in the stacked wrench (the last
        three of its slice: after the torque of a plane contact); f_x, f_y tangential."""
        return slice(self.offset + self.size - 3, self.offset + self.size)

    @property
    def normal(self) -> int:
        """Row of this effector's normal force in the stacked wrench."""
        return self.offset + self.size - 1


class EffectorLayout:
    """The ordered effectors of a robot and the stacked-wrench layout they imply.

    >>> lay = EffectorLayout([("left_foot", "plane"), ("left_hand", "point")])
    >>> lay.wrench_size, lay.slot("left_hand").wrench
    (9, slice(6, 9, None))
    """

    def __init__(self, effectors: Sequence[tuple[str, ...]]):
        """``effectors``: (name, kind) or (name, kind, role) tuples."""
        slots, offset = [], 0
        for k, (name, kind, *role) in enumerate(effectors):
            if kind not in _WRENCH_SIZE:
                raise ConfigError(f"effector {name!r}: kind {kind!r} is not "
                                  f"{PLANE!r} or {POINT!r}")
            slots.append(EffectorSlot(name, kind, k, offset, role[0] if role else ""))
            offset += _WRENCH_SIZE[kind]
        if not slots:
            raise ConfigError("an effector layout needs at least one effector")
        self.slots: tuple[EffectorSlot, ...] = tuple(slots)
        self.names: tuple[str, ...] = tuple(s.name for s in slots)
        if len(set(self.names)) != len(self.names):
            raise ConfigError(f"duplicate effector names in {list(self.names)}")
        self._index = {s.name: s.index for s in slots}
        self.count: int = len(slots)
        #: Size of the stacked wrench of all the effectors.
        self.wrench_size: int = offset
        self.sizes = np.array([s.size for s in slots], dtype=int)
        self.offsets = np.array([s.offset for s in slots], dtype=int)
        self.normal_index = np.array([s.normal for s in slots], dtype=int)
        self.is_plane = np.array([s.is_plane for s in slots], dtype=bool)
        self.is_foot = np.array([s.is_foot for s in slots], dtype=bool)
        for a in (self.sizes, self.offsets, self.normal_index, self.is_plane, self.is_foot):
            a.flags.writeable = False

    @classmethod
    def from_robot(cls, robot) -> EffectorLayout:
        """The layout of a :class:`seiko_drake.robot.RobotDescription`."""
        return cls([(e.name, e.type, e.contact_role) for e in robot.effectors])

    # ---- lookups ------------------------------------------------------------------
    def index(self, name: str) -> int:
        """Position of effector ``name``; a ConfigError lists the known names."""
        try:
            return self._index[name]
        except (KeyError, TypeError):
            raise ConfigError(f"unknown effector {name!r}; known: {list(self.names)}") \
                from None

    def slot(self, name_or_index: str | int) -> EffectorSlot:
        if isinstance(name_or_index, str):
            return self.slots[self.index(name_or_index)]
        return self.slots[name_or_index]

    def __iter__(self) -> Iterator[EffectorSlot]:
        return iter(self.slots)

    def __len__(self) -> int:
        return self.count

    def __eq__(self, other) -> bool:
        return isinstance(other, EffectorLayout) and [
            (s.name, s.kind, s.role) for s in self.slots] == [
            (s.name, s.kind, s.role) for s in other.slots]

    def __hash__(self) -> int:
        return hash(tuple((s.name, s.kind, s.role) for s in self.slots))

    def __repr__(self) -> str:
        return "EffectorLayout(" + ", ".join(f"{s.name}:{s.kind}" for s in self.slots) + ")"

    # ---- vectors ------------------------------------------------------------------
    def axes(self, flags) -> np.ndarray:
        """Per-effector booleans spread over the stacked wrench's rows (bool array)."""
        return np.repeat(np.asarray(flags, dtype=bool), self.sizes)

    def plane_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.slots if s.is_plane)

    def foot_names(self) -> tuple[str, ...]:
        """The feet (plane contacts, or point contacts of role foot), in layout order."""
        return tuple(s.name for s in self.slots if s.is_foot)

    def support_name(self) -> str:
        """The default support: the first foot (the origin of the model's world at the
        start, WholeBodyModel.default_configuration)."""
        feet = self.foot_names()
        if not feet:
            raise ConfigError(f"the layout {self!r} has no foot")
        return feet[0]


@functools.lru_cache(maxsize=1)
def default_layout() -> EffectorLayout:
    """The layout of the default robot description (models/__init__.py)."""
    from seiko_drake.robot import load_robot_description
    return EffectorLayout.from_robot(load_robot_description())
