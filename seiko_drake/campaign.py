"""The campaign runner shared by the robustness grid, the figure scripts and sweeps.

A campaign is a list of independent, picklable trials, each a simulation that returns
one row of ``OUT/trials.csv``. Every trial has

* ``key``: a stable, hashable key (its coordinates in the campaign: a cell and a trial
  index; :attr:`Campaign.row_key` reads the same key back from a CSV row);
* ``label``: how an error message names it;
* ``target()``: the ``{column: value}`` of its row that must be the same when a folder is
  resumed (the grid: the hand target; the figure scripts: the scenario's digest).

A trial may be a batch of several rows (the fault campaign's groups): its ``run_trial``
returns a list of rows and its ``size`` says how many (the bar counts rows).

:func:`run_campaign` resumes: ``trials.csv`` is append-only (one row per finished trial,
flushed at once, so a killed run keeps every finished trial), trials whose key is
already in it are skipped, and a row whose ``target()`` columns differ from the trial's
today (the code or the inputs changed since it ran) stops the run with a
:class:`~seiko_drake.errors.ConfigError` naming the trial. The trials run in this
process (``workers <= 1``), in a local pool of spawned processes (each building its own
Drake objects), on a Dask cluster (``cluster``, :mod:`seiko_drake.cluster`) or on any
other :class:`concurrent.futures.Executor` passed in (:func:`local_executor` and
:func:`map_unordered` are the plain pool and loop, for other callers). A trial whose
worker dies is retried once, then recorded with ``Campaign.error_row``
(:mod:`seiko_drake.campaign_loop`). A tqdm bar counts finished trials (with an ETA and
the simulated time of the running ones: a trial reports it with
:func:`seiko_drake.trial_progress.sim_progress`), and ``Campaign.summarize(out)``
writes the summaries at the end.
"""
from __future__ import annotations

import concurrent.futures
import contextlib
import csv
import dataclasses
import functools
import multiprocessing
import sys
import typing
from pathlib import Path

import numpy as np

from seiko_drake.cluster import ClusterSpec, InlineExecutor, open_backend, parse_cluster
from seiko_drake.errors import ConfigError

__all__ = ["Campaign", "CampaignResult", "InlineExecutor", "local_executor",
           "map_unordered", "run_campaign", "read_trials_csv", "check_resumed_rows",
           "trial_rng", "git_commit", "replace_fields"]


@dataclasses.dataclass(frozen=True)
class Campaign:
    """What :func:`run_campaign` runs (see the module docstring for the trials)."""
    name: str                                   # the progress bar's label
    trials: typing.Sequence[typing.Any]         # in run order (``limit`` takes a prefix)
    # picklable: trial -> its CSV row (a batch's: its rows)
    run_trial: typing.Callable[[typing.Any], dict | list[dict]]
    columns: typing.Sequence[str]               # trials.csv header; columns[0] non-empty
    row_key: typing.Callable[[dict], typing.Hashable]   # a CSV row -> its trial's key
    summarize: typing.Callable[[Path], typing.Any] | None = None  # out -> the summary
    foreign_rows: bool = True   # False: a row of a key not in ``trials`` is refused
    # (trial, message) -> the row of a trial whose worker died twice (None: that stops
    # the campaign, seiko_drake.campaign_loop)
    error_row: typing.Callable[[typing.Any, str], dict | list[dict]] | None = None


@dataclasses.dataclass(frozen=True)
class CampaignResult:
    total: int        # trials of the campaign
    skipped: int      # already in trials.csv
    ran: int          # run now
    remaining: int    # left for a later run (``limit``)
    summary: typing.Any = None

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@contextlib.contextmanager
def local_executor(workers: int) -> typing.Iterator[concurrent.futures.Executor]:
    """This process (``workers <= 1``) or ``workers`` spawned processes."""
    if workers <= 1:
        yield InlineExecutor()
        return
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        yield pool


_END = object()


def map_unordered(fn: typing.Callable, items: typing.Iterable,
                  executor: concurrent.futures.Executor, *, window: int = 1,
                  on_result: typing.Callable = lambda result: None) -> None:
    """Calls ``fn(item)`` for every item on ``executor``, at most ``window`` calls
    submitted and not yet handled; ``on_result(result)`` runs in this process as each
    call finishes (completion order). An exception cancels the calls not started and
    propagates."""
    it = iter(items)
    pending: set = set()
    try:
        for _ in range(max(1, window)):
            item = next(it, _END)
            if item is _END:
                break
            pending.add(executor.submit(fn, item))
        while pending:
            done, pending = concurrent.futures.wait(
                pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for fut in done:
                on_result(fut.result())
                item = next(it, _END)
                if item is not _END:
                    pending.add(executor.submit(fn, item))
    except BaseException:
        for fut in pending:
            fut.cancel()
        raise


def read_trials_csv(path: str | Path, key_column: str) -> list[dict]:
    """The rows of a trials.csv (none if it is missing), those with ``key_column`` set."""
    path = Path(path)
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return [r for r in csv.DictReader(f) if r.get(key_column)]


class _CsvAppender:
    def __init__(self, path: Path, columns: typing.Sequence[str]):
        new = not path.is_file() or path.stat().st_size == 0
        self._f = path.open("a", newline="")
        self._w = csv.DictWriter(self._f, fieldnames=list(columns), extrasaction="ignore")
        if new:
            self._w.writeheader()
            self._f.flush()

    def write(self, row: dict) -> None:
        self._w.writerow(row)
        self._f.flush()  # a killed run keeps every finished trial

    def close(self) -> None:
        self._f.close()


def _same_value(saved: str | None, value) -> bool:
    """A CSV cell against the value a trial gives it (floats within 1e-6)."""
    saved = "" if saved is None else str(saved).strip()
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        try:
            return abs(float(saved) - float(value)) <= 1e-6
        except ValueError:
            return False
    return saved == ("" if value is None else str(value))


def check_resumed_rows(rows: typing.Iterable[dict], campaign: Campaign, *,
                       where: str = "trials.csv") -> None:
    """Refuses rows that ran with other targets than their trial has now (and, unless
    ``campaign.foreign_rows``, rows of keys that are not the campaign's)."""
    by_key = {t.key: t for t in campaign.trials}
    for r in rows:
        key = campaign.row_key(r)
        trial = by_key.get(key)
        if trial is None:
            if not campaign.foreign_rows:
                raise ConfigError(f"{where}: a row of trial {key} is not one of the "
                                  f"trials of this {campaign.name}: use another --out")
            continue
        target = trial.target()
        diff = [c for c, v in target.items() if not _same_value(r.get(c), v)]
        if diff:
            was = ", ".join(f"{c} {r.get(c)}" for c in diff)
            now = ", ".join(f"{c} {target[c]}" for c in diff)
            raise ConfigError(
                f"{where}: trial {trial.label} ran with {was}, but this {campaign.name} "
                f"now gives it {now} (the code or its inputs changed since commit "
                f"{r.get('commit') or '?'}): resume with that code or use another --out")


def run_campaign(campaign: Campaign, out_dir: str | Path, *, workers: int = 1,
                 executor: concurrent.futures.Executor | None = None,
                 cluster: str | ClusterSpec | None = None,
                 limit: int | None = None, progress: bool = True,
                 max_pending: int | None = None) -> CampaignResult:
    """Runs the trials not yet in ``out_dir/trials.csv``, then ``campaign.summarize``.

    Where: ``cluster`` (``--cluster``: None, ``"local:N"`` or ``"tcp://HOST:PORT"``,
    :mod:`seiko_drake.cluster`; None: this process for ``workers <= 1``, else a local
    pool of ``workers`` processes) or ``executor`` (that one; the caller shuts it down).
    ``max_pending``: how many trials are submitted ahead (default: twice the workers).
    ``limit``: run at most this many of the remaining trials, in order (a long campaign
    in parts). A trial whose worker dies is retried once (:mod:`seiko_drake.campaign_loop`).
    """
    if limit is not None and limit < 0:
        raise ConfigError(f"limit must be >= 0, got {limit}")
    spec = cluster if isinstance(cluster, ClusterSpec) else parse_cluster(cluster, workers)
    trials = list(campaign.trials)
    if len({t.key for t in trials}) != len(trials):
        raise ValueError(f"{campaign.name}: the trials' keys are not unique")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "trials.csv"
    rows = read_trials_csv(path, campaign.columns[0])
    check_resumed_rows(rows, campaign, where=str(path))
    done = {campaign.row_key(r) for r in rows}
    todo = [t for t in trials if t.key not in done]
    skipped = len(trials) - len(todo)
    if limit is not None:
        todo = todo[:limit]
    if todo:
        _run_todo(campaign, todo, out, spec, executor, progress, max_pending,
                  total=skipped + sum(getattr(t, "size", 1) for t in todo),
                  skipped=skipped)
    summary = campaign.summarize(out) if campaign.summarize is not None else None
    return CampaignResult(len(trials), skipped, len(todo),
                          len(trials) - skipped - len(todo), summary)


def _run_todo(campaign: Campaign, todo: list, out: Path, spec: ClusterSpec, executor,
              progress: bool, max_pending: int | None, *, total: int, skipped: int) -> None:
    from seiko_drake.campaign_loop import run_on_backend
    with contextlib.ExitStack() as stack:
        backend = stack.enter_context(open_backend(spec, out, executor))
        bar = _progress_bar(stack, campaign.name, total, skipped, progress)
        appender = _CsvAppender(out / "trials.csv", campaign.columns)
        stack.callback(appender.close)

        def on_row(row: dict | list[dict]) -> None:
            rows = row if isinstance(row, list) else [row]   # a batch: several rows
            for r in rows:
                appender.write(r)
            if bar is not None:
                bar.update(len(rows))

        def notify(message: str) -> None:
            text = f"{campaign.name}: {message}"
            if bar is not None:
                bar.write(text, file=sys.stderr)
            else:
                print(text, file=sys.stderr)
        run_on_backend(backend, campaign.run_trial, todo, on_row=on_row,
                       error_row=campaign.error_row, bar=bar, notify=notify,
                       window=max_pending)


def _progress_bar(stack: contextlib.ExitStack, name: str, total: int, initial: int,
                  enabled: bool):
    """A tqdm bar by finished trial (ETA from the trials run now; the simulated time of
    the running ones as its postfix), closed by ``stack``; while it shows, log records
    (Drake's, Dask's) print above it instead of through it."""
    if not enabled:
        return None
    import logging
    from tqdm import tqdm
    from tqdm.contrib.logging import logging_redirect_tqdm
    bar = tqdm(total=total, initial=initial, unit="trial", desc=name, smoothing=0.0)
    stack.callback(bar.close)
    stack.enter_context(logging_redirect_tqdm(
        loggers=[logging.getLogger(n) for n in ("", "drake", "distributed")]))
    return bar


def trial_rng(seed: int, index: int) -> np.random.Generator:
    """The random generator of trial ``index`` of a campaign seeded with ``seed``: the
    same draws for that index whatever else the campaign holds or runs first."""
    return np.random.default_rng([int(seed), int(index)])


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The source's git commit (with ``+dirty`` if modified), "" outside a checkout."""
    import subprocess
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here,
                              capture_output=True, text=True, timeout=10, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=here, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return ""
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def replace_fields(obj, changes: typing.Mapping[str, typing.Any]
                   | typing.Iterable[tuple[str, typing.Any]]):
    """A copy of the dataclass ``obj`` with the dotted fields set, in order::

        replace_fields(scenario, {"pipeline.controller.Kd": 0.05})

    (``dataclasses.replace`` along the path: the other fields are shared, not copied;
    each replaced dataclass runs its ``__post_init__`` again). A ConfigError names a
    field that does not exist."""
    items = changes.items() if isinstance(changes, typing.Mapping) else changes
    for path, value in items:
        obj = _replace_path(obj, path.split("."), value, path)
    return obj


def _replace_path(obj, parts: list[str], value, path: str):
    name = parts[0]
    if not (dataclasses.is_dataclass(obj) and not isinstance(obj, type)
            and name in {f.name for f in dataclasses.fields(obj)}):
        raise ConfigError(f"{path}: {type(obj).__name__} has no field {name!r}")
    if len(parts) > 1:
        value = _replace_path(getattr(obj, name), parts[1:], value, path)
    return dataclasses.replace(obj, **{name: value})
