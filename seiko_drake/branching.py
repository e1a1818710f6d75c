"""Runs that branch from a checkpoint: one simulated prefix, several continuations.

The fault campaign (:mod:`seiko_drake.fault_campaign`) runs every fault of a (scenario,
seed) from the same prefix: before a fault's onset all its trials are the same run. A
:class:`BranchingRun` simulates that prefix once, takes a :class:`Checkpoint` just before
each onset and runs each branch from it. A branch is the same run as the trial
simulated from t = 0 (tests/test_branching.py compares their logs sample by sample):

* One Diagram holds every fault of the branches, each armed by a numeric parameter of
  its fault system (:func:`seiko_drake.faults.arm_faults`): a branch arms its own, so
  the prefix and its branches share one Context layout.
* A checkpoint is a ``Context.Clone()`` of the whole Diagram's context (time, discrete
  and abstract state, parameters, and the cache, which holds the VectorLogSinks' logs
  and the health monitor's events are in its state), so a branch's logs start with the
  prefix's samples. A branch ``Simulator.reset_context`` s a clone of it and
  ``Initialize`` s without the initialization events (they ran at t = 0).
* The checkpoint's time is :data:`BRANCH_LEAD_S` before the onset, between two ticks of
  every periodic event (1 ms plant, 2 ms pipeline, 10 ms logs): there no event is due,
  so ``Initialize`` dispatches nothing and the next tick is the one the uninterrupted
  run takes. (At a tick, ``AdvanceTo`` returns with that tick's publishes done and its
  updates pending; ``Initialize`` would publish again: one duplicated log sample.)
* The chunked loop of :mod:`seiko_drake.run` (fall checks every 50 ms, load events)
  pauses at the checkpoint without leaving its chunk grid (:class:`~seiko_drake.run.
  LoopState`), so the fall checks are at the times of the uninterrupted run.
* Python-side state that no Context holds: every system's was checked (docs/
  decisions.md#fault-campaign-branches). Only the QP solvers' warm starts (the
  previous solve's multipliers or solution, :mod:`seiko_drake.qp.strategies`) change
  what a tick computes; they are copied into the checkpoint and back. The rest is
  computed from the context (the sensor noise is a function of the seed and the tick;
  the models' and the timeline's caches are keyed by their inputs; the ReadModel's and
  the models' contact frames are set from an input before each use) or is timing only
  (StepTimer samples, the cores' ``timing``).
"""
from __future__ import annotations

import dataclasses
import typing

import numpy as np
from pydrake.systems.analysis import InitializeParams, Simulator

from seiko_drake.faults import arm_faults
from seiko_drake.run import LoopOutcome, LoopState, _simulate, start_loop

__all__ = ["BRANCH_LEAD_S", "Checkpoint", "BranchingRun", "qp_warm_starts"]

#: How long before a branch's first event its checkpoint is taken [s]: a quarter of the
#: shortest period (the 1 ms plant step), so never on a tick.
BRANCH_LEAD_S = 0.00025


def qp_warm_starts(built) -> list:
    """The QP solver strategies of the pipeline's cores (their warm starts are the
    Python-side state a context does not hold)."""
    pipeline = built.pipeline
    if pipeline is None:
        return []
    out = []
    for field in dataclasses.fields(pipeline):
        core = getattr(getattr(pipeline, field.name), "core", None)
        qp = getattr(core, "qp", None)
        out += list(getattr(qp, "_strategies", {}).values())
    return out


def _save_warm(strategies: list) -> list[dict]:
    """Each strategy's array (or unset) attributes: its warm start."""
    return [{k: (None if v is None else v.copy()) for k, v in vars(s).items()
             if v is None or isinstance(v, np.ndarray)} for s in strategies]


def _load_warm(strategies: list, saved: list[dict]) -> None:
    for s, attrs in zip(strategies, saved):
        for k, v in attrs.items():
            setattr(s, k, None if v is None else v.copy())


@dataclasses.dataclass
class Checkpoint:
    """A paused run: the whole Diagram's context, the loop's state, the warm starts."""
    context: typing.Any
    loop: LoopState
    warm: list

    @property
    def time(self) -> float:
        return float(self.context.get_time())


class BranchingRun:
    """A scenario's Diagram (``built``, :func:`seiko_drake.diagram.build_scenario`) and
    its Simulator, run in branches. ``armed``: one flag per fault of
    ``built.scenario.station.faults`` (the prefix's: usually none armed)."""

    def __init__(self, built, armed: typing.Sequence[bool]):
        self.built = built
        self.simulator = Simulator(built.diagram)
        self._systems = (getattr(built.station, "sensor_faults", None),
                         getattr(built.station, "servo_faults", None))
        self._arm(armed)
        self.simulator.Initialize()
        self.loop = start_loop(built, self.simulator)
        self._strategies = qp_warm_starts(built)

    def _arm(self, armed: typing.Sequence[bool]) -> None:
        faults = self.built.scenario.station.faults
        if len(armed) != len(faults):
            raise ValueError(f"armed: {len(armed)} flags for {len(faults)} faults")
        arm_faults(self._systems, self.simulator.get_mutable_context(), armed)

    @property
    def context(self):
        return self.simulator.get_mutable_context()

    def advance(self, duration: float, pause_s: float | None = None) -> LoopOutcome:
        """Runs on to ``duration`` (or pauses at ``pause_s``), as run.py's loop."""
        return _simulate(self.built, self.simulator, duration, None, loop=self.loop,
                         pause_s=pause_s)

    def checkpoint(self) -> Checkpoint:
        return Checkpoint(self.context.Clone(), self.loop.copy(),
                          _save_warm(self._strategies))

    def restore(self, checkpoint: Checkpoint, armed: typing.Sequence[bool]) -> None:
        """Back to ``checkpoint`` with the faults ``armed``."""
        self.simulator.reset_context(checkpoint.context.Clone())
        self._arm(armed)
        _load_warm(self._strategies, checkpoint.warm)
        self.simulator.Initialize(InitializeParams(suppress_initialization_events=True))
        self.loop = checkpoint.loop.copy()
