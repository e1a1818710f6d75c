"""The robustness grid's typed config (``diagrams/grids/*.yaml``) and its loader."""
import dataclasses
import math
import typing
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_load_typed

from seiko_drake.errors import ConfigError

__all__ = ["VARIANTS", "REACH_MODES", "TrialProtocol", "QuickGrid", "GridConfig",
           "load_grid_config"]

VARIANTS = ("open_loop", "no_torque_limits", "full")
REACH_MODES = ("uniform", "edge")


@dataclasses.dataclass
class TrialProtocol:
    """One trial: the left hand out to a random target at ``v`` and back at ``v``."""
    effector: str = "left_hand"
    start_s: float = 2.5           # motion start (Controller on at 0.5 s + 2 s crossfade)
    direction: typing.List[float] = dataclasses.field(default_factory=lambda: [1.0, 0.0, 0.0])
    yaw_spread_deg: float = 20.0   # direction: yaw, pitch uniform in +- spread about it
    pitch_spread_deg: float = 10.0
    # How far: "uniform" draws the distance uniform in distance_m; "edge" puts the
    # target at the edge of feasibility (docs/decisions.md#grid-edge-of-feasibility): the reach
    # of the Retargeting alone along the trial's direction (see edge_reach) minus
    # edge_margin_m.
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
    # The physics engine of every trial (station.engine; seiko-drake grid --engine).
    engine: str = "drake"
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
        for i, variant in enumerate(self.variants):
            if variant not in VARIANTS:
                bad(f"variants[{i}]", f"= {variant!r} is not one of {list(VARIANTS)}")
        if len(set(self.variants)) != len(self.variants):
            bad("variants", f"has duplicates: {self.variants}")
        if self.trials_per_cell < 1:
            bad("trials_per_cell", f"must be >= 1, got {self.trials_per_cell}")
        if self.seed < 0:
            bad("seed", f"must be >= 0, got {self.seed}")
        if self.engine not in ("drake", "mujoco"):      # seiko_drake.station.ENGINES
            bad("engine", f"= {self.engine!r} is not 'drake' or 'mujoco'")
        if p.effector != "left_hand":
            bad("protocol.effector", f"must be 'left_hand' (paper Fig. 7), got {p.effector!r}")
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
