"""Paper-figure experiments: one scenario under several conditions, several trials each.

The scripts in ``examples/`` (one per figure of the paper) describe their conditions --
e.g. "with the Controller" / "without" (``--no-controller``), or one Kd each -- as inline
YAML overrides of a scenario file, and :func:`run_trials` runs every (condition, trial)
pair, in parallel processes, each into its own record folder::

    OUT/<condition>/trial_<i>/{metrics.json, logs.npz, config.yaml, *.png[, replay.html]}

Trials differ by the sensors' noise seed (``station.sensors.seed = i``): the same
scenario, another realisation of the F/T, encoder and torque noise. Only trial 0 of each
condition writes a Meshcat replay (they are ~10 MB each). A finished run (its
``metrics.json`` exists) is not run again, so an interrupted script resumes.
:func:`load_trials` reads the results back for the figure.
"""
from __future__ import annotations

import dataclasses
import json
import typing
from pathlib import Path

import numpy as np

from seiko_drake.parallel import map_unordered


@dataclasses.dataclass(frozen=True)
class Condition:
    """One arm of a comparison: a name (its folder), a label (for the figure) and the
    YAML overrides applied to the scenario, in order."""
    name: str
    label: str
    overrides: tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True)
class TrialRun:
    scenario: str
    condition: Condition
    trial: int
    out: str
    duration_s: float | None = None

    @property
    def record_dir(self) -> Path:
        return Path(self.out) / self.condition.name / f"trial_{self.trial}"


@dataclasses.dataclass
class TrialResult:
    condition: Condition
    trial: int
    metrics: dict
    logs: dict
    record_dir: Path
    scenario: object          # the run's seiko_drake.scenario.Scenario (its config.yaml)


def seed_override(trial: int) -> str:
    return f"station: {{sensors: {{seed: {int(trial)}}}}}"


def _run_one(job: TrialRun) -> None:
    """One run into its record folder (its metrics.json is the result)."""
    from seiko_drake.run import run_scenario
    from seiko_drake.scenario import load_scenario
    scenario = load_scenario(job.scenario,
                             overrides=list(job.condition.overrides) + [seed_override(job.trial)])
    run_scenario(scenario, record_dir=job.record_dir, progress=False,
                 duration_s=job.duration_s, replay=job.trial == 0)


def run_trials(scenario: str | Path, conditions: typing.Sequence[Condition], trials: int,
               out: str | Path, *, workers: int = 2, duration_s: float | None = None,
               progress: bool = True) -> list[TrialRun]:
    """Runs every (condition, trial) not already in ``out`` and returns all the jobs."""
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    names = [c.name for c in conditions]
    if len(set(names)) != len(names):
        raise ValueError(f"condition names must be unique, got {names}")
    jobs = [TrialRun(str(scenario), c, i, str(out), duration_s)
            for i in range(trials) for c in conditions]
    todo = [j for j in jobs if not (j.record_dir / "metrics.json").is_file()]
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), unit="run", desc="trials",
                   smoothing=0.0)
    try:
        map_unordered(_run_one, todo, workers=workers, bar=bar)
    finally:
        if bar is not None:
            bar.close()
    return jobs


def load_trials(jobs: typing.Iterable[TrialRun]) -> list[TrialResult]:
    from seiko_drake.scenario import load_scenario
    out = []
    for j in jobs:
        d = j.record_dir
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
        row = {"trials": len(rs), "fell": sum(bool(r.metrics.get("fell")) for r in rs)}
        for key in keys:
            vals = []
            for r in rs:
                v = r.metrics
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
SENSOR_NOISE = ("station: {sensors: {ft_force: {std: 0.5}, ft_torque: {std: 0.05}, "
                "joint_torque: {std: 0.2}, joint_position: {std: 1.0e-5}, "
                "joint_velocity: {std: 1.0e-3}, gyro: {std: 1.0e-3}}}")


def example_parser(description: str, *, trials: int, out: str):
    """The command line shared by the figure scripts of ``examples/``."""
    import argparse
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--trials", type=int, default=trials, help=f"per condition (default {trials})")
    p.add_argument("--workers", type=int, default=2, help="parallel processes (default 2)")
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
    return [dataclasses.replace(c, overrides=(SENSOR_NOISE,) + tuple(c.overrides))
            for c in conditions]


def plot_trials(ax, results: typing.Sequence[TrialResult], signal: typing.Callable,
                *, label: str, color=None, desired: typing.Callable | None = None,
                desired_label: str = "desired") -> None:
    """One line per trial of ``signal(logs)`` against time (trial 0 labelled), and the
    desired ``desired(logs)`` of trial 0 (the same in every trial) in black."""
    for i, r in enumerate(results):
        t = r.logs["time"]
        ax.plot(t, signal(r.logs), color=color, lw=0.9, alpha=0.75,
                label=f"{label} ({len(results)} trials)" if i == 0 else None)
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


def save_figure(fig, path: Path, title: str) -> None:
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    pyplot().close(fig)


def figure_main(argv, *, description: str, name: str, scenario: str | Path,
                conditions: typing.Sequence[Condition], keys: typing.Sequence[str],
                figure: typing.Callable[[list, Path], None], trials: int) -> int:
    """The whole ``main()`` of a figure script: parse the command line
    (:func:`example_parser`), run the trials, write ``OUT/summary.json`` and
    ``OUT/<name>.png`` (``figure(results, path)``) and print the summary."""
    import sys
    args = example_parser(description, trials=trials, out=f"out/{name}").parse_args(argv)
    jobs = run_trials(scenario, conditions_with_noise(conditions, not args.no_noise),
                      args.trials, args.out, workers=args.workers, duration_s=args.duration,
                      progress=not args.quiet)
    results = load_trials(jobs)
    summary = summarize(results, keys)
    command = ["python"] + (sys.argv if argv is None else [f"examples/{name}.py", *argv])
    write_summary(args.out, summary, " ".join(command))
    png = Path(args.out) / f"{name}.png"
    figure(results, png)
    print_summary(summary, keys)
    print(f"wrote {png} and {Path(args.out) / 'summary.json'}")
    return 0
