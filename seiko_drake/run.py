"""Build the scenario's Diagram, simulate it, and write the run's outputs.

Outputs of ``run_scenario(..., record_dir=DIR)``:
``DIR/metrics.json``, ``DIR/config.yaml`` (the effective scenario), ``DIR/logs.npz``
(sensor signals and ground truth, one row per log sample), ``DIR/*.png`` plots and
``DIR/replay.html`` (a self-contained Meshcat replay that needs no server).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from seiko_drake.scenario import Scenario, dump_scenario
from seiko_drake.station import TalosStation

SENSOR_LOGS = ("joint_position", "joint_velocity", "joint_torque", "imu_angular_velocity",
               "wrench_left_foot", "wrench_right_foot", "wrench_left_hand",
               "wrench_right_hand")


@dataclass
class BuiltScenario:
    scenario: Scenario
    station: TalosStation
    diagram: object
    station_system: object
    loggers: dict


def build_scenario(scenario: Scenario, *, meshcat=None) -> BuiltScenario:
    """The full Diagram of a scenario.

    Today the command source is the default posture held by the servos; the SEIKO
    Retargeting and Controller systems plug in between the sensors and ``desired_state``.
    """
    builder = DiagramBuilder()
    station = TalosStation(scenario.station, meshcat=meshcat)
    st = builder.AddSystem(station.diagram)
    command = builder.AddSystem(ConstantVectorSource(station.default_desired_state()))
    command.set_name("posture_hold")
    builder.Connect(command.get_output_port(), st.GetInputPort("desired_state"))
    loggers = {}
    for name in SENSOR_LOGS:
        loggers[name] = LogVectorOutput(st.GetOutputPort(name), builder,
                                        publish_period=scenario.log_period_s)
    loggers["plant_state"] = LogVectorOutput(st.GetOutputPort("plant_state"), builder,
                                             publish_period=scenario.log_period_s)
    diagram = builder.Build()
    diagram.set_name(f"seiko_drake_{scenario.name}")
    return BuiltScenario(scenario, station, diagram, st, loggers)


def graphviz(scenario: Scenario) -> str:
    built = build_scenario(scenario)
    return built.diagram.GetGraphvizString(max_depth=2)


def run_scenario(scenario: Scenario, *, meshcat=None, record_dir: str | Path | None = None,
                 progress: bool = True, duration_s: float | None = None) -> dict:
    """Simulates the scenario and returns its metrics (also written to record_dir)."""
    if record_dir is not None and meshcat is None:
        from pydrake.geometry import Meshcat
        meshcat = Meshcat()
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
    while t < duration - 1e-12:
        t_next = min(duration, t + chunk)
        if events and events[0][0] <= t_next:
            t_next = max(t, events[0][0])
        simulator.AdvanceTo(t_next)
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
        "sim_time_s": t,
        "wall_time_s": wall,
        "realtime_factor": t / wall if wall > 0 else float("inf"),
        "fell": fell_at is not None,
        "fell_at_s": fell_at,
        "initial_base_height_m": h0,
        "min_base_height_m": min_height,
        "max_base_tilt_deg": math.degrees(max_tilt),
    }
    logs = {name: logger.FindLog(root) for name, logger in built.loggers.items()}
    metrics.update(_standing_metrics(station, logs))

    if record_dir is not None:
        out = Path(record_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        (out / "config.yaml").write_text(dump_scenario(scenario))
        arrays = {"time": logs["plant_state"].sample_times()}
        for name, log in logs.items():
            arrays[name] = log.data().T
        np.savez_compressed(out / "logs.npz", **arrays)
        _plots(out, station, logs)
        if meshcat is not None:
            meshcat.StopRecording()
            meshcat.PublishRecording()
            (out / "replay.html").write_text(meshcat.StaticHtml())
    return metrics


def _standing_metrics(station: TalosStation, logs: dict) -> dict:
    t = logs["wrench_left_foot"].sample_times()
    fz = logs["wrench_left_foot"].data()[5] + logs["wrench_right_foot"].data()[5]
    ctx = station.plant.CreateDefaultContext()
    weight = station.plant.CalcTotalMass(ctx) * 9.81
    late = t >= 0.5 * t[-1] if len(t) else np.zeros(0, bool)
    return {
        "robot_weight_n": float(weight),
        "sole_normal_force_sum_n_final": float(fz[-1]) if len(fz) else None,
        "sole_normal_force_sum_n_mean_2nd_half": float(fz[late].mean()) if late.any() else None,
    }


def _plots(out: Path, station: TalosStation, logs: dict) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for eff in station.robot.effector_names:
        log = logs[f"wrench_{eff}"]
        axes[0].plot(log.sample_times(), log.data()[5], label=f"{eff} f_z")
    axes[0].set_ylabel("measured normal force [N]")
    axes[0].legend(loc="best", fontsize=8)
    log = logs["joint_torque"]
    ratio = np.abs(log.data()) / station.robot.effort[:, None]
    axes[1].plot(log.sample_times(), ratio.max(axis=0), label="max |tau|/tau_max")
    axes[1].set_ylabel("torque ratio")
    axes[1].set_xlabel("time [s]")
    axes[1].legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "forces.png", dpi=100)
    plt.close(fig)
