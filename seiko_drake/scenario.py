"""Typed scenario files (diagrams/*.yaml), loaded with Drake's yaml_load_typed.

Unknown keys and badly typed values stop the load with a :class:`ConfigError` that names
the file and the offending key; value ranges are checked when the station is built.
"""

import dataclasses
import math
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from seiko_drake.errors import ConfigError
from seiko_drake.station import StationConfig


@dataclasses.dataclass
class FallCriteria:
    """The robot 'fell' when its base drops or tilts past these (evaluation only)."""
    base_drop_m: float = 0.25    # below its initial height
    base_tilt_deg: float = 45.0  # between the base z axis and the vertical


@dataclasses.dataclass
class Scenario:
    name: str = "stand"
    description: str = ""
    duration_s: float = 5.0
    station: StationConfig = dataclasses.field(default_factory=StationConfig)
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


def load_scenario(path: str | Path | None = None, *, overrides: str | None = None) -> Scenario:
    """Loads a scenario file, then applies an optional inline YAML override string."""
    scenario = Scenario()
    try:
        if path is not None:
            path = Path(path)
            if not path.is_file():
                raise ConfigError(f"scenario file not found: {str(path)!r}")
            scenario = yaml_load_typed(schema=Scenario, filename=str(path), defaults=scenario)
        if overrides:
            scenario = yaml_load_typed(schema=Scenario, data=overrides, defaults=scenario)
    except ConfigError:
        raise
    except Exception as e:  # yaml_load_typed raises RuntimeError/ValueError with the key
        where = str(path) if path is not None else "<overrides>"
        raise ConfigError(f"{where}: {e}") from e
    scenario.validate()
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    return yaml_dump_typed(scenario)
