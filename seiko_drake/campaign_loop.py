"""The campaign loop: trials submitted to a :class:`~seiko_drake.cluster.Backend`, their
rows handed on as they finish, the simulated time of the running ones on the bar, and
the trials whose worker died retried once or recorded as error rows.

A worker that dies under a trial (killed, out of memory, a crash in C++):

* on a Dask cluster, the scheduler runs the trial again on another worker; when that
  one dies too (``distributed.scheduler.allowed-failures``, 1 on a ``local:N`` cluster,
  :data:`seiko_drake.cluster.DASK_CONFIG`), its future raises ``KilledWorker`` and the
  trial gets an error row;
* in a local process pool, the whole pool breaks (every pending call fails): the trials
  that had not started are submitted again to a new pool, and each trial that had
  started (its progress file says so, :class:`~seiko_drake.trial_progress.FileChannel`)
  runs again alone, in a process of its own, so that a second death is its own: then it
  gets an error row.

Every finished trial's row is written as it arrives, so nothing finished is lost; an
error row is a finished trial for the resume rule (delete its row to run it again).
"""
from __future__ import annotations

import collections
import concurrent.futures
import time
import typing

from seiko_drake.trial_progress import TrialCall

__all__ = ["WorkerDied", "run_on_backend", "POLL_S", "DEATH_MESSAGE"]

#: Wall seconds between two looks at the running trials (the bar's postfix).
POLL_S = 0.5
#: The ``error`` of the row of a trial whose worker died twice.
DEATH_MESSAGE = ("WorkerDied: the worker process running this trial died twice (killed "
                 "or crashed, e.g. out of memory; see workers.log): {detail}")


class WorkerDied(RuntimeError):
    """A trial's worker died twice and its campaign has no ``error_row``."""


def _death_row(error_row, trial, detail: str) -> dict:
    message = DEATH_MESSAGE.format(detail=detail)
    if error_row is None:
        raise WorkerDied(f"trial {trial.label}: {message}")
    return error_row(trial, message)


def _show_running(bar, backend) -> None:
    if bar is None:
        return
    running = sorted(backend.running().values(), key=lambda r: r.get("label", ""))
    parts = [f"{r['t']:.1f}/{r['total']:.1f}s" for r in running if r.get("total")]
    bar.set_postfix_str(("running " + ", ".join(parts[:8])) if parts else "", refresh=True)


def _collect(done, pending: dict, backend, on_row) -> list:
    """Hands on the rows of ``done``; returns the ``(trial, exc)`` whose worker died
    (any other exception propagates)."""
    dead = []
    for fut in done:
        trial = pending.pop(fut)
        exc = fut.exception()
        if not backend.breaks_all:   # (a broken pool's files name the started trials)
            backend.forget(trial.key)
        if exc is None:
            on_row(fut.result())
        elif backend.is_worker_death(exc):
            dead.append((trial, exc))
        else:
            raise exc
    return dead


class _NoWorkers:
    """A cluster that has lost all its workers (e.g. a nanny that could not restart its
    worker on a loaded machine) would leave the campaign waiting for ever: after
    ``backend.no_worker_timeout_s`` with none and trials waiting, it stops."""

    def __init__(self):
        self.since: float | None = None

    def check(self, backend, waiting: int, notify) -> None:
        n = backend.workers() if waiting else None
        if n is None or n > 0:
            self.since = None
            return
        now = time.monotonic()
        if self.since is None:
            self.since = now
            notify(f"{backend.name} has no worker: {waiting} trials wait")
        elif now - self.since > backend.no_worker_timeout_s:
            raise RuntimeError(
                f"{backend.name} has had no worker for {backend.no_worker_timeout_s:g} s "
                f"with {waiting} trials waiting: stopped (the finished trials are in "
                "trials.csv; rerun to resume)")


class _PoolBreaks:
    """A broken process pool: who to run again, with whom, and when to give up."""

    def __init__(self):
        self.unexplained = 0   # breaks in a row with no started trial to blame

    def handle(self, dead, pending: dict, queue: collections.deque, backend, call,
               on_row, error_row, notify) -> None:
        done, _ = concurrent.futures.wait(list(pending))   # all fail, or just finished
        dead = dead + _collect(done, pending, backend, on_row)
        started = backend.running()      # read before recover() clears it
        backend.recover()
        suspects = [t for t, _ in dead if repr(t.key) in started]
        queue.extendleft(reversed([t for t, _ in dead if repr(t.key) not in started]))
        self.unexplained = 0 if suspects else self.unexplained + 1
        if self.unexplained >= 2:
            raise RuntimeError("the process pool broke twice with no trial started: its "
                               "workers die before running any (see workers.log)")
        for trial in suspects:
            notify(f"trial {trial.label}: its worker died; running it again alone")
            try:
                row = backend.run_alone(call, trial)
            except Exception as exc:
                if not backend.is_worker_death(exc):
                    raise
                row = _death_row(error_row, trial, f"{type(exc).__name__}: {exc}")
            on_row(row)


def run_on_backend(backend, run_trial: typing.Callable, todo: typing.Sequence, *,
                   on_row: typing.Callable[[typing.Any], None],
                   error_row: typing.Callable[[typing.Any, str], typing.Any] | None = None,
                   bar=None, notify: typing.Callable[[str], None] = print,
                   window: int | None = None) -> None:
    """Runs ``run_trial`` on every trial of ``todo`` (submitted in order, at most
    ``window`` not finished; None: ``backend.window()``), ``on_row(row)`` in this process
    as each one finishes. An exception of a trial (other than its worker's death)
    cancels the trials not started and propagates."""
    call = TrialCall(run_trial, backend.channel, backend.log_file)
    if hasattr(backend.channel, "on_report"):   # this process: show as it reports
        backend.channel.on_report = lambda: _show_running(bar, backend)
    queue = collections.deque(todo)
    pending: dict = {}
    breaks, idle = _PoolBreaks(), _NoWorkers()
    try:
        while queue or pending:
            limit = window if window is not None else backend.window()
            while queue and len(pending) < max(1, limit):
                trial = queue.popleft()
                pending[backend.executor.submit(call, trial)] = trial
            done, _ = concurrent.futures.wait(
                list(pending), timeout=POLL_S,
                return_when=concurrent.futures.FIRST_COMPLETED)
            dead = _collect(done, pending, backend, on_row)
            if dead and backend.breaks_all:
                breaks.handle(dead, pending, queue, backend, call, on_row, error_row,
                              notify)
            for trial, exc in ([] if backend.breaks_all else dead):
                notify(f"trial {trial.label}: its worker died twice ({type(exc).__name__})")
                on_row(_death_row(error_row, trial, type(exc).__name__))
            _show_running(bar, backend)
            idle.check(backend, len(pending), notify)
    except BaseException:
        for fut in pending:
            fut.cancel()
        raise
