"""Robustness grid (paper Fig. 7): ``seiko-drake grid CONFIG.yaml``.

A typed grid config (:class:`GridConfig`, loaded with Drake's ``yaml_load_typed``; an
unknown key or a bad value stops with a :class:`~seiko_drake.errors.ConfigError` naming
the field) gives the base scenario, the trial protocol and the grid axes:

* protocol: double support (the base scenario's ``initial_contacts``); the **left hand**
  is driven by a ``!Velocity`` at ``v`` toward a distant target (direction drawn per
  trial from ``seed``; distance ``reach: edge``: at the edge of feasibility, where the
  Retargeting alone stops the hand, :func:`edge_reach`, or ``reach: uniform``: drawn in
  ``distance_m``), held ``hold_s``, then driven back at ``v`` for the same time, i.e. to
  its initial position; the scenario lasts ``start_s + 2 d/v + hold_s + settle_s`` (no
  longer: the motion and a short settle);
* axes: hand speed ``velocities_cm_s`` x unmodelled left-hand mass ``masses_kg`` (a
  station ``HandLoad`` on ``left_hand``, attached at ``load_time_s``) x ``variants``:
  ``open_loop`` (``pipeline.controller.enabled: false``, Retargeting only),
  ``no_torque_limits`` (``pipeline.controller.torque_limits: false``: no (11i), no law
  (12)) and ``full``; ``trials_per_cell`` trials per cell.

Trial ``i`` uses the same target in every cell (common random numbers: the cells differ
only by speed, mass and variant). A trial **succeeds** when the robot did not fall (the
run's ``fell`` metric: base height more than ``FallCriteria.base_drop_m`` = 0.25 m below
its initial height, or base tilt above ``FallCriteria.base_tilt_deg`` = 45 deg) and the
sequence completed (the simulation reached the scenario's end without an error).

The runner (:func:`run_grid`) is :func:`seiko_drake.campaign.run_campaign` on the
grid's trials: they run in a process pool (``--workers N``; each worker builds its own
Diagrams) or on any other ``concurrent.futures`` executor, one row per finished trial is
appended to ``OUT/trials.csv`` (an interrupted run resumes: trials already in the file
are skipped, keyed by variant / velocity / mass / trial index; the grid reads the trial
targets back from ``OUT/targets.csv`` rather than probing again, and refuses to go on if
the trials already run used other targets) and at the end it writes
``OUT/success.csv``, ``OUT/success.md`` and ``OUT/heatmap.png``.

The modules: :mod:`~seiko_drake.grid_config` (the typed config),
:mod:`~seiko_drake.grid_targets` (seeded targets, the edge probe, targets.csv),
:mod:`~seiko_drake.grid_trials` (the trials, their scenarios and rows),
:mod:`~seiko_drake.grid_summary` (success tables, paired comparison, heat map).
"""
import concurrent.futures
import functools
import typing
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed

from seiko_drake.campaign import Campaign, run_campaign
from seiko_drake.errors import ConfigError
from seiko_drake.grid_config import (
    REACH_MODES, VARIANTS, GridConfig, QuickGrid, TrialProtocol, load_grid_config,
)
from seiko_drake.grid_summary import (
    grid_title, mcnemar_exact_p, overall, paired_comparison, success_markdown, summarize,
    write_heatmap, write_summaries,
)
from seiko_drake.grid_targets import (
    TARGET_COLUMNS, EdgeReach, edge_reach, protocol_edge_reach, read_targets_csv,
    seeded_target, trial_target, write_targets_csv,
)
from seiko_drake.grid_trials import (
    TRIAL_COLUMNS, VARIANT_CONTROLLER, Trial, done_keys, enumerate_trials,
    read_trials_csv, row_key, run_trial, trial_key, trial_row, trial_scenario,
)

__all__ = ["VARIANTS", "REACH_MODES", "TrialProtocol", "QuickGrid", "GridConfig",
           "load_grid_config", "EdgeReach", "edge_reach", "protocol_edge_reach",
           "trial_target", "seeded_target", "TARGET_COLUMNS", "write_targets_csv",
           "read_targets_csv", "VARIANT_CONTROLLER", "TRIAL_COLUMNS", "Trial",
           "trial_key", "row_key", "enumerate_trials", "trial_scenario", "run_trial",
           "trial_row", "read_trials_csv", "done_keys", "summarize", "mcnemar_exact_p",
           "paired_comparison", "overall", "write_summaries", "success_markdown",
           "write_heatmap", "grid_title", "grid_campaign", "run_grid"]


def _check_same_grid(out: Path, cfg: GridConfig) -> None:
    """Resuming into a folder written by another grid would mix two experiments."""
    dumped = yaml_dump_typed(cfg)
    saved = out / "grid_config.yaml"
    if saved.is_file() and read_trials_csv(out / "trials.csv"):
        if saved.read_text() != dumped:
            raise ConfigError(f"{out} holds trials of another grid config "
                              f"({saved} differs): use another --out folder")
    saved.write_text(dumped)


def run_grid(cfg: GridConfig, base_scenario: str | Path, out_dir: str | Path, *,
             workers: int = 1, trial_fn: typing.Callable[[Trial], dict] = run_trial,
             progress: bool = True, limit: int | None = None,
             executor: concurrent.futures.Executor | None = None,
             cluster: str | None = None) -> dict:
    """Runs the trials not yet in ``out_dir/trials.csv`` and writes the summaries.

    ``workers <= 1`` runs them one after the other in this process; otherwise in a
    ``ProcessPoolExecutor`` (spawned workers; ``trial_fn`` must be picklable), or on
    ``executor`` if given, or on a Dask ``cluster`` (``"local:N"``, ``"tcp://HOST:PORT"``,
    :mod:`seiko_drake.cluster`).
    ``limit``: run at most this many of the remaining trials (in order: trial index
    first, so ``limit`` = the number of cells adds one trial to every cell), to run a
    long grid in parts. Returns ``{"total", "skipped", "ran", "remaining", "summary"}``.
    """
    if limit is not None and limit < 0:
        raise ConfigError(f"limit must be >= 0, got {limit}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _check_same_grid(out, cfg)
    # Resuming (trials already in the folder, its config checked equal above): the
    # targets those trials used, from targets.csv, without probing again (~3.5 s per
    # trial index with reach: edge). Else computed (probed) and written.
    targets = read_targets_csv(out / "targets.csv", cfg) if read_trials_csv(
        out / "trials.csv") else None
    if targets is None:
        targets = write_targets_csv(out / "targets.csv", cfg, base_scenario)
    campaign = grid_campaign(cfg, enumerate_trials(cfg, base_scenario, targets), trial_fn)
    return run_campaign(campaign, out, workers=workers, executor=executor, limit=limit,
                        progress=progress, cluster=cluster).as_dict()


def grid_campaign(cfg: GridConfig, trials: typing.Sequence[Trial],
                  trial_fn: typing.Callable[[Trial], dict] = run_trial) -> Campaign:
    """The grid's trials as a campaign: rows of other trials are refused (the folder's
    config is this one, see ``run_grid``), the summaries are :func:`write_summaries`,
    a trial whose worker died twice is a failed trial with that error."""
    return Campaign("grid", trials, trial_fn, TRIAL_COLUMNS, row_key,
                    summarize=functools.partial(write_summaries, cfg=cfg),
                    foreign_rows=False, error_row=_error_row)


def _error_row(trial: Trial, message: str) -> dict:
    return trial_row(trial, {"fell": False, "error": message, "sim_time_s": 0.0},
                     wall_time_s=0.0)
