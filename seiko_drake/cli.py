"""Command line: ``seiko-drake run SCENARIO.yaml``, ``seiko-drake graph SCENARIO.yaml`` and
``seiko-drake grid GRID.yaml``."""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

from seiko_drake.errors import SeikoError


def _load(args):
    from seiko_drake.scenario import load_scenario
    scenario = load_scenario(args.scenario, overrides=args.set)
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
    print(json.dumps(metrics, indent=2))
    if args.record:
        print(f"wrote {Path(args.record) / 'replay.html'} and the logs, plots, metrics")
    if args.meshcat and not args.quiet:
        input("Simulation done; press Enter to close the Meshcat server.")
    if metrics.get("error"):
        print(f"seiko-drake: error: the simulation stopped: {metrics['error']}", file=sys.stderr)
        return 1
    return 0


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
    from seiko_drake.grid import load_grid_config, overall, run_grid
    cfg, base = load_grid_config(args.config, quick=args.quick)
    t0 = time.perf_counter()
    result = run_grid(cfg, base, args.out, workers=args.workers, progress=not args.quiet,
                      limit=args.limit)
    out = Path(args.out)
    print(f"grid: {result['ran']} trials run, {result['skipped']} already in "
          f"{out / 'trials.csv'}, {result['remaining']} left, "
          f"{time.perf_counter() - t0:.1f} s wall")
    for variant, cells in result["summary"].items():
        s, n = overall(cells)
        print(f"  {variant}: {s}/{n} succeeded")
    print(f"wrote {out / 'success.csv'}, {out / 'success.md'}, {out / 'heatmap.png'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="seiko-drake", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate a scenario")
    run.add_argument("scenario", help="a diagrams/*.yaml scenario file")
    run.add_argument("--meshcat", action="store_true", help="serve the live Meshcat view")
    run.add_argument("--record", metavar="DIR",
                     help="write replay.html, metrics.json, config.yaml, logs and plots")
    run.add_argument("--duration", type=float, help="override the scenario's duration (s)")
    run.add_argument("--set", metavar="YAML", help="inline YAML overriding scenario fields")
    run.add_argument("--no-controller", action="store_true",
                     help="SEIKO Retargeting only: sets pipeline.controller.enabled = false")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)
    graph = sub.add_parser("graph", help="write the GraphViz picture of the Diagram")
    graph.add_argument("scenario")
    graph.add_argument("-o", "--output", required=True, help="FILE.dot, FILE.svg, FILE.png")
    graph.add_argument("--set", metavar="YAML")
    graph.add_argument("--no-controller", action="store_true")
    graph.set_defaults(func=_cmd_graph)
    grid = sub.add_parser("grid", help="robustness grid (Fig. 7): trials in parallel, "
                          "resumable, success tables and heatmap")
    grid.add_argument("config", help="a grid config, e.g. diagrams/grids/grid.yaml")
    grid.add_argument("--workers", type=int, default=1,
                      help="worker processes (1: in this process)")
    grid.add_argument("--out", required=True, metavar="DIR",
                      help="writes DIR/trials.csv (resumed), success.csv, success.md, "
                      "heatmap.png")
    grid.add_argument("--quick", action="store_true",
                      help="the config's tiny 'quick' grid (CI)")
    grid.add_argument("--limit", type=int, metavar="N",
                      help="run at most N of the remaining trials (a part of a long grid; "
                      "trial index first: N = the number of cells adds one per cell)")
    grid.add_argument("--quiet", action="store_true", help="no progress bar")
    grid.set_defaults(func=_cmd_grid)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except SeikoError as e:
        print(f"seiko-drake: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
