"""Parameter sweeps: ``seiko-drake sweep BASE.yaml --param PATH=V1,V2 ... --metric M``.

The cartesian product of the ``--param`` values, each combination a condition of
:func:`seiko_drake.experiments.run_trials` (so: the campaign runner, its resume rule,
``--workers`` / ``--cluster``; ``--trials N`` runs differ by the sensors' noise seed,
``station.sensors.seed = i``; ``--noise`` adds the figure scripts' sensor noise,
:data:`~seiko_drake.experiments.SENSOR_NOISE`, without which the trials of a noise-free
scenario are the same run). Every value is loaded into the base scenario with the
scenario loader (typed, range-checked) and every combination validated before any trial
runs: a bad path or value stops with a :class:`~seiko_drake.errors.ConfigError` naming
its ``--param``. Writes ``OUT/sweep.csv`` and ``OUT/sweep.md`` (one row per
combination: the values, trials, falls, errors, each metric's mean / min / max) and
``OUT/<metric>.png`` (each metric over the first parameter's values, a line per
combination of the others).
"""
from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import math
import re
import typing
from pathlib import Path

import yaml

from seiko_drake.errors import ConfigError

__all__ = ["SweepParam", "parse_param", "sweep_conditions", "sweep_table", "write_table",
           "write_plots", "run_sweep", "add_arguments", "main_args"]


@dataclasses.dataclass(frozen=True)
class SweepParam:
    path: str                  # a dotted scenario field, e.g. pipeline.controller.Kp
    texts: tuple[str, ...]     # its values as given
    values: tuple = ()         # typed (as the scenario holds them), by sweep_conditions


_PATH = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


def parse_param(text: str) -> SweepParam:
    """``PATH=V1,V2,...`` (each value a YAML scalar: 0.5, true, a name)."""
    path, sep, values = text.partition("=")
    path = path.strip()
    if not sep or not _PATH.match(path):
        raise ConfigError(f"--param {text!r}: expected PATH=V1,V2,... with PATH a dotted "
                          "scenario field, e.g. pipeline.controller.Kp=0.2,0.5,1.0")
    texts = tuple(v.strip() for v in values.split(","))
    if not all(texts):
        raise ConfigError(f"--param {text!r}: an empty value")
    if len(set(texts)) != len(texts):
        raise ConfigError(f"--param {text!r}: a value given twice")
    return SweepParam(path, texts)


def _override(path: str, text: str) -> str:
    """The inline-YAML override setting ``path`` to the YAML value ``text``."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"--param {path}={text}: not a YAML value ({e})") from e
    for part in reversed(path.split(".")):
        value = {part: value}
    return yaml.safe_dump(value, default_flow_style=True).strip()


def _get(obj, path: str):
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def _name(values: typing.Sequence[tuple[str, str]]) -> str:
    """A folder name of a combination, e.g. ``Kp=0.5_Kd=0.05``."""
    short = [p.rsplit(".", 1)[-1] for p, _ in values]
    keys = short if len(set(short)) == len(short) else [p for p, _ in values]
    return "_".join(re.sub(r"[^A-Za-z0-9.=+-]", "-", f"{k}={v}")
                    for k, (_, v) in zip(keys, values))


def sweep_conditions(base: str | Path, params: typing.Sequence[SweepParam]):
    """``(params, conditions)``: the params with their typed values and one
    :class:`~seiko_drake.experiments.Condition` per combination (first param slowest).
    Every value, then every combination, is loaded into ``base`` (errors name the
    ``--param``) before anything runs."""
    from seiko_drake.experiments import Condition
    from seiko_drake.scenario import load_scenario
    paths = [p.path for p in params]
    if not params:
        raise ConfigError("sweep: give at least one --param PATH=V1,V2,...")
    if len(set(paths)) != len(paths):
        raise ConfigError(f"sweep: a --param path given twice: {paths}")
    load_scenario(base)   # the base's own errors name the file
    typed = []
    for p in params:
        vals = tuple(_get(load_scenario(base, overrides=_override(p.path, t),
                                        overrides_source=f"--param {p.path}={t}"), p.path)
                     for t in p.texts)
        typed.append(dataclasses.replace(p, values=vals))
    conditions = []
    for combo in itertools.product(*[range(len(p.texts)) for p in typed]):
        chosen = [(p.path, p.texts[i]) for p, i in zip(typed, combo)]
        where = "--param " + " --param ".join(f"{k}={v}" for k, v in chosen)
        load_scenario(base, overrides=[_override(k, v) for k, v in chosen],
                      overrides_source=where)   # the combination's own checks
        conditions.append(Condition(
            _name(chosen), ", ".join(f"{k}={v}" for k, v in chosen),
            tuple((p.path, p.values[i]) for p, i in zip(typed, combo))))
    return typed, conditions


def _metric(metrics: dict, key: str):
    v: typing.Any = metrics
    for part in key.split("."):
        v = v.get(part) if isinstance(v, dict) else None
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def sweep_table(jobs, params: typing.Sequence[SweepParam],
                metrics: typing.Sequence[str]) -> list[dict]:
    """One row per combination (in order): its values, ``trials``, ``fell``, ``errors``
    (trials without a metrics.json) and each metric's ``per_trial`` / mean / min / max."""
    rows: dict[str, dict] = {}
    for job in jobs:
        c = job.condition
        row = rows.setdefault(c.name, {
            "condition": c.name, **{p: v for p, v in c.overrides if p in
                                   {q.path for q in params}},
            "trials": 0, "fell": 0, "errors": 0, "per_trial": {m: [] for m in metrics}})
        row["trials"] += 1
        path = job.record_dir / "metrics.json"
        if not path.is_file():
            row["errors"] += 1
            continue
        m = json.loads(path.read_text())
        row["fell"] += int(bool(m.get("fell")))
        row["errors"] += int(bool(m.get("error")))
        for key in metrics:
            row["per_trial"][key].append(_metric(m, key))
    for row in rows.values():
        for key in metrics:
            vals = [v for v in row["per_trial"][key] if v is not None]
            for stat, f in (("mean", lambda a: sum(a) / len(a)), ("min", min), ("max", max)):
                row[f"{key}.{stat}"] = f(vals) if vals else None
    missing = [k for k in metrics if all(r[f"{k}.mean"] is None for r in rows.values())]
    if missing and any(r["trials"] > r["errors"] for r in rows.values()):
        raise ConfigError(f"--metric {', '.join(missing)}: no trial's metrics.json has it "
                          f"as a number (see {next(iter(jobs)).record_dir / 'metrics.json'})")
    return list(rows.values())


def _fmt(v) -> str:
    return "" if v is None else (f"{v:.6g}" if isinstance(v, float) else str(v))


def write_table(out: Path, table: list[dict], params, metrics) -> tuple[Path, Path]:
    """``out/sweep.csv`` and ``out/sweep.md``."""
    cols = [p.path for p in params] + ["trials", "fell", "errors"] + [
        f"{m}.{s}" for m in metrics for s in ("mean", "min", "max")]
    with (out / "sweep.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        w.writerows([[_fmt(r[c]) for c in cols] for r in table])
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(_fmt(r[c]) for c in cols) + " |" for r in table]
    (out / "sweep.md").write_text("\n".join(lines) + "\n")
    return out / "sweep.csv", out / "sweep.md"


def write_plots(out: Path, table: list[dict], params, metrics) -> list[Path]:
    """``out/<metric>.png``: the metric (mean, min-max bar, each trial) over the first
    param's values, one line per combination of the other params."""
    from seiko_drake.experiments import pyplot
    plt = pyplot()
    first, others = params[0], params[1:]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool)
                  for v in first.values)
    xs = list(first.values) if numeric else list(range(len(first.values)))
    paths = []
    for key in metrics:
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for combo in itertools.product(*[p.values for p in others]) or [()]:
            rows = [r for r in table
                    if all(r[p.path] == v for p, v in zip(others, combo))]
            label = ", ".join(f"{p.path}={v}" for p, v in zip(others, combo)) or None
            mean = [r[f"{key}.mean"] for r in rows]
            x = [xi for xi, m in zip(xs, mean) if m is not None]
            y = [m for m in mean if m is not None]
            lo = [m - r[f"{key}.min"] for r, m in zip(rows, mean) if m is not None]
            hi = [r[f"{key}.max"] - m for r, m in zip(rows, mean) if m is not None]
            line = ax.errorbar(x, y, yerr=[lo, hi], marker="o", capsize=3, label=label)
            for xi, r in zip(xs, rows):
                pts = [v for v in r["per_trial"][key] if v is not None]
                ax.plot([xi] * len(pts), pts, ".", color=line[0].get_color(), alpha=0.5)
        ax.set_xlabel(first.path)
        if not numeric:
            ax.set_xticks(xs, [str(v) for v in first.values])
        ax.set_ylabel(key)
        ax.set_title(f"{key} over {first.path} (mean, min-max, trials)", fontsize=9)
        ax.grid(True, alpha=0.3)
        if others:
            ax.legend(fontsize=7)
        fig.tight_layout()
        path = out / f"{re.sub(r'[^A-Za-z0-9._-]', '-', key)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def run_sweep(base: str | Path, params: typing.Sequence[SweepParam],
              metrics: typing.Sequence[str], out: str | Path, *, trials: int = 1,
              noise: bool = False, duration_s: float | None = None, workers: int = 1,
              cluster: str | None = None, progress: bool = True) -> list[dict]:
    """Checks every value and combination, runs the trials, writes the table and plots;
    returns the table."""
    from seiko_drake import experiments as ex
    from seiko_drake.cluster import check_cluster
    check_cluster(cluster, workers)
    if not metrics:
        raise ConfigError("sweep: give at least one --metric (a key of metrics.json)")
    if trials < 1:
        raise ConfigError(f"--trials must be >= 1, got {trials}")
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise ConfigError(f"--duration must be > 0 s, got {duration_s}")
    typed, conditions = sweep_conditions(base, params)
    out = Path(out)
    result: list[dict] = []

    def summaries(jobs) -> None:
        result.extend(sweep_table(jobs, typed, metrics))
        write_table(out, result, typed, metrics)
        write_plots(out, result, typed, metrics)
    ex.run_trials(base, ex.conditions_with_noise(conditions, noise), trials, out,
                  workers=workers, duration_s=duration_s, progress=progress,
                  summaries=summaries, cluster=cluster, replay=False)
    return result


def add_arguments(p) -> None:
    """The ``seiko-drake sweep`` command line."""
    p.add_argument("scenario", help="the base scenario, e.g. diagrams/wall_push.yaml")
    p.add_argument("--param", action="append", required=True, metavar="PATH=V1,V2,...",
                   help="a scenario field and its values (repeatable: the cartesian "
                   "product), e.g. pipeline.controller.Kp=0.2,0.5,1.0")
    p.add_argument("--metric", action="append", required=True, metavar="KEY",
                   help="a metrics.json key to tabulate and plot (repeatable), e.g. "
                   "push_force_rms_error_n")
    p.add_argument("--trials", type=int, default=1, help="per combination (default 1)")
    p.add_argument("--noise", action="store_true",
                   help="the figure scripts' sensor noise (trials differ by its seed)")
    p.add_argument("--duration", type=float, metavar="SECONDS",
                   help="override the scenario's duration")
    p.add_argument("--workers", type=int, default=1, help="local worker processes")
    p.add_argument("--cluster", metavar="local:N|tcp://HOST:PORT",
                   help="run on Dask instead (docs/cluster.md)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="writes DIR/sweep.csv, sweep.md, METRIC.png, a folder per run")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def main_args(args) -> int:
    """``seiko-drake sweep`` with parsed ``args``."""
    params = [parse_param(t) for t in args.param]
    table = run_sweep(args.scenario, params, args.metric, args.out, trials=args.trials,
                      noise=args.noise, duration_s=args.duration, workers=args.workers,
                      cluster=args.cluster, progress=not args.quiet)
    print((Path(args.out) / "sweep.md").read_text(), end="")
    print(f"wrote {Path(args.out) / 'sweep.csv'}, sweep.md and "
          f"{', '.join(m + '.png' for m in args.metric)} ({len(table)} combinations)")
    return 0
