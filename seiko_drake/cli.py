"""Command line: ``seiko-drake run SCENARIO.yaml``, ``seiko-drake teleop SCENARIO.yaml``,
``seiko-drake graph SCENARIO.yaml``, ``seiko-drake grid GRID.yaml`` and ``seiko-drake
sweep SCENARIO.yaml``."""
from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

from seiko_drake.errors import SeikoError

#: Exit codes of ``run`` and ``teleop``: 0 ran to the end standing; 1 the simulation
#: stopped on an error; 2 a bad scenario or option (nothing simulated); 3 the robot fell.
EXIT_ERROR, EXIT_CONFIG, EXIT_FELL = 1, 2, 3


def _positive_seconds(text: str) -> float:
    """argparse type of --duration: the same rule as a scenario's ``duration_s`` (a finite
    number > 0)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}")
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be > 0 s (like duration_s), got {text}")
    return value


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        drake = version("drake")
    except PackageNotFoundError:
        drake = "not installed"
    from seiko_drake import __version__
    return f"seiko-drake {__version__} (drake {drake}, Python {sys.version.split()[0]})"


def summary_line(metrics: dict) -> str:
    """One line for a human, printed after the progress bar and before the JSON metrics,
    e.g. ``wall_push: 30.0 s simulated in 71.0 s (0.42x real time), no fall, plateau RMS
    error 1.96 N``. Metrics missing from the dict are left out."""
    sim, wall = metrics.get("sim_time_s"), metrics.get("wall_time_s")
    head = f"{metrics.get('scenario', 'scenario')}:"
    if sim is not None and wall is not None:
        head += f" {sim:.1f} s simulated in {wall:.1f} s"
        if wall > 0:
            head += f" ({sim / wall:.2f}x real time)"
    parts = [head]
    if metrics.get("error"):
        parts.append("stopped by an error")
    if metrics.get("fell"):
        at = metrics.get("fell_at_s")
        parts.append(f"FELL at {at:.2f} s" if at is not None else "FELL")
    elif "fell" in metrics:
        parts.append("no fall")
    if metrics.get("qp_failures"):
        parts.append(f"{metrics['qp_failures']} QP failures")
    if metrics.get("removals_before_unload"):
        parts.append(f"{metrics['removals_before_unload']} contact removals made by the "
                     "unload timeout (still loaded)")
    for key, fmt in (("push_force_rms_error_n", "plateau RMS error {:.2f} N"),
                     ("log_decrement_median", "log decrement {:.3f}"),
                     ("hand_reach_m", "hand reach {:.3f} m")):
        if isinstance(metrics.get(key), (int, float)):
            parts.append(fmt.format(metrics[key]))
    return ", ".join(parts)


def fall_line(metrics: dict) -> str:
    """The one-line message of a run that fell, e.g. ``wall_push: the robot fell at
    4.05 s (base drop 0.31 m)`` (the drop: initial minus lowest base height seen)."""
    at, h0 = metrics.get("fell_at_s"), metrics.get("initial_base_height_m")
    line = f"{metrics.get('scenario', 'scenario')}: the robot fell"
    if at is not None:
        line += f" at {at:.2f} s"
    if h0 is not None and metrics.get("min_base_height_m") is not None:
        line += f" (base drop {h0 - metrics['min_base_height_m']:.2f} m)"
    return line


def _exit_code(metrics: dict) -> int:
    """1 (and its message) if the simulation stopped on an error, else 3 if the robot
    fell, else 0."""
    if metrics.get("error"):
        print(f"seiko-drake: error: the simulation stopped: {metrics['error']}", file=sys.stderr)
        return EXIT_ERROR
    if metrics.get("fell"):
        print(f"seiko-drake: {fall_line(metrics)}", file=sys.stderr)
        return EXIT_FELL
    return 0


def _load(args):
    from seiko_drake.scenario import load_scenario
    scenario = load_scenario(args.scenario, overrides=args.set, overrides_source="--set")
    if getattr(args, "no_controller", False):
        # The open-loop counterpart: the Retargeting's command goes to the servos as is.
        scenario.pipeline.controller.enabled = False
        if not scenario.pipeline.enabled:
            print("seiko-drake: note: --no-controller has no effect, the scenario has "
                  "pipeline.enabled: false", file=sys.stderr)
    return scenario


def _cmd_run(args) -> int:
    from seiko_drake.run import run_scenario
    scenario = _load(args)
    meshcat = None
    if args.meshcat:
        from pydrake.geometry import Meshcat
        meshcat = Meshcat()
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    metrics = run_scenario(scenario, meshcat=meshcat, record_dir=args.record,
                           progress=not args.quiet, duration_s=args.duration)
    print(summary_line(metrics))
    print(json.dumps(metrics, indent=2))
    if args.record:
        print(f"wrote {Path(args.record) / 'replay.html'} and the logs, plots, metrics")
    if args.meshcat and not args.quiet:
        # Only a terminal can press Enter: with stdin a pipe or /dev/null, input() would
        # raise EOFError (or read a line meant for something else).
        if sys.stdin is not None and sys.stdin.isatty():
            try:
                input("Simulation done; press Enter to close the Meshcat server.")
            except EOFError:
                pass
        else:
            print("seiko-drake: stdin is not a terminal: not waiting; the Meshcat server "
                  "closes now (use --record DIR for a replay.html)", file=sys.stderr)
    return _exit_code(metrics)


def _realtime_rate(text: str) -> float:
    """argparse type of --realtime: a finite rate >= 0 (0 = as fast as possible)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a rate, got {text!r}")
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite rate >= 0, got {text}")
    return value


def _cmd_teleop(args) -> int:
    from seiko_drake.teleop import TeleopConfig, run_teleop
    scenario = _load(args)
    config = TeleopConfig(realtime=args.realtime, duration_s=args.duration,
                          start_paused=args.paused)
    metrics = run_teleop(scenario, port=args.port, host=args.host, config=config,
                         record_dir=args.record, print_fn=lambda s: print(s, flush=True))
    print(summary_line(metrics))
    teleop = dict(metrics["teleop"])
    teleop.pop("final_readout", None)
    print(json.dumps(teleop, indent=2))
    if args.record:
        out = Path(args.record)
        print(f"wrote {out / 'session.yaml'} (replay: seiko-drake run "
              f"{out / 'session.yaml'}), metrics.json and logs.npz", flush=True)
    return _exit_code(metrics)


def _cmd_graph(args) -> int:
    from seiko_drake.run import graphviz
    dot = graphviz(_load(args))
    out = Path(args.output)
    if out.suffix == ".dot":
        out.write_text(dot)
    else:
        exe = shutil.which("dot")
        if exe is None:
            raise SeikoError(f"writing {out.suffix!r} needs GraphViz's 'dot' program "
                             "(apt-get install graphviz); or ask for a .dot file")
        subprocess.run([exe, f"-T{out.suffix[1:]}", "-o", str(out)], input=dot.encode(),
                       check=True)
    print(f"wrote {out}")
    return 0


def _cmd_grid(args) -> int:
    import time
    from seiko_drake.cluster import check_cluster
    from seiko_drake.grid import load_grid_config, overall, run_grid
    check_cluster(args.cluster, args.workers)   # before the targets' probes
    cfg, base = load_grid_config(args.config, quick=args.quick)
    if args.engine is not None:
        cfg.engine = args.engine
    t0 = time.perf_counter()
    result = run_grid(cfg, base, args.out, workers=args.workers, progress=not args.quiet,
                      limit=args.limit, cluster=args.cluster)
    out = Path(args.out)
    print(f"grid: {result['ran']} trials run, {result['skipped']} already in "
          f"{out / 'trials.csv'}, {result['remaining']} left, "
          f"{time.perf_counter() - t0:.1f} s wall")
    for variant, cells in result["summary"].items():
        s, n = overall(cells)
        print(f"  {variant}: {s}/{n} succeeded")
    print(f"wrote {out / 'success.csv'}, {out / 'success.md'}, {out / 'heatmap.png'}")
    return 0


def _cmd_sweep(args) -> int:
    from seiko_drake.sweep import main_args
    return main_args(args)


def _add_campaign_parsers(sub) -> None:
    """``grid`` and ``sweep``: campaigns of trials (seiko_drake.campaign)."""
    grid = sub.add_parser("grid", help="robustness grid (Fig. 7): trials in parallel, "
                          "resumable, success tables and heatmap")
    grid.add_argument("config", help="a grid config, e.g. diagrams/grids/grid.yaml")
    grid.add_argument("--workers", type=int, default=1,
                      help="worker processes (1: in this process)")
    grid.add_argument("--cluster", metavar="local:N|tcp://HOST:PORT",
                      help="run the trials on Dask instead (pip install -e '.[cluster]'; "
                      "docs/cluster.md)")
    grid.add_argument("--out", required=True, metavar="DIR",
                      help="writes DIR/trials.csv (resumed), success.csv, success.md, "
                      "heatmap.png")
    grid.add_argument("--quick", action="store_true",
                      help="the config's tiny 'quick' grid (CI)")
    grid.add_argument("--limit", type=int, metavar="N",
                      help="run at most N of the remaining trials (a part of a long grid; "
                      "trial index first: N = the number of cells adds one per cell)")
    grid.add_argument("--quiet", action="store_true", help="no progress bar")
    grid.add_argument("--engine", choices=["drake", "mujoco"],
                      help="every trial's station.engine (default: the config's, drake)")
    grid.set_defaults(func=_cmd_grid)
    from seiko_drake.sweep import add_arguments
    sweep = sub.add_parser("sweep", help="parameter sweep: the cartesian product of "
                           "--param values, a table and a plot per --metric")
    add_arguments(sweep)
    sweep.set_defaults(func=_cmd_sweep)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="seiko-drake", description=__doc__)
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate a scenario")
    run.add_argument("scenario", help="a diagrams/*.yaml scenario file")
    run.add_argument("--meshcat", action="store_true", help="serve the live Meshcat view")
    run.add_argument("--record", metavar="DIR",
                     help="write replay.html, metrics.json, config.yaml, logs and plots")
    run.add_argument("--duration", type=_positive_seconds, metavar="SECONDS",
                     help="override the scenario's duration (s, > 0)")
    run.add_argument("--set", metavar="YAML", action="append",
                     help="inline YAML overriding scenario fields, e.g. "
                     "'pipeline: {controller: {Kd: 2.0}}' (repeatable; a later one wins)")
    run.add_argument("--no-controller", action="store_true",
                     help="SEIKO Retargeting only: sets pipeline.controller.enabled = false")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)
    tele = sub.add_parser("teleop", help="live teleoperation in Meshcat (docs/teleop.md)")
    tele.add_argument("scenario", help="a diagrams/*.yaml scenario (its station and pipeline)")
    tele.add_argument("--port", type=int, metavar="P",
                      help="Meshcat port (default: Drake's, 7000 or the next free one; "
                      "0 = any free port)")
    tele.add_argument("--host", default="localhost",
                      help="interface Meshcat listens on (default: localhost)")
    tele.add_argument("--realtime", type=_realtime_rate, default=1.0, metavar="R",
                      help="target real-time rate (default 1.0; 0 = as fast as possible)")
    tele.add_argument("--record", metavar="DIR",
                      help="write DIR/session.yaml (replay with seiko-drake run), "
                      "metrics.json, logs.npz")
    tele.add_argument("--duration", type=_positive_seconds, metavar="SECONDS",
                      help="stop at this simulated time (default: at the Stop button)")
    tele.add_argument("--paused", action="store_true", help="start paused")
    tele.add_argument("--set", metavar="YAML", action="append",
                      help="inline YAML overriding scenario fields (repeatable)")
    tele.add_argument("--no-controller", action="store_true",
                      help="SEIKO Retargeting only: sets pipeline.controller.enabled = false")
    tele.set_defaults(func=_cmd_teleop)
    graph = sub.add_parser("graph", help="write the GraphViz picture of the Diagram")
    graph.add_argument("scenario")
    graph.add_argument("-o", "--output", required=True, help="FILE.dot, FILE.svg, FILE.png")
    graph.add_argument("--set", metavar="YAML", action="append",
                       help="inline YAML overriding scenario fields (repeatable)")
    graph.add_argument("--no-controller", action="store_true")
    graph.set_defaults(func=_cmd_graph)
    _add_campaign_parsers(sub)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except SeikoError as e:
        print(f"seiko-drake: error: {e}", file=sys.stderr)
        return EXIT_CONFIG
    except KeyboardInterrupt:
        print("seiko-drake: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
