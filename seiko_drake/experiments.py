"""Paper-figure experiments: one scenario under several conditions, several trials each.

The scripts in ``examples/`` (one per figure of the paper) describe their conditions --
e.g. "with the Controller" / "without" (``--no-controller``), or one Kd each -- as typed
field assignments on a scenario file (``("pipeline.controller.enabled", False)``,
applied with :func:`seiko_drake.campaign.replace_fields`), and :func:`run_trials` runs
every (condition, trial) pair with the campaign runner (:mod:`seiko_drake.campaign`), in
parallel processes, each into its own record folder::

    OUT/<condition>/trial_<i>/{metrics.json, logs.npz, config.yaml, *.png[, replay.html]}

Trials differ by the sensors' noise seed (``station.sensors.seed = i``): the same
scenario, another realisation of the F/T, encoder and torque noise. Only trial 0 of each
condition writes a Meshcat replay (they are ~10 MB each). Each finished run appends a
row to ``OUT/trials.csv``, so an interrupted script resumes; a run recorded there with
another scenario (its digest) or ``--duration`` than the script would run now is refused.
:func:`load_trials` reads the results back for the figure.
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import hashlib
import json
import time
import typing
from pathlib import Path

import numpy as np

from seiko_drake.campaign import Campaign, git_commit, replace_fields, run_campaign

__all__ = ["Condition", "TrialRun", "TrialResult", "TRIAL_COLUMNS", "run_trials",
           "load_trials", "by_condition", "summarize", "write_summary", "band",
           "SENSOR_NOISE", "example_parser", "conditions_with_noise", "plot_trials",
           "plot_wrench_tracking", "plot_normal_force_rows", "print_summary", "pyplot",
           "condition_axes", "save_figure",
           "figure_main"]

#: An assignment of a scenario field: its dotted name and its value.
Override = tuple[str, typing.Any]


@dataclasses.dataclass(frozen=True)
class Condition:
    """One arm of a comparison: a name (its folder), a label (for the figure) and the
    scenario fields it sets, in order (``(("pipeline.controller.Kd", 0.05),)``)."""
    name: str
    label: str
    overrides: tuple[Override, ...] = ()


@dataclasses.dataclass(frozen=True)
class TrialRun:
    """One run of a condition: a campaign trial keyed by (condition, trial index)."""
    scenario: str
    condition: Condition
    trial: int
    out: str
    duration_s: float | None = None
    replay: bool = True       # trial 0 writes a Meshcat replay.html

    @property
    def record_dir(self) -> Path:
        return Path(self.out) / self.condition.name / f"trial_{self.trial}"

    @property
    def key(self) -> tuple[str, int]:
        return (self.condition.name, self.trial)

    @property
    def label(self) -> str:
        return f"{self.trial} of {self.condition.name}"

    def build_scenario(self):
        """The scenario file with the condition's fields and the trial's noise seed."""
        from seiko_drake.scenario import load_scenario
        scenario = replace_fields(load_scenario(self.scenario),
                                  [*self.condition.overrides,
                                   ("station.sensors.seed", int(self.trial))])
        scenario.validate()
        return scenario

    def target(self) -> dict:
        """What a resumed run must have run with: the scenario (digest) and duration."""
        from pydrake.common.yaml import yaml_dump_typed
        text = yaml_dump_typed(self.build_scenario())
        return {"duration_s": self.duration_s,
                "scenario_sha256": hashlib.sha256(text.encode()).hexdigest()[:16]}


@dataclasses.dataclass
class TrialResult:
    condition: Condition
    trial: int
    metrics: dict
    logs: dict
    record_dir: Path
    scenario: object          # the run's seiko_drake.scenario.Scenario (its config.yaml)


TRIAL_COLUMNS = ("condition", "trial", "duration_s", "scenario_sha256", "fell",
                 "sim_time_s", "wall_time_s", "record_dir", "commit", "error")


def _run_one(job: TrialRun) -> dict:
    """One run into its record folder (its metrics.json is the result); its CSV row."""
    from seiko_drake.run import run_scenario
    from seiko_drake.trial_progress import sim_progress
    wall0 = time.perf_counter()
    m = run_scenario(job.build_scenario(), record_dir=job.record_dir, progress=False,
                     duration_s=job.duration_s, replay=job.replay and job.trial == 0,
                     sim_progress=sim_progress())
    return {"condition": job.condition.name, "trial": job.trial,
            **{k: "" if v is None else v for k, v in job.target().items()},
            "fell": int(bool(m.get("fell"))), "sim_time_s": m.get("sim_time_s", ""),
            "wall_time_s": round(time.perf_counter() - wall0, 3),
            "record_dir": str(job.record_dir), "commit": git_commit(),
            "error": m.get("error") or ""}


def _row_key(row: dict) -> tuple[str, int]:
    return (row["condition"], int(row["trial"]))


def _error_row(job: TrialRun, message: str) -> dict:
    """The row of a run whose worker died twice (no record folder)."""
    return {"condition": job.condition.name, "trial": job.trial,
            **{k: "" if v is None else v for k, v in job.target().items()},
            "fell": "", "sim_time_s": "", "wall_time_s": "", "record_dir": "",
            "commit": git_commit(), "error": message}


def run_trials(scenario: str | Path, conditions: typing.Sequence[Condition], trials: int,
               out: str | Path, *, workers: int = 2, duration_s: float | None = None,
               progress: bool = True,
               summaries: typing.Callable[[list[TrialRun]], typing.Any] | None = None,
               executor: concurrent.futures.Executor | None = None,
               cluster: str | None = None, replay: bool = True) -> list[TrialRun]:
    """Runs every (condition, trial) not already in ``out/trials.csv``, then
    ``summaries(jobs)`` (the summaries and the figure), and returns all the jobs
    (trial-index-major). ``executor``, ``cluster``: see
    :func:`seiko_drake.campaign.run_campaign`. ``replay``: trial 0 of each condition
    writes a Meshcat replay."""
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    names = [c.name for c in conditions]
    if len(set(names)) != len(names):
        raise ValueError(f"condition names must be unique, got {names}")
    jobs = [TrialRun(str(scenario), c, i, str(out), duration_s, replay)
            for i in range(trials) for c in conditions]
    campaign = Campaign("trials", jobs, _run_one, TRIAL_COLUMNS, _row_key,
                        summarize=None if summaries is None else lambda _: summaries(jobs),
                        error_row=_error_row)
    run_campaign(campaign, out, workers=workers, executor=executor, progress=progress,
                 cluster=cluster)
    return jobs


def load_trials(jobs: typing.Iterable[TrialRun]) -> list[TrialResult]:
    """The results of the jobs that wrote their record folder (a trial whose worker
    died twice has only its error row in trials.csv: left out, with a note)."""
    import sys
    from seiko_drake.scenario import load_scenario
    out = []
    for j in jobs:
        d = j.record_dir
        if not (d / "metrics.json").is_file():
            print(f"note: trial {j.label} has no {d / 'metrics.json'} (its error is in "
                  "trials.csv): left out", file=sys.stderr)
            continue
        metrics = json.loads((d / "metrics.json").read_text())
        with np.load(d / "logs.npz") as f:
            logs = {k: f[k] for k in f.files}
        out.append(TrialResult(j.condition, j.trial, metrics, logs, d,
                               load_scenario(d / "config.yaml")))
    return out


def by_condition(results: typing.Iterable[TrialResult]) -> dict[str, list[TrialResult]]:
    groups: dict[str, list[TrialResult]] = {}
    for r in results:
        groups.setdefault(r.condition.name, []).append(r)
    return groups


def summarize(results: typing.Iterable[TrialResult], keys: typing.Sequence[str]) -> dict:
    """{condition: {key: {"per_trial": [...], "mean", "min", "max"}}} for numeric metrics
    (a dotted key reads into nested dicts: ``"max_vertical_force_rate_n_per_s.left_foot"``);
    also ``fell`` (how many trials fell) and ``trials``."""
    table = {}
    for name, rs in by_condition(results).items():
        row: dict = {"trials": len(rs),
                     "fell": sum(bool(r.metrics.get("fell")) for r in rs)}
        for key in keys:
            vals = []
            for r in rs:
                v: typing.Any = r.metrics
                for part in key.split("."):
                    v = v.get(part) if isinstance(v, dict) else None
                vals.append(None if v is None else float(v))
            finite = [v for v in vals if v is not None]
            row[key] = {"per_trial": vals,
                        "mean": float(np.mean(finite)) if finite else None,
                        "min": float(np.min(finite)) if finite else None,
                        "max": float(np.max(finite)) if finite else None}
        table[name] = row
    return table


def write_summary(out: str | Path, summary: dict, command: str) -> Path:
    path = Path(out) / "summary.json"
    path.write_text(json.dumps({"command": command, "summary": summary}, indent=2) + "\n")
    return path


def band(traces: typing.Sequence[np.ndarray], lo: float = 20.0, hi: float = 80.0):
    """Median and the [lo, hi] percentile band over equal-length traces (rows)."""
    a = np.vstack(traces)
    return np.median(a, axis=0), np.percentile(a, lo, axis=0), np.percentile(a, hi, axis=0)


#: Sensor noise of the example trials (an assumption, not from the paper: the order of
#: magnitude of a 6-axis F/T sensor's and a joint torque sensor's noise, and of an
#: encoder's resolution). The trials of a condition differ by its seed only.
SENSOR_NOISE: tuple[Override, ...] = (
    ("station.sensors.ft_force.std", 0.5), ("station.sensors.ft_torque.std", 0.05),
    ("station.sensors.joint_torque.std", 0.2),
    ("station.sensors.joint_position.std", 1.0e-5),
    ("station.sensors.joint_velocity.std", 1.0e-3), ("station.sensors.gyro.std", 1.0e-3))


def example_parser(description: str, *, trials: int, out: str):
    """The command line shared by the figure scripts of ``examples/``."""
    import argparse
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--trials", type=int, default=trials, help=f"per condition (default {trials})")
    p.add_argument("--workers", type=int, default=2, help="parallel processes (default 2)")
    p.add_argument("--cluster", metavar="local:N|tcp://HOST:PORT",
                   help="run on Dask (docs/cluster.md) instead of the local process pool")
    p.add_argument("--out", default=out, help=f"output folder (default {out})")
    p.add_argument("--duration", type=float, default=None,
                   help="override the scenario's duration (s), e.g. for a smoke test")
    p.add_argument("--no-noise", action="store_true",
                   help="noise-free sensors (then every trial is the same run)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def conditions_with_noise(conditions: typing.Sequence[Condition], noise: bool) -> list[Condition]:
    if not noise:
        return list(conditions)
    return [dataclasses.replace(c, overrides=SENSOR_NOISE + tuple(c.overrides))
            for c in conditions]


def plot_trials(ax, results: typing.Sequence[TrialResult], signal: typing.Callable,
                *, label: str, color=None, desired: typing.Callable | None = None,
                desired_label: str = "desired") -> None:
    """One line per trial of ``signal(logs)`` against time (trial 0 labelled, with the
    number of trials when there are several), and the desired ``desired(logs)`` of trial
    0 (the same in every trial) in black."""
    legend = f"{label} ({len(results)} trials)" if len(results) > 1 else label
    for i, r in enumerate(results):
        t = r.logs["time"]
        ax.plot(t, signal(r.logs), color=color, lw=0.9, alpha=0.75,
                label=legend if i == 0 else None)
    if desired is not None and results:
        ax.plot(results[0].logs["time"], desired(results[0].logs), "k", lw=1.2,
                label=desired_label)


def plot_wrench_tracking(ax, results: typing.Sequence[TrialResult], index: int, *,
                         color=None) -> None:
    """Component ``index`` of the stacked 18-vector wrench: measured (``lambda_read``)
    per trial and ``lambda_d``."""
    plot_trials(ax, results, lambda L: L["lambda_read"][:, index], label="measured",
                color=color, desired=lambda L: L["lambda_d"][:, index],
                desired_label="lambda_d")


def plot_normal_force_rows(axes, col: int, results: typing.Sequence[TrialResult],
                           normals: dict) -> None:
    """The first rows of column ``col``: per ``label -> index`` of ``normals`` (rows of
    the stacked wrench), the measured and desired normal force; the condition's title
    and the legend on the first row."""
    for row, (label, j) in enumerate(normals.items()):
        ax = axes[row, col]
        plot_wrench_tracking(ax, results, j, color="tab:orange")
        ax.set_ylabel(f"{label} f_n [N]")
        if row == 0:
            ax.set_title(results[0].condition.label)
            ax.legend(loc="best", fontsize=7)


def print_summary(summary: dict, keys: typing.Sequence[str]) -> None:
    for name, row in summary.items():
        print(f"{name}: {row['trials']} trials, {row['fell']} fell")
        for key in keys:
            s = row[key]
            vals = ", ".join("-" if v is None else f"{v:.3g}" for v in s["per_trial"])
            mean = "-" if s["mean"] is None else f"{s['mean']:.3g}"
            print(f"  {key}: mean {mean}  [{vals}]")


def pyplot():
    """matplotlib.pyplot on the file-only Agg backend (the scripts run headless)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def condition_axes(results: typing.Sequence[TrialResult], *, rows: int, height: float):
    """``(groups, fig, axes)``: the results by condition (:func:`by_condition`) and a
    figure with one column of ``rows`` axes per condition (shared time axis, rows
    sharing their y axis), 6 inches wide per column and ``height`` high."""
    groups = by_condition(results)
    fig, axes = pyplot().subplots(rows, len(groups), figsize=(6 * len(groups), height),
                                  sharex=True, sharey="row", squeeze=False)
    return groups, fig, axes


def save_figure(fig, path: Path, title: str) -> None:
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    pyplot().close(fig)


def figure_main(argv, *, description: str, name: str, scenario: str | Path,
                conditions: typing.Sequence[Condition], keys: typing.Sequence[str],
                figure: typing.Callable[[list, Path], None], trials: int) -> int:
    """The whole ``main()`` of a figure script: parse the command line
    (:func:`example_parser`), run the trials and, at the end, write ``OUT/summary.json``
    and ``OUT/<name>.png`` (``figure(results, path)``) and print the summary."""
    import sys
    from seiko_drake.cluster import check_cluster
    args = example_parser(description, trials=trials, out=f"out/{name}").parse_args(argv)
    check_cluster(args.cluster, args.workers)
    command = ["python"] + (sys.argv if argv is None else [f"examples/{name}.py", *argv])
    png = Path(args.out) / f"{name}.png"

    def write_outputs(jobs: list[TrialRun]) -> None:
        results = load_trials(jobs)
        summary = summarize(results, keys)
        write_summary(args.out, summary, " ".join(command))
        figure(results, png)
        print_summary(summary, keys)
        print(f"wrote {png} and {Path(args.out) / 'summary.json'}")
    run_trials(scenario, conditions_with_noise(conditions, not args.no_noise), args.trials,
               args.out, workers=args.workers, duration_s=args.duration,
               progress=not args.quiet, summaries=write_outputs, cluster=args.cluster)
    return 0
