"""What a campaign's trial tells the campaign while it runs, from its worker.

:class:`TrialCall` wraps a campaign's ``run_trial`` (it is what the executor runs):
in the worker it sends the workers' log lines (stdout, stderr: Drake's and Dask's
messages) to a log file instead of the terminal, so they never break the campaign's
progress bar, and it makes :func:`sim_progress` give the trial's code a callback that
reports the trial's simulated time (``run_scenario(..., sim_progress=sim_progress())``).
The reports travel on a channel:

* :class:`FileChannel` (this machine: this process or a local process pool): one small
  JSON file per running trial in a folder, removed when the trial ends; a file left
  behind names a trial whose worker died;
* :class:`DaskChannel` (a Dask cluster, any machine): Dask worker events on a topic
  (``Worker.log_event``), which the campaign's client subscribes to.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import sys
import threading
import time
import typing
from pathlib import Path

__all__ = ["TrialCall", "FileChannel", "DaskChannel", "sim_progress", "REPORT_PERIOD_S"]

#: Wall seconds between two reports of a trial's simulated time.
REPORT_PERIOD_S = 0.5

_LOCAL = threading.local()       # the trial this worker thread runs
_REDIRECTED: list[str] = []      # the log file this process writes to, once set


def sim_progress() -> typing.Callable[[float, float], None] | None:
    """The running trial's ``(t, duration)`` callback, None outside a campaign trial."""
    return getattr(_LOCAL, "report", None)


class FileChannel:
    """Running trials as ``{dir}/{digest}.json`` files ``{"label", "pid", "t", "total"}``."""

    def __init__(self, folder: str | Path):
        self.folder = str(folder)

    def _path(self, key) -> Path:
        return Path(self.folder) / (hashlib.sha1(repr(key).encode()).hexdigest()[:16]
                                    + ".json")

    def report(self, key, label: str, t: float, total: float) -> None:
        path = self._path(key)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        try:
            tmp.write_text(json.dumps({"key": repr(key), "label": label,
                                       "pid": os.getpid(), "t": t, "total": total}))
            os.replace(tmp, path)
        except OSError:
            pass   # a progress report is never worth a trial

    def finish(self, key) -> None:
        try:
            self._path(key).unlink(missing_ok=True)
        except OSError:
            pass

    def running(self) -> dict[str, dict]:
        """``{repr(key): report}`` of the trials started and not finished."""
        out = {}
        for p in Path(self.folder).glob("*.json"):
            try:
                r = json.loads(p.read_text())
            except (OSError, ValueError):
                continue   # replaced or removed while read
            out[r["key"]] = r
        return out

    def clear(self) -> None:
        Path(self.folder).mkdir(parents=True, exist_ok=True)
        for p in Path(self.folder).glob("*.json"):
            p.unlink(missing_ok=True)


@dataclasses.dataclass(frozen=True)
class DaskChannel:
    """Running trials as Dask worker events on ``topic`` (see :class:`DaskMonitor`)."""
    topic: str

    def report(self, key, label: str, t: float, total: float) -> None:
        self._send({"key": repr(key), "label": label, "pid": os.getpid(), "t": t,
                    "total": total})

    def finish(self, key) -> None:
        self._send({"key": repr(key), "done": True})

    def _send(self, msg: dict) -> None:
        try:
            from distributed import get_worker
            get_worker().log_event(self.topic, msg)
        except (ImportError, ValueError):
            pass   # not on a Dask worker (e.g. called inline): nobody to tell


class DaskMonitor:
    """The client side of a :class:`DaskChannel`: the last report of each running trial."""

    def __init__(self, client, topic: str):
        self._lock = threading.Lock()
        self._running: dict[str, dict] = {}
        self._client, self._topic = client, topic
        client.subscribe_topic(topic, self._on_event)

    def _on_event(self, event) -> None:
        _, msg = event
        with self._lock:
            if msg.get("done"):
                self._running.pop(msg["key"], None)
            else:
                self._running[msg["key"]] = msg

    def running(self) -> dict[str, dict]:
        with self._lock:
            return dict(self._running)

    def forget(self, key) -> None:
        """A trial that ended without its ``done`` event (its worker died)."""
        with self._lock:
            self._running.pop(repr(key), None)

    def clear(self) -> None:
        with self._lock:
            self._running.clear()

    def close(self) -> None:
        self._client.unsubscribe_topic(self._topic)


def _redirect_output(log_file: str) -> None:
    """This process's stdout and stderr (the file descriptors: C++ writes too) appended
    to ``log_file``, once per process."""
    if _REDIRECTED:
        return
    sys.stdout.flush()
    sys.stderr.flush()
    fd = os.open(log_file, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    _REDIRECTED.append(log_file)


@dataclasses.dataclass(frozen=True)
class TrialCall:
    """``run_trial`` as the executor runs it (picklable when ``fn`` is): the trial's
    start, simulated time and end on ``channel``; the worker's output to ``log_file``
    (None: left alone, e.g. in the campaign's own process or on another machine)."""
    fn: typing.Callable[[typing.Any], dict]
    channel: typing.Any = None
    log_file: str | None = None

    def __call__(self, trial) -> dict:
        if self.log_file:
            _redirect_output(self.log_file)
        if self.channel is None:
            return self.fn(trial)
        key, label, channel = trial.key, trial.label, self.channel
        last = [0.0]

        def report(t: float, total: float) -> None:
            now = time.monotonic()
            if now - last[0] >= REPORT_PERIOD_S or t >= total:
                last[0] = now
                channel.report(key, label, t, total)
        channel.report(key, label, 0.0, 0.0)   # started (the file names it if it dies)
        _LOCAL.report = report
        try:
            return self.fn(trial)
        finally:
            _LOCAL.report = None
            channel.finish(key)
