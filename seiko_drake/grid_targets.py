"""The grid's trial targets: seeded directions and, with ``reach: edge``, the edge of
feasibility probed with the Retargeting alone (:func:`edge_reach`); ``OUT/targets.csv``."""
import csv
import dataclasses
import functools
import math
from pathlib import Path

import numpy as np

from seiko_drake.campaign import trial_rng
from seiko_drake.errors import ConfigError
from seiko_drake.grid_config import GridConfig, TrialProtocol

__all__ = ["EdgeReach", "edge_reach", "protocol_edge_reach", "trial_target",
           "seeded_target", "TARGET_COLUMNS", "write_targets_csv", "read_targets_csv"]


@dataclasses.dataclass(frozen=True)
class EdgeReach:
    """Where the Retargeting alone (its unloaded model and its own constraints) stops a
    hand driven along a direction: the edge of feasibility of the robustness grid (paper
    Fig. 7, docs/decisions.md#grid-edge-of-feasibility)."""
    reach_m: float           # the hand's largest progress along the direction
    stalled: bool            # it had stopped (< 10 % of the probe speed over the last 0.5 s)
    max_torque_ratio: float  # max |tau_d| / URDF effort at the end (the Retargeting's
    max_torque_joint: str    # own bound is retargeting.torque_limit_ratio, 0.65)
    qp_failures: int


@functools.lru_cache(maxsize=128)
def edge_reach(base_scenario: str, direction: tuple, *, effector: str = "left_hand",
               start_s: float = 2.5, speed_m_s: float = 0.1,
               max_m: float = 1.0) -> EdgeReach:
    """Drives ``effector`` of the base scenario's Retargeting (no plant, no Controller:
    the planner alone, as configured in ``pipeline.retargeting``, from its initial
    double-support state) along the unit ``direction`` at ``speed_m_s`` for ``max_m``,
    after ``start_s`` at rest (its start ramp), and returns how far the hand got.

    Deterministic (the Retargeting is a pure function of its commands); ~3 s for 1 m at
    10 cm/s. The hand stops where the Retargeting's constraints bind: measured for the
    grid's directions, the hip pitch joints at its 0.65 torque bound with the arm
    stretched, 0.64-0.74 m from the start (diagrams/grids/grid_base.yaml).
    """
    from seiko_drake.model import WholeBodyModel
    from seiko_drake.retargeting import SeikoRetargetingCore
    from seiko_drake.robot import load_robot_description
    from seiko_drake.scenario import load_scenario
    if not (speed_m_s > 0 and max_m > 0 and start_s >= 0):
        raise ConfigError(f"edge_reach: needs speed_m_s > 0, max_m > 0, start_s >= 0, got "
                          f"{speed_m_s!r}, {max_m!r}, {start_s!r}")
    u = np.asarray(direction, float)
    if u.shape != (3,) or not abs(np.linalg.norm(u) - 1.0) < 1e-6:
        raise ConfigError(f"edge_reach: direction must be a unit 3-vector, got {direction!r}")
    sc = load_scenario(base_scenario)
    model = WholeBodyModel(load_robot_description(sc.station.robot_file or None))
    core = SeikoRetargetingCore(model, sc.pipeline.retargeting)
    if effector not in core.layout.names:
        raise ConfigError(f"edge_reach: unknown effector {effector!r}; known: "
                          f"{list(core.layout.names)}")
    s = core.initial_state(contacts=sc.pipeline.initial_contacts)
    k, dt = core.layout.index(effector), core.dt
    cmd = core.zero_command()
    failures = 0
    for _ in range(round(start_s / dt)):
        s, info = core.step(s, cmd)
        failures += not info.success
    model.set_configuration(s.q)
    p0 = model.effector_pose(effector)[1].copy()
    cmd.velocity[k, 3:] = speed_m_s * u
    every = max(1, round(0.1 / dt))       # a progress sample every 0.1 s
    along = [0.0]
    for i in range(round(max_m / speed_m_s / dt)):
        s, info = core.step(s, cmd)
        failures += not info.success
        if (i + 1) % every == 0:
            model.set_configuration(s.q)
            along.append(float((model.effector_pose(effector)[1] - p0) @ u))
    window = min(5, len(along) - 1)       # the last 0.5 s
    stalled = along[-1] - along[-1 - window] < 0.1 * speed_m_s * window * every * dt
    ratio = np.abs(s.tau) / model.effort
    j = int(np.argmax(ratio))
    return EdgeReach(max(along), bool(stalled), float(ratio[j]), model.joint_names[j],
                     int(failures))


def protocol_edge_reach(p: TrialProtocol, direction, base_scenario) -> EdgeReach:
    """:func:`edge_reach` along ``direction`` with the protocol's probe settings."""
    unit = tuple(float(x) for x in np.asarray(direction, float) / np.linalg.norm(direction))
    return edge_reach(str(base_scenario), unit, effector=p.effector, start_s=p.start_s,
                      speed_m_s=p.edge_probe_speed_cm_s / 100.0, max_m=p.edge_probe_max_m)


def trial_target(cfg: GridConfig, trial: int, base_scenario: str | Path | None = None
                 ) -> tuple[float, tuple]:
    """Distance and unit direction of trial ``trial`` (the same in every cell).

    ``protocol.reach == "edge"`` needs ``base_scenario`` (the Retargeting probed by
    :func:`edge_reach`); the random draws are the same in both modes, so a trial index
    has the same direction either way.
    """
    d, u, _edge = _trial_target_and_edge(cfg, trial, base_scenario)
    return d, u


def seeded_target(cfg: GridConfig, trial: int) -> tuple[float, tuple]:
    """Trial ``trial``'s seeded draws (:func:`~seiko_drake.campaign.trial_rng`): the
    ``reach: uniform`` distance and the direction."""
    p = cfg.protocol
    rng = trial_rng(cfg.seed, trial)
    d = float(rng.uniform(p.distance_m[0], p.distance_m[1]))
    yaw = math.radians(float(rng.uniform(-p.yaw_spread_deg, p.yaw_spread_deg)))
    pitch = math.radians(float(rng.uniform(-p.pitch_spread_deg, p.pitch_spread_deg)))
    u = np.asarray(p.direction, float) / np.linalg.norm(p.direction)
    # Rotate the nominal direction by yaw about world z, then tilt it by pitch (up/down).
    cz, sz = math.cos(yaw), math.sin(yaw)
    u = np.array([cz * u[0] - sz * u[1], sz * u[0] + cz * u[1], u[2]])
    horiz = math.hypot(u[0], u[1])
    elev = math.atan2(u[2], horiz) + pitch
    az = math.atan2(u[1], u[0])
    u = np.array([math.cos(elev) * math.cos(az), math.cos(elev) * math.sin(az),
                  math.sin(elev)])
    return d, tuple(round(float(x), 9) for x in u)


def _trial_target_and_edge(cfg: GridConfig, trial: int, base_scenario
                           ) -> tuple[float, tuple, EdgeReach | None]:
    """:func:`trial_target` and, with ``reach: edge``, the probe it used (else None)."""
    p = cfg.protocol
    d, u = seeded_target(cfg, trial)
    edge = None
    if p.reach == "edge":
        if base_scenario is None:
            raise ConfigError("trial_target: protocol.reach 'edge' needs the base scenario")
        edge = protocol_edge_reach(p, u, base_scenario)
        if edge.qp_failures:
            raise RuntimeError(f"trial {trial}: the edge probe's Retargeting QP failed "
                               f"{edge.qp_failures} times")
        d = round(edge.reach_m - p.edge_margin_m, 4)
        if d <= 0:
            raise ConfigError(f"trial {trial}: the edge of feasibility along {u} is "
                              f"{edge.reach_m:.3f} m, not beyond edge_margin_m")
    return d, u, edge


TARGET_COLUMNS = ("trial", "distance_m", "direction_x", "direction_y", "direction_z",
                  "edge_reach_m", "edge_stalled", "edge_max_torque_ratio",
                  "edge_max_torque_joint")


def write_targets_csv(path: Path, cfg: GridConfig, base_scenario: str | Path
                      ) -> list[tuple[float, tuple]]:
    """One row per trial index: its target and, with ``reach: edge``, what the probe
    found (the edge reach and the Retargeting's most loaded joint there). Returns the
    targets ``[(distance, direction)]`` by trial index."""
    targets = []
    with Path(path).open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=TARGET_COLUMNS)
        w.writeheader()
        for i in range(cfg.trials_per_cell):
            d, u, e = _trial_target_and_edge(cfg, i, base_scenario)
            targets.append((d, u))
            row = {"trial": i, "distance_m": d, "direction_x": u[0], "direction_y": u[1],
                   "direction_z": u[2]}
            if e is not None:
                row.update(edge_reach_m=round(e.reach_m, 4), edge_stalled=int(e.stalled),
                           edge_max_torque_ratio=round(e.max_torque_ratio, 3),
                           edge_max_torque_joint=e.max_torque_joint)
            w.writerow(row)
    return targets


def _row_target(r: dict) -> tuple[float, tuple]:
    """``(distance_m, direction)`` of a targets.csv or trials.csv row (same columns)."""
    return float(r["distance_m"]), tuple(float(r[f"direction_{c}"]) for c in "xyz")


def read_targets_csv(path: Path, cfg: GridConfig) -> list[tuple[float, tuple]] | None:
    """The targets of a ``targets.csv`` written for ``cfg``, by trial index, or None when
    the file is missing or is not this grid's (other trial indices, other directions)."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        with path.open(newline="") as f:
            by_index = {int(r["trial"]): _row_target(r) for r in csv.DictReader(f)}
    except (KeyError, TypeError, ValueError):
        return None
    if sorted(by_index) != list(range(cfg.trials_per_cell)):
        return None
    for i, (_, u) in by_index.items():
        if not np.allclose(u, seeded_target(cfg, i)[1], atol=1e-6):
            return None
    return [by_index[i] for i in range(cfg.trials_per_cell)]
