"""The robot's start on the props: station.start_on_props and the inside-a-prop error."""
import math

import pytest

from seiko_drake.errors import ConfigError
from seiko_drake.station import StationConfig, RobotStation
from seiko_drake.world import Slope, Stairs, Table, surface_under

# A first step 1 m deep under both soles (the soles are at x = 0, y = +-0.085).
WIDE_STEP = Stairs(x_start=-0.3, step_depth=1.0, num_steps=1, step_height=0.1)


def test_surface_under_props():
    assert surface_under([], 0.0, 0.0) == (0.0, "ground")
    z, what = surface_under([Stairs(x_start=0.1)], 0.45, 0.0)   # over the second step
    assert z == pytest.approx(0.2) and what == "props[0] (Stairs)"
    z, _ = surface_under([Slope(x_start=0.0, angle_deg=10.0)], 0.3, 0.0)
    assert z == pytest.approx(0.3 * math.tan(math.radians(10.0)))
    assert surface_under([Table()], 0.0, 0.0) == (0.0, "ground")   # beside the table


def test_start_on_a_step_raises_the_robot_by_its_height():
    flat = RobotStation(StationConfig()).X_WB_default.translation()
    on = RobotStation(StationConfig(props=[WIDE_STEP], start_on_props=True))
    assert on.X_WB_default.translation()[2] == pytest.approx(flat[2] + 0.1)


@pytest.mark.parametrize("props, on, match", [
    ([WIDE_STEP], False, r"props\[0\] \(Stairs\): the left_foot sole .* inside it"),
    ([Stairs(x_start=0.0)], True, "not on a flat surface"),          # a step edge
    ([Slope(x_start=-0.5, angle_deg=2.0)], True, "not on a flat surface"),
    ([Table(x=0.0, y=0.085, height=0.1, size_x=0.5, size_y=0.16)], True,
     "different heights"),                             # a low table under the left sole
])
def test_inconsistent_starts_are_config_errors(props, on, match):
    with pytest.raises(ConfigError, match=match):
        RobotStation(StationConfig(props=props, start_on_props=on))
