"""The metrics of one run that come from the simulation itself (metrics.json).

:func:`run_metrics` gathers them: the outcome of the loop (fall, heights, tilt, timing),
standing forces, torque ratios and, with the SEIKO pipeline, QP statistics, step timings,
contact switches and normal-force tracking; then the per-experiment metrics of
:func:`seiko_drake.metrics.experiment_metrics`. (The experiment metrics live in
seiko_drake.metrics; these need the station or the diagram.)
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from seiko_drake.metrics import experiment_metrics
from seiko_drake.station import RobotStation
from seiko_drake.layout import EffectorLayout

if TYPE_CHECKING:  # pragma: no cover
    from seiko_drake.diagram import BuiltScenario
    from seiko_drake.run import LoopOutcome

__all__ = ["run_metrics", "standing_metrics", "torque_metrics", "pipeline_metrics"]


def run_metrics(built: BuiltScenario, root, logs: dict, outcome: LoopOutcome) -> dict:
    """Every metric of a finished run (the content of metrics.json)."""
    scenario, station = built.scenario, built.station
    plant_ctx = station.plant_context(root)
    o = outcome
    metrics = {
        "scenario": scenario.name,
        "pipeline_enabled": bool(scenario.pipeline.enabled),
        "controller_enabled": bool(scenario.pipeline.enabled
                                   and scenario.pipeline.controller.enabled),
        "sim_time_s": o.t,
        "wall_time_s": o.wall,
        "realtime_factor": o.t / o.wall if o.wall > 0 else float("inf"),
        "error": o.error,
        "fell": o.fell_at is not None,
        "fell_at_s": o.fell_at,
        "initial_base_height_m": o.h0,
        "min_base_height_m": o.min_height,
        "max_base_tilt_deg": math.degrees(o.max_tilt),
        # at the end of the run (a fall in progress when it ends shows here)
        "final_base_drop_m": o.h0 - station.base_height(plant_ctx),
    }
    metrics.update(standing_metrics(station, logs))
    metrics.update(torque_metrics(station, logs))
    if built.pipeline is not None:
        metrics.update(pipeline_metrics(built, root, logs))
        mon = built.pipeline.health
        if mon is not None:   # every detection and action (seiko_drake.health)
            metrics["health_events"] = mon.events(mon.GetMyContextFromRoot(root))
    metrics.update(experiment_metrics(scenario, logs, fell_at_s=o.fell_at))
    return metrics


def _feet_vertical_force(station: RobotStation, logs: dict) -> np.ndarray:
    """The sum of the soles' normal forces (F/T z, the last of [torque; force]); with
    point feet only, of the feet's vertical forces: their weld reactions (effector
    frame) rotated to the world with the true plant state (evaluation only)."""
    lay = EffectorLayout.from_robot(station.robot)
    if lay.plane_names():
        return sum(logs[f"wrench_{e}"][:, 5] for e in lay.plane_names())
    plant = station.plant
    ctx = plant.CreateDefaultContext()
    frames = [plant.GetFrameByName(station.robot.effector(e).frame) for e in lay.foot_names()]
    x, nq = logs["plant_state"], plant.num_positions()
    fz = np.zeros(len(x))
    for i in range(len(x)):
        plant.SetPositions(ctx, x[i, :nq])
        fz[i] = sum(f.CalcPoseInWorld(ctx).rotation().matrix()[2] @ logs[f"wrench_{e}"][i, 3:]
                    for f, e in zip(frames, lay.foot_names()))
    return fz


def standing_metrics(station: RobotStation, logs: dict) -> dict:
    t = logs["time"]
    fz = _feet_vertical_force(station, logs)
    ctx = station.plant.CreateDefaultContext()
    weight = station.plant.CalcTotalMass(ctx) * 9.81
    late = t >= 0.5 * t[-1] if len(t) else np.zeros(0, bool)
    return {
        "robot_weight_n": float(weight),
        "sole_normal_force_sum_n_final": float(fz[-1]) if len(fz) else None,
        "sole_normal_force_sum_n_mean_2nd_half": float(fz[late].mean()) if late.any() else None,
    }


def torque_metrics(station: RobotStation, logs: dict) -> dict:
    tau = logs["joint_torque"]
    if not len(tau):
        return {"max_torque_ratio": None}
    ratio = np.abs(tau) / station.robot.effort[None, :]
    i, j = np.unravel_index(np.argmax(ratio), ratio.shape)
    return {"max_torque_ratio": float(ratio[i, j]),
            "max_torque_ratio_joint": station.robot.joint_names[j],
            "max_torque_ratio_time_s": float(logs["time"][i])}


def _diag_index(names, name):
    return list(names).index(name)


def _qp_metrics(built: BuiltScenario, root, logs: dict) -> dict:
    """QP failure and solve counts, step timings, QP solve times, Controller extremes."""
    from seiko_drake.systems.controller import DIAGNOSTICS_NAMES as CTRL_DIAG
    p = built.pipeline
    RT_DIAG = p.retargeting.diagnostics_names
    rt_d = p.retargeting.GetOutputPort("diagnostics").Eval(p.retargeting.GetMyContextFromRoot(root))
    ct_d = p.controller.GetOutputPort("diagnostics").Eval(p.controller.GetMyContextFromRoot(root))
    rt_fail = int(rt_d[_diag_index(RT_DIAG, "qp_num_failures")])
    ct_fail = int(ct_d[_diag_index(CTRL_DIAG, "qp_num_failures")])
    m: dict = {
        "qp_failures": rt_fail + ct_fail,
        "retargeting_qp_failures": rt_fail,
        "controller_qp_failures": ct_fail,
        "retargeting_qp_solves": int(rt_d[_diag_index(RT_DIAG, "qp_num_solves")]),
        "controller_qp_solves": int(ct_d[_diag_index(CTRL_DIAG, "qp_num_solves")]),
        # removals made by the unload timeout while still measured loaded
        "removals_before_unload": int(sum(
            rt_d[i] for i, n in enumerate(RT_DIAG) if n.startswith("unload_timeouts_"))),
    }
    for name, timer in built.timers.items():
        s = timer.summary_ms()
        m[f"{name}_ms_median"] = s["median"]
        m[f"{name}_ms_p95"] = s["p95"]
        m[f"{name}_ms_max"] = s["max"]
    # The QP solve alone (diagnostics' solve_time, sampled at the log period).
    for name, final, names in (("retargeting", rt_d, RT_DIAG),
                               ("controller", ct_d, CTRL_DIAG)):
        d = logs[f"{name}_diagnostics"]
        solve = d[:, _diag_index(names, "qp_solve_time")] * 1e3
        solve = solve[d[:, _diag_index(names, "qp_num_solves")] > 0]
        m[f"{name}_qp_solve_ms_median"] = float(np.median(solve)) if len(solve) else None
        m[f"{name}_qp_solve_ms_max"] = float(final[_diag_index(names, "qp_max_solve_time")] * 1e3)
    m["controller_max_abs_offset_rad"] = float(
        np.max(logs["controller_diagnostics"][:, _diag_index(CTRL_DIAG, "max_abs_offset")]))
    m["controller_min_torque_limit_ratio"] = float(
        np.min(logs["controller_diagnostics"][:, _diag_index(CTRL_DIAG, "min_torque_limit_ratio")]))
    return m


def _contact_metrics(logs: dict, layout: EffectorLayout) -> dict:
    """Contact set: final state and the switches seen in the log."""
    cs = logs["contact_state"]
    t = logs["time"]
    switches = []
    for k, e in enumerate(layout.names):
        on = cs[:, k] > 0.5
        for i in np.flatnonzero(on[1:] != on[:-1]) + 1:
            switches.append({"time_s": float(t[i]), "effector": e,
                             "enabled": bool(on[i])})
    return {"contacts_final": [e for k, e in enumerate(layout.names) if cs[-1, k] > 0.5],
            "contact_switches": sorted(switches, key=lambda s: s["time_s"])}


def _normal_force_tracking(logs: dict, ramp_s: float, layout: EffectorLayout) -> dict:
    """Normal-force tracking of each contact while enabled (after the start-up ramp)."""
    cs = logs["contact_state"]
    t = logs["time"]
    tracking = {}
    for slot in layout:
        k, e, j = slot.index, slot.name, slot.normal
        mask = (cs[:, k] > 0.5) & (t >= ramp_s)
        if not mask.any():
            continue
        err = logs["lambda_read"][mask, j] - logs["lambda_d"][mask, j]
        tracking[e] = {
            "rms_error_n": float(np.sqrt(np.mean(err ** 2))),
            "max_abs_error_n": float(np.max(np.abs(err))),
            "desired_final_n": float(logs["lambda_d"][-1, j]),
            "measured_final_n": float(logs["lambda_read"][-1, j]),
            "desired_max_n": float(np.max(logs["lambda_d"][mask, j])),
            "measured_max_n": float(np.max(logs["lambda_read"][mask, j])),
        }
    return tracking


def pipeline_metrics(built: BuiltScenario, root, logs: dict) -> dict:
    """The SEIKO pipeline's metrics (QPs, timings, contacts, normal-force tracking)."""
    m = _qp_metrics(built, root, logs)
    m.update(_contact_metrics(logs, built.layout))
    ramp = built.scenario.pipeline.retargeting.startup_ramp_s
    m["normal_force_tracking"] = _normal_force_tracking(logs, ramp, built.layout)
    return m
