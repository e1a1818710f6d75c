"""Benchmark the QP solve paths of seiko_drake.qp on SEIKO-Controller-shaped problems.

A sequence of slowly varying random QPs (56 variables, dense Hessian of condition 1e7,
24 equality rows, 200 one-sided inequality rows with ~20 active; see
``MakeRandomFeasibleQpSequence`` in tests/qp_data.py) is solved by every path, interleaved
problem by problem (the order rotates), each path with its own ``DenseQp`` so that warm
starts stay separate.
The time is ``QpResult.solve_time``: the whole ``DenseQp.Solve`` call (input checks, data
transfer — for Drake solvers the in-place program update —, solver, accuracy check).

Paths:
  daqp           daqp, warm-started with the previous active set (the default)
  daqp_cold      daqp, warm start reset before every solve
  daqp_raw       the bare ``daqp.solve(..., dual_start=...)`` call on the same arrays
                 (no input/accuracy checks; shows the wrapper's overhead)
  clarabel       Drake ClarabelSolver with Drake's default options
  clarabel_ref   Drake ClarabelSolver with kClarabelReferenceOptions (tight tolerances)
  osqp           Drake OsqpSolver with Drake's default options
  sync           DenseQp.SyncProgram() alone (the MathematicalProgram in-place update)

Usage:
  python examples/benchmark_qp.py [--problems 300] [--seed 0] [--row-density 1.0]
                                  [--paths daqp,clarabel,...] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from seiko_drake.qp import DenseQp, kClarabelReferenceOptions

# The random problems are test data (tests/qp_data.py), not part of the package.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from qp_data import MakeRandomFeasibleQpSequence  # noqa: E402

_ALL_PATHS = ("daqp", "daqp_cold", "daqp_raw", "clarabel", "clarabel_ref", "osqp", "sync")
_DATA_KEYS = ("H", "g", "A_eq", "b_eq", "A_in", "lb", "ub", "x_lb", "x_ub")


def _make_path(name: str, sizes):
    if name in ("daqp", "daqp_cold", "daqp_raw", "sync"):
        return DenseQp(*sizes, solver="daqp")
    if name == "clarabel":
        return DenseQp(*sizes, solver="clarabel")
    if name == "clarabel_ref":
        return DenseQp(*sizes, solver="clarabel", solver_options=kClarabelReferenceOptions)
    if name == "osqp":
        return DenseQp(*sizes, solver="osqp")
    raise SystemExit(f"unknown path {name!r}; valid: {', '.join(_ALL_PATHS)}")


def _run_path(name: str, qp: DenseQp, raw_state: dict):
    """Solves once; returns (seconds, iterations, success, x or None)."""
    if name == "daqp_cold":
        qp.ResetWarmStart()
    if name == "sync":
        t0 = time.perf_counter()
        qp.SyncProgram()
        return time.perf_counter() - t0, 0, True, None
    if name == "daqp_raw":
        import daqp

        np.copyto(qp._b_eq_lower, qp.b_eq)  # noqa: SLF001 (benchmark peeks inside)
        t0 = time.perf_counter()
        x, _, flag, info = daqp.solve(
            qp._H, qp._g, qp._A_all, qp._bu_all, qp._bl_all, qp._sense,  # noqa: SLF001
            dual_start=raw_state.get("lam"),
        )
        dt = time.perf_counter() - t0
        raw_state["lam"] = info["lam"] if flag > 0 else None
        return dt, int(info["iterations"]), flag > 0, x if flag > 0 else None
    r = qp.Solve()
    return r.solve_time, r.iterations, r.success, r.x


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--problems", type=int, default=300, help="sequence length")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--num-vars", type=int, default=56)
    parser.add_argument("--num-eq", type=int, default=24)
    parser.add_argument("--num-in", type=int, default=200)
    parser.add_argument("--row-density", type=float, default=1.0,
                        help="fraction of nonzeros kept in the inequality rows")
    parser.add_argument("--paths", default=",".join(_ALL_PATHS),
                        help=f"comma-separated subset of {','.join(_ALL_PATHS)}")
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = parser.parse_args(argv)

    paths = [p.strip() for p in args.paths.split(",") if p.strip()]
    sizes = (args.num_vars, args.num_eq, args.num_in)
    qps = {name: _make_path(name, sizes) for name in paths}
    raw_state: dict = {}
    times = {name: [] for name in paths}
    iters = {name: [] for name in paths}
    fails = {name: 0 for name in paths}
    errors = {name: 0.0 for name in paths}
    problems = MakeRandomFeasibleQpSequence(
        args.problems, num_vars=args.num_vars, num_eq=args.num_eq, num_in=args.num_in,
        row_density=args.row_density, seed=args.seed,
    )
    t_start = time.perf_counter()
    for k, p in enumerate(problems):
        data = {key: p[key] for key in _DATA_KEYS}
        for qp in qps.values():
            qp.Update(**data)
        order = paths[k % len(paths):] + paths[:k % len(paths)]  # rotate: no fixed slot
        for name in order:
            dt, it, ok, x = _run_path(name, qps[name], raw_state)
            times[name].append(dt)
            iters[name].append(it)
            if not ok:
                fails[name] += 1
            elif x is not None:
                err = np.linalg.norm(x - p["x_star"]) / max(np.linalg.norm(p["x_star"]), 1.0)
                errors[name] = max(errors[name], float(err))
    wall = time.perf_counter() - t_start

    rows = []
    for name in paths:
        t = np.asarray(times[name]) * 1e3
        rows.append(dict(
            path=name, median_ms=float(np.median(t)), p95_ms=float(np.percentile(t, 95)),
            max_ms=float(np.max(t)), median_iterations=float(np.median(iters[name])),
            failures=fails[name], solves=len(t),
            max_rel_error=None if name == "sync" else errors[name],
        ))
    print(f"{args.problems} problems: {args.num_vars} vars, {args.num_eq} eq rows, "
          f"{args.num_in} ineq rows (row density {args.row_density}), seed {args.seed}; "
          f"paths interleaved; {wall:.1f} s total")
    print(f"{'path':<14}{'median ms':>10}{'p95 ms':>9}{'max ms':>9}{'iters':>7}"
          f"{'fail':>6}{'max err vs x*':>15}")
    for r in rows:
        err = "-" if r["max_rel_error"] is None else f"{r['max_rel_error']:.1e}"
        print(f"{r['path']:<14}{r['median_ms']:>10.3f}{r['p95_ms']:>9.3f}{r['max_ms']:>9.3f}"
              f"{r['median_iterations']:>7.0f}{r['failures']:>6d}{err:>15}")
    print("(err = max ||x - x*|| / max(||x*||, 1); a failure includes OSQP results rejected "
          "as 'inaccurate' by DenseQp's violation check)")
    if args.json:
        import pydrake

        meta = dict(problems=args.problems, seed=args.seed, sizes=sizes,
                    row_density=args.row_density, python=platform.python_version(),
                    machine=platform.machine(), drake=getattr(pydrake, "__version__", "?"))
        with open(args.json, "w") as f:
            json.dump(dict(meta=meta, results=rows), f, indent=2)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
