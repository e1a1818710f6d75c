"""Typed scenario files (diagrams/*.yaml), loaded with Drake's yaml_load_typed.

Unknown keys, unknown ``!Tags`` and badly typed values stop the load with a
:class:`ConfigError` that says where the value came from (the file, or the override
string) and names the key by its full path, e.g. ``pipeline.controller.Kp: expected a
float, got 'abc'`` or ``timeline[2] (!PushTo).target_n: ...``. Value ranges are checked
by :meth:`Scenario.validate` (and, for the station, when it is built).

A scenario is the station (simulated robot and world), an optional SEIKO ``pipeline``
(``enabled: false`` = the servos hold the default posture) and a ``timeline`` of scripted
operator events (:mod:`seiko_drake.timeline`).
"""

import dataclasses
import difflib
import math
import types
import typing
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load, yaml_load_typed

from seiko_drake.controller import ControllerConfig
from seiko_drake.errors import ConfigError
from seiko_drake.health import HealthConfig
from seiko_drake.filters import AdmittanceConfig, WrenchFilterConfig
from seiko_drake.retargeting import RetargetingConfig
from seiko_drake.layout import EffectorLayout
from seiko_drake.robot import load_robot_description
from seiko_drake.station import StationConfig
from seiko_drake.timing import LOOKAHEAD_S, PERIOD_S
from seiko_drake.timeline import PIPELINE_EVENT_TYPES, TimelineEvent, validate_timeline


@dataclasses.dataclass
class FallCriteria:
    """The robot 'fell' when its base drops or tilts past these (evaluation only)."""
    base_drop_m: float = 0.25    # below its initial height
    base_tilt_deg: float = 45.0  # between the base z axis and the vertical


@dataclasses.dataclass
class PipelineConfig:
    """The SEIKO pipeline between the sensors and the servos (seiko_drake.pipeline).

    ``period_s`` and ``lookahead_s`` are set here once and handed to every system
    (docs/algorithm.md#timing-and-pipeline-wiring)."""
    enabled: bool = False        # False: the servos hold the default posture (no SEIKO)
    period_s: float = PERIOD_S   # the 500 Hz tick of every SEIKO system
    lookahead_s: float = LOOKAHEAD_S  # theta_d_ahead = theta_d + lookahead_s theta_d_rate
    retargeting: RetargetingConfig = dataclasses.field(default_factory=RetargetingConfig)
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    wrench_filter: WrenchFilterConfig = dataclasses.field(default_factory=WrenchFilterConfig)
    admittance: AdmittanceConfig = dataclasses.field(default_factory=AdmittanceConfig)
    use_admittance: bool = True
    # The health monitor (issue 21, seiko_drake.health; enabled: false removes it).
    health: HealthConfig = dataclasses.field(default_factory=HealthConfig)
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
        for name in ("period_s", "lookahead_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0 and (v > 0 or name == "lookahead_s")):
                raise ConfigError(f"pipeline.{name} must be a finite time "
                                  f"{'>' if name == 'period_s' else '>='} 0, got {v!r}")
        # One idiom: every config checks itself in validate() (yaml_load_typed sets the
        # fields after construction, so nothing is checked at construction).
        for prefix, check in (
                ("pipeline.retargeting", lambda: self.retargeting.validate(self.period_s)),
                ("pipeline.controller", self.controller.validate),
                ("pipeline.wrench_filter", lambda: self.wrench_filter.validate(self.period_s)),
                ("pipeline.admittance", self.admittance.validate),
                ("pipeline.health", self.health.validate)):
            try:
                check()
            except ConfigError as e:
                raise ConfigError(f"{prefix}: {e}") from e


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


# -- checking a YAML document against the schema, with key paths ------------------------
# yaml_load_typed's own messages name only the last key ("could not convert string to
# float: 'abc'", or "'_'" inside lists) and list the allowed !Tags as class reprs. This walk
# follows the same rules (pydrake.common.yaml: int -> float promotion, integral float -> int,
# numeric strings parsed, booleans only from true/false, an untagged mapping in a Union is
# its first type) over the raw document, so that the first bad value is reported with its
# full path. It only checks: the values are then loaded by yaml_load_typed itself.

_PRIMITIVE_NAMES = {bool: "a bool (true or false)", int: "an int", float: "a float",
                    str: "a string", bytes: "bytes"}


def _describe(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list {value!r}" if len(repr(value)) <= 60 else "a list"
    return repr(value)


def _is_union(schema) -> bool:
    return typing.get_origin(schema) in (typing.Union, types.UnionType)


def _field_types(cls) -> dict:
    hints = None
    out = {}
    for f in dataclasses.fields(cls):
        t = f.type
        if isinstance(t, str):  # postponed annotations
            hints = hints if hints is not None else typing.get_type_hints(cls)
            t = hints[f.name]
        out[f.name] = t
    return out


def _tag_name(schema) -> str:
    return getattr(schema, "__name__", str(schema)).split("[", 1)[0]


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _fail(path: str, message: str) -> typing.NoReturn:
    raise ConfigError(f"{path}: {message}" if path else message)


def _check_primitive(value, schema, path: str) -> None:
    ok = type(value) is schema
    if not ok and schema is float:
        ok = type(value) is int
    if not ok and schema is int:
        ok = type(value) is float and value.is_integer()
    if not ok and schema in (float, int) and type(value) is str:
        try:
            schema(value)
            ok = True
        except ValueError:
            ok = False
    if not ok and schema is bool:
        ok = value in ("true", "false")
    if not ok:
        _fail(path, f"expected {_PRIMITIVE_NAMES[schema]}, got {_describe(value)}")


def _check_union(value, schema, path: str) -> None:
    args = typing.get_args(schema)
    if not isinstance(value, dict):
        return  # a scalar in a Union: yaml_load_typed's own rules and message
    tag = value.get("_tag")
    if tag is None:
        chosen = args[0]
    else:
        names = {_tag_name(a): a for a in args}
        chosen = names.get(tag[1:])
        if chosen is None:
            allowed = ", ".join(f"!{n}" for n in names)
            close = difflib.get_close_matches(tag[1:], list(names), n=1)
            hint = f" (did you mean !{close[0]}?)" if close else ""
            _fail(path, f"unknown tag {tag}{hint}; allowed: {allowed}")
        value = {k: v for k, v in value.items() if k != "_tag"}
    _check_value(value, chosen, f"{path} (!{_tag_name(chosen)})")


def _check_value(value, schema, path: str) -> None:
    if schema in _PRIMITIVE_NAMES:
        _check_primitive(value, schema, path)
        return
    if _is_union(schema):
        args = typing.get_args(schema)
        if len(args) == 2 and args[1] is type(None):  # Optional[T]
            if value is not None:
                _check_value(value, args[0], path)
            return
        _check_union(value, schema, path)
        return
    if schema is Path:
        if not isinstance(value, str):
            _fail(path, f"expected a path string, got {_describe(value)}")
        return
    if schema is np.ndarray:
        try:
            np.array(value, dtype=float)
        except (TypeError, ValueError):
            _fail(path, f"expected a list of floats, got {_describe(value)}")
        return
    origin = typing.get_origin(schema)
    if origin in (list, typing.List):
        if not isinstance(value, list):
            _fail(path, f"expected a list, got {_describe(value)}")
        (item,) = typing.get_args(schema)
        for i, v in enumerate(value):
            _check_value(v, item, f"{path}[{i}]")
        return
    if origin in (dict, typing.Dict):
        if not isinstance(value, dict):
            _fail(path, f"expected a mapping, got {_describe(value)}")
        _, item = typing.get_args(schema)
        for k, v in value.items():
            _check_value(v, item, _join(path, str(k)))
        return
    if isinstance(schema, type) and dataclasses.is_dataclass(schema):
        if isinstance(value, dict) and "_tag" in value:
            _fail(path, f"a {value['_tag']} tag is not allowed here (a {schema.__name__})")
        if not isinstance(value, dict):
            _fail(path, f"expected a mapping of {schema.__name__} keys, got {_describe(value)}")
        _check_mapping(value, schema, path)
    # anything else: left to yaml_load_typed


#: Keys of earlier versions: the key path (list indices as "[]") -> what replaced it.
RENAMED_KEYS = {
    "pipeline.retargeting.dt": "pipeline.period_s (the period is set once)",
    "pipeline.retargeting.command.dt": "pipeline.period_s (the period is set once)",
    "pipeline.retargeting.push.dt": "pipeline.period_s (the period is set once)",
    "pipeline.controller.dt": "pipeline.period_s (the period is set once)",
    "pipeline.wrench_filter.dt": "pipeline.period_s (the period is set once)",
    "pipeline.retargeting.lookahead_s": "pipeline.lookahead_s (set once)",
    "pipeline.controller.lookahead_s": "pipeline.lookahead_s (set once)",
    "pipeline.retargeting.torque_ratio": "pipeline.retargeting.torque_limit_ratio",
    "pipeline.controller.torque_ratio": "pipeline.controller.torque_trigger_ratio",
}


def _check_mapping(value: dict, schema, path: str) -> None:
    fields = _field_types(schema)
    for key in value:
        renamed = RENAMED_KEYS.get(_join(path, str(key)))
        if key not in fields and renamed is not None:
            _fail(_join(path, str(key)), f"this key was replaced: use {renamed}")
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            where = f"{path} ({schema.__name__})" if path else schema.__name__
            _fail(_join(path, str(key)), f"unknown key{hint}; {where} has: {', '.join(fields)}")
    for key, v in value.items():
        _check_value(v, fields[key], _join(path, str(key)))


def check_document(document, schema=None) -> None:
    """Checks a raw YAML document (as parsed by ``pydrake.common.yaml.yaml_load``) against
    a dataclass schema (default :class:`Scenario`); raises a :class:`ConfigError` naming
    the first bad key by its full path."""
    schema = Scenario if schema is None else schema
    if document is None:
        raise ConfigError("the YAML document is empty; expected a mapping of "
                          f"{schema.__name__} keys, e.g. 'duration_s: 2.0'")
    if not isinstance(document, dict):
        raise ConfigError(f"expected a YAML mapping of {schema.__name__} keys, e.g. "
                          f"'duration_s: 2.0', got {_describe(document)}")
    _check_mapping(document, schema, "")


def _load_one(scenario: Scenario, *, data: str | None = None,
              filename: str | None = None) -> Scenario:
    try:
        document = yaml_load(data=data, filename=filename)
    except yaml.YAMLError as e:
        raise ConfigError(f"not valid YAML: {e}") from e
    check_document(document)
    return yaml_load_typed(schema=Scenario, data=data, filename=filename, defaults=scenario)


def load_scenario(path: str | Path | None = None, *,
                  overrides: str | typing.Sequence[str] | None = None,
                  overrides_source: str = "override") -> Scenario:
    """Loads a scenario file, then applies optional inline YAML override strings (one, or
    several applied in order; a later one wins).

    Errors name their origin: the file's path, or ``{overrides_source} '{text}'`` for an
    override (the command line passes ``overrides_source="--set"``).
    """
    scenario = Scenario()
    if path is not None and not Path(path).is_file():
        raise ConfigError(f"scenario file not found: {str(path)!r}")
    steps = [] if path is None else [(str(path), {"filename": str(path)})]
    steps += [(f"{overrides_source} {text!r}", {"data": text})
              for text in ([overrides] if isinstance(overrides, str) else overrides or [])
              if text]
    if not steps:
        scenario.validate()
    for where, source in steps:
        # Each step is loaded and range-checked on its own, so an error names the file
        # or the override that brought the bad value.
        try:
            scenario = _load_one(scenario, **source)
            scenario.validate()
        except Exception as e:  # ours, or yaml_load_typed's RuntimeError/ValueError
            raise ConfigError(f"{where}: {e}") from e
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    return yaml_dump_typed(scenario)
