"""Typed scenario files (diagrams/*.yaml), loaded with Drake's yaml_load_typed.

Unknown keys and badly typed values stop the load with a :class:`ConfigError` that names
the file and the offending key; value ranges are checked by :meth:`Scenario.validate`
(and, for the station, when it is built).

A scenario is the station (simulated robot and world), an optional SEIKO ``pipeline``
(``enabled: false`` = the servos hold the default posture) and a ``timeline`` of scripted
operator events (:mod:`seiko_drake.timeline`).
"""

import dataclasses
import math
import typing
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from seiko_drake.controller import ControllerConfig
from seiko_drake.errors import ConfigError
from seiko_drake.filters import AdmittanceConfig, WrenchFilterConfig
from seiko_drake.retargeting import RetargetingConfig
from seiko_drake.station import StationConfig
from seiko_drake.layout import EffectorLayout
from seiko_drake.robot import load_robot_description
from seiko_drake.timeline import PIPELINE_EVENT_TYPES, TimelineEvent, validate_timeline


@dataclasses.dataclass
class FallCriteria:
    """The robot 'fell' when its base drops or tilts past these (evaluation only)."""
    base_drop_m: float = 0.25    # below its initial height
    base_tilt_deg: float = 45.0  # between the base z axis and the vertical


@dataclasses.dataclass
class PipelineConfig:
    """The SEIKO pipeline between the sensors and the servos (seiko_drake.pipeline)."""
    enabled: bool = False        # False: the servos hold the default posture (no SEIKO)
    retargeting: RetargetingConfig = dataclasses.field(default_factory=RetargetingConfig)
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    wrench_filter: WrenchFilterConfig = dataclasses.field(default_factory=WrenchFilterConfig)
    admittance: AdmittanceConfig = dataclasses.field(default_factory=AdmittanceConfig)
    use_admittance: bool = True
    initial_contacts: typing.List[str] = dataclasses.field(
        default_factory=lambda: ["left_foot", "right_foot"])

    def validate(self, layout: EffectorLayout) -> None:
        if not self.initial_contacts:
            raise ConfigError("pipeline.initial_contacts must list at least one contact")
        for i, e in enumerate(self.initial_contacts):
            if e not in layout.names:
                raise ConfigError(f"pipeline.initial_contacts[{i}] = {e!r} is not one of "
                                  f"{list(layout.names)}")
        if len(set(self.initial_contacts)) != len(self.initial_contacts):
            raise ConfigError(f"pipeline.initial_contacts has duplicates: {self.initial_contacts}")
        periods = {"retargeting": self.retargeting.dt, "controller": self.controller.dt,
                   "wrench_filter": self.wrench_filter.dt}
        if len(set(periods.values())) != 1:
            raise ConfigError(f"pipeline: the systems' dt must be equal (one 500 Hz loop), got "
                              f"{periods}")
        # yaml_load_typed sets fields after construction, so the filters' __post_init__
        # checks ran on the defaults only: run them (and the configs' validate) again.
        for prefix, cfg in (("pipeline.retargeting", self.retargeting),
                            ("pipeline.controller", self.controller),
                            ("pipeline.wrench_filter", self.wrench_filter),
                            ("pipeline.admittance", self.admittance)):
            try:
                _revalidate(cfg)
            except ConfigError as e:
                raise ConfigError(f"{prefix}: {e}") from e


def _revalidate(obj) -> None:
    """Re-runs __post_init__ / validate() of a config dataclass and its nested ones."""
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            _revalidate(v)
    if hasattr(obj, "__post_init__"):
        obj.__post_init__()
    if hasattr(obj, "validate"):
        obj.validate()


@dataclasses.dataclass
class Scenario:
    name: str = "stand"
    description: str = ""
    duration_s: float = 5.0
    station: StationConfig = dataclasses.field(default_factory=StationConfig)
    pipeline: PipelineConfig = dataclasses.field(default_factory=PipelineConfig)
    timeline: typing.List[TimelineEvent] = dataclasses.field(default_factory=list)
    fall: FallCriteria = dataclasses.field(default_factory=FallCriteria)
    log_period_s: float = 0.01        # logs and plots
    publish_period_s: float = 1 / 32  # Meshcat live view and replay frames

    def validate(self) -> None:
        for field in ("duration_s", "log_period_s", "publish_period_s"):
            v = getattr(self, field)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"scenario {self.name!r}: {field} must be > 0, got {v!r}")
        if not (self.fall.base_drop_m > 0 and 0 < self.fall.base_tilt_deg < 180):
            raise ConfigError(f"scenario {self.name!r}: fall criteria out of range: {self.fall!r}")
        try:
            layout = scenario_layout(self)
            self.pipeline.validate(layout)
            validate_timeline(self.timeline, layout=layout)
        except ConfigError as e:
            raise ConfigError(f"scenario {self.name!r}: {e}") from e
        if not self.pipeline.enabled:
            for i, ev in enumerate(self.timeline):
                if isinstance(ev, PIPELINE_EVENT_TYPES):
                    raise ConfigError(
                        f"scenario {self.name!r}: timeline[{i}] (!{type(ev).__name__}) "
                        "commands the SEIKO Retargeting: it needs pipeline.enabled: true")


def scenario_layout(scenario: Scenario) -> EffectorLayout:
    """The effector layout of the scenario's robot (station.robot_file)."""
    return EffectorLayout.from_robot(
        load_robot_description(scenario.station.robot_file or None))


def load_scenario(path: str | Path | None = None, *,
                  overrides: str | typing.Sequence[str] | None = None) -> Scenario:
    """Loads a scenario file, then applies optional inline YAML override strings (one, or
    several applied in order; a later one wins)."""
    scenario = Scenario()
    try:
        if path is not None:
            path = Path(path)
            if not path.is_file():
                raise ConfigError(f"scenario file not found: {str(path)!r}")
            scenario = yaml_load_typed(schema=Scenario, filename=str(path), defaults=scenario)
        for text in ([overrides] if isinstance(overrides, str) else overrides or []):
            if text:
                scenario = yaml_load_typed(schema=Scenario, data=text, defaults=scenario)
    except ConfigError:
        raise
    except Exception as e:  # yaml_load_typed raises RuntimeError/ValueError with the key
        where = str(path) if path is not None else "<overrides>"
        raise ConfigError(f"{where}: {e}") from e
    scenario.validate()
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    return yaml_dump_typed(scenario)
