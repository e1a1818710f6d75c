"""Packing a core's state dataclass into one flat vector (a LeafSystem's discrete state).

A SEIKO core keeps its state in a dataclass of numpy arrays; a LeafSystem stores it as
one BasicVector. :class:`StateCodec` maps between the two: each :class:`Field` has a
size, an optional shape (e.g. ``(ne, 12)`` for one row per effector) and may be a flag
(booleans in the dataclass, 0.0 / 1.0 in the vector).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Field", "StateCodec"]


class Field(NamedTuple):
    name: str
    size: int
    shape: tuple[int, ...] | None = None   # None: a flat vector of ``size``
    flag: bool = False                     # booleans in the dataclass


class StateCodec:
    """Packs a state dataclass (fields in ``fields`` order) into a flat vector and back."""

    def __init__(self, state_cls, fields: list[Field]):
        self.state_cls = state_cls
        self.fields = tuple(fields)
        self.slices: dict[str, slice] = {}
        start = 0
        for f in self.fields:
            if f.shape is not None and int(np.prod(f.shape)) != f.size:
                raise ValueError(f"state field {f.name!r}: shape {f.shape} != size {f.size}")
            self.slices[f.name] = slice(start, start + f.size)
            start += f.size
        self.size = start

    def pack(self, s) -> np.ndarray:
        out = np.empty(self.size)
        for f in self.fields:
            out[self.slices[f.name]] = np.ravel(getattr(s, f.name))
        return out

    def _decode(self, x: np.ndarray, copy: bool):
        values = {}
        for f in self.fields:
            v = x[self.slices[f.name]]
            if f.flag:
                v = v > 0.5
            elif copy:
                v = v.copy()
            if f.shape is not None:
                v = v.reshape(f.shape)
            values[f.name] = v
        return self.state_cls(**values)

    def unpack(self, x):
        """A state whose arrays are copies of the vector's entries."""
        return self._decode(np.asarray(x, dtype=float), copy=True)

    def view(self, x):
        """Like :meth:`unpack` but the non-flag fields are views of ``x`` (no copies),
        for a caller that only reads them (the cores' ``step`` copies its input)."""
        return self._decode(np.asarray(x, dtype=float), copy=False)
