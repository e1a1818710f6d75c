"""Per-tick cost of the SEIKO Retargeting and Controller, fast path vs reference path.

1. Records a closed-loop sequence on the simulated Talos (both feet in contact, the left
   hand moving forward then up, the right hand forward; SEIKO Controller on): at every
   500 Hz tick the state and inputs of both systems.
2. Replays the recorded ticks through
   - the fast path: closed-form equilibrium derivative + daqp + the compiled kernels
     (the defaults), and
   - the reference path: Drake AutoDiffXd derivative + MathematicalProgram/Clarabel and
     the numpy model formulas (``WholeBodyModel(compiled=False)``),
   alternating in blocks of 50 consecutive ticks (``--block``), and prints median / p95 /
   max of the whole tick and of its phases (model update + derivative, QP assembly,
   solve, integration), the ratio, and the largest difference between the two paths'
   next states (they must agree).
3. Times 10 s of the wall push (diagrams/wall_push.yaml, no recording) for the closed
   loop's real-time factor and the cores' medians inside the loop.

    python examples/benchmark_tick.py [--seconds 3] [--block 50] [--wall-push-seconds 10]
                                      [--json FILE]

Speed is measured here, never asserted in tests.
"""
import argparse
import json
import platform
import sys
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from seiko_drake.controller import ControllerConfig, SeikoControllerCore
from seiko_drake.model import WholeBodyModel
from seiko_drake.pipeline import add_seiko_pipeline
from seiko_drake.qp import kClarabelReferenceOptions
from seiko_drake.retargeting import RetargetingConfig, SeikoRetargetingCore
from seiko_drake.station import RobotStation

PHASES = ("model", "assembly", "solve", "integration")


def record(seconds: float):
    """Closed-loop run; returns per-tick (state, command) of both systems and the rtf."""
    station = RobotStation()
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    p = add_seiko_pipeline(builder, st)
    v = np.zeros((24, 4))
    v[12 + 3, 1] = 0.05          # left hand forward from 1.0 s
    v[12 + 5, 2] = 0.05          # then up
    v[18 + 3, 1:3] = 0.03        # right hand forward
    times = [0.0, 1.0, 1.0 + seconds / 2, 99.0]
    src = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, v)))
    builder.Connect(src.get_output_port(), p.retargeting.GetInputPort("velocity_command"))
    sim = Simulator(builder.Build())
    root = sim.get_mutable_context()
    rt, ctrl = p.retargeting, p.controller
    start = ControllerConfig().start_time_s
    sim.AdvanceTo(start + 0.01)   # past the Controller's reset
    ticks = []
    dt = rt.core.dt
    t = sim.get_context().get_time()
    wall0 = time.perf_counter()
    n = int(round(seconds / dt))
    for k in range(n):
        rc = rt.GetMyContextFromRoot(root)
        cc = ctrl.GetMyContextFromRoot(root)
        ticks.append((rt.state_of(rc), rt._command(rc), ctrl.state_of(cc), ctrl._input(cc)))
        t += dt
        sim.AdvanceTo(t)
    wall = time.perf_counter() - wall0
    # The recording itself reads every port each tick; time a plain run for the rtf.
    sim2 = Simulator(sim.get_system())
    sim2.AdvanceTo(start + 0.01)
    w0 = time.perf_counter()
    sim2.AdvanceTo(start + 0.01 + seconds)
    rtf = seconds / (time.perf_counter() - w0)
    return ticks, rtf, wall


def replay(ticks, fast_rt, ref_rt, fast_c, ref_c, block: int = 50):
    """Replays the ticks through the four paths, alternating in blocks of ``block``
    consecutive ticks (each path runs a block, then the next path the same block).

    Block-wise rather than tick-by-tick: a real 500 Hz loop runs one path tick after
    tick, while alternating with the reference path every tick (AutoDiffXd, Clarabel)
    evicts the fast path's data from the CPU caches between its ticks (measured: the
    fast Retargeting 1.03 ms interleaved per tick vs 0.94 ms alone, the Controller
    0.67 vs 0.50-0.59 ms). block=1 gives the tick-by-tick interleaving."""
    names = ("retargeting", "reference_retargeting", "controller", "reference_controller")
    out = {name: {"total": [], **{ph: [] for ph in PHASES}} for name in names}
    diff_rt, diff_c = 0.0, 0.0
    failures = {name: 0 for name in out}
    paths = (("retargeting", fast_rt, 0), ("reference_retargeting", ref_rt, 0),
             ("controller", fast_c, 2), ("reference_controller", ref_c, 2))
    for start in range(0, len(ticks), block):
        chunk = ticks[start:start + block]
        results = {}
        for name, core, i in paths:
            res = []
            for tick in chunk:
                t0 = time.perf_counter()
                nxt, info = core.step(tick[i], tick[i + 1])
                out[name]["total"].append(time.perf_counter() - t0)
                failures[name] += not info.success
                for ph in PHASES:
                    out[name][ph].append(core.timing[ph])
                res.append((nxt, info.success))
            results[name] = res
        # Compared where both paths solved (a failed tick holds its state; counted).
        for (a, ok_a), (b, ok_b) in zip(results["retargeting"],
                                        results["reference_retargeting"]):
            if ok_a and ok_b:
                diff_rt = max(diff_rt, np.max(np.abs(a.q - b.q)),
                              np.max(np.abs(a.lam - b.lam)) * 1e-3)
        for (a, ok_a), (b, ok_b) in zip(results["controller"],
                                        results["reference_controller"]):
            if ok_a and ok_b:
                diff_c = max(diff_c, np.max(np.abs(a.o - b.o)),
                             np.max(np.abs(a.lam - b.lam)) * 1e-3)
    return out, diff_rt, diff_c, failures


def wall_push(seconds: float) -> dict:
    """The closed loop on diagrams/wall_push.yaml (no recording): real-time factor and
    the SEIKO cores' per-tick medians inside the loop (StepTimer)."""
    from pathlib import Path

    from seiko_drake.run import run_scenario
    from seiko_drake.scenario import load_scenario
    path = Path(__file__).resolve().parents[1] / "diagrams" / "wall_push.yaml"
    m = run_scenario(load_scenario(path), progress=False, duration_s=seconds, replay=False)
    return {"realtime_factor": m["realtime_factor"],
            "retargeting_ms_median": m["retargeting_ms_median"],
            "controller_ms_median": m["controller_ms_median"]}


def _stats(x):
    x = 1e3 * np.asarray(x)
    return np.median(x), np.percentile(x, 95), np.max(x)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=3.0, help="recorded seconds")
    parser.add_argument("--json", metavar="FILE")
    parser.add_argument("--wall-push-seconds", type=float, default=10.0,
                        help="simulated seconds of the wall push timed for the real-time "
                             "factor (0 = skip)")
    parser.add_argument("--block", type=int, default=50,
                        help="ticks per path before switching to the next path (1 = "
                             "interleave tick by tick)")
    args = parser.parse_args(argv)

    ticks, rtf, _ = record(args.seconds)
    fast_rt = SeikoRetargetingCore()
    # The reference path: AutoDiffXd derivative, Clarabel through MathematicalProgram,
    # and the numpy model formulas (compiled=False) instead of the numba kernels.
    ref_rt = SeikoRetargetingCore(model=WholeBodyModel(compiled=False),
                                  config=RetargetingConfig(solver="clarabel",
                                                           derivative="autodiff"))
    ref_rt.qp.SetSolverOptions("clarabel", {**kClarabelReferenceOptions,
                                            "tol_gap_abs": 1e-14, "tol_gap_rel": 1e-14})
    fast_c = SeikoControllerCore()
    ref_c = SeikoControllerCore(model=WholeBodyModel(compiled=False),
                                config=ControllerConfig(solver="clarabel",
                                                        derivative="autodiff"))
    # kClarabelReferenceOptions (1e-12) stall on most Controller ticks (Clarabel
    # "InsufficientProgress", the tick then holds its state and the comparison below would
    # be against a held state); at 1e-10 it solves them (measured 249/250) and agrees with
    # daqp to ~5e-11.
    ref_c.qp.SetSolverOptions("clarabel", {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10,
                                           "tol_feas": 1e-10, "tol_ktratio": 1e-8})
    out, diff_rt, diff_c, failures = replay(ticks, fast_rt, ref_rt, fast_c, ref_c, args.block)

    print(f"{len(ticks)} recorded ticks; machine: {platform.processor() or platform.machine()}, "
          f"Python {sys.version.split()[0]}")
    print(f"{'system':24s} {'phase':12s} {'median ms':>10s} {'p95 ms':>8s} {'max ms':>8s}")
    for name, data in out.items():
        for ph in ("total",) + PHASES:
            med, p95, mx = _stats(data[ph])
            print(f"{name:24s} {ph:12s} {med:10.3f} {p95:8.3f} {mx:8.3f}")
    r_rt = np.median(out["reference_retargeting"]["total"]) / np.median(out["retargeting"]["total"])
    r_c = np.median(out["reference_controller"]["total"]) / np.median(out["controller"]["total"])
    print(f"reference / fast: retargeting {r_rt:.1f}x, controller {r_c:.1f}x")
    print(f"max |fast - reference| of the next state (ticks both solved): "
          f"retargeting {diff_rt:.2e}, "
          f"controller {diff_c:.2e} (q/offset in rad or m; wrenches in kN)")
    # A failed solve holds the state (the phases after the solve are not timed), so a
    # path that fails often is both faster and not comparable on those ticks.
    print("failed solves (state held): " + ", ".join(
        f"{name} {n}/{len(ticks)}" for name, n in failures.items()))
    print(f"closed-loop realtime factor of the recorded scenario: {rtf:.2f}")
    wp = wall_push(args.wall_push_seconds) if args.wall_push_seconds > 0 else None
    if wp is not None:
        med = {k: "n/a" if wp[k] is None else f"{wp[k]:.3f} ms"
               for k in ("retargeting_ms_median", "controller_ms_median")}
        print(f"wall push ({args.wall_push_seconds:g} s, no recording): realtime factor "
              f"{wp['realtime_factor']:.2f}, in-loop medians retargeting "
              f"{med['retargeting_ms_median']}, controller {med['controller_ms_median']}")
    result = {
        "retargeting_ms_median": _stats(out["retargeting"]["total"])[0],
        "retargeting_ms_p95": _stats(out["retargeting"]["total"])[1],
        "controller_ms_median": _stats(out["controller"]["total"])[0],
        "controller_ms_p95": _stats(out["controller"]["total"])[1],
        "reference_retargeting_ms_median": _stats(out["reference_retargeting"]["total"])[0],
        "reference_controller_ms_median": _stats(out["reference_controller"]["total"])[0],
        "realtime_factor_wall_push": None if wp is None else wp["realtime_factor"],
        "wall_push_in_loop_ms_median": wp,
        "realtime_factor_recorded_scenario": rtf,
        "max_state_difference_retargeting": diff_rt,
        "max_state_difference_controller": diff_c,
        "failed_solves": failures,
        "phases_ms_median": {name: {ph: _stats(d[ph])[0] for ph in PHASES}
                             for name, d in out.items()},
        "ticks": len(ticks),
        "block": args.block,
    }
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return result


if __name__ == "__main__":
    main()
