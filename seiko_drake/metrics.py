"""The experiments' metrics (paper Figs. 3-7), computed from a run's logs.

See docs/results.md#paper-figures.

Each function takes the scenario and the logs of :func:`seiko_drake.run.run_scenario`
(one row per log sample, every ``scenario.log_period_s``) and returns plain JSON-able
values. They apply to any scenario whose timeline holds the events they measure, not to
scenario names:

* :func:`push_metrics` (pushing mode, Fig. 3): the pushed hand's normal force against
  lambda_d over the plateau, and the feet's sagittal tangential force tracking;
* :func:`contact_switch_metrics` (Fig. 4): the measured vertical force rate of the feet
  while the load is transferred, and the touchdown peak of a re-placed foot;
* :func:`damping_metrics` (Fig. 5): the logarithmic decrement after each torso push;
* :func:`reach_metrics` (Fig. 6): how far each velocity-driven free effector went.

Only sensor-side signals are used for "measured": ``lambda_read`` (the ReadModel's
wrenches from the F/T sensors and joint torques) and the gyroscope; the effector
positions come from the plant state (what a motion-capture system would give), and are
used only for the reach distance.
"""

import math

import numpy as np

from seiko_drake.layout import EffectorLayout
from seiko_drake.timeline import Contact, ExternalPush, Push, PushTo, Velocity


def _robot(scenario, robot=None):
    """The scenario's robot description: ``robot`` if given (:func:`experiment_metrics`
    reads the robot file once for every metric family), else read from
    ``scenario.station.robot_file``."""
    if robot is not None:
        return robot
    from seiko_drake.robot import load_robot_description
    return load_robot_description(scenario.station.robot_file or None)


def _rms(x: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(x ** 2))) if len(x) else None


def _slope(t: np.ndarray, y: np.ndarray, window_s: float) -> np.ndarray:
    """Least-squares slope of y over a centred window of window_s (a derivative robust
    to the F/T noise and the 10 ms log period); NaN where the window is cut by an end."""
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    h = max(1, int(round(0.5 * window_s / dt)))
    out = np.full(len(y), np.nan)
    k = np.arange(-h, h + 1) * dt
    if len(y) > 2 * h:
        # sum_j k_j y[i + j] for every full window (a correlation: convolve with k reversed)
        out[h:len(y) - h] = np.convolve(y, k[::-1], mode="valid") / float(k @ k)
    return out


# -- Fig. 3: pushing mode -----------------------------------------------------------------
def push_metrics(scenario, logs: dict, *, plateau_tolerance_n: float = 0.5,
                 robot=None) -> dict:
    """Hand normal-force tracking in pushing mode (paper Fig. 3).

    For the first pushed effector: ``push_force_target_n`` (the largest ``!PushTo``
    target, or the largest lambda_d reached under ``!Push``), ``push_force_rms_error_n``
    (measured normal force minus lambda_d, RMS over the **plateau**: pushing mode on and
    lambda_d within ``plateau_tolerance_n`` of the target), the same over the whole
    pushing interval (ramps included), and ``foot_tangential_rms_error_n`` (left foot
    sagittal tangential force, measured minus lambda_d, RMS over the pushing interval;
    both feet in ``foot_tangential_rms_error_n_per_foot``).
    """
    events = [e for e in scenario.timeline if isinstance(e, (Push, PushTo))]
    if not events or "lambda_read" not in logs:
        return {}
    eff = events[0].effector
    robot = _robot(scenario, robot)
    lay = EffectorLayout.from_robot(robot)
    k = lay.index(eff)
    j = lay.slot(k).normal
    t = logs["time"]
    lam_d, lam = logs["lambda_d"], logs["lambda_read"]
    pushing = logs["contact_state"][:, 2 * lay.count + k] > 0.5
    targets = [e.target_n for e in events if isinstance(e, PushTo) and e.effector == eff]
    target = max(targets) if targets else float(np.max(lam_d[pushing, j], initial=0.0))
    plateau = pushing & (np.abs(lam_d[:, j] - target) <= plateau_tolerance_n)
    err = lam[:, j] - lam_d[:, j]
    out = {
        "push_effector": eff,
        "push_force_target_n": float(target),
        "push_force_rms_error_n": _rms(err[plateau]),
        "push_force_plateau_s": float(np.count_nonzero(plateau) * np.median(np.diff(t))),
        "push_force_plateau_mean_measured_n": (float(np.mean(lam[plateau, j]))
                                               if plateau.any() else None),
        "push_force_rms_error_whole_push_n": _rms(err[pushing]),
        "push_force_max_abs_error_whole_push_n": (float(np.max(np.abs(err[pushing])))
                                                  if pushing.any() else None),
    }
    true_n = _true_point_normal_force(robot, logs, eff)
    if true_n is not None:
        # Against the simulator's contact force (the weld reaction at the hand frame;
        # evaluation only): with wrenches estimated from joint torques, lambda_read is the
        # estimate the Controller tracks, this is what the wall received.
        err_true = true_n - lam_d[:, j]
        out["push_force_rms_error_true_n"] = _rms(err_true[plateau])
        out["push_force_plateau_mean_true_n"] = (float(np.mean(true_n[plateau]))
                                                 if plateau.any() else None)
    per_foot = {}
    feet = lay.foot_names()
    for foot in feet:
        # f_x of a sole's frame (x = the foot's forward direction), of a point foot's
        # contact frame: sagittal.
        i = lay.slot(foot).force.start
        per_foot[foot] = _rms(lam[pushing, i] - lam_d[pushing, i])
    out["foot_tangential_rms_error_n"] = per_foot[feet[0]] if feet else None
    out["foot_tangential_rms_error_n_per_foot"] = per_foot
    return out


def _true_point_normal_force(robot, logs: dict, eff: str) -> np.ndarray | None:
    """The normal force of point contact ``eff`` in its contact frame from the station's
    weld reaction ``wrench_<eff>`` (effector frame) rotated with the TRUE plant state
    (evaluation only); None if the logs lack them or ``eff`` is a plane contact."""
    if f"wrench_{eff}" not in logs or "plant_state" not in logs:
        return None
    from seiko_drake.model import WholeBodyModel
    if robot.effector(eff).type != "point":
        return None
    model = WholeBodyModel(robot)
    R_CW = model.contact_frame_rotation(eff).T
    x, w = logs["plant_state"], logs[f"wrench_{eff}"]
    out = np.empty(len(w))
    for i in range(len(w)):
        R_WE, _ = model.effector_pose(eff, x[i, :model.nq])
        out[i] = (R_CW @ (R_WE @ w[i, 3:]))[2]
    return out


# -- Fig. 4: contact switch -----------------------------------------------------------------
def _fired_index(logs: dict, enabled: np.ndarray, k: int, enable: bool,
                 i_from: int) -> int | None:
    """The sample at which a conditional Contact of effector k took effect: the first
    change of ``contact_desired`` to the request at or after ``i_from`` (the events of one
    effector fire in order; the previous one's sample + 1), else, without that log, for
    an enable the contact's first rising edge. None if it never fired. A release may
    still be under way at time_s, and a chain's events share it."""
    i_from = max(i_from, 1)
    if "contact_desired" in logs:
        col = logs["contact_desired"][:, k] == (1.0 if enable else 0.0)
    elif enable:
        col = enabled
    else:
        return i_from
    hit = np.flatnonzero(col[i_from:] & ~col[i_from - 1:-1])
    return None if not len(hit) else i_from + int(hit[0])


def contact_switch_metrics(scenario, logs: dict, *, slope_window_s: float = 0.5,
                           settle_rate_n_per_s: float = 1.0,
                           lift_threshold_n: float = 5.0, robot=None) -> dict:
    """Vertical force rates while a foot's load is transferred (paper Fig. 4).

    Transfer windows: for each foot ``!Contact`` event, from its time (a conditional
    enable's, ``when:``, from when it took effect) until the
    Retargeting finished the transfer: for a disable, the sample at which the foot left
    the contact set; for an enable, the first sample after which lambda_d of that foot
    changes by less than ``settle_rate_n_per_s``. In those windows the measured normal
    force of **each** foot (the load goes to the other one) is differentiated by a
    least-squares slope over ``slope_window_s`` (0.5 s: the F/T noise and touchdown
    ringing are not the transfer) and ``max_vertical_force_rate_n_per_s`` gives the
    largest |rate| per foot; the same for lambda_d in ``..._desired``.

    ``touchdown_peak_force_n`` (per re-placed foot): the largest measured normal force
    between its first lift-off after the disable (measured below ``lift_threshold_n``)
    and its re-enable: the impact of lowering it onto the ground.
    """
    robot = _robot(scenario, robot)
    lay = EffectorLayout.from_robot(robot)
    feet = lay.foot_names()
    events = sorted([e for e in scenario.timeline
                     if isinstance(e, Contact) and e.effector in feet],
                    key=lambda e: e.time_s)
    if not events or "lambda_read" not in logs:
        return {}
    t = logs["time"]
    enabled = logs["contact_state"][:, :lay.count] > 0.5
    lam_d, lam = logs["lambda_d"], logs["lambda_read"]
    windows: list[dict] = []
    after = np.full(lay.count, -1)     # the sample at which each effector's last event began
    for e in events:
        k = lay.index(e.effector)
        i0 = int(np.searchsorted(t, e.time_s))
        if i0 >= len(t):
            continue
        if getattr(e, "when", None) is not None:
            fired = _fired_index(logs, enabled[:, k], k, e.enable, max(i0, after[k] + 1))
            if fired is None:
                continue
            i0 = fired
        after[k] = i0
        if not e.enable:
            i1 = _disable_window_end(t, enabled[:, k], i0)
        else:
            i1 = _enable_window_end(t, lam_d[:, lay.slot(k).normal], i0, settle_rate_n_per_s)
        windows.append({"effector": e.effector, "enable": bool(e.enable),
                        "start_s": float(t[i0]), "end_s": float(t[i1]), "i": (i0, i1)})
    rates, rates_d, rates_true = {}, {}, {}
    for foot in feet:
        j = lay.slot(foot).normal
        rates[foot] = _max_rate_in_windows(t, lam[:, j], windows, slope_window_s)
        rates_d[foot] = _max_rate_in_windows(t, lam_d[:, j], windows, slope_window_s)
        # The station's weld reaction at the sole (evaluation only; the sole frame is
        # the plane contact's frame; a point foot's rotated to its contact frame with
        # the true state): the true rate when lambda_read is estimated.
        true_n = logs[f"wrench_{foot}"][:, 5] if lay.slot(foot).is_plane and \
            f"wrench_{foot}" in logs else _true_point_normal_force(robot, logs, foot)
        if true_n is not None:
            rates_true[foot] = _max_rate_in_windows(t, true_n, windows, slope_window_s)
    extra = {"max_vertical_force_rate_n_per_s_true": rates_true} if rates_true else {}
    return {
        **extra,
        "transfer_windows": [{k: v for k, v in w.items() if k != "i"} for w in windows],
        "max_vertical_force_rate_n_per_s": rates,
        "max_vertical_force_rate_n_per_s_desired": rates_d,
        "touchdown_peak_force_n": _touchdown_peaks(events, lay, t, lam, lift_threshold_n),
    }


def _disable_window_end(t: np.ndarray, enabled: np.ndarray, i0: int) -> int:
    """End of a disable's transfer: the first sample from i0 with the foot out of contact."""
    off = np.flatnonzero(~enabled[i0:])
    return i0 + int(off[0]) if len(off) else len(t) - 1


def _enable_window_end(t: np.ndarray, lam_d_n: np.ndarray, i0: int,
                       settle_rate_n_per_s: float) -> int:
    """End of an enable's transfer: where lambda_d's normal force first settles after i0."""
    rate_d = np.abs(np.gradient(lam_d_n, t))
    moving = np.flatnonzero(rate_d[i0:] > settle_rate_n_per_s)
    i1 = min(len(t) - 1, i0 + int(moving[-1]) + 1) if len(moving) else i0
    # Only the first settling: stop at the first quiet half second.
    quiet = int(round(0.5 / np.median(np.diff(t))))
    for i in range(i0, i1):
        if np.all(rate_d[i:i + quiet] <= settle_rate_n_per_s):
            return max(i, i0 + 1)
    return i1


def _max_rate_in_windows(t: np.ndarray, f: np.ndarray, windows: list[dict],
                         slope_window_s: float) -> float:
    """Largest |slope| of the force f within the transfer windows (0 where none is finite)."""
    r = np.abs(_slope(t, f, slope_window_s))
    best = 0.0
    for w in windows:
        i0, i1 = w["i"]
        seg = r[i0:i1 + 1]
        if np.isfinite(seg).any():
            best = max(best, float(np.nanmax(seg)))
    return best


def _touchdown_peaks(events: list, lay, t: np.ndarray, lam: np.ndarray,
                     lift_threshold_n: float) -> dict:
    """Per re-enabled foot: the peak normal force from its lift-off to its re-enable."""
    touchdown = {}
    for e in events:
        if not e.enable:
            continue
        j = lay.slot(e.effector).normal
        before = [d for d in events if d.effector == e.effector and not d.enable
                  and d.time_s < e.time_s]
        if not before:
            continue
        i_off = int(np.searchsorted(t, before[-1].time_s))
        i_on = int(np.searchsorted(t, e.time_s))
        lifted = np.flatnonzero(lam[i_off:i_on, j] < lift_threshold_n)
        if not len(lifted):
            continue
        i_lift = i_off + int(lifted[0])
        touchdown[e.effector] = float(np.max(lam[i_lift:i_on + 1, j]))
    return touchdown


# -- Fig. 5: damping ----------------------------------------------------------------------
def damping_metrics(scenario, logs: dict) -> dict:
    """Logarithmic decrement of the sagittal (world y) IMU angular velocity after each
    external push (paper Fig. 5): delta = 2 mean ln(|w_i| / |w_i+1|) over
    successive extrema (half periods), the first four above 10 % of the first one.
    ``log_decrement`` is the median over the pushes (``kd``: the Controller's Kd)."""
    pushes = sorted([e for e in scenario.timeline if isinstance(e, ExternalPush)],
                    key=lambda e: e.start_s)
    if not pushes:
        return {}
    t = logs["time"]
    w = sagittal_rate(logs)
    deltas, peaks = [], []
    for i, e in enumerate(pushes):
        t0 = e.start_s + e.duration_s
        t1 = pushes[i + 1].start_s if i + 1 < len(pushes) else t[-1]
        t1 = min(t1, t0 + 3.0)
        mask = (t >= t0) & (t < t1)
        delta, peak = log_decrement(w[mask])
        peaks.append(peak)
        if delta is not None:
            deltas.append(delta)
    ctrl = scenario.pipeline.controller
    out = {"push_count": len(pushes),
           "kd": float(ctrl.Kd) if scenario.pipeline.enabled and ctrl.enabled else None,
           "push_peak_sagittal_rate_rad_s": [float(p) if p is not None else None for p in peaks],
           "log_decrement_per_push": [float(d) for d in deltas]}
    if deltas:
        d = np.asarray(deltas)
        out.update({"log_decrement": float(np.median(d)),
                    "log_decrement_median": float(np.median(d)),
                    "log_decrement_p20": float(np.percentile(d, 20)),
                    "log_decrement_p80": float(np.percentile(d, 80)),
                    "damping_ratio_median": float(np.median(d / np.sqrt(4 * np.pi ** 2 + d ** 2)))})
    else:
        out["log_decrement"] = out["log_decrement_median"] = None
    return out


def sagittal_rate(logs: dict) -> np.ndarray:
    """The gyroscope rotated to world, its y (pitch, sagittal-plane) component."""
    from seiko_drake.se3 import quat_to_rotation
    w_I = logs["imu_angular_velocity"]
    q = logs["imu_orientation"]
    return np.array([(quat_to_rotation(qi) @ wi)[1] for qi, wi in zip(q, w_I)])


def log_decrement(w: np.ndarray):
    """(delta, first peak) of a decaying oscillation; delta None with < 2 usable peaks."""
    if len(w) < 5:
        return None, None
    # Local extrema of the signal (sign changes of its difference).
    d = np.diff(w)
    idx = np.flatnonzero(np.sign(d[1:]) != np.sign(d[:-1])) + 1
    if not len(idx):
        return None, float(np.max(np.abs(w)))
    amps = np.abs(w[idx])
    first = int(np.argmax(amps))
    amps = amps[first:]
    signs = np.sign(w[idx][first:])
    # Keep alternating-sign extrema (one per half period), the largest of each run.
    seq: list = []
    for a, s in zip(amps, signs):
        if seq and seq[-1][1] == s:
            if a > seq[-1][0]:
                seq[-1] = (a, s)
        else:
            seq.append((a, s))
    a = np.array([x[0] for x in seq])
    peak = float(a[0])
    a = a[a > 0.1 * peak][:5]
    if len(a) < 2:
        return None, peak
    return float(2.0 * np.mean(np.log(a[:-1] / a[1:]))), peak


# -- Fig. 6: reach --------------------------------------------------------------------------
def reach_metrics(scenario, logs: dict, *, upright_tilt_deg: float = 30.0,
                  fell_at_s: float | None = None, fall_onset_s: float = 1.0,
                  robot=None) -> dict:
    """How far each velocity-driven free effector went (paper Fig. 6).

    For each effector with ``!Velocity`` events and never in contact: the largest
    displacement of its measured position from the start of its first motion, along
    that motion's direction (``effector_reach_m``, and ``..._desired`` for the
    Retargeting's); ``hand_reach_m`` is the largest over the hands. Only samples up to
    the first one whose base tilt exceeds ``upright_tilt_deg`` count: a robot falling
    forward does not "reach" (the Retargeting itself pitches the base ~20 deg in the
    far reach, so the threshold sits between that and the 45 deg fall criterion), and,
    for a run that fell at ``fell_at_s``, only those up to ``fall_onset_s`` before it
    (measured: the far reach's topple takes ~1 s from its last balanced posture).
    """
    vel = [e for e in scenario.timeline if isinstance(e, Velocity)
           and np.linalg.norm(e.twist[3:]) > 0]
    if not vel or "effector_position" not in logs:
        return {}
    t = logs["time"]
    n_up = len(t)
    if "plant_state" in logs:
        from seiko_drake.se3 import quat_to_rotation
        cos_tilt = np.array([quat_to_rotation(q)[2, 2] for q in logs["plant_state"][:, :4]])
        over = np.flatnonzero(cos_tilt < math.cos(math.radians(upright_tilt_deg)))
        n_up = int(over[0]) if len(over) else len(t)
    if fell_at_s is not None:
        n_up = min(n_up, int(np.searchsorted(t, fell_at_s - fall_onset_s)))
    state = logs.get("contact_state")
    reach, reach_d = {}, {}
    lay = EffectorLayout.from_robot(_robot(scenario, robot))
    for eff in dict.fromkeys(e.effector for e in vel):
        k = lay.index(eff)
        if state is not None and np.any(state[:, k] > 0.5):
            continue
        first = min((e for e in vel if e.effector == eff), key=lambda e: e.start_s)
        u = np.asarray(first.twist[3:], float)
        u /= np.linalg.norm(u)
        i0 = int(np.searchsorted(t, first.start_s))
        if i0 >= n_up:
            continue
        p = logs["effector_position"][:n_up, 3 * k:3 * k + 3]
        reach[eff] = float(np.max((p[i0:] - p[i0]) @ u))
        if "effector_position_d" in logs:
            p_d = logs["effector_position_d"][:n_up, 3 * k:3 * k + 3]
            reach_d[eff] = float(np.max((p_d[i0:] - p_d[i0]) @ u))
    hands = [reach[e] for e in reach if e.endswith("hand")]
    out: dict = {"effector_reach_m": reach, "effector_reach_m_desired": reach_d}
    if hands:
        out["hand_reach_m"] = max(hands)
    return out


def experiment_metrics(scenario, logs: dict, *, fell_at_s: float | None = None) -> dict:
    """All the experiment metrics that apply to this scenario's timeline (the robot
    file read once)."""
    robot = _robot(scenario)
    out = {}
    out.update(push_metrics(scenario, logs, robot=robot))
    out.update(contact_switch_metrics(scenario, logs, robot=robot))
    out.update(damping_metrics(scenario, logs))
    out.update(reach_metrics(scenario, logs, fell_at_s=fell_at_s, robot=robot))
    return out


__all__ = ["push_metrics", "contact_switch_metrics", "damping_metrics", "reach_metrics",
           "experiment_metrics", "sagittal_rate", "log_decrement"]
