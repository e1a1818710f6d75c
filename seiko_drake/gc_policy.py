"""The garbage-collector policy of a simulation run: collect once, then freeze the heap.

After a diagram is built and its simulator initialised, the Python heap holds ~140 000
tracked objects (pydrake bindings, numba's dispatchers, the scenario) that live for the
whole run. CPython's cyclic collector scans the generations they sit in whenever enough
new objects have been allocated. The run itself allocates little (2 s of the wall push:
21 gen-0 collections, at most 0.26 ms, and one gen-1), but every ~10th gen-1 pass is a
full one, and a full collection of that heap took 167-218 ms (measured after
``Simulator.Initialize`` on the wall push, loaded 2-core machine): one such pause lands
inside a 2 ms tick (docs/decisions.md#gc-policy).
:func:`settle_heap` runs one full collection and moves every surviving object to the
permanent generation (``gc.freeze``), so later collections scan only what the run
itself allocates. Nothing is disabled: garbage made during the run is still collected,
and :func:`release_heap` (at the end of a run) hands the frozen objects back to the
collector, so a process that runs many scenarios (a test session, a grid) does not keep
the cycles of finished runs.
"""
import gc

__all__ = ["settle_heap", "release_heap"]


def settle_heap() -> int:
    """Collects all generations, then freezes the survivors (call once, after warm-up:
    the diagram built and the simulator initialised). Returns the number of objects
    frozen."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def release_heap() -> None:
    """Undoes :func:`settle_heap` (``gc.unfreeze``): the frozen objects join the oldest
    generation again and are collected as usual."""
    gc.unfreeze()
