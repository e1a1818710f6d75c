"""The Meshcat views (seiko_drake.views): default camera, force arrows, CoM, support
polygon, sim-time readout, page title. A fake Meshcat records the calls."""
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from seiko_drake.diagram import add_posture_hold
from seiko_drake.scenario import load_scenario
from seiko_drake.station import StationConfig, RobotStation
from seiko_drake.views import (
    SeikoViews, _Clock, _prop_obbs, _robot_points, _segment_hits_box, convex_hull_2d,
    default_camera, set_page_title,
)
from seiko_drake.world import SideWall, Table, Wall

from test_scenario_cli import ROOT

PELVIS = np.array([0.0, 0.0, 1.05])


class FakeMeshcat:
    """Keeps the last transform / property of every path, and every call's time."""

    def __init__(self):
        self.objects, self.transforms, self.properties = {}, {}, {}
        self.times = []

    def Delete(self, path=""):
        for d in (self.objects, self.transforms, self.properties):
            for k in [k for k in d if (k[0] if isinstance(k, tuple) else k).startswith(path)]:
                del d[k]

    def SetObject(self, path, shape, rgba=None):
        self.objects[path] = (shape, rgba)

    def SetTransform(self, path, X, time_in_recording=None):
        self.transforms[path] = X
        self.times.append((path, time_in_recording))

    def SetProperty(self, path, prop, value, time_in_recording=None):
        self.properties[(path, prop)] = value
        self.times.append((path, time_in_recording))

    def visible(self, path):
        return self.properties.get((path, "visible"), True)

    def world_pose(self, path):
        X = RigidTransform()
        parts = path.strip("/").split("/")
        for i in range(1, len(parts) + 1):
            X = X @ self.transforms.get("/" + "/".join(parts[:i]), RigidTransform())
        return X


# -- camera ------------------------------------------------------------------------------
def _sees_robot(props, eye):
    obbs = _prop_obbs(props)
    return not any(_segment_hits_box(eye, p, X, h) for p in _robot_points(PELVIS[:2])
                   for X, h in obbs)


@pytest.mark.parametrize("name", ["wall_push", "contact_switch", "stand", "stand_props",
                                  "far_reach", "damping"])
def test_default_camera_sees_the_whole_robot_past_every_prop(name):
    props = load_scenario(ROOT / "diagrams" / f"{name}.yaml").station.props
    eye, target = default_camera(props, PELVIS)
    assert np.allclose(target, PELVIS)
    assert _sees_robot(props, eye)
    # Far enough to frame ~2.3 m in Meshcat's 75 deg field of view, not in the next room.
    assert 1.3 < np.linalg.norm(eye - target) < 2.5
    assert eye[2] > target[2]


def test_default_camera_of_the_wall_push_is_on_the_robots_side_of_the_wall():
    eye, _ = default_camera([Wall(distance=0.48, height=2.0, width=1.5)], PELVIS)
    assert eye[0] < 0.48
    # The former fixed eye (1.7, 1.2, 1.3) was behind the wall.
    assert not _sees_robot([Wall(distance=0.48, height=2.0, width=1.5)],
                           np.array([1.7, 1.2, 1.3]))


def test_default_camera_prefers_a_front_three_quarter_view():
    eye, _ = default_camera([], PELVIS)
    assert math.degrees(math.atan2(eye[1], eye[0])) == pytest.approx(30.0, abs=8.0)
    eye, _ = default_camera([SideWall(y_face=-0.418, length=1.0, x_center=0.275)], PELVIS)
    assert eye[0] > 0 and eye[1] > 0        # front left, the wall behind the robot
    eye, _ = default_camera([Table()], PELVIS)
    assert _sees_robot([Table()], eye)


def test_a_climb_is_framed_from_its_left_side_at_both_ends():
    """The stairs: the robot's travel (its feet's last world-frame targets) is 0.65 m
    forward and 0.20 m up; the view is centred half-way, from the robot's left (the rail
    on its right), far enough to frame the start and the top."""
    from seiko_drake.station import RobotStation
    from seiko_drake.views import scenario_travel, scene_camera
    s = load_scenario(ROOT / "diagrams" / "stairs_handrail.yaml")
    station = RobotStation(s.station)
    np.testing.assert_allclose(scenario_travel(s, station), [0.65, 0.0, 0.20], atol=1e-9)
    eye, target = scene_camera(s, station)
    np.testing.assert_allclose(target, PELVIS + [0.325, 0.0, 0.10], atol=0.01)
    assert eye[1] > 1.0 and abs(eye[0] - target[0]) < 0.3
    start, top = PELVIS, PELVIS + [0.65, 0.0, 0.20]
    for p in (start, top):
        assert not any(_segment_hits_box(eye, p, X, h) for X, h in _prop_obbs(s.station.props))
    # A scenario that stays in place keeps the former view.
    w = load_scenario(ROOT / "diagrams" / "wall_push.yaml")
    assert np.all(scenario_travel(w, RobotStation(w.station)) == 0.0)


def test_segment_box_intersection():
    X = RigidTransform([1.0, 0.0, 0.0])
    half = np.array([0.1, 0.5, 0.5])
    assert _segment_hits_box([0, 0, 0], [2, 0, 0], X, half)
    assert not _segment_hits_box([0, 0, 0], [0.8, 0, 0], X, half)
    assert not _segment_hits_box([0, 1, 0], [2, 1, 0], X, half)


# -- small pieces ------------------------------------------------------------------------
def test_convex_hull_of_two_soles():
    corners = [(x + dx, y + dy) for x, y in ((0, 0.1), (0, -0.1))
               for dx in (-0.1, 0.1) for dy in (-0.05, 0.05)]
    hull = convex_hull_2d(corners)
    assert {tuple(np.round(p, 3)) for p in hull} == {
        (-0.1, -0.15), (0.1, -0.15), (0.1, 0.15), (-0.1, 0.15)}
    area = 0.5 * abs(sum(a[0] * b[1] - b[0] * a[1]
                         for a, b in zip(hull, np.roll(hull, -1, axis=0))))
    assert area == pytest.approx(0.2 * 0.3)


def test_clock_text():
    assert _Clock.text(0.0) == "  t 000"
    assert _Clock.text(3.25) == "  t 325"
    assert _Clock.text(36.0) == " t 3600"
    assert _Clock.text(123.456) == "t 12346"


def test_page_title():
    page = "<html><head>\n<title>MeshCat</title></head><body></body></html>"
    assert "<title>wall_push</title>" in set_page_title(page, "wall_push")
    assert "MeshCat" not in set_page_title(page, "wall_push")
    assert "<title>a &lt;b&gt;</title>" in set_page_title("<head></head>", "a <b>")


# -- the system on a standing robot (no pipeline: raw F/T) --------------------------------
def run_standing_views(config: StationConfig, t: float):
    """SeikoViews (no pipeline: raw F/T) on a station holding its default posture for
    ``t`` s: (station, the FakeMeshcat it drew on)."""
    station = RobotStation(config)
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    add_posture_hold(builder, station, st)
    meshcat = FakeMeshcat()
    views = builder.AddSystem(SeikoViews(station, meshcat, period=1 / 32, pipeline=False))
    builder.Connect(st.GetOutputPort("plant_state"), views.GetInputPort("plant_state"))
    for s in views.layout:
        builder.Connect(st.GetOutputPort(f"wrench_{s.name}"),
                        views.GetInputPort(f"wrench_{s.name}"))
    sim = Simulator(builder.Build())
    sim.Initialize()
    sim.AdvanceTo(t)
    return station, meshcat


@pytest.fixture(scope="module")
def standing_views():
    return run_standing_views(StationConfig(), 0.5)


def test_sole_force_arrows_point_up_out_of_the_ground(standing_views):
    station, m = standing_views
    weight = 9.81 * station.plant.CalcTotalMass(station.plant.CreateDefaultContext())
    lengths = []
    for foot in ("left_foot", "right_foot"):
        path = f"/seiko/forces/measured/{foot}"
        assert m.visible(path)
        X = m.world_pose(path)
        assert X.rotation().col(2)[2] > 0.99            # along +z: the force on the robot
        assert abs(X.translation()[2]) < 0.01            # from the sole, on the ground
        lengths.append(m.world_pose(f"{path}/head").translation()[2] - X.translation()[2])
    # 1 mm per newton: the two arrows together are the robot's weight.
    assert sum(lengths) == pytest.approx(weight * 1e-3, rel=0.1)
    for hand in ("left_hand", "right_hand"):            # free hands: no arrow
        assert not m.visible(f"/seiko/forces/measured/{hand}")
    assert not any(k.startswith("/seiko/forces/desired") for k in m.objects)


def test_com_projection_lies_in_the_support_polygon(standing_views):
    _, m = standing_views
    com = m.world_pose("/seiko/com").translation()
    assert abs(com[2]) < 0.01
    edges = [k for k in m.objects if k.startswith("/seiko/support/")]
    shown = [p.rsplit("/", 1)[0] for p in edges if m.visible(p.rsplit("/", 1)[0])]
    assert len(shown) >= 4
    points = np.array([m.world_pose(p).translation()[:2] for p in shown])
    hull = convex_hull_2d(points)
    # The CoM is inside the polygon whose edge midpoints these are.
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        assert (b[0] - a[0]) * (com[1] - a[1]) - (b[1] - a[1]) * (com[0] - a[0]) > 0
    assert 0.8 < m.world_pose("/seiko/com/line").translation()[2] * 2 < 1.2


def test_every_call_is_stamped_for_the_recording(standing_views):
    _, m = standing_views
    # All but the fixed layout of the clock's segments, set once, goes into the recording.
    assert all(t is not None or p.startswith("/seiko/clock") for p, t in m.times)
    stamped = {t for _, t in m.times if t is not None}
    assert {round(k / 32, 6) for k in range(17)} <= {round(t, 6) for t in stamped}


def test_clock_shows_the_sim_time(standing_views):
    _, m = standing_views
    lit = {i: "".join(s for s in "abcdefg" if m.visible(f"/seiko/clock/c{i}/{s}"))
           for i in range(7)}
    digits = {v: k for k, v in {"0": "abcdef", "5": "acdfg"}.items()}
    assert lit[2] == "defg"                       # "t"
    assert [digits.get(lit[i]) for i in (4, 5, 6)] == ["0", "5", "0"]   # 0.50


def test_point_contact_force_is_drawn_from_the_wall_surface():
    station = RobotStation(StationConfig())
    from seiko_drake.model import WholeBodyModel
    model = WholeBodyModel(station.robot)
    rotations = {n: model.contact_frame_rotation(n) for n in ("left_hand", "right_hand")}
    views = SeikoViews(station, FakeMeshcat(), period=0.1, pipeline=True,
                       contact_rotations=rotations)
    slot = views.layout.slot("left_hand")
    X_WE = RigidTransform([0.42, 0.2, 0.8])
    start, f = views._force(slot, X_WE, [0.0, 0.0, 50.0])   # 50 N normal, contact frame
    # The wall in front pushes the robot back (-x), from the ball's front surface.
    assert np.allclose(f, [-50.0, 0.0, 0.0], atol=1e-9)
    assert np.allclose(start, [0.44, 0.2, 0.8])
    foot = views.layout.slot("left_foot")
    start, f = views._force(foot, RigidTransform(), [0.0, -4.0, 0.0, 0.0, 0.0, 400.0])
    assert np.allclose(f, [0, 0, 400]) and np.allclose(start, [0.01, 0.0, 0.0])


def test_the_health_light_shows_the_worst_state():
    station = RobotStation(StationConfig())
    hands = {e.name: np.eye(3) for e in station.robot.effectors if e.type == "point"}
    meshcat = FakeMeshcat()
    views = SeikoViews(station, meshcat, period=0.1, pipeline=True, contact_rotations=hands)
    from seiko_drake.views import _Painter
    views._painter = _Painter(meshcat)
    ne = views.layout.count
    status = np.zeros(4 * ne + 3)
    lit = lambda: [meshcat.visible(f"/seiko/clock/health/{i}") for i in range(3)]  # noqa: E731
    views._draw_health(status)
    assert lit() == [True, False, False]
    status[ne + 2] = 1.0                    # a command stopped (left hand)
    views._draw_health(status)
    assert lit() == [False, True, False]
    status[4 * ne] = 0.3                    # fading
    views._draw_health(status)
    assert lit() == [False, False, True]
