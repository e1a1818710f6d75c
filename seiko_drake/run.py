"""Build the scenario's Diagram, simulate it, and write the run's outputs.

The Diagram is the station (simulated Talos) driven either by a constant default-posture
hold (``pipeline.enabled: false``) or by the SEIKO pipeline (Retargeting -> Controller ->
servos, seiko_drake.pipeline), whose command inputs come from the scenario's timeline
(:class:`~seiko_drake.timeline.CommandTimeline`, which also applies external pushes).

Outputs of ``run_scenario(..., record_dir=DIR)``:
``DIR/metrics.json``, ``DIR/config.yaml`` (the effective scenario), ``DIR/logs.npz``
(sensor signals, SEIKO signals and ground truth, one row per log sample; see
:data:`LOG_DESCRIPTIONS`), ``DIR/*.png`` plots and ``DIR/replay.html`` (a self-contained
Meshcat replay that needs no server).
"""
from __future__ import annotations

import copy
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from seiko_drake.metrics import experiment_metrics, sagittal_rate
from seiko_drake.layout import EffectorLayout
from seiko_drake.scenario import Scenario, dump_scenario
from seiko_drake.station import TalosStation
from seiko_drake.timeline import (
    CommandTimeline, ExternalPush, Push, PushTo, Velocity, body_indices_for,
)

SENSOR_LOGS = ("joint_position", "joint_velocity", "joint_torque", "imu_angular_velocity",
               "imu_orientation", "wrench_left_foot", "wrench_right_foot",
               "wrench_left_hand", "wrench_right_hand")

#: What each array of logs.npz holds (rows = samples at ``time``).
LOG_DESCRIPTIONS = {
    "time": "sample times [s]",
    "joint_position": "encoders (n), robot-description joint order",
    "joint_velocity": "encoders (n)",
    "joint_torque": "measured joint torques (n) [N m]",
    "imu_angular_velocity": "gyroscope, IMU frame (3) [rad/s]",
    "imu_orientation": "IMU attitude quaternion w x y z (4)",
    "wrench_<effector>": "raw F/T [torque; force] at the effector frame, in it (6)",
    "plant_state": "ground truth [q; v] of the plant",
    "effector_position": "ground truth effector positions, station world (4 x 3 = 12)",
    "q_d": "Retargeting desired configuration (nq, Retargeting world = initial left sole)",
    "effector_position_d": "desired effector positions from q_d, station world (12)",
    "lambda_d": "Retargeting desired wrenches (18 = [lf 6, rf 6, lh 3, rh 3])",
    "lambda_read": "measured wrenches in contact frames (18, ReadModel), same layout",
    "lambda_filtered": "complementary-filtered measured wrenches (18, eq. 13)",
    "lambda_flex": "Controller flexible-model wrenches (18)",
    "tau_d": "Retargeting desired joint torques (n)",
    "contact_state": "12 = enabled (4), disabling (4), pushing (4)",
    "servo_command": "desired_state sent to the servos (2n: theta_cmd, rate)",
    "retargeting_diagnostics": "see SeikoRetargeting.diagnostics_names",
    "controller_diagnostics": "see seiko_drake.systems.controller.DIAGNOSTICS_NAMES",
    "admittance_velocity": "EffectorAdmittance output (24)",
    "velocity_command, contact_desired, push_mode, push_force_rate": "timeline outputs",
}


class StepTimer:
    """Wall time of every call of ``obj.step`` (a timing hook on the SEIKO cores).

    The LeafSystems call ``self._core.step(...)`` in their discrete update, so replacing
    the bound method on the core instance measures the update's computation (QP build,
    solve, integration) without the input evaluation of upstream systems.
    """

    def __init__(self, obj):
        self.samples: list[float] = []
        inner = obj.step

        def step(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                self.samples.append(time.perf_counter() - t0)

        obj.step = step

    def summary_ms(self) -> dict:
        if not self.samples:
            return {"median": None, "p95": None, "max": None, "count": 0}
        s = np.asarray(self.samples) * 1e3
        return {"median": float(np.median(s)), "p95": float(np.percentile(s, 95)),
                "max": float(s.max()), "count": int(s.size)}


@dataclass
class BuiltScenario:
    scenario: Scenario
    station: TalosStation
    diagram: object
    station_system: object
    loggers: dict
    pipeline: object = None          # seiko_drake.pipeline.SeikoPipeline or None
    timeline: CommandTimeline | None = None
    timers: dict = field(default_factory=dict)

    @property
    def layout(self) -> EffectorLayout:
        """The effector layout of the scenario's robot."""
        return EffectorLayout.from_robot(self.station.robot)


def build_scenario(scenario: Scenario, *, meshcat=None) -> BuiltScenario:
    """The full Diagram of a scenario: station + (SEIKO pipeline or posture hold) +
    timeline + loggers (publish period ``scenario.log_period_s``)."""
    builder = DiagramBuilder()
    station = TalosStation(scenario.station, meshcat=meshcat)
    st = builder.AddSystem(station.diagram)
    period = scenario.log_period_s
    loggers = {}

    def log(name, port):
        loggers[name] = LogVectorOutput(port, builder, publish_period=period)

    timeline = None
    layout = EffectorLayout.from_robot(station.robot)
    if scenario.timeline:
        timeline = builder.AddSystem(CommandTimeline(
            scenario.timeline, body_indices=body_indices_for(scenario.timeline, station.plant),
            layout=layout))
        timeline.set_name("timeline")
        if timeline.has_external_pushes:
            builder.Connect(timeline.GetOutputPort("applied_spatial_force"),
                            st.GetInputPort("applied_spatial_force"))

    pipeline, timers = None, {}
    cfg = scenario.pipeline
    if cfg.enabled:
        from seiko_drake.pipeline import add_seiko_pipeline
        pipeline = add_seiko_pipeline(
            builder, st, robot=station.robot,
            retargeting=copy.deepcopy(cfg.retargeting),
            controller=copy.deepcopy(cfg.controller),
            wrench_filter=copy.deepcopy(cfg.wrench_filter),
            admittance=copy.deepcopy(cfg.admittance),
            use_admittance=cfg.use_admittance,
            initial_contacts=tuple(cfg.initial_contacts))
        rt, ctrl = pipeline.retargeting, pipeline.controller
        timers = {"retargeting": StepTimer(rt.core), "controller": StepTimer(ctrl.core)}
        if timeline is not None:
            for name in ("velocity_command", "contact_desired", "push_mode", "push_force_rate"):
                builder.Connect(timeline.GetOutputPort(name), rt.GetInputPort(name))
                log(name, timeline.GetOutputPort(name))
            builder.Connect(rt.GetOutputPort("lambda_d"), timeline.GetInputPort("lambda_d"))
        log("q_d", rt.GetOutputPort("q_d"))
        log("lambda_d", rt.GetOutputPort("lambda_d"))
        log("tau_d", rt.GetOutputPort("tau_d"))
        log("contact_state", rt.GetOutputPort("contact_state"))
        log("retargeting_diagnostics", rt.GetOutputPort("diagnostics"))
        log("lambda_flex", ctrl.GetOutputPort("lambda_flex"))
        log("controller_diagnostics", ctrl.GetOutputPort("diagnostics"))
        log("servo_command", ctrl.GetOutputPort("desired_state"))
        log("lambda_filtered", pipeline.wrench_filter.GetOutputPort("lambda_filtered"))
        for e in layout.names:
            log(f"lambda_read_{e}", pipeline.read_model.GetOutputPort(f"wrench_{e}"))
        if pipeline.admittance is not None:
            log("admittance_velocity", pipeline.admittance.GetOutputPort("admittance_velocity"))
    else:
        command = builder.AddSystem(ConstantVectorSource(station.default_desired_state()))
        command.set_name("posture_hold")
        builder.Connect(command.get_output_port(), st.GetInputPort("desired_state"))

    for name in SENSOR_LOGS:
        log(name, st.GetOutputPort(name))
    log("plant_state", st.GetOutputPort("plant_state"))
    diagram = builder.Build()
    diagram.set_name(f"seiko_drake_{scenario.name}")
    return BuiltScenario(scenario, station, diagram, st, loggers, pipeline, timeline, timers)


def graphviz(scenario: Scenario) -> str:
    built = build_scenario(scenario)
    return built.diagram.GetGraphvizString(max_depth=2)


def run_scenario(scenario: Scenario, *, meshcat=None, record_dir: str | Path | None = None,
                 progress: bool = True, duration_s: float | None = None,
                 replay: bool = True) -> dict:
    """Simulates the scenario and returns its metrics (also written to record_dir, with
    the logs, plots and, if ``replay``, a Meshcat ``replay.html``)."""
    if record_dir is not None and meshcat is None and replay:
        # Only for replay.html: Meshcat.StaticHtml needs a Meshcat, and pydrake's always
        # runs a server. Bind it to loopback on an ephemeral port (not 7000+, the live
        # view's) and drop its "listening" log line: nobody is meant to connect.
        import logging
        from pydrake.geometry import Meshcat, MeshcatParams
        drake_log, level = logging.getLogger("drake"), logging.getLogger("drake").level
        drake_log.setLevel(logging.WARNING)
        try:
            meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
        finally:
            drake_log.setLevel(level)
    built = build_scenario(scenario, meshcat=meshcat)
    station = built.station
    if meshcat is not None:
        # A three-quarter front view of the robot and the props in front of it.
        meshcat.SetCameraPose(np.array([1.7, 1.2, 1.3]), np.array([0.1, 0.0, 0.7]))
    duration = float(duration_s if duration_s is not None else scenario.duration_s)

    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    plant_ctx = station.plant.GetMyContextFromRoot(root)
    simulator.Initialize()
    if meshcat is not None and record_dir is not None:
        meshcat.StartRecording(frames_per_second=1.0 / scenario.publish_period_s,
                               set_visualizations_while_recording=True)

    h0 = station.base_height(plant_ctx)
    min_height, max_tilt, fell_at = h0, 0.0, None
    events = station.pending_load_events()
    chunk = 0.05
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=duration, unit="sim s", desc=scenario.name,
                   bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")
    wall0 = time.perf_counter()
    t = 0.0
    error = None
    while t < duration - 1e-12:
        t_next = min(duration, t + chunk)
        if events and events[0][0] <= t_next:
            t_next = max(t, events[0][0])
        try:
            simulator.AdvanceTo(t_next)
        except (RuntimeError, ValueError) as e:
            # Keep what was logged up to here: the outputs are written, the error reported.
            error = f"{type(e).__name__} at t = {root.get_time():.3f} s: {e}"
            t = root.get_time()
            break
        while events and events[0][0] <= t_next + 1e-12:
            _, body, mass = events.pop(0)
            station.attach_load(plant_ctx, body, mass)
        if bar is not None:
            bar.update(t_next - t)
        t = t_next
        h = station.base_height(plant_ctx)
        tilt = station.base_tilt(plant_ctx)
        min_height, max_tilt = min(min_height, h), max(max_tilt, tilt)
        if fell_at is None and (h0 - h > scenario.fall.base_drop_m
                                or tilt > math.radians(scenario.fall.base_tilt_deg)):
            fell_at = t
            break  # nothing useful happens after a fall
    wall = time.perf_counter() - wall0
    if bar is not None:
        bar.close()

    metrics = {
        "scenario": scenario.name,
        "pipeline_enabled": bool(scenario.pipeline.enabled),
        "controller_enabled": bool(scenario.pipeline.enabled
                                   and scenario.pipeline.controller.enabled),
        "sim_time_s": t,
        "wall_time_s": wall,
        "realtime_factor": t / wall if wall > 0 else float("inf"),
        "error": error,
        "fell": fell_at is not None,
        "fell_at_s": fell_at,
        "initial_base_height_m": h0,
        "min_base_height_m": min_height,
        "max_base_tilt_deg": math.degrees(max_tilt),
        # at the end of the run (a fall in progress when it ends shows here)
        "final_base_drop_m": h0 - station.base_height(plant_ctx),
    }
    logs = _collect_logs(built, root)
    metrics.update(_standing_metrics(station, logs))
    metrics.update(_torque_metrics(station, logs))
    if built.pipeline is not None:
        metrics.update(_pipeline_metrics(built, root, logs))
    metrics.update(experiment_metrics(scenario, logs, fell_at_s=fell_at))

    if record_dir is not None:
        out = Path(record_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        (out / "config.yaml").write_text(dump_scenario(scenario))
        np.savez_compressed(out / "logs.npz", **logs)
        _plots(out, built, logs)
        if meshcat is not None:
            meshcat.StopRecording()
            meshcat.PublishRecording()
            (out / "replay.html").write_text(meshcat.StaticHtml())
    return metrics


# -- logs -------------------------------------------------------------------------------
def _collect_logs(built: BuiltScenario, root) -> dict:
    """All logs as arrays, one row per sample, with derived effector positions."""
    raw = {name: logger.FindLog(root) for name, logger in built.loggers.items()}
    t = raw["plant_state"].sample_times()
    logs = {"time": t.copy()}
    for name, log in raw.items():
        data = log.data().T
        if len(log.sample_times()) != len(t):   # every logger shares the period
            data = data[:len(t)]
        logs[name] = data.copy()
    if built.pipeline is not None:
        logs["lambda_read"] = np.hstack([logs.pop(f"lambda_read_{e}")
                                         for e in built.layout.names])
    logs["effector_position"] = _measured_effector_positions(built.station, logs["plant_state"])
    if "q_d" in logs:
        logs["effector_position_d"] = _desired_effector_positions(built, logs["q_d"])
    return logs


def _measured_effector_positions(station: TalosStation, plant_state: np.ndarray) -> np.ndarray:
    plant = station.plant
    ctx = plant.CreateDefaultContext()
    frames = [plant.GetFrameByName(e.frame) for e in station.robot.effectors]
    nq = plant.num_positions()
    out = np.zeros((len(plant_state), 3 * len(frames)))
    for i, x in enumerate(plant_state):
        plant.SetPositions(ctx, x[:nq])
        for k, f in enumerate(frames):
            out[i, 3 * k:3 * k + 3] = f.CalcPoseInWorld(ctx).translation()
    return out


def _retargeting_origin(station: TalosStation) -> np.ndarray:
    """Station-world position of the Retargeting world's origin (the initial support
    sole: the robot's first plane contact)."""
    plant = station.plant
    ctx = plant.CreateDefaultContext()
    support = EffectorLayout.from_robot(station.robot).plane_names()[0]
    frame = plant.GetFrameByName(station.robot.effector(support).frame)
    return frame.CalcPoseInWorld(ctx).translation()


def _desired_effector_positions(built: BuiltScenario, q_d: np.ndarray) -> np.ndarray:
    model = built.pipeline.retargeting.core.model
    origin = _retargeting_origin(built.station)
    names = built.layout.names
    out = np.zeros((len(q_d), 3 * len(names)))
    for i, q in enumerate(q_d):
        model.set_configuration(q)
        for k, e in enumerate(names):
            out[i, 3 * k:3 * k + 3] = model.effector_pose(e)[1] + origin
    return out


# -- metrics ----------------------------------------------------------------------------
def _standing_metrics(station: TalosStation, logs: dict) -> dict:
    t = logs["time"]
    fz = logs["wrench_left_foot"][:, 5] + logs["wrench_right_foot"][:, 5]
    ctx = station.plant.CreateDefaultContext()
    weight = station.plant.CalcTotalMass(ctx) * 9.81
    late = t >= 0.5 * t[-1] if len(t) else np.zeros(0, bool)
    return {
        "robot_weight_n": float(weight),
        "sole_normal_force_sum_n_final": float(fz[-1]) if len(fz) else None,
        "sole_normal_force_sum_n_mean_2nd_half": float(fz[late].mean()) if late.any() else None,
    }


def _torque_metrics(station: TalosStation, logs: dict) -> dict:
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


def _pipeline_metrics(built: BuiltScenario, root, logs: dict) -> dict:
    from seiko_drake.systems.controller import DIAGNOSTICS_NAMES as CTRL_DIAG
    RT_DIAG = built.pipeline.retargeting.diagnostics_names
    p = built.pipeline
    rt_d = p.retargeting.GetOutputPort("diagnostics").Eval(p.retargeting.GetMyContextFromRoot(root))
    ct_d = p.controller.GetOutputPort("diagnostics").Eval(p.controller.GetMyContextFromRoot(root))
    rt_fail = int(rt_d[_diag_index(RT_DIAG, "qp_num_failures")])
    ct_fail = int(ct_d[_diag_index(CTRL_DIAG, "qp_num_failures")])
    m = {
        "qp_failures": rt_fail + ct_fail,
        "retargeting_qp_failures": rt_fail,
        "controller_qp_failures": ct_fail,
        "retargeting_qp_solves": int(rt_d[_diag_index(RT_DIAG, "qp_num_solves")]),
        "controller_qp_solves": int(ct_d[_diag_index(CTRL_DIAG, "qp_num_solves")]),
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

    # Contact set: final state and the switches seen in the log.
    cs = logs["contact_state"]
    t = logs["time"]
    layout = built.layout
    m["contacts_final"] = [e for k, e in enumerate(layout.names) if cs[-1, k] > 0.5]
    switches = []
    for k, e in enumerate(layout.names):
        on = cs[:, k] > 0.5
        for i in np.flatnonzero(on[1:] != on[:-1]) + 1:
            switches.append({"time_s": float(t[i]), "effector": e,
                             "enabled": bool(on[i])})
    m["contact_switches"] = sorted(switches, key=lambda s: s["time_s"])

    # Normal-force tracking of each contact while enabled (after the 2 s start-up ramp).
    ramp = built.scenario.pipeline.retargeting.startup_ramp_s
    tracking = {}
    for slot in layout:
        k, e, j = slot.index, slot.name, slot.normal
        mask = (cs[:, k] > 0.5) & (t >= ramp)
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
    m["normal_force_tracking"] = tracking
    return m


# -- plots ------------------------------------------------------------------------------
def _plots(out: Path, built: BuiltScenario, logs: dict) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    station, scenario = built.station, built.scenario
    t = logs["time"]
    if built.pipeline is None:
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for eff in station.robot.effector_names:
            axes[0].plot(t, logs[f"wrench_{eff}"][:, 5], label=f"{eff} f_z")
        axes[0].set_ylabel("measured normal force [N]")
        axes[0].legend(loc="best", fontsize=8)
        _torque_axes(axes[1], station, logs, None)
        fig.tight_layout()
        fig.savefig(out / "forces.png", dpi=100)
        plt.close(fig)
        if any(isinstance(e, ExternalPush) for e in scenario.timeline):
            _imu_plot(out, scenario, logs, plt)
        return

    cs = logs["contact_state"]
    layout = built.layout
    used = [k for k in range(layout.count) if np.any(cs[:, k] > 0.5)]
    # 1. Desired vs measured normal force of every contact that was enabled.
    fig, axes = plt.subplots(len(used), 1, figsize=(9, 2.4 * len(used) + 0.6), sharex=True,
                             squeeze=False)
    for ax, k in zip(axes[:, 0], used):
        _normal_force_axes(ax, layout.slot(k), logs)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{scenario.name}: normal forces (contact frames)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "forces.png", dpi=100)
    plt.close(fig)

    # 2. Torque ratios.
    fig, ax = plt.subplots(1, 1, figsize=(9, 4))
    _torque_axes(ax, station, logs, scenario.pipeline)
    fig.tight_layout()
    fig.savefig(out / "torque_ratios.png", dpi=100)
    plt.close(fig)

    # 3. Feet tangential (sagittal) forces: the lean of a hand push shows here.
    feet = [slot for slot in layout if slot.is_plane]
    fig, axes = plt.subplots(len(feet), 1, figsize=(9, 5), sharex=True, squeeze=False)
    for ax, slot in zip(axes[:, 0], feet):
        j = slot.offset + 3
        ax.plot(t, logs["lambda_d"][:, j], label="lambda_d f_x")
        ax.plot(t, logs["lambda_read"][:, j], label="measured f_x", alpha=0.8)
        ax.set_ylabel(f"{slot.name} f_x [N]")
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(out / "feet_tangential.png", dpi=100)
    plt.close(fig)

    # 4. Each pushing effector: its normal force vs lambda_d and the pushing flag.
    pushed = sorted({layout.index(e.effector) for e in scenario.timeline
                     if isinstance(e, (Push, PushTo))})
    for k in pushed:
        fig, ax = plt.subplots(1, 1, figsize=(9, 4))
        _normal_force_axes(ax, layout.slot(k), logs)
        push = cs[:, 2 * layout.count + k] > 0.5
        if push.any():
            ax.fill_between(t, 0, 1, where=push, transform=ax.get_xaxis_transform(),
                            color="orange", alpha=0.12, label="pushing mode")
        ax.legend(loc="best", fontsize=8)
        ax.set_xlabel("time [s]")
        fig.tight_layout()
        fig.savefig(out / f"push_{layout.names[k]}.png", dpi=100)
        plt.close(fig)

    # 5. Effectors moved by velocity commands: desired vs measured displacement from the
    #    initial position (station world frame).
    moved = sorted({layout.index(e.effector) for e in scenario.timeline
                    if isinstance(e, Velocity)})
    if moved:
        fig, axes = plt.subplots(len(moved), 1, figsize=(9, 2.8 * len(moved) + 0.4),
                                 sharex=True, squeeze=False)
        for ax, k in zip(axes[:, 0], moved):
            cols = slice(3 * k, 3 * k + 3)
            p0 = logs["effector_position"][0, cols]
            for c, axis in enumerate("xyz"):
                line, = ax.plot(t, logs["effector_position_d"][:, cols][:, c] - p0[c],
                                label=f"desired {axis}")
                ax.plot(t, logs["effector_position"][:, cols][:, c] - p0[c], "--",
                        color=line.get_color(), label=f"measured {axis}")
            ax.set_ylabel(f"{layout.names[k]} - start [m]")
            ax.legend(loc="best", fontsize=7, ncol=3)
        axes[-1, 0].set_xlabel("time [s]")
        fig.tight_layout()
        fig.savefig(out / "effector_positions.png", dpi=100)
        plt.close(fig)

    if any(isinstance(e, ExternalPush) for e in scenario.timeline):
        _imu_plot(out, scenario, logs, plt)


def _normal_force_axes(ax, slot, logs):
    t = logs["time"]
    k, j = slot.index, slot.normal
    ax.plot(t, logs["lambda_d"][:, j], label="lambda_d (desired)")
    ax.plot(t, logs["lambda_read"][:, j], label="measured", alpha=0.8)
    ax.plot(t, logs["lambda_flex"][:, j], ":", label="lambda_flex")
    on = logs["contact_state"][:, k] > 0.5
    ax.fill_between(t, 0, 1, where=on, transform=ax.get_xaxis_transform(), color="green",
                    alpha=0.06, label="enabled")
    ax.set_ylabel(f"{slot.name} f_n [N]")
    ax.legend(loc="best", fontsize=7)


def _torque_axes(ax, station, logs, pipeline_cfg):
    t = logs["time"]
    ratio = np.abs(logs["joint_torque"]) / station.robot.effort[None, :]
    ax.plot(t, ratio.max(axis=1), "k", label="max |tau|/tau_max")
    top = np.argsort(ratio.max(axis=0))[::-1][:4]
    for j in top:
        ax.plot(t, ratio[:, j], lw=0.8, label=station.robot.joint_names[j])
    if pipeline_cfg is not None and pipeline_cfg.controller.enabled:
        ax.axhline(pipeline_cfg.controller.torque_ratio, color="r", ls="--", lw=0.8,
                   label=f"trigger r = {pipeline_cfg.controller.torque_ratio}")
    ax.set_ylabel("torque ratio")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=7)


def _imu_plot(out, scenario, logs, plt):
    t = logs["time"]
    fig, ax = plt.subplots(1, 1, figsize=(9, 4))
    ax.plot(t, sagittal_rate(logs), lw=0.8, label="gyro, world y (sagittal)")
    for e in scenario.timeline:
        if isinstance(e, ExternalPush):
            ax.axvspan(e.start_s, e.start_s + e.duration_s, color="red", alpha=0.2)
    ax.set_ylabel("angular velocity [rad/s]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "imu.png", dpi=100)
    plt.close(fig)
