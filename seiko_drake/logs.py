"""What a run logs, and the logs of a finished simulation as arrays.

:data:`SENSOR_LOGS` are the station outputs every scenario logs (the pipeline's signals
are added when it is enabled, see :mod:`seiko_drake.diagram`); :data:`LOG_DESCRIPTIONS`
says what each array of ``logs.npz`` holds; :func:`collect_logs` reads the log sinks of a
simulated :class:`~seiko_drake.diagram.BuiltScenario` into those arrays, with the
effector positions derived from the logged configurations.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from seiko_drake.station import RobotStation

if TYPE_CHECKING:  # pragma: no cover
    from seiko_drake.diagram import BuiltScenario

__all__ = ["SENSOR_LOGS", "LOG_DESCRIPTIONS", "collect_logs"]

#: Station outputs every run logs (their descriptions: :data:`LOG_DESCRIPTIONS`).
#: (and the raw F/T reading ``wrench_<effector>`` of each effector of the robot)
SENSOR_LOGS = ("joint_position", "joint_velocity", "joint_torque", "imu_angular_velocity",
               "imu_orientation")

#: What each array of logs.npz holds (rows = samples at ``time``).
LOG_DESCRIPTIONS = {
    "time": "sample times [s]",
    "joint_position": "encoders (n), robot-description joint order",
    "joint_velocity": "encoders (n)",
    "joint_torque": "measured joint torques (n) [N m]",
    "imu_angular_velocity": "gyroscope, IMU frame (3) [rad/s]",
    "imu_orientation": "IMU attitude quaternion w x y z (4)",
    "wrench_<effector>": "F/T as read (station.faults included) [torque; force] at the "
                         "effector frame, in it (6)",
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




def collect_logs(built: BuiltScenario, root) -> dict:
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


def _measured_effector_positions(station: RobotStation, plant_state: np.ndarray) -> np.ndarray:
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


def _desired_effector_positions(built: BuiltScenario, q_d: np.ndarray) -> np.ndarray:
    """Effector positions of the Retargeting's q_d (its world M: the initial support
    sole) in the station world W, through X_WM of :meth:`RobotStation.model_world_in_scene`."""
    model = built.pipeline.retargeting.core.model
    X_WM = built.station.model_world_in_scene(model)
    R_WM, p_WM = X_WM[:3, :3], X_WM[:3, 3]
    names = built.layout.names
    out = np.zeros((len(q_d), 3 * len(names)))
    for i, q in enumerate(q_d):
        model.set_configuration(q)
        for k, e in enumerate(names):
            out[i, 3 * k:3 * k + 3] = R_WM @ model.effector_pose(e)[1] + p_WM
    return out

