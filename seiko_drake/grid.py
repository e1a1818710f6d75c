"""Robustness grid (seiko-reference §11.5, paper Fig. 7): ``seiko-drake grid CONFIG.yaml``.

A typed grid config (:class:`GridConfig`, loaded with Drake's ``yaml_load_typed``; an
unknown key or a bad value stops with a :class:`~seiko_drake.errors.ConfigError` naming
the field) gives the base scenario, the trial protocol and the grid axes:

* protocol: double support (the base scenario's ``initial_contacts``); the **left hand**
  is driven by a ``!Velocity`` at ``v`` toward a distant target (direction drawn per
  trial from ``seed``; distance ``reach: edge``: at the edge of feasibility, where the
  Retargeting alone stops the hand, :func:`edge_reach`, or ``reach: uniform``: drawn in
  ``distance_m``), held ``hold_s``, then driven back at ``v`` for the same time, i.e. to
  its initial position; the scenario lasts ``start_s + 2 d/v + hold_s + settle_s`` (no
  longer: the motion and a short settle);
* axes: hand speed ``velocities_cm_s`` x unmodelled left-hand mass ``masses_kg`` (a
  station ``HandLoad`` on ``left_hand``, attached at ``load_time_s``) x ``variants``:
  ``open_loop`` (``pipeline.controller.enabled: false``, Retargeting only),
  ``no_torque_limits`` (``pipeline.controller.torque_limits: false``: no (11i), no law
  (12)) and ``full``; ``trials_per_cell`` trials per cell.

Trial ``i`` uses the same target in every cell (common random numbers: the cells differ
only by speed, mass and variant). A trial **succeeds** when the robot did not fall (the
run's ``fell`` metric: base height more than ``FallCriteria.base_drop_m`` = 0.25 m below
its initial height, or base tilt above ``FallCriteria.base_tilt_deg`` = 45 deg) and the
sequence completed (the simulation reached the scenario's end without an error).

The runner (:func:`run_grid`) runs the trials in a process pool (each worker builds its
own Diagrams), appends one row per finished trial to ``OUT/trials.csv`` (an interrupted
run resumes: trials already in the file are skipped, keyed by variant / velocity / mass /
trial index; it reads the trial targets back from ``OUT/targets.csv`` rather than probing
again, and refuses to go on if the trials already run used other targets) and at the end
writes ``OUT/success.csv``, ``OUT/success.md`` and
``OUT/heatmap.png``. The trial function is a plain picklable function of a
:class:`Trial`, so the same function can be mapped on any other executor (Ray, Dask).
"""

import csv
import dataclasses
import functools
import math
import time
import typing
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from seiko_drake.errors import ConfigError
from seiko_drake.parallel import map_unordered

VARIANTS = ("open_loop", "no_torque_limits", "full")
REACH_MODES = ("uniform", "edge")

#: The overrides of the base scenario's controller for each variant.
VARIANT_CONTROLLER = {
    "open_loop": {"enabled": False, "torque_limits": True},
    "no_torque_limits": {"enabled": True, "torque_limits": False},
    "full": {"enabled": True, "torque_limits": True},
}

TRIAL_COLUMNS = ("variant", "velocity_cm_s", "mass_kg", "trial", "success", "fell",
                 "fell_at_s", "completed", "sim_time_s", "duration_s", "wall_time_s",
                 "distance_m", "direction_x", "direction_y", "direction_z",
                 "min_base_height_m", "max_base_tilt_deg", "final_base_drop_m",
                 "max_torque_ratio", "commit", "error")


@dataclasses.dataclass
class TrialProtocol:
    """One trial: the left hand out to a random target at ``v`` and back at ``v``."""
    effector: str = "left_hand"
    start_s: float = 2.5           # motion start (Controller on at 0.5 s + 2 s crossfade)
    direction: typing.List[float] = dataclasses.field(default_factory=lambda: [1.0, 0.0, 0.0])
    yaw_spread_deg: float = 20.0   # direction: yaw, pitch uniform in +- spread about it
    pitch_spread_deg: float = 10.0
    # How far: "uniform" draws the distance uniform in distance_m; "edge" puts the
    # target at the edge of feasibility (§11.5): the reach of the Retargeting alone along
    # the trial's direction (see edge_reach) minus edge_margin_m.
    reach: str = "uniform"
    distance_m: typing.List[float] = dataclasses.field(default_factory=lambda: [0.35, 0.45])
    edge_margin_m: float = 0.02    # "edge": so the hand arrives, and comes back to its start
    edge_probe_speed_cm_s: float = 10.0  # "edge": the probe's hand speed
    edge_probe_max_m: float = 1.0  # "edge": the probe's commanded distance
    hold_s: float = 0.5            # at the target, before the way back
    settle_s: float = 2.0          # after the hand is back, before the end
    load_time_s: float = 2.5       # when the hand load is attached (sim time)
    load_at: str = "hand"          # HandLoad.at: "hand" (the hand point) or "wrist"
    # Success also needs the base within this of its initial height at the end: a fall
    # already under way when the trial ends is not a success (0 = no such check).
    standing_drop_m: float = 0.0


@dataclasses.dataclass
class QuickGrid:
    """What ``--quick`` replaces: a tiny grid for CI (every variant kept)."""
    velocities_cm_s: typing.List[float] = dataclasses.field(default_factory=lambda: [10.0])
    masses_kg: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 12.0])
    trials_per_cell: int = 1
    reach: str = "uniform"
    distance_m: typing.List[float] = dataclasses.field(default_factory=lambda: [0.1, 0.1])
    hold_s: float = 0.0
    settle_s: float = 1.0


@dataclasses.dataclass
class GridConfig:
    base_scenario: str = "far_reach.yaml"   # relative to the grid config file
    protocol: TrialProtocol = dataclasses.field(default_factory=TrialProtocol)
    velocities_cm_s: typing.List[float] = dataclasses.field(
        default_factory=lambda: [2.0, 5.0, 10.0, 20.0, 40.0])
    masses_kg: typing.List[float] = dataclasses.field(
        default_factory=lambda: [0.0, 3.0, 6.0, 9.0, 12.0])
    variants: typing.List[str] = dataclasses.field(default_factory=lambda: list(VARIANTS))
    trials_per_cell: int = 10
    seed: int = 0
    quick: QuickGrid = dataclasses.field(default_factory=QuickGrid)

    def validate(self) -> None:
        p = self.protocol

        def bad(field, msg):
            raise ConfigError(f"grid config: {field} {msg}")

        if not self.base_scenario:
            bad("base_scenario", "must name a scenario file")
        for field, values in (("velocities_cm_s", self.velocities_cm_s),
                              ("masses_kg", self.masses_kg)):
            if not values:
                bad(field, "must list at least one value")
            if len(set(values)) != len(values):
                bad(field, f"has duplicates: {values}")
        for i, v in enumerate(self.velocities_cm_s):
            if not (math.isfinite(v) and v > 0):
                bad(f"velocities_cm_s[{i}]", f"must be > 0, got {v!r}")
        for i, m in enumerate(self.masses_kg):
            if not (math.isfinite(m) and m >= 0):
                bad(f"masses_kg[{i}]", f"must be >= 0, got {m!r}")
        if not self.variants:
            bad("variants", "must list at least one variant")
        for i, v in enumerate(self.variants):
            if v not in VARIANTS:
                bad(f"variants[{i}]", f"= {v!r} is not one of {list(VARIANTS)}")
        if len(set(self.variants)) != len(self.variants):
            bad("variants", f"has duplicates: {self.variants}")
        if self.trials_per_cell < 1:
            bad("trials_per_cell", f"must be >= 1, got {self.trials_per_cell}")
        if self.seed < 0:
            bad("seed", f"must be >= 0, got {self.seed}")
        if p.effector != "left_hand":
            bad("protocol.effector", f"must be 'left_hand' (§11.5), got {p.effector!r}")
        if p.load_at not in ("hand", "wrist"):
            bad("protocol.load_at", f"must be 'hand' or 'wrist', got {p.load_at!r}")
        if len(p.direction) != 3 or not np.linalg.norm(p.direction) > 0:
            bad("protocol.direction", f"must be a non-zero 3-vector, got {p.direction}")
        if p.reach not in REACH_MODES:
            bad("protocol.reach", f"must be one of {list(REACH_MODES)}, got {p.reach!r}")
        if not (math.isfinite(p.edge_probe_speed_cm_s) and p.edge_probe_speed_cm_s > 0):
            bad("protocol.edge_probe_speed_cm_s", f"must be > 0, got "
                f"{p.edge_probe_speed_cm_s!r}")
        if not (math.isfinite(p.edge_margin_m) and p.edge_margin_m >= 0):
            bad("protocol.edge_margin_m", f"must be >= 0, got {p.edge_margin_m!r}")
        if not (math.isfinite(p.edge_probe_max_m) and p.edge_probe_max_m > p.edge_margin_m):
            bad("protocol.edge_probe_max_m", f"must be > edge_margin_m, got "
                f"{p.edge_probe_max_m!r}")
        if (len(p.distance_m) != 2 or not 0 < p.distance_m[0] <= p.distance_m[1]):
            bad("protocol.distance_m", f"must be [min, max] with 0 < min <= max, got "
                f"{p.distance_m}")
        for field in ("start_s", "hold_s", "settle_s", "load_time_s", "yaw_spread_deg",
                      "pitch_spread_deg", "standing_drop_m"):
            v = getattr(p, field)
            if not (math.isfinite(v) and v >= 0):
                bad(f"protocol.{field}", f"must be >= 0, got {v!r}")

    def quick_grid(self) -> "GridConfig":
        """This config with its ``quick`` section applied (``--quick``)."""
        q = self.quick
        cfg = dataclasses.replace(
            self, velocities_cm_s=list(q.velocities_cm_s), masses_kg=list(q.masses_kg),
            trials_per_cell=q.trials_per_cell,
            protocol=dataclasses.replace(self.protocol, reach=q.reach,
                                         distance_m=list(q.distance_m),
                                         hold_s=q.hold_s, settle_s=q.settle_s))
        try:
            cfg.validate()
        except ConfigError as e:
            raise ConfigError(f"{e} (from the 'quick' section)") from e
        return cfg


def load_grid_config(path: str | Path, *, quick: bool = False) -> tuple[GridConfig, Path]:
    """The grid config and the resolved path of its base scenario."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"grid config file not found: {str(path)!r}")
    try:
        cfg = yaml_load_typed(schema=GridConfig, filename=str(path), defaults=GridConfig())
    except Exception as e:  # yaml_load_typed names unknown keys, not always bad values
        where = _failing_field(path.read_text())
        raise ConfigError(f"{path}: {where + ': ' if where else ''}{e}") from e
    try:
        cfg.validate()
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from e
    if quick:
        cfg = cfg.quick_grid()
    base = Path(cfg.base_scenario)
    if not base.is_absolute():
        base = (path.parent / base).resolve()
    if not base.is_file():
        raise ConfigError(f"{path}: base_scenario {cfg.base_scenario!r} not found ({base})")
    return cfg, base


def _failing_field(text: str) -> str:
    """The dotted name of the first field whose value alone fails to load."""
    import yaml
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return ""

    def nest(prefix, leaf):
        for k in reversed(prefix):
            leaf = {k: leaf}
        return leaf

    def fails(doc) -> bool:
        try:
            yaml_load_typed(schema=GridConfig, data=yaml.safe_dump(doc),
                            defaults=GridConfig())
            return False
        except Exception:
            return True

    def search(prefix, node):
        for k, v in node.items():
            if fails(nest(prefix, {k: v})):
                if isinstance(v, dict):
                    return search(prefix + [k], v) or ".".join(map(str, prefix + [k]))
                return ".".join(map(str, prefix + [k]))
        return ""

    return search([], data) if isinstance(data, dict) else ""


# -- trials -----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Trial:
    variant: str
    velocity_cm_s: float
    mass_kg: float
    trial: int
    base_scenario: str
    distance_m: float
    direction: tuple
    start_s: float
    hold_s: float
    settle_s: float
    load_time_s: float
    effector: str = "left_hand"
    load_at: str = "hand"
    standing_drop_m: float = 0.0

    @property
    def key(self) -> tuple:
        return trial_key(self.variant, self.velocity_cm_s, self.mass_kg, self.trial)

    @property
    def motion_s(self) -> float:
        return self.distance_m / (self.velocity_cm_s / 100.0)

    @property
    def duration_s(self) -> float:
        return self.start_s + 2 * self.motion_s + self.hold_s + self.settle_s


def trial_key(variant, velocity_cm_s, mass_kg, trial) -> tuple:
    """The resume key; floats rounded so that a CSV round trip gives the same key."""
    return (str(variant), round(float(velocity_cm_s), 6), round(float(mass_kg), 6),
            int(trial))


@dataclasses.dataclass(frozen=True)
class EdgeReach:
    """Where the Retargeting alone (its unloaded model and its own constraints) stops a
    hand driven along a direction: the edge of feasibility of seiko-reference §11.5."""
    reach_m: float           # the hand's largest progress along the direction
    stalled: bool            # it had stopped (< 10 % of the probe speed over the last 0.5 s)
    max_torque_ratio: float  # max |tau_d| / URDF effort at the end (the Retargeting's
    max_torque_joint: str    # own bound is retargeting.torque_ratio, 0.65)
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
    from seiko_drake.retargeting import EFFECTORS, RetargetingCommand, SeikoRetargetingCore
    from seiko_drake.robot import load_robot_description
    from seiko_drake.scenario import load_scenario
    if effector not in EFFECTORS:
        raise ConfigError(f"edge_reach: unknown effector {effector!r}")
    if not (speed_m_s > 0 and max_m > 0 and start_s >= 0):
        raise ConfigError(f"edge_reach: needs speed_m_s > 0, max_m > 0, start_s >= 0, got "
                          f"{speed_m_s!r}, {max_m!r}, {start_s!r}")
    u = np.asarray(direction, float)
    if u.shape != (3,) or not abs(np.linalg.norm(u) - 1.0) < 1e-6:
        raise ConfigError(f"edge_reach: direction must be a unit 3-vector, got {direction!r}")
    sc = load_scenario(base_scenario)
    model = WholeBodyModel(load_robot_description(sc.station.robot_file or None))
    core = SeikoRetargetingCore(model, sc.pipeline.retargeting)
    s = core.initial_state(contacts=sc.pipeline.initial_contacts)
    k, dt = EFFECTORS.index(effector), core.config.dt
    cmd = RetargetingCommand.zero()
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


def _seeded_target(cfg: GridConfig, trial: int) -> tuple[float, tuple]:
    """Trial ``trial``'s seeded draws: the ``reach: uniform`` distance and the direction."""
    p = cfg.protocol
    rng = np.random.default_rng([cfg.seed, trial])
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
    d, u = _seeded_target(cfg, trial)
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
        if not np.allclose(u, _seeded_target(cfg, i)[1], atol=1e-6):
            return None
    return [by_index[i] for i in range(cfg.trials_per_cell)]


def check_rows_used_targets(rows: typing.Iterable[dict],
                            targets: typing.Sequence[tuple[float, tuple]]) -> None:
    """A resumed grid must give each trial index the target its earlier trials had."""
    for r in rows:
        i = int(r["trial"])
        if not 0 <= i < len(targets):
            raise ConfigError(f"trials.csv: trial index {i} is not in this grid "
                              f"(trials_per_cell {len(targets)})")
        d, u = targets[i]
        used = _row_target(r)
        if abs(used[0] - d) > 1e-6 or not np.allclose(used[1], u, atol=1e-6):
            raise ConfigError(
                f"trials.csv: trial {i} ({r['variant']}, {r['velocity_cm_s']} cm/s, "
                f"{r['mass_kg']} kg) ran with distance_m {used[0]} and direction "
                f"{used[1]}, but this grid now gives trial {i} {d} and {u} (the edge "
                f"probe's code or base scenario changed since commit "
                f"{r.get('commit') or '?'}): resume with that code or use another --out")


def enumerate_trials(cfg: GridConfig, base_scenario: str | Path,
                     targets: typing.Sequence[tuple[float, tuple]] | None = None
                     ) -> list[Trial]:
    """Every trial of the grid, trial-index-major (trial index, variant, velocity, mass).

    Trial 0 of every cell comes first, then trial 1 of every cell, ...: a grid run in
    parts (interrupted and resumed) covers every cell at each stage, with the same number
    of trials per cell (within one). ``targets``: the ``[(distance, direction)]`` by
    trial index when already known (:func:`read_targets_csv`); else
    :func:`trial_target` computes them (with ``reach: edge``, one probe per index).
    """
    p = cfg.protocol
    trials = []
    if targets is None:
        targets = [trial_target(cfg, i, base_scenario) for i in range(cfg.trials_per_cell)]
    for i, (d, u) in enumerate(targets):
        for variant in cfg.variants:
            for v in cfg.velocities_cm_s:
                for m in cfg.masses_kg:
                    trials.append(Trial(variant, float(v), float(m), i, str(base_scenario),
                                        d, u, p.start_s, p.hold_s, p.settle_s,
                                        p.load_time_s, p.effector, p.load_at,
                                        p.standing_drop_m))
    return trials


def trial_scenario(trial: Trial):
    """The base scenario with the trial's name, duration, hand load, controller variant
    and timeline (the two ``!Velocity`` legs: out at ``v`` and back at ``v``)."""
    from seiko_drake.campaign import replace_fields
    from seiko_drake.scenario import load_scenario
    from seiko_drake.station import HandLoad
    from seiko_drake.timeline import Velocity
    v = trial.velocity_cm_s / 100.0
    t1 = trial.start_s + trial.motion_s
    t2 = t1 + trial.hold_s
    t3 = t2 + trial.motion_s
    loads = ([HandLoad(effector=trial.effector, mass_kg=trial.mass_kg,
                       time_s=trial.load_time_s, at=trial.load_at)]
             if trial.mass_kg > 0 else [])
    ctrl = VARIANT_CONTROLLER[trial.variant]
    timeline = [
        Velocity(effector=trial.effector, start_s=trial.start_s, end_s=t1,
                 twist=[0.0, 0.0, 0.0] + [v * c for c in trial.direction]),
        Velocity(effector=trial.effector, start_s=t2, end_s=t3,
                 twist=[0.0, 0.0, 0.0] + [-v * c for c in trial.direction]),
    ]
    scenario = replace_fields(load_scenario(trial.base_scenario), {
        "name": (f"grid_{trial.variant}_v{trial.velocity_cm_s:g}_m{trial.mass_kg:g}"
                 f"_t{trial.trial}"),
        "description": "robustness grid trial (seiko-reference 11.5)",
        "duration_s": trial.duration_s,
        "station.model_errors.hand_loads": loads,
        "pipeline.enabled": True,
        "pipeline.initial_contacts": ["left_foot", "right_foot"],
        "pipeline.controller.enabled": ctrl["enabled"],
        "pipeline.controller.torque_limits": ctrl["torque_limits"],
        "timeline": timeline,
    })
    scenario.validate()
    return scenario


def run_trial(trial: Trial) -> dict:
    """Simulates one trial (builds its own Diagram) and returns its CSV row."""
    from seiko_drake.run import run_scenario
    wall0 = time.perf_counter()
    scenario = trial_scenario(trial)
    try:
        m = run_scenario(scenario, progress=False)
    except Exception as e:  # a trial that cannot run is a failed trial, not a dead grid
        m = {"fell": False, "error": f"{type(e).__name__}: {e}", "sim_time_s": 0.0}
    return trial_row(trial, m, wall_time_s=time.perf_counter() - wall0)


def trial_row(trial: Trial, m: dict, *, wall_time_s: float) -> dict:
    completed = (not m.get("error")) and (
        float(m.get("sim_time_s", 0.0)) >= trial.duration_s - 1e-6)
    fell = bool(m.get("fell"))
    drop = m.get("final_base_drop_m")
    standing = (trial.standing_drop_m <= 0 or drop is None
                or float(drop) <= trial.standing_drop_m)
    return {
        "variant": trial.variant, "velocity_cm_s": trial.velocity_cm_s,
        "mass_kg": trial.mass_kg, "trial": trial.trial,
        "success": int(completed and not fell and standing), "fell": int(fell),
        "fell_at_s": "" if m.get("fell_at_s") is None else m["fell_at_s"],
        "completed": int(completed), "sim_time_s": m.get("sim_time_s", 0.0),
        "duration_s": trial.duration_s, "wall_time_s": round(wall_time_s, 3),
        "distance_m": trial.distance_m, "direction_x": trial.direction[0],
        "direction_y": trial.direction[1], "direction_z": trial.direction[2],
        "min_base_height_m": m.get("min_base_height_m", ""),
        "max_base_tilt_deg": m.get("max_base_tilt_deg", ""),
        "final_base_drop_m": "" if drop is None else drop,
        "max_torque_ratio": m.get("max_torque_ratio", ""),
        "commit": _git_commit(),
        "error": m.get("error") or "",
    }


@functools.lru_cache(maxsize=1)
def _git_commit() -> str:
    """The source's git commit (with ``+dirty`` if modified), "" outside a checkout."""
    import subprocess
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here,
                              capture_output=True, text=True, timeout=10, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=here, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return ""
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


# -- the runner -------------------------------------------------------------------------
def read_trials_csv(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return [r for r in csv.DictReader(f) if r.get("variant")]


def done_keys(rows: typing.Iterable[dict]) -> set:
    return {trial_key(r["variant"], r["velocity_cm_s"], r["mass_kg"], r["trial"])
            for r in rows}


class _CsvAppender:
    def __init__(self, path: Path):
        new = not path.is_file() or path.stat().st_size == 0
        self._f = path.open("a", newline="")
        self._w = csv.DictWriter(self._f, fieldnames=TRIAL_COLUMNS, extrasaction="ignore")
        if new:
            self._w.writeheader()
            self._f.flush()

    def write(self, row: dict) -> None:
        self._w.writerow(row)
        self._f.flush()  # a killed run keeps every finished trial

    def close(self) -> None:
        self._f.close()


def _check_same_grid(out: Path, cfg: GridConfig) -> None:
    """Resuming into a folder written by another grid would mix two experiments."""
    dumped = yaml_dump_typed(cfg)
    saved = out / "grid_config.yaml"
    if saved.is_file() and read_trials_csv(out / "trials.csv"):
        if saved.read_text() != dumped:
            raise ConfigError(f"{out} holds trials of another grid config "
                              f"({saved} differs): use another --out folder")
    saved.write_text(dumped)


def run_grid(cfg: GridConfig, base_scenario: str | Path, out_dir: str | Path, *,
             workers: int = 1, trial_fn: typing.Callable[[Trial], dict] = run_trial,
             progress: bool = True, limit: int | None = None) -> dict:
    """Runs the trials not yet in ``out_dir/trials.csv`` and writes the summaries.

    ``workers <= 1`` runs them one after the other in this process; otherwise in a
    ``ProcessPoolExecutor`` (spawned workers; ``trial_fn`` must be picklable).
    ``limit``: run at most this many of the remaining trials (in order: trial index
    first, so ``limit`` = the number of cells adds one trial to every cell), to run a
    long grid in parts. Returns ``{"total", "skipped", "ran", "remaining", "summary"}``.
    """
    if limit is not None and limit < 0:
        raise ConfigError(f"limit must be >= 0, got {limit}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _check_same_grid(out, cfg)
    trials_csv = out / "trials.csv"
    rows = read_trials_csv(trials_csv)
    # Resuming (trials already in the folder, its config checked equal above): the
    # targets those trials used, from targets.csv, without probing again (~3.5 s per
    # trial index with reach: edge). Else computed (probed) and written.
    targets = read_targets_csv(out / "targets.csv", cfg) if rows else None
    if targets is None:
        targets = write_targets_csv(out / "targets.csv", cfg, base_scenario)
    check_rows_used_targets(rows, targets)
    trials = enumerate_trials(cfg, base_scenario, targets)
    done = done_keys(rows)
    todo = [t for t in trials if t.key not in done]
    skipped = len(trials) - len(todo)
    if limit is not None:
        todo = todo[:limit]
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=skipped + len(todo), initial=skipped, unit="trial",
                   desc="grid", smoothing=0.0)
    appender = _CsvAppender(trials_csv)
    try:
        map_unordered(trial_fn, todo, workers=workers, on_result=appender.write, bar=bar)
    finally:
        appender.close()
        if bar is not None:
            bar.close()
    summary = write_summaries(out, cfg)
    return {"total": len(trials), "skipped": skipped, "ran": len(todo),
            "remaining": len(trials) - skipped - len(todo), "summary": summary}


# -- summaries --------------------------------------------------------------------------
def summarize(rows: typing.Iterable[dict], cfg: GridConfig | None = None) -> dict:
    """{variant: {(velocity, mass): (successes, trials)}} over the rows (one per key)."""
    seen = _latest_by_key(rows)
    table: dict = {}
    if cfg is not None:  # every cell of the grid, also those without a trial yet
        for variant in cfg.variants:
            for v in cfg.velocities_cm_s:
                for m in cfg.masses_kg:
                    table.setdefault(variant, {})[(round(float(v), 6),
                                                   round(float(m), 6))] = [0, 0]
    for (variant, v, m, _), r in seen.items():
        cell = table.setdefault(variant, {}).setdefault((v, m), [0, 0])
        cell[0] += _flag(r["success"])
        cell[1] += 1
    return {variant: {k: tuple(c) for k, c in cells.items()}
            for variant, cells in table.items()}


def _flag(value) -> bool:
    """A trials.csv 0/1 column (``success``, ``fell``) as a bool."""
    return bool(int(float(value)))


def _latest_by_key(rows: typing.Iterable[dict]) -> dict:
    """{trial key: row}, the last row of a key winning (as :func:`summarize` counts)."""
    return {trial_key(r["variant"], r["velocity_cm_s"], r["mass_kg"], r["trial"]): r
            for r in rows}


def mcnemar_exact_p(a_only: int, b_only: int) -> float:
    """Two-sided exact McNemar (sign) test on the discordant pairs of a paired design.

    Under "a and b are equally robust" each discordant pair goes either way with
    probability 1/2, so the count one way is Binomial(a_only + b_only, 1/2).
    """
    if a_only < 0 or b_only < 0:
        raise ValueError(f"discordant counts must be >= 0, got {a_only}, {b_only}")
    n = a_only + b_only
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, j) for j in range(min(a_only, b_only) + 1))
    return min(1.0, 2.0 * tail / 2.0 ** n)


def paired_comparison(rows: typing.Iterable[dict], a: str, b: str) -> dict:
    """Variant ``a`` against ``b`` on the trials both ran (same speed, mass and trial
    index, hence the same target: the grid's common random numbers).

    Returns ``pairs`` (how many such trials), ``both`` / ``neither`` (both stood, both
    fell), ``a_only`` / ``b_only`` (the keys ``(velocity, mass, trial)`` where only that
    variant stood), ``p_value``, the exact McNemar test on the discordant pairs, and
    ``fall_delay_s``: for the pairs where both fell (at a recorded time), a's fall time
    minus b's (> 0: a fell later).
    """
    latest = _latest_by_key(rows)
    ok = {k: _flag(r["success"]) for k, r in latest.items()}

    def fell_at(key):
        r = latest[key]
        t = str(r.get("fell_at_s", "")).strip()
        return float(t) if _flag(r.get("fell") or 0) and t else None
    fall_delay_s = []
    a_only, b_only, both, neither, pairs = [], [], 0, 0, 0
    for (variant, v, m, i), sa in sorted(ok.items()):
        if variant != a or (b, v, m, i) not in ok:
            continue
        sb = ok[(b, v, m, i)]
        pairs += 1
        if sa and sb:
            both += 1
        elif sa:
            a_only.append((v, m, i))
        elif sb:
            b_only.append((v, m, i))
        else:
            neither += 1
        ta, tb = fell_at((variant, v, m, i)), fell_at((b, v, m, i))
        if ta is not None and tb is not None:
            fall_delay_s.append(ta - tb)
    return {"a": a, "b": b, "pairs": pairs, "both": both, "neither": neither,
            "a_only": a_only, "b_only": b_only,
            "p_value": mcnemar_exact_p(len(a_only), len(b_only)),
            "fall_delay_s": fall_delay_s}


def _axes(cells: dict) -> tuple[list, list]:
    return sorted({k[0] for k in cells}), sorted({k[1] for k in cells})


def overall(cells: dict) -> tuple[int, int]:
    return sum(s for s, _ in cells.values()), sum(n for _, n in cells.values())


def write_summaries(out: str | Path, cfg: GridConfig | None = None) -> dict:
    """success.csv, success.md and heatmap.png from out/trials.csv."""
    out = Path(out)
    rows = read_trials_csv(out / "trials.csv")
    summary = summarize(rows, cfg)
    with (out / "success.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["variant", "velocity_cm_s", "mass_kg", "successes", "trials",
                    "success_ratio"])
        for variant, cells in summary.items():
            for (v, m), (s, n) in sorted(cells.items()):
                w.writerow([variant, f"{v:g}", f"{m:g}", s, n,
                            f"{s / n:.3f}" if n else ""])
    variants = list(summary)
    pairs = [paired_comparison(rows, a, b) for i, a in enumerate(variants)
             for b in variants[:i]]
    (out / "success.md").write_text(success_markdown(summary, pairs))
    write_heatmap(summary, out / "heatmap.png")
    return summary


def success_markdown(summary: dict, pairs: typing.Sequence[dict] = ()) -> str:
    lines = ["# Robustness grid (seiko-reference §11.5, paper Fig. 7)", "",
             "Success = no fall (base drop > 0.25 m or tilt > 45 deg, `FallCriteria`), "
             "the sequence completed and, if the protocol sets `standing_drop_m`, the base "
             "within it of its initial height at the end. Cells: successes/trials.", ""]
    for variant, cells in summary.items():
        vs, ms = _axes(cells)
        s, n = overall(cells)
        ratio = f"{100.0 * s / n:.0f}%" if n else "n/a"
        lines += [f"## {variant}: {s}/{n} = {ratio}", "",
                  "| mass kg \\ speed cm/s | " + " | ".join(f"{v:g}" for v in vs) + " |",
                  "|---" * (len(vs) + 1) + "|"]
        for m in reversed(ms):
            row = []
            for v in vs:
                cs, cn = cells.get((v, m), (0, 0))
                row.append(f"{cs}/{cn}" if cn else "-")
            lines.append(f"| {m:g} | " + " | ".join(row) + " |")
        lines.append("")
    if pairs:
        lines += ["## Paired comparison", "",
                  "Each trial index has the same target in every cell, so two variants "
                  "are compared trial by trial. Discordant pairs: trials where only one "
                  "of the two stood. p: two-sided exact McNemar test on those (the "
                  "chance of a split at least this uneven if the two were equally "
                  "robust). When both fell: in how many pairs a fell later / earlier "
                  "than b, and the median of a's fall time minus b's.", "",
                  "| a vs b | pairs | both stood | both fell | only a stood | "
                  "only b stood | p | both fell: a later / earlier, median |",
                  "|---|---|---|---|---|---|---|---|"]
        for c in pairs:
            dt = c["fall_delay_s"]
            delay = (f"{sum(x > 0 for x in dt)} / {sum(x < 0 for x in dt)}, "
                     f"{float(np.median(dt)):+.2f} s" if dt else "-")
            lines.append(f"| {c['a']} vs {c['b']} | {c['pairs']} | {c['both']} | "
                         f"{c['neither']} | {len(c['a_only'])} | {len(c['b_only'])} | "
                         f"{c['p_value']:.2g} | {delay} |")
        lines.append("")
        for c in pairs:
            for who, keys in ((c["a"], c["a_only"]), (c["b"], c["b_only"])):
                if keys and len(keys) <= 12:
                    where = ", ".join(f"{v:g} cm/s {m:g} kg #{i}" for v, m, i in keys)
                    other = c["b"] if who == c["a"] else c["a"]
                    lines.append(f"- only {who} stood (vs {other}): {where}")
        lines.append("")
    return "\n".join(lines)


def write_heatmap(summary: dict, path: str | Path) -> None:
    """One panel per variant: success ratio over speed (x) and mass (y), like Fig. 7."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    variants = list(summary) or ["(no trials)"]
    fig, axes = plt.subplots(1, len(variants), figsize=(4.0 * len(variants) + 1.5, 4.0),
                             squeeze=False)
    im = None
    for ax, variant in zip(axes[0], variants):
        cells = summary.get(variant, {})
        vs, ms = _axes(cells)
        grid = np.full((len(ms), len(vs)), np.nan)
        for (v, m), (s, n) in cells.items():
            if n:
                grid[ms.index(m), vs.index(v)] = s / n
        im = ax.imshow(grid, origin="lower", cmap="RdYlGn", vmin=0.0, vmax=1.0,
                       aspect="auto")
        for (v, m), (s, n) in cells.items():
            ax.text(vs.index(v), ms.index(m), f"{s}/{n}" if n else "-", ha="center",
                    va="center", fontsize=8)
        s, n = overall(cells)
        ax.set_title(f"{variant}: {100.0 * s / n:.0f}% success" if n else variant)
        ax.set_xticks(range(len(vs)), [f"{v:g}" for v in vs])
        ax.set_yticks(range(len(ms)), [f"{m:g}" for m in ms])
        ax.set_xlabel("left-hand speed [cm/s]")
        if ax is axes[0][0]:
            ax.set_ylabel("added left-hand mass [kg]")
    if im is not None:
        fig.colorbar(im, ax=list(axes[0]), label="success ratio", shrink=0.9)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
