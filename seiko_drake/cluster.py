"""Where a campaign's trials run: ``--cluster`` (docs/cluster.md).

* no ``--cluster``: this process (``--workers 1``) or a local process pool of
  ``--workers N`` spawned processes;
* ``--cluster local:N``: a Dask ``LocalCluster`` of N single-threaded worker processes
  on this machine (loopback only, no dashboard);
* ``--cluster tcp://HOST:PORT``: the workers of an existing Dask scheduler (on any
  machines; each worker needs seiko-drake installed, docs/cluster.md).

Dask is an optional extra (``pip install -e ".[cluster]"``); without it, a Dask
``--cluster`` stops with a :class:`~seiko_drake.errors.ConfigError` saying so.

A :class:`Backend` is what :mod:`seiko_drake.campaign_loop` runs the trials on: an
executor, the channel the trials report their simulated time on
(:mod:`seiko_drake.trial_progress`), the log file of its workers' output, and how a
worker that died under a trial shows (:meth:`Backend.is_worker_death`).
"""
from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import logging
import multiprocessing
import re
import typing
import uuid
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from seiko_drake.errors import ConfigError
from seiko_drake.trial_progress import DaskChannel, DaskMonitor, FileChannel

__all__ = ["ClusterSpec", "parse_cluster", "check_cluster", "require_dask", "Backend",
           "open_backend", "InlineExecutor", "DASK_CONFIG", "DASK_VERSION",
           "CONNECT_TIMEOUT_S"]

#: The pinned Dask release of the ``cluster`` extra (pyproject.toml).
DASK_VERSION = "2026.8.0"
#: The scheduler settings of a ``local:N`` cluster (docs/decisions.md#campaign-worker-deaths):
#: a task whose worker dies is retried once (the second death fails it: an error row);
#: a worker is given no more tasks than its threads (the campaign submits one trial
#: per worker thread, see _DaskBackend.window).
DASK_CONFIG = {"distributed.scheduler.allowed-failures": 1,
               "distributed.scheduler.worker-saturation": 1.0}


@dataclasses.dataclass(frozen=True)
class ClusterSpec:
    kind: str            # "pool" (this process when workers <= 1), "local" or "scheduler"
    workers: int = 1     # pool / local: worker processes
    address: str = ""    # scheduler: tcp://HOST:PORT

    @property
    def text(self) -> str:
        """As ``--cluster`` gives it."""
        return f"local:{self.workers}" if self.kind == "local" else self.address

    def __str__(self) -> str:
        if self.kind == "pool":
            return f"local process pool of {self.workers}" if self.workers > 1 else \
                "this process"
        return f"Dask LocalCluster of {self.workers}" if self.kind == "local" else \
            f"Dask scheduler {self.address}"


#: How long to wait for a ``tcp://`` scheduler to answer.
CONNECT_TIMEOUT_S = 15.0

_TCP = re.compile(r"^tcp://[^\s:/]+:\d{1,5}$")


def parse_cluster(text: str | None, workers: int = 1) -> ClusterSpec:
    """``--cluster`` (None: the local pool of ``workers``)."""
    if workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {workers}")
    if text is None or text == "":
        return ClusterSpec("pool", workers)
    if text.startswith("local:"):
        n = text[len("local:"):]
        if not n.isdigit() or int(n) < 1:
            raise ConfigError(f"--cluster {text!r}: expected local:N with N >= 1 workers")
        return ClusterSpec("local", int(n))
    if _TCP.match(text):
        return ClusterSpec("scheduler", 0, text)
    raise ConfigError(f"--cluster {text!r}: expected local:N (a Dask LocalCluster of N "
                      "workers) or tcp://HOST:PORT (an existing Dask scheduler)")


def check_cluster(text: str | None, workers: int = 1) -> ClusterSpec:
    """:func:`parse_cluster`, and Dask importable if it names a Dask cluster: the
    commands call it first, before any probe or trial."""
    spec = parse_cluster(text, workers)
    if spec.kind != "pool":
        require_dask(f"--cluster {spec.text}")
    return spec


def require_dask(what: str):
    """The ``distributed`` module, or a ConfigError naming the extra to install."""
    try:
        import distributed
    except ImportError as e:
        raise ConfigError(
            f"{what} needs Dask, an optional extra: pip install -e \".[cluster]\" "
            f"(dask and distributed {DASK_VERSION}); or leave --cluster out to use the "
            f"local process pool ({e})") from e
    return distributed


class InlineExecutor(concurrent.futures.Executor):
    """An Executor that runs each call in this process when it is submitted."""

    def submit(self, fn, /, *args, **kwargs):
        fut: concurrent.futures.Future = concurrent.futures.Future()
        fut.set_running_or_notify_cancel()
        try:
            fut.set_result(fn(*args, **kwargs))
        except Exception as e:  # (KeyboardInterrupt and the like propagate at once)
            fut.set_exception(e)
        return fut


class _InProcessChannel:
    """The reports of the trial running in this process (an inline campaign)."""

    def __init__(self):
        self._running: dict[str, dict] = {}
        self.on_report: typing.Callable[[], None] = lambda: None

    def report(self, key, label, t, total):
        self._running[repr(key)] = {"label": label, "t": t, "total": total}
        self.on_report()

    def finish(self, key):
        self._running.pop(repr(key), None)

    def running(self) -> dict[str, dict]:
        return dict(self._running)

    def clear(self) -> None:
        self._running.clear()


def _spawn_pool(workers: int) -> concurrent.futures.ProcessPoolExecutor:
    return concurrent.futures.ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


class Backend:
    """An executor and what the campaign loop needs to know about it."""
    breaks_all = False   # a worker death fails every pending call (a process pool)

    def __init__(self, executor: concurrent.futures.Executor, *, channel=None,
                 monitor=None, log_file: str | None = None, window: int = 1,
                 name: str = "executor"):
        self.executor, self.channel, self.log_file = executor, channel, log_file
        self.monitor = monitor if monitor is not None else channel
        self._window, self.name = window, name

    def window(self) -> int:
        """How many trials to keep submitted and not finished."""
        return self._window

    #: Seconds with no worker and trials waiting before the campaign stops.
    no_worker_timeout_s = 120.0

    def workers(self) -> int | None:
        """How many workers there are now (None: not known, e.g. a given executor)."""
        return None

    def is_worker_death(self, exc: BaseException) -> bool:
        return False

    def running(self) -> dict[str, dict]:
        return self.monitor.running() if self.monitor is not None else {}

    def forget(self, key) -> None:
        """A trial's future is done: it is not running any more, whatever it reported."""
        if self.monitor is not None and hasattr(self.monitor, "forget"):
            self.monitor.forget(key)

    def recover(self) -> None:
        """After a death that broke the executor (``breaks_all``): a new one."""

    def run_alone(self, call, trial) -> dict:
        """``call(trial)`` in a worker of its own (raises if that one dies too)."""
        raise NotImplementedError

    def close(self) -> None:
        pass


class _PoolBackend(Backend):
    breaks_all = True

    def __init__(self, workers: int, out: Path):
        channel = FileChannel(out / ".running")
        channel.clear()
        super().__init__(_spawn_pool(workers), channel=channel,
                         log_file=str(out / "workers.log"), window=2 * workers,
                         name=f"local process pool of {workers}")
        self._workers = workers

    def is_worker_death(self, exc: BaseException) -> bool:
        return isinstance(exc, BrokenProcessPool)

    def recover(self) -> None:
        self.executor.shutdown(wait=True, cancel_futures=True)
        self.channel.clear()
        self.executor = _spawn_pool(self._workers)

    def run_alone(self, call, trial) -> dict:
        with _spawn_pool(1) as pool:
            try:
                return pool.submit(call, trial).result()
            finally:
                self.channel.clear()

    def close(self) -> None:
        self.executor.shutdown(wait=True, cancel_futures=True)
        self.channel.clear()
        with contextlib.suppress(OSError):
            Path(self.channel.folder).rmdir()


class _DaskBackend(Backend):
    def __init__(self, client, cluster, out: Path):
        topic = f"seiko-drake-progress-{uuid.uuid4().hex[:8]}"
        local = cluster is not None
        super().__init__(client.get_executor(), channel=DaskChannel(topic),
                         monitor=DaskMonitor(client, topic),
                         log_file=str((out / "workers.log").resolve()) if local else None,
                         name=f"Dask {'LocalCluster' if local else 'scheduler'} "
                         f"{client.scheduler.address}")
        self.client, self.cluster = client, cluster
        if not local:   # workers of a scheduler may take a while to join
            self.no_worker_timeout_s = 600.0
        from distributed import KilledWorker
        self._killed = KilledWorker
        # The scheduler's and nannies' INFO lines (a worker registered, restarted) in
        # this process: not on the terminal; warnings still print (above the bar).
        self._log = logging.getLogger("distributed")
        self._log_level = self._log.level
        self._log.setLevel(logging.WARNING)

    def workers(self) -> int | None:
        return len(self.client.scheduler_info().get("workers", {}))

    def window(self) -> int:
        """One trial per worker thread: the scheduler assigns a submitted trial to a
        worker at once (independent tasks are not queued), and a worker's death counts
        against every trial assigned to it, so none waits behind a running one."""
        workers = self.client.scheduler_info().get("workers", {})
        return max(1, sum(w.get("nthreads", 1) for w in workers.values()))

    def is_worker_death(self, exc: BaseException) -> bool:
        return isinstance(exc, self._killed)

    def close(self) -> None:
        # Closing: a loaded machine's nannies warn that they had to kill their workers.
        self._log.setLevel(logging.ERROR)
        self.monitor.close()
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self._log.setLevel(self._log_level)


def _worker_check() -> str:
    """Run on each worker of a scheduler: its seiko-drake and drake versions."""
    from importlib.metadata import version
    import seiko_drake
    return f"seiko-drake {seiko_drake.__version__}, drake {version('drake')}"


def _connect(spec: ClusterSpec):
    require_dask(f"--cluster {spec.text}")
    import dask
    from distributed import Client, LocalCluster
    if spec.kind == "local":
        with dask.config.set(DASK_CONFIG):
            cluster = LocalCluster(n_workers=spec.workers, threads_per_worker=1,
                                   processes=True, host="127.0.0.1",
                                   dashboard_address=None, silence_logs=logging.WARNING)
        return Client(cluster), cluster
    try:
        client = Client(spec.address, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError) as e:
        raise ConfigError(f"--cluster {spec.address}: no Dask scheduler answers there "
                          f"({type(e).__name__}: {e})") from e
    try:
        client.run(_worker_check)
    except Exception as e:  # a worker that cannot import seiko_drake, or another Dask
        client.close()
        raise ConfigError(f"--cluster {spec.address}: a worker cannot run seiko-drake "
                          f"trials ({type(e).__name__}: {e}); each worker needs the same "
                          "seiko-drake installed, docs/cluster.md") from e
    return client, None


@contextlib.contextmanager
def open_backend(spec: ClusterSpec, out: str | Path,
                 executor: concurrent.futures.Executor | None = None
                 ) -> typing.Iterator[Backend]:
    """The :class:`Backend` of ``spec`` (``executor``: that one instead, e.g. a test's
    thread pool; the caller shuts it down), closed on exit."""
    out = Path(out)
    if executor is not None:
        backend: Backend = Backend(executor, window=2 * max(1, spec.workers))
    elif spec.kind == "pool" and spec.workers <= 1:
        backend = Backend(InlineExecutor(), channel=_InProcessChannel(), name=str(spec))
    elif spec.kind == "pool":
        backend = _PoolBackend(spec.workers, out)
    else:
        client, cluster = _connect(spec)
        backend = _DaskBackend(client, cluster, out)
    try:
        yield backend
    finally:
        backend.close()
