"""Per-tick cost of the SEIKO Retargeting and Controller, replayed and in the closed loop,
optionally side by side with a baseline commit.

1. Records the closed loop of the wall push (diagrams/wall_push.yaml, ``--scenario``;
   double support, the left hand reaches the wall, its contact is enabled at 5 s and
   the push starts at 6 s) with the current code: at every 500 Hz tick from the
   Controller's start to ``--seconds`` (default 10 s) the state and inputs of both
   systems.
2. Runs each code version in its own fresh process (a "worker"), ``--repeat`` times,
   alternating versions in ABBA order (baseline, new, new, baseline, ...) so that the
   machine's load falls on both alike (``--concurrent``: both versions' workers at the
   same time instead, for a machine whose load changes faster than a run). A worker
   - replays the recorded ticks through its fast Retargeting and Controller (the
     defaults), each in blocks of ``--block`` consecutive ticks in turn, after
     ``--warmup`` untimed ticks; and
   - runs ``--wall-push-seconds`` (default 10 s, the recorded span) of the wall push
     (no recording) and times every SEIKO step inside the closed loop and the loop's
     real-time factor: the same ticks as the replay, computed inside the loop.
3. Prints p50 / p95 / p99 / max of the replay and the in-loop ticks of each version, in
   wall time and in the thread's CPU time (``*_cpu_*``: without the preemption by the
   machine's other jobs)
   (each a JSON key), the baseline / new ratios, the largest difference between the two
   versions' next states on the same recorded ticks, and (``--reference``, on by
   default) the agreement of the fast path with the slow reference path (Drake AutoDiffXd
   derivative, Clarabel, the numpy model formulas).

The baseline is a commit (``--baseline-ref REV``: extracted with ``git archive`` into
``/tmp/seiko-drake-baseline-<sha>``, kept for reuse, and run with this venv's Python) or
a JSON this script wrote earlier (``--baseline-json FILE``, its ``new`` statistics).

    python examples/benchmark_tick.py --baseline-ref a73c57e --json out.json

Speed is measured here, never asserted in tests.
"""
import argparse
import dataclasses
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PHASES = ("model", "assembly", "solve", "integration")
SYSTEMS = ("retargeting", "controller")
# The recorded tick: (Retargeting state, its command, Controller state, its input).
PARTS = ("rs", "rc", "cs", "ci")
QUANTILES = (("p50", 50.0), ("p95", 95.0), ("p99", 99.0))


# ---- recording (current code) ---------------------------------------------------------
def record(seconds: float, scenario_path: Path):
    """The scenario's closed loop with the current code, from just after the
    Controller's start to ``seconds``; returns the per-tick (state, command) of both
    systems (the replay then runs the same ticks as the in-loop measurement)."""
    from pydrake.systems.analysis import Simulator

    from seiko_drake.diagram import build_scenario
    from seiko_drake.scenario import load_scenario
    scenario = load_scenario(scenario_path)
    built = build_scenario(scenario)
    sim = Simulator(built.diagram)
    sim.Initialize()
    root = sim.get_mutable_context()
    rt, ctrl = built.pipeline.retargeting, built.pipeline.controller
    dt = scenario.pipeline.period_s
    t = scenario.pipeline.controller.start_time_s + 0.01   # past the Controller's reset
    sim.AdvanceTo(t)
    ticks = []
    while t < seconds - 1e-9:
        rc = rt.GetMyContextFromRoot(root)
        cc = ctrl.GetMyContextFromRoot(root)
        ticks.append((rt.state_of(rc), rt._command(rc), ctrl.state_of(cc), ctrl._input(cc)))
        t += dt
        sim.AdvanceTo(t)
    return ticks


def save_ticks(ticks, path: Path) -> None:
    """The ticks as one npz: ``<part>.<field>`` stacked over the ticks."""
    arrays = {}
    for i, part in enumerate(PARTS):
        for f in dataclasses.fields(ticks[0][i]):
            values = [getattr(t[i], f.name) for t in ticks]
            if any(v is None for v in values):
                continue      # an optional input left unset (e.g. feedback_hold): default
            arrays[f"{part}.{f.name}"] = np.stack(values)
    np.savez(path, **arrays)


def load_ticks(path: Path, classes, templates=None) -> list:
    """The ticks of :func:`save_ticks` as this version's dataclasses (same field names).

    ``templates``: one instance per part (or a callable of the first tick's parts, for
    templates built from them); each field is reshaped and cast to its template's shape
    and dtype (versions store e.g. the contact targets as (ne, 12) or flat)."""
    data = np.load(path)
    n = next(iter(data.values())).shape[0]
    columns = []
    for part, cls in zip(PARTS, classes):
        # A field with a default may be absent (not recorded, or unset: None).
        names = [f.name for f in dataclasses.fields(cls) if f"{part}.{f.name}" in data
                 or (f.default is dataclasses.MISSING
                     and f.default_factory is dataclasses.MISSING)]
        missing = [k for k in names if f"{part}.{k}" not in data]
        if missing:
            raise SystemExit(f"{path}: {cls.__name__} fields {missing} not recorded")
        columns.append((cls, {k: data[f"{part}.{k}"] for k in names}))
    if callable(templates):
        templates = templates([{k: v[0] for k, v in cols.items()} for _, cols in columns])
    if templates is not None:
        for (cls, cols), tpl in zip(columns, templates):
            for k, v in cols.items():
                if getattr(tpl, k) is None:
                    continue      # an optional field the template leaves unset: as recorded
                ref = np.asarray(getattr(tpl, k))
                cols[k] = v.reshape((n,) + ref.shape).astype(ref.dtype, copy=False)
    return [tuple(cls(**{k: v[i].copy() for k, v in cols.items()}) for cls, cols in columns)
            for i in range(n)]


# ---- worker (runs one code version: whatever ``import seiko_drake`` finds) -------------
def replay(ticks, cores, block: int, warmup: int):
    """Replays the ticks through the fast cores, each a block of ``block`` ticks in turn.
    Returns {system: {"total"/phase: seconds}}, the next states and the failed solves."""
    out = {name: {"total": [], "cpu": [], **{ph: [] for ph in PHASES}} for name in SYSTEMS}
    nxt = {"retargeting.q": [], "retargeting.lam": [], "controller.o": [],
           "controller.lam": []}
    failures = {name: 0 for name in SYSTEMS}
    for tick in ticks[:warmup]:                       # untimed (caches, solver warm start)
        cores[0].step(tick[0], tick[1])
        cores[1].step(tick[2], tick[3])
    for start in range(0, len(ticks), block):
        chunk = ticks[start:start + block]
        for name, core, i, fields in (("retargeting", cores[0], 0, ("q", "lam")),
                                      ("controller", cores[1], 2, ("o", "lam"))):
            for tick in chunk:
                if i == 0:
                    # Untimed: the Retargeting's model at the tick's q_d, where the loop's
                    # previous tick (its projection) left it; otherwise only the version
                    # whose next states are bit-identical to the recording's would find
                    # it there (docs/decisions.md#tick-benchmark-design).
                    core.model.set_configuration(tick[0].q)
                c0, t0 = time.thread_time(), time.perf_counter()
                s, info = core.step(tick[i], tick[i + 1])
                out[name]["total"].append(time.perf_counter() - t0)
                out[name]["cpu"].append(time.thread_time() - c0)
                failures[name] += not info.success
                for ph in PHASES:
                    out[name][ph].append(core.timing[ph])
                for f in fields:
                    nxt[f"{name}.{f}"].append(np.array(getattr(s, f)))
    return out, {k: np.stack(v) for k, v in nxt.items()}, failures


def in_loop(root: Path, seconds: float) -> tuple[dict, float]:
    """Every SEIKO step of ``seconds`` of the wall push (no recording), timed by wrapping
    the cores' step at class level; returns ({system: seconds}, real-time factor)."""
    from seiko_drake.controller import SeikoControllerCore
    from seiko_drake.retargeting import SeikoRetargetingCore
    from seiko_drake.run import run_scenario
    from seiko_drake.scenario import load_scenario
    samples: dict = {key: [] for name in SYSTEMS for key in (name, name + "_cpu")}
    for name, cls in zip(SYSTEMS, (SeikoRetargetingCore, SeikoControllerCore)):
        def timed(self, *args, _inner=cls.step, _out=samples[name],
                  _cpu=samples[name + "_cpu"]):
            c0, t0 = time.thread_time(), time.perf_counter()
            try:
                return _inner(self, *args)
            finally:
                _out.append(time.perf_counter() - t0)
                _cpu.append(time.thread_time() - c0)
        cls.step = timed
    scenario = load_scenario(root / "diagrams" / "wall_push.yaml")
    w0 = time.perf_counter()
    m = run_scenario(scenario, progress=False, duration_s=seconds, replay=False)
    rtf = float(m.get("realtime_factor") or seconds / (time.perf_counter() - w0))
    return samples, rtf


def _import_models_of(root: Path) -> None:
    """``seiko_drake.models`` is the checkout's models/ (pyproject's package-dir); the
    venv's editable finder would map it to the installed tree's instead."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        "seiko_drake.models", root / "models" / "__init__.py",
        submodule_search_locations=[str(root / "models")])
    module = importlib.util.module_from_spec(spec)
    sys.modules["seiko_drake.models"] = module
    spec.loader.exec_module(module)


def worker(args) -> None:
    """One version's replay and in-loop run; writes ``<out>.json`` and ``<out>.npz``."""
    import seiko_drake
    _import_models_of(Path(args.root).resolve())
    from seiko_drake.controller import ControllerInput, ControllerState, SeikoControllerCore
    from seiko_drake.retargeting import (
        RetargetingCommand, RetargetingState, SeikoRetargetingCore,
    )
    root = Path(args.root).resolve()
    if not Path(seiko_drake.__file__).resolve().is_relative_to(root):
        raise SystemExit(f"worker for {root} imported {seiko_drake.__file__}")
    cores = (SeikoRetargetingCore(), SeikoControllerCore())

    def templates(first):
        inp = ControllerInput(**{k: np.asarray(v).copy() for k, v in first[3].items()})
        return (cores[0].initial_state(), RetargetingCommand.zero(),
                cores[1].initial_state(inp), inp)
    ticks = load_ticks(Path(args.worker), (RetargetingState, RetargetingCommand,
                                           ControllerState, ControllerInput), templates)
    out, nxt, failures = replay(ticks, cores, args.block, args.warmup)
    loop, rtf = in_loop(root, args.wall_push_seconds) if args.wall_push_seconds > 0 \
        else ({key: [] for name in SYSTEMS for key in (name, name + "_cpu")}, None)
    arrays = {f"replay.{name}.{ph}": np.asarray(v) for name, d in out.items()
              for ph, v in d.items()}
    arrays.update({f"in_loop.{name}": np.asarray(v) for name, v in loop.items()})
    arrays.update({f"next.{k}": v for k, v in nxt.items()})
    np.savez(args.out + ".npz", **arrays)
    Path(args.out + ".json").write_text(json.dumps(
        {"failed_solves": failures, "realtime_factor_wall_push": rtf,
         "module": seiko_drake.__file__}))


# ---- statistics and the main process ---------------------------------------------------
def stats_ms(x) -> dict:
    """p50 / p95 / p99 / max (ms) of samples in seconds (None when there are none)."""
    x = 1e3 * np.asarray(x, dtype=float)
    if x.size == 0:
        return {k: None for k, _ in QUANTILES} | {"max": None, "count": 0}
    return {k: float(np.percentile(x, q)) for k, q in QUANTILES} | {
        "max": float(x.max()), "count": int(x.size)}


def version_stats(runs: list) -> dict:
    """The pooled statistics of a version's worker runs (each (json, npz))."""
    res: dict = {"runs": len(runs), "rtf_wall_push": [r[0]["realtime_factor_wall_push"]
                                                       for r in runs]}
    for name in SYSTEMS:
        res[f"replay_{name}_ms"] = stats_ms(np.concatenate(
            [r[1][f"replay.{name}.total"] for r in runs]))
        res[f"replay_{name}_ms_p50_per_run"] = [
            stats_ms(r[1][f"replay.{name}.total"])["p50"] for r in runs]
        res[f"replay_{name}_phases_ms_p50"] = {ph: stats_ms(np.concatenate(
            [r[1][f"replay.{name}.{ph}"] for r in runs]))["p50"] for ph in PHASES}
        res[f"in_loop_{name}_ms"] = stats_ms(np.concatenate(
            [r[1][f"in_loop.{name}"] for r in runs]))
        # CPU time of the thread (time.thread_time): what the machine's other jobs do not
        # add (preemption), on a shared machine the steadier measure.
        res[f"replay_{name}_cpu_ms"] = stats_ms(np.concatenate(
            [r[1][f"replay.{name}.cpu"] for r in runs]))
        res[f"in_loop_{name}_cpu_ms"] = stats_ms(np.concatenate(
            [r[1][f"in_loop.{name}_cpu"] for r in runs]))
        res[f"in_loop_{name}_ms_p50_per_run"] = [
            stats_ms(r[1][f"in_loop.{name}"])["p50"] for r in runs]
        res[f"failed_solves_{name}"] = sum(r[0]["failed_solves"][name] for r in runs)
    return res


def baseline_checkout(rev: str) -> Path:
    """``rev`` extracted (git archive) to /tmp/seiko-drake-baseline-<sha>, reused."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", rev + "^{commit}"],
                         check=True, capture_output=True, text=True).stdout.strip()
    path = Path(tempfile.gettempdir()) / f"seiko-drake-baseline-{sha[:12]}"
    if not (path / "seiko_drake").is_dir():
        tmp = Path(tempfile.mkdtemp(prefix=path.name + "."))
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", sha],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive, check=True)
        tmp.rename(path)
    return path


def start_worker(root: Path, ticks: Path, out: str, args) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(root))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(ticks),
           "--root", str(root), "--out", out, "--block", str(args.block),
           "--warmup", str(args.warmup), "--wall-push-seconds", str(args.wall_push_seconds)]
    return subprocess.Popen(cmd, env=env, cwd=str(root))


def collect_worker(proc: subprocess.Popen, out: str) -> tuple:
    if proc.wait() != 0:
        raise SystemExit(f"worker {out} failed (exit code {proc.returncode})")
    return json.loads(Path(out + ".json").read_text()), dict(np.load(out + ".npz"))


def state_difference(new_runs, base_runs) -> dict:
    """Largest relative difference of the next states of the two versions (same ticks)."""
    out = {}
    for key in ("retargeting.q", "retargeting.lam", "controller.o", "controller.lam"):
        a, b = new_runs[0][1][f"next.{key}"], base_runs[0][1][f"next.{key}"]
        out[key] = float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))
    return out


def reference_check(ticks) -> dict:
    """The fast path against the reference path (AutoDiffXd, Clarabel, numpy model, the
    QP terms' assembly) of the current code on the recorded ticks: the largest
    next-state difference."""
    from seiko_drake.controller import ControllerConfig, SeikoControllerCore
    from seiko_drake.model import WholeBodyModel
    from seiko_drake.qp import kClarabelReferenceOptions
    from seiko_drake.retargeting import RetargetingConfig, SeikoRetargetingCore
    fast = (SeikoRetargetingCore(), SeikoControllerCore())
    ref_rt = SeikoRetargetingCore(model=WholeBodyModel(compiled=False),
                                  config=RetargetingConfig(solver="clarabel",
                                                           derivative="autodiff",
                                                           assembly="terms"))
    ref_rt.qp.SetSolverOptions("clarabel", {**kClarabelReferenceOptions,
                                            "tol_gap_abs": 1e-14, "tol_gap_rel": 1e-14})
    ref_c = SeikoControllerCore(model=WholeBodyModel(compiled=False),
                                config=ControllerConfig(solver="clarabel",
                                                        derivative="autodiff",
                                                        assembly="terms"))
    # kClarabelReferenceOptions (1e-12) stall on most Controller ticks (Clarabel
    # "InsufficientProgress", the tick then holds its state); at 1e-10 it solves them
    # and agrees with daqp to ~5e-11.
    ref_c.qp.SetSolverOptions("clarabel", {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10,
                                           "tol_feas": 1e-10, "tol_ktratio": 1e-8})
    diff = {"retargeting": 0.0, "controller": 0.0}
    failures = {"reference_retargeting": 0, "reference_controller": 0}
    times = {"reference_retargeting": [], "reference_controller": []}
    for tick in ticks:
        for name, f, r, i, a in (("retargeting", fast[0], ref_rt, 0, "q"),
                                 ("controller", fast[1], ref_c, 2, "o")):
            s_f, ok_f = f.step(tick[i], tick[i + 1])
            t0 = time.perf_counter()
            s_r, ok_r = r.step(tick[i], tick[i + 1])
            times["reference_" + name].append(time.perf_counter() - t0)
            failures["reference_" + name] += not ok_r.success
            if ok_f.success and ok_r.success:
                diff[name] = max(diff[name], np.max(np.abs(getattr(s_f, a) - getattr(s_r, a))),
                                 np.max(np.abs(s_f.lam - s_r.lam)) * 1e-3)
    return {"max_state_difference": diff, "failed_solves": failures,
            "ms_p50": {k: stats_ms(v)["p50"] for k, v in times.items()}}


def machine() -> dict:
    """The machine the numbers come from (they mean nothing without it)."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": model, "cores": os.cpu_count(), "python": sys.version.split()[0],
            "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
            "loadavg_start": list(os.getloadavg())}


def print_table(new: dict, base: dict | None) -> dict:
    """The side-by-side table; returns the baseline / new ratios."""
    ratios: dict = {}
    print(f"{'per tick (ms)':34s} {'p50':>7s} {'p95':>7s} {'p99':>7s} {'max':>7s}")
    for where in ("replay", "in_loop", "replay_cpu", "in_loop_cpu"):
        for name in SYSTEMS:
            w, cpu = where.split("_cpu")[0], "_cpu" if where.endswith("_cpu") else ""
            key = f"{w}_{name}{cpu}_ms"
            for label, v in (("baseline", base), ("new", new)):
                if v is None or v.get(key, {}).get("p50") is None:
                    continue
                s = v[key]
                print(f"{where + ' ' + name + ' ' + label:34s} " + " ".join(
                    f"{s[k]:7.3f}" for k in ("p50", "p95", "p99", "max")))
            if base is not None and base.get(key, {}).get("p50") and new[key]["p50"]:
                ratios[key] = {k: base[key][k] / new[key][k]
                               for k in ("p50", "p95", "p99", "max")}
                print(f"{'  ratio baseline / new':34s} " + " ".join(
                    f"{ratios[key][k]:6.2f}x" for k in ("p50", "p95", "p99", "max")))
    return ratios


def flat_keys(new: dict) -> dict:
    """The new version's statistics as flat JSON keys (one key per number)."""
    out = {}
    for where in ("replay", "in_loop"):
        for name in SYSTEMS:
            for cpu in ("", "_cpu"):
                for k, v in new[f"{where}_{name}{cpu}_ms"].items():
                    out[f"{where}_{name}{cpu}_ms_{k}"] = v
    out["retargeting_ms_median"] = new["replay_retargeting_ms"]["p50"]
    out["retargeting_ms_p95"] = new["replay_retargeting_ms"]["p95"]
    out["controller_ms_median"] = new["replay_controller_ms"]["p50"]
    out["controller_ms_p95"] = new["replay_controller_ms"]["p95"]
    rtf = [r for r in new["rtf_wall_push"] if r is not None]
    out["realtime_factor_wall_push"] = float(np.median(rtf)) if rtf else None
    return out


def parse(argv):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=10.0,
                        help="recorded seconds of the scenario (from its start)")
    parser.add_argument("--scenario", default=str(ROOT / "diagrams" / "wall_push.yaml"),
                        help="the scenario recorded for the replay")
    parser.add_argument("--json", metavar="FILE")
    parser.add_argument("--wall-push-seconds", type=float, default=10.0,
                        help="simulated seconds of the wall push per worker (0 = skip)")
    parser.add_argument("--block", type=int, default=50,
                        help="ticks per system before switching to the other")
    parser.add_argument("--warmup", type=int, default=50, help="untimed ticks first")
    parser.add_argument("--repeat", type=int, default=2, help="worker runs per version")
    parser.add_argument("--concurrent", action="store_true",
                        help="run the two versions' workers at the same time (on a "
                             "shared machine: the same external load on both)")
    base = parser.add_mutually_exclusive_group()
    base.add_argument("--baseline-ref", metavar="REV", help="a commit to compare against")
    base.add_argument("--baseline-json", metavar="FILE",
                      help="a JSON of an earlier run of this script (its 'new' numbers)")
    parser.add_argument("--no-reference", dest="reference", action="store_false",
                        help="skip the fast-vs-reference path check")
    parser.add_argument("--reference-every", type=int, default=10, metavar="K",
                        help="the reference check on every K-th tick (~12 ms per tick)")
    parser.add_argument("--ticks", metavar="NPZ", help="reuse recorded ticks")
    parser.add_argument("--worker", metavar="NPZ", help=argparse.SUPPRESS)
    parser.add_argument("--root", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    return parser.parse_args(argv)


def run_versions(args, ticks_path: Path, tmp: Path) -> tuple:
    """The worker runs in ABBA order; returns (new runs, baseline runs or None)."""
    base_root = baseline_checkout(args.baseline_ref) if args.baseline_ref else None
    versions = [("new", ROOT)] + ([("baseline", base_root)] if base_root else [])
    runs: dict = {name: [] for name, _ in versions}
    for rep in range(args.repeat):
        order = versions if rep % 2 else versions[::-1]
        if args.concurrent:
            # Both versions at once (one per core): the machine's other load falls on
            # both at the same moments; they share the two cores alike.
            print(f"run {rep + 1}/{args.repeat}: " + " and ".join(n for n, _ in order)
                  + " concurrently", flush=True)
            procs = [(name, start_worker(root, ticks_path, str(tmp / f"{name}{rep}"), args))
                     for name, root in order]
            for name, proc in procs:
                runs[name].append(collect_worker(proc, str(tmp / f"{name}{rep}")))
            continue
        for name, root in order:
            print(f"run {rep + 1}/{args.repeat}: {name} ({root})", flush=True)
            out = str(tmp / f"{name}{rep}")
            runs[name].append(collect_worker(start_worker(root, ticks_path, out, args), out))
    return runs["new"], runs.get("baseline")


def main(argv=None):
    args = parse(argv)
    if args.worker:
        return worker(args)
    info = {"machine": machine(), "argv": sys.argv[1:] if argv is None else list(argv)}
    with tempfile.TemporaryDirectory(prefix="benchmark_tick.") as tmp_dir:
        tmp = Path(tmp_dir)
        ticks_path = Path(args.ticks) if args.ticks else tmp / "ticks.npz"
        ticks = None
        if not args.ticks:
            ticks = record(args.seconds, Path(args.scenario))
            save_ticks(ticks, ticks_path)
        new_runs, base_runs = run_versions(args, ticks_path, tmp)
        new = version_stats(new_runs)
        base = version_stats(base_runs) if base_runs else None
        if args.baseline_json:
            base = json.loads(Path(args.baseline_json).read_text())["new"]
        if args.reference:
            if ticks is None:
                from seiko_drake.controller import ControllerInput, ControllerState
                from seiko_drake.retargeting import RetargetingCommand, RetargetingState
                ticks = load_ticks(ticks_path, (RetargetingState, RetargetingCommand,
                                                ControllerState, ControllerInput))
            info["reference"] = reference_check(ticks[::max(1, args.reference_every)])
        n_ticks = int(new_runs[0][1]["replay.retargeting.total"].size)
    info["machine"]["loadavg_end"] = list(os.getloadavg())
    print(f"{n_ticks} recorded ticks x {args.repeat} runs; {info['machine']}")
    ratios = print_table(new, base)
    result = {**info, **flat_keys(new), "new": new, "baseline": base, "ratios": ratios,
              "baseline_ref": args.baseline_ref, "ticks": n_ticks, "block": args.block}
    if base_runs:
        result["max_relative_state_difference_vs_baseline"] = state_difference(new_runs,
                                                                               base_runs)
        print("max relative next-state difference new vs baseline:",
              result["max_relative_state_difference_vs_baseline"])
    result["failed_solves"] = {name: new[f"failed_solves_{name}"] for name in SYSTEMS}
    if args.reference:
        ref = info["reference"]
        result["failed_solves"].update(ref["failed_solves"])
        for name in SYSTEMS:
            result[f"max_state_difference_{name}"] = ref["max_state_difference"][name]
            result[f"reference_{name}_ms_median"] = ref["ms_p50"]["reference_" + name]
        print(f"fast vs reference path, max next-state difference: "
              f"{ref['max_state_difference']} (rad or m; wrenches in kN); failed "
              f"reference solves {ref['failed_solves']}")
    print("real-time factor of the wall push per run: new", new["rtf_wall_push"],
          "baseline", None if base is None else base.get("rtf_wall_push"))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
