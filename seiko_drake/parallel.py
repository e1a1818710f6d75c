"""The process pool shared by the batch runners (robustness grid, figure scripts)."""
from __future__ import annotations

import concurrent.futures
import multiprocessing
import typing


def map_unordered(fn: typing.Callable, items: typing.Sequence, *, workers: int,
                  on_result: typing.Callable = lambda result: None, bar=None) -> None:
    """Calls ``fn(item)`` for every item, one after the other in this process
    (``workers <= 1``) or in ``workers`` spawned processes (each builds its own Drake
    objects; ``fn`` and the items must be picklable). ``on_result(result)`` runs in this
    process as each call finishes (completion order), then ``bar.update(1)`` if a
    progress bar is given. An exception cancels the calls not started and propagates."""
    if workers <= 1:
        for item in items:
            on_result(fn(item))
            if bar is not None:
                bar.update(1)
        return
    if not items:
        return
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(fn, item) for item in items]
        try:
            for fut in concurrent.futures.as_completed(futures):
                on_result(fut.result())
                if bar is not None:
                    bar.update(1)
        except BaseException:
            for f in futures:
                f.cancel()
            raise
