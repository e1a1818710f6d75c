"""What the Meshcat views (the live view and ``replay.html``) show besides the robot.

- :func:`default_camera`: a camera per scenario that looks at the pelvis from the open
  side of every prop (no line of sight from the eye to the robot crosses a prop), at a
  distance that frames the whole robot in Meshcat's default field of view.
- :class:`SeikoViews`, a LeafSystem that publishes at the scenario's publish period
  (so that a Meshcat recording records it like the robot), under ``/seiko``:

  - ``/seiko/forces/measured/<effector>`` and ``/seiko/forces/desired/<effector>``:
    contact-force arrows, the force ON the robot drawn from the contact point out of the
    surface (1 mm/N for the soles, 4 mm/N for the hands' smaller forces, by default):
    measured (``lambda_read`` of the ReadModel; raw F/T
    without the pipeline) and desired (``lambda_d`` of the Retargeting). Plane contacts
    start at their centre of pressure, point contacts on the ball's surface.
  - ``/seiko/com``: the ground projection of the true centre of mass (a disc and a plumb
    line up to the CoM);
  - ``/seiko/support``: the support polygon, the convex hull of the sole corners of the
    enabled feet (without the pipeline: the feet that carry > 20 N);
  - ``/seiko/clock``: the simulated time on a seven-segment readout above the robot,
    facing the default camera (Drake's Meshcat has no text object, and a 2-D overlay
    would not be recorded into the replay; its visibility switches are).

  Each group is a folder of Meshcat's control tree, so its checkbox toggles it.
- :func:`set_page_title`: the ``<title>`` of a StaticHtml page.

The views read only the pipeline's output ports and the station's ground-truth
``plant_state``; they change nothing in the simulation.
"""
from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import Box, Cylinder, MeshcatCone, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from seiko_drake.errors import ConfigError
from seiko_drake.layout import EffectorLayout
from seiko_drake.world import prop_boxes

if TYPE_CHECKING:  # pragma: no cover
    from seiko_drake.station import RobotStation

__all__ = ["ViewParams", "SeikoViews", "add_views", "default_camera", "scene_camera",
           "scenario_travel", "set_default_camera",
           "set_page_title", "MEASURED_RGBA", "DESIRED_RGBA"]

ROOT = "/seiko"
MEASURED_RGBA = Rgba(0.85, 0.2, 0.1, 1.0)     # red: measured (lambda_read)
DESIRED_RGBA = Rgba(0.1, 0.45, 0.95, 0.45)    # translucent blue, thicker: desired
_COM_RGBA = Rgba(0.95, 0.75, 0.0, 1.0)
_SUPPORT_RGBA = Rgba(0.1, 0.6, 0.2, 1.0)
_CLOCK_RGBA = Rgba(0.1, 0.1, 0.1, 1.0)
# The health light above the clock (issue 21): no action / a sensor dropped, a command
# stopped or refused, a push ended / faded to the Retargeting-only command or safe stop.
_HEALTH_RGBA = (Rgba(0.1, 0.7, 0.2, 1.0), Rgba(0.95, 0.65, 0.05, 1.0),
                Rgba(0.9, 0.1, 0.1, 1.0))

#: Meshcat's default camera: three.js PerspectiveCamera, vertical field of view 75 deg.
MESHCAT_FOV_DEG = 75.0


@dataclass
class ViewParams:
    meters_per_newton: float = 0.001   # arrow length per newton, plane contacts (soles)
    point_meters_per_newton: float = 0.004  # point contacts (hands: 75 N -> 30 cm)
    min_force_n: float = 2.0           # arrows of smaller forces are hidden
    support_min_force_n: float = 20.0  # without the pipeline: a foot in support
    frame_height_m: float = 2.3        # the height framed by the default camera
    elevation_deg: float = 20.0        # of the default camera above the horizontal


# -- the default camera ------------------------------------------------------------------
def _prop_obbs(props) -> list[tuple[RigidTransform, np.ndarray]]:
    """(X_WB, half sizes) of every prop's box (a cylinder by its bounding box)."""
    out = []
    for prop in props:
        for _, shape, X_WG in prop_boxes(prop):
            if isinstance(shape, Box):
                half = np.asarray(shape.size()) / 2
            elif isinstance(shape, Cylinder):  # along its z
                r = shape.radius()
                half = np.array([r, r, shape.length() / 2])
            else:
                raise TypeError(f"no bounding box for a {type(shape).__name__}")
            out.append((X_WG, half))
    return out


def _segment_hits_box(a, b, X_WB: RigidTransform, half: np.ndarray) -> bool:
    """Whether the segment a-b crosses the (oriented) box (slab test in its frame)."""
    X_BW = X_WB.inverse()
    p, q = X_BW.multiply(np.asarray(a, float)), X_BW.multiply(np.asarray(b, float))
    d = q - p
    t0, t1 = 0.0, 1.0
    for i in range(3):
        if abs(d[i]) < 1e-12:
            if abs(p[i]) > half[i]:
                return False
            continue
        ta, tb = (-half[i] - p[i]) / d[i], (half[i] - p[i]) / d[i]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        if t0 > t1:
            return False
    return True


def _robot_points(base_xy) -> np.ndarray:
    """Sample points of the standing robot's volume (feet to head)."""
    x0, y0 = base_xy
    return np.array([[x0 + x, y0 + y, z] for x in (-0.12, 0.12) for y in (-0.25, 0.0, 0.25)
                     for z in (0.05, 0.5, 1.0, 1.45, 1.75)])


#: The preferred view azimuth [deg] (0 = in front of the robot, along +x; 90 = its left):
#: a three-quarter front view, which sees the hands' and the feet's forces from the side.
PREFERRED_AZIMUTH_DEG = 35.0


def _angle_between_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def default_camera(props, target, *, params: ViewParams | None = None,
                   travel=None) -> tuple[np.ndarray, np.ndarray]:
    """(eye, target) of the default view of a scenario, in the world frame.

    Among view directions every 15 deg of azimuth around ``target`` (the pelvis), at the
    camera's elevation and the distance that frames ``frame_height_m`` in Meshcat's
    75 deg field of view, takes the one from which the fewest lines of sight to points of
    the robot's volume cross a prop box (none, unless the props surround the robot); among
    those, the one nearest :data:`PREFERRED_AZIMUTH_DEG`. E.g. a wall in front of the robot
    turns the view to its left side (the wall then seen edge-on beside the robot).
    ``travel``: how far the pelvis goes during the scenario (:func:`scenario_travel`,
    e.g. up a flight of stairs): the view is centred half-way, frames the height plus
    the travel, sees the robot at both ends and prefers the walk's left side.
    """
    params = params or ViewParams()
    travel = np.zeros(3) if travel is None else np.asarray(travel, dtype=float)
    start = np.asarray(target, dtype=float)
    target = start + travel / 2
    obbs = _prop_obbs(props)
    points = np.vstack([_robot_points(start[:2]),
                        _robot_points((start + travel)[:2]) + [0.0, 0.0, travel[2]]])
    distance = (params.frame_height_m + float(np.linalg.norm(travel))) / 2 \
        / math.tan(math.radians(MESHCAT_FOV_DEG / 2))
    preferred = PREFERRED_AZIMUTH_DEG
    if np.linalg.norm(travel[:2]) > 0.1:       # a walk: seen from its left side
        preferred = math.degrees(math.atan2(travel[1], travel[0])) + 90.0
    el = math.radians(params.elevation_deg)
    best = None
    for k in range(24):
        az = k * 15.0
        a = math.radians(az)
        u = np.array([math.cos(el) * math.cos(a), math.cos(el) * math.sin(a), math.sin(el)])
        eye = target + distance * u
        blocked = sum(any(_segment_hits_box(eye, p, X, h) for X, h in obbs) for p in points)
        key = (blocked, _angle_between_deg(az, preferred))
        if best is None or key < best[0]:
            best = (key, eye)
    assert best is not None
    return best[1], target


def clock_pose(props, eye, target) -> RigidTransform:
    """Where the sim-time readout goes: beside the robot's head, in the plane through the
    target that faces the camera (x to the screen's right, z up), on the side (right, else
    left) from which the camera sees it past the props."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    u = eye - target
    u[2] = 0.0
    u /= max(np.linalg.norm(u), 1e-9)
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(-u, up)
    R = RotationMatrix(np.column_stack([right, np.cross(up, right), up]))
    obbs = _prop_obbs(props)
    for side in (1.0, -1.0):
        p = target + side * 0.55 * right + np.array([0.0, 0.0, 0.62])
        if not any(_segment_hits_box(eye, p, X, h) for X, h in obbs):
            break
    return RigidTransform(R, p)


def camera_target(station: RobotStation) -> np.ndarray:
    """The pelvis (floating base) at the default pose."""
    return np.asarray(station.X_WB_default.translation(), dtype=float)


def scenario_travel(scenario, station: RobotStation) -> np.ndarray:
    """How far the robot goes in a scenario, estimated from its timeline: the midpoint of
    the feet's last absolute (``frame: world`` ``pose``) !MoveTo targets, on the surface
    under them for ``onto_surface``, from the feet's midpoint at the start (the world
    origin, on the surface under it: RobotStation's default pose); zero when a foot has
    none (the robot stays where it stands)."""
    from seiko_drake.timeline import MoveTo
    from seiko_drake.world import surface_under
    last: dict = {}
    feet = set(EffectorLayout.from_robot(station.robot).foot_names())
    for e in scenario.timeline:
        if isinstance(e, MoveTo) and e.effector in feet and len(e.pose or ()) >= 3 \
                and e.frame == "world":
            x, y, z = (float(v) for v in e.pose[:3])
            if e.onto_surface:
                z = surface_under(scenario.station.props, x, y)[0]
            last[e.effector] = np.array([x, y, z])
    if len(last) < len(feet):
        return np.zeros(3)
    start = np.array([0.0, 0.0, surface_under(scenario.station.props, 0.0, 0.0)[0]])
    return np.mean([last[f] for f in sorted(feet)], axis=0) - start


def scene_camera(scenario, station: RobotStation) -> tuple[np.ndarray, np.ndarray]:
    """(eye, target) of a scenario's default view: :func:`default_camera` at the start
    pelvis, with the robot's :func:`scenario_travel`."""
    return default_camera(scenario.station.props, camera_target(station),
                          travel=scenario_travel(scenario, station))


def set_default_camera(meshcat, built) -> tuple[np.ndarray, np.ndarray]:
    """Puts Meshcat's camera at the scenario's :func:`scene_camera`; returns it."""
    eye, target = scene_camera(built.scenario, built.station)
    meshcat.SetCameraPose(eye, target)
    return eye, target


def set_page_title(page: str, title: str) -> str:
    """The StaticHtml ``page`` with its ``<title>`` set to ``title``."""
    tag = f"<title>{html.escape(title)}</title>"
    if re.search(r"<title>.*?</title>", page, flags=re.S | re.I):
        return re.sub(r"<title>.*?</title>", lambda _: tag, page, count=1,
                      flags=re.S | re.I)
    return re.sub(r"<head>", lambda m: m.group(0) + tag, page, count=1, flags=re.I)


# -- drawing helpers ----------------------------------------------------------------------
def _z_to(v: np.ndarray) -> RotationMatrix:
    """A rotation whose z axis is along the unit vector ``v``."""
    z = v / np.linalg.norm(v)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return RotationMatrix(np.column_stack([x, np.cross(z, x), z]))


_FLIP = RotationMatrix.MakeXRotation(math.pi)


class _Painter:
    """Meshcat calls stamped with the publish time (recorded while recording).

    Every frame sends every value, visibilities included: a recording starts after the
    simulator's initialization, and each animation track shows its first key until then.
    """

    def __init__(self, meshcat):
        self.meshcat = meshcat
        self.t = 0.0

    def pose(self, path: str, X: RigidTransform) -> None:
        self.meshcat.SetTransform(path, X, self.t)

    def scale(self, path: str, s) -> None:
        self.meshcat.SetProperty(path, "scale", [float(v) for v in s], self.t)

    def show(self, path: str, visible: bool) -> None:
        self.meshcat.SetProperty(path, "visible", bool(visible), self.t)


class _Arrow:
    """An arrow from a start point along a vector: a unit cylinder scaled to the shaft's
    length and a cone head, under ``path``."""
    HEAD = 0.03  # m

    def __init__(self, painter: _Painter, path: str, rgba: Rgba, radius: float):
        self.p, self.path = painter, path
        m = painter.meshcat
        m.SetObject(f"{path}/shaft/bar", Cylinder(radius, 1.0), rgba)
        m.SetObject(f"{path}/head/cone", MeshcatCone(self.HEAD, 2.2 * radius, 2.2 * radius),
                    rgba)

    def draw(self, start, vec, min_length: float) -> None:
        length = float(np.linalg.norm(vec))
        if not np.isfinite(length) or length < min_length:
            self.p.show(self.path, False)
            return
        self.p.show(self.path, True)
        s = min(1.0, length / (2 * self.HEAD))        # short arrows: a smaller head
        shaft = max(length - s * self.HEAD, 1e-4)
        self.p.pose(self.path, RigidTransform(_z_to(np.asarray(vec)), np.asarray(start)))
        self.p.pose(f"{self.path}/shaft", RigidTransform([0.0, 0.0, shaft / 2]))
        self.p.scale(f"{self.path}/shaft/bar", [1.0, 1.0, shaft])
        self.p.pose(f"{self.path}/head", RigidTransform(_FLIP, [0.0, 0.0, length]))
        self.p.scale(f"{self.path}/head/cone", [s, s, s])


class _Bar:
    """A segment between two points: a unit box along x scaled to the length."""

    def __init__(self, painter: _Painter, path: str, rgba: Rgba, width: float,
                 thickness: float):
        self.p, self.path = painter, path
        painter.meshcat.SetObject(f"{path}/bar", Box(1.0, width, thickness), rgba)

    def draw(self, a, b) -> None:
        a, b = np.asarray(a, float), np.asarray(b, float)
        d = b - a
        length = float(np.linalg.norm(d))
        if length < 1e-6:
            self.p.show(self.path, False)
            return
        self.p.show(self.path, True)
        x = d / length
        z = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        y = np.cross(z, x)
        y /= np.linalg.norm(y)
        R = RotationMatrix(np.column_stack([x, y, np.cross(x, y)]))
        self.p.pose(self.path, RigidTransform(R, (a + b) / 2))
        self.p.scale(f"{self.path}/bar", [length, 1.0, 1.0])


# Seven-segment digits: segments a (top), b (top right), c (bottom right), d (bottom),
# e (bottom left), f (top left), g (middle).
_SEGMENTS = {
    "0": "abcdef", "1": "bc", "2": "abdeg", "3": "abcdg", "4": "bcfg", "5": "acdfg",
    "6": "acdefg", "7": "abc", "8": "abcdefg", "9": "abcdfg", " ": "", "t": "defg",
}


class _Clock:
    """``t 12.34`` (seconds): seven-segment characters in the plane of ``X_WClock`` (x to the
    right, z up); each segment a box whose visibility follows the time."""
    H, W, T = 0.10, 0.05, 0.011   # digit height, width, segment thickness [m]
    INT_DIGITS = 3

    def __init__(self, painter: _Painter, path: str, X_WClock: RigidTransform):
        self.p, self.path = painter, path
        m = painter.meshcat
        m.SetTransform(path, X_WClock)
        H, W, T = self.H, self.W, self.T
        centres = {"a": (0, H), "b": (W / 2, 3 * H / 4), "c": (W / 2, H / 4), "d": (0, 0),
                   "e": (-W / 2, H / 4), "f": (-W / 2, 3 * H / 4), "g": (0, H / 2)}
        pitch = W * 1.8
        # "t", a blank, then the digits: the "t" moves next to the first digit.
        self._chars = 2 + self.INT_DIGITS + 2
        for i in range(self._chars):
            x0 = (i - (self._chars - 1) / 2) * pitch + (0.5 * pitch if i >= 5 else 0.0)
            for seg, (cx, cz) in centres.items():
                horizontal = seg in "adg"
                shape = Box(W, T, T) if horizontal else Box(T, T, H / 2)
                m.SetObject(f"{path}/c{i}/{seg}", shape, _CLOCK_RGBA)
                m.SetTransform(f"{path}/c{i}/{seg}", RigidTransform([x0 + cx, 0.0, cz]))
            if i == 4:  # the decimal point after the last integer digit
                m.SetObject(f"{path}/point", Box(T, T, T), _CLOCK_RGBA)
                m.SetTransform(f"{path}/point", RigidTransform([x0 + 0.75 * pitch, 0, 0]))

    @classmethod
    def text(cls, t: float) -> str:
        """The characters shown at time t, e.g. ``"t   325"`` for 3.25 s (the decimal point
        is fixed before the last two)."""
        width = cls.INT_DIGITS + 3
        number = f"{min(max(t, 0.0), 10 ** cls.INT_DIGITS - 0.01):{width}.2f}"
        chars = list("  " + number.replace(".", ""))
        first = next(i for i, c in enumerate(chars) if c != " ")
        chars[first - 2] = "t"
        return "".join(chars)

    def draw(self, t: float) -> None:
        for i, ch in enumerate(self.text(t)):
            on = _SEGMENTS.get(ch, "")
            for seg in "abcdefg":
                self.p.show(f"{self.path}/c{i}/{seg}", seg in on)


def convex_hull_2d(points) -> np.ndarray:
    """Counter-clockwise convex hull of 2-D points (Andrew's monotone chain)."""
    pts = sorted({(float(p[0]), float(p[1])) for p in points})
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


# -- the system ---------------------------------------------------------------------------
class SeikoViews(LeafSystem):
    """Publishes the contact forces, CoM projection, support polygon and sim time to
    Meshcat (see the module docstring), every ``period`` seconds and at initialization.

    Input ports: ``plant_state`` (the station's ground truth); with ``pipeline=True``
    ``lambda_d`` (stacked, contact frames), ``contact_state`` (3 ne) and
    ``wrench_<effector>`` (the ReadModel's contact-frame wrenches); without it the same
    ports carry the raw F/T readings (6, effector frame). ``contact_rotations``: R_WC of the
    point contacts' fixed contact frames (the Retargeting model's), needed with the
    pipeline.
    """

    def __init__(self, station: RobotStation, meshcat, *, period: float, pipeline: bool,
                 contact_rotations: dict | None = None, camera=None,
                 params: ViewParams | None = None):
        super().__init__()
        self._station, self._plant = station, station.plant
        self._meshcat, self._params = meshcat, params or ViewParams()
        self.layout = lay = EffectorLayout.from_robot(station.robot)
        self._pipeline = pipeline
        self._R_WC = {k: np.asarray(v) for k, v in (contact_rotations or {}).items()}
        if pipeline and any(s.name not in self._R_WC for s in lay if not s.is_plane):
            raise ValueError("SeikoViews: contact_rotations needs every point contact")
        self._camera = camera
        plant = self._plant
        self._ctx = plant.CreateDefaultContext()
        self._frames = [plant.GetFrameByName(station.robot.effector(s.name).frame)
                        for s in lay]
        self._radius = {e.frame: station.robot.ball_radius(e.frame)
                        for e in station.robot.effectors}
        self._sole = np.asarray(station.robot.contact.sole_size, dtype=float)
        self._late_loads = [(load.time_s, body, load.mass_kg)
                            for load, body in station.hand_load_bodies if load.time_s > 0]
        self._state_port = self.DeclareVectorInputPort(
            "plant_state", plant.num_multibody_states())
        if pipeline:
            self._lambda_d = self.DeclareVectorInputPort("lambda_d", lay.wrench_size)
            self._cs = self.DeclareVectorInputPort("contact_state", 3 * lay.count)
            self._read = [self.DeclareVectorInputPort(f"wrench_{s.name}", s.size)
                          for s in lay]
            # The Retargeting's contact_frames (optional: else contact_rotations).
            self._frames_in = self.DeclareVectorInputPort("contact_frames", 9 * lay.count)
            # Optional: the HealthMonitor's status (seiko_drake.systems.health).
            self._health = self.DeclareVectorInputPort("health_status", 4 * lay.count + 3)
        else:
            self._read = [self.DeclareVectorInputPort(f"wrench_{s.name}", 6) for s in lay]
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self.DeclareInitializationPublishEvent(self._initialize)
        self._painter: _Painter | None = None
        self._health_level: int | None = None

    # -- typed port getters (the rule: seiko_drake.systems) ------------------------------
    def get_input_port_plant_state(self):
        return self._state_port

    def _pipeline_port(self, name: str):
        if not self._pipeline:
            raise ConfigError(f"SeikoViews: no {name!r} input without the pipeline")
        return getattr(self, name)

    def get_input_port_lambda_d(self):
        return self._pipeline_port("_lambda_d")

    def get_input_port_contact_state(self):
        return self._pipeline_port("_cs")

    def get_input_port_contact_frames(self):
        return self._pipeline_port("_frames_in")
    def get_input_port_health_status(self):
        return self._pipeline_port("_health")

    def get_input_port_wrench(self, effector: str):
        """The measured wrench of ``effector``: the ReadModel's contact-frame one with the
        pipeline, the raw F/T reading without it."""
        return self._read[self.layout.index(effector)]

    # -- scene ---------------------------------------------------------------------------
    def _initialize(self, context) -> None:
        m = self._meshcat
        m.Delete(ROOT)
        p = self._painter = _Painter(m)
        self._measured = [_Arrow(p, f"{ROOT}/forces/measured/{s.name}", MEASURED_RGBA, 0.006)
                          for s in self.layout]
        self._desired = ([_Arrow(p, f"{ROOT}/forces/desired/{s.name}", DESIRED_RGBA, 0.012)
                          for s in self.layout] if self._pipeline else [])
        m.SetObject(f"{ROOT}/com/disc", Cylinder(0.03, 0.004), _COM_RGBA)
        m.SetObject(f"{ROOT}/com/line/bar", Cylinder(0.004, 1.0), _COM_RGBA)
        n_edges = 4 * len(self.layout.foot_names())   # a sole's 4 corners, a point's 1
        self._edges = [_Bar(p, f"{ROOT}/support/edge{i}", _SUPPORT_RGBA, 0.012, 0.004)
                       for i in range(n_edges)]
        self._loads_done = 0
        self._health_level = None
        self._clock = _Clock(p, f"{ROOT}/clock", self._clock_pose())
        self._publish(context)

    def _clock_pose(self) -> RigidTransform:
        if self._camera is None:
            return RigidTransform([0.5, 0.0, 1.7])
        return clock_pose(self._station.config.props, *self._camera)

    # -- one frame -----------------------------------------------------------------------
    def _publish(self, context) -> None:
        if self._painter is None:
            return
        t = context.get_time()
        self._painter.t = t
        plant, ctx = self._plant, self._ctx
        while self._loads_done < len(self._late_loads) and \
                self._late_loads[self._loads_done][0] <= t + 1e-9:
            _, body, mass = self._late_loads[self._loads_done]
            self._station.attach_load(ctx, body, mass)   # the CoM sees the load too
            self._loads_done += 1
        plant.SetPositionsAndVelocities(ctx, self._state_port.Eval(context))
        poses = [f.CalcPoseInWorld(ctx) for f in self._frames]
        lay, prm = self.layout, self._params
        read = [np.asarray(port.Eval(context)) for port in self._read]
        if self._pipeline:
            lambda_d = np.asarray(self._lambda_d.Eval(context))
            enabled = np.asarray(self._cs.Eval(context))[:lay.count] > 0.5
            if self._frames_in.HasValue(context):
                F = np.asarray(self._frames_in.Eval(context)).reshape(lay.count, 3, 3)
                self._R_WC.update({s.name: F[k] for k, s in enumerate(lay)
                                   if not s.is_plane})
        for k, slot in enumerate(lay):
            mpn = prm.meters_per_newton if slot.is_plane else prm.point_meters_per_newton
            min_len = prm.min_force_n * mpn
            start, f = self._force(slot, poses[k], read[k])
            self._measured[k].draw(start, mpn * f, min_len)
            if self._pipeline:
                start, f = self._force(slot, poses[k], lambda_d[slot.wrench])
                self._desired[k].draw(start, mpn * f, min_len)
        if self._pipeline:
            feet = [k for k, s in enumerate(lay) if s.is_foot and enabled[k]]
        else:   # raw F/T in the effector frame: the sole's z, a point's world z
            feet = [k for k, s in enumerate(lay) if s.is_foot and (
                read[k][5] if s.is_plane else poses[k].rotation().multiply(read[k][3:])[2])
                > self._params.support_min_force_n]
        vertices = self._support_vertices([(lay.slot(k), poses[k]) for k in feet])
        self._draw_support(vertices)
        self._draw_com(plant.CalcCenterOfMassPositionInWorld(ctx),
                       min((v[2] for v in vertices), default=0.0))
        self._clock.draw(t)
        if self._pipeline and self._health.HasValue(context):
            self._draw_health(np.asarray(self._health.Eval(context)))

    def _draw_health(self, status: np.ndarray) -> None:
        """The light: the worst state of the health monitor's status (three boxes, one
        visible; every frame, so that a recording animates it)."""
        ne, p = self.layout.count, self._painter
        assert p is not None
        level = 2 if status[4 * ne] > 0 or status[4 * ne + 1] > 0 else (
            1 if status[:4 * ne].any() else 0)
        if self._health_level is None:   # first frame of this scene: the boxes
            for i, rgba in enumerate(_HEALTH_RGBA):
                path = f"{ROOT}/clock/health/{i}"
                self._meshcat.SetObject(path, Box(0.06, 0.02, 0.06), rgba)
                self._meshcat.SetTransform(path, RigidTransform([0.0, 0.0, 0.17]))
        self._health_level = level
        for i in range(len(_HEALTH_RGBA)):
            p.show(f"{ROOT}/clock/health/{i}", i == level)

    def _force(self, slot, X_WE: RigidTransform, wrench) -> tuple[np.ndarray, np.ndarray]:
        """(start point, force on the robot) in the world, from a wrench in its frame."""
        wrench = np.asarray(wrench, dtype=float)
        if slot.is_plane:   # [torque; force] at the sole frame, in it
            tau, f = wrench[:3], wrench[3:]
            cop = np.zeros(3)
            if f[2] > 1.0:  # centre of pressure, kept on the sole
                half = self._sole[:2] / 2
                cop[:2] = np.clip([-tau[1] / f[2], tau[0] / f[2]], -half, half)
            return X_WE.multiply(cop), X_WE.rotation().multiply(f)
        if self._pipeline:  # 3-D force in the fixed contact frame C
            f_W = self._R_WC[slot.name] @ wrench
        else:               # raw F/T: [torque; force] in the effector frame
            f_W = X_WE.rotation().multiply(wrench[3:])
        n = np.linalg.norm(f_W)
        r = self._radius[self._station.robot.effector(slot.name).frame]
        start = X_WE.translation() - (r * f_W / n if n > 1e-9 else 0.0)
        return start, f_W

    def _support_vertices(self, feet: list) -> list:
        """The support polygon's candidate vertices (world): the corners of each sole,
        the lowest point of each point foot's ball."""
        sx, sy = self._sole[:2] / 2
        out = []
        for slot, X in feet:
            if slot.is_plane:
                out += [X.multiply([cx, cy, 0.0]) for cx in (-sx, sx) for cy in (-sy, sy)]
            else:
                r = self._radius[self._station.robot.effector(slot.name).frame]
                out.append(X.translation() - [0.0, 0.0, r])
        return out

    def _draw_support(self, vertices: list) -> None:
        corners = [v[:2] for v in vertices]
        hull = convex_hull_2d(corners) if corners else np.zeros((0, 2))
        z = min((v[2] for v in vertices), default=0.0) + 0.003
        for i, edge in enumerate(self._edges):
            if len(hull) >= 2 and i < len(hull):
                a, b = hull[i], hull[(i + 1) % len(hull)]
                edge.draw([a[0], a[1], z], [b[0], b[1], z])
            else:
                self._painter.show(edge.path, False)  # type: ignore[union-attr]

    def _draw_com(self, com, ground_z: float) -> None:
        p = self._painter
        assert p is not None
        z = ground_z + 0.004
        p.pose(f"{ROOT}/com", RigidTransform([com[0], com[1], z]))
        height = max(float(com[2]) - z, 1e-3)
        p.pose(f"{ROOT}/com/line", RigidTransform([0.0, 0.0, height / 2]))
        p.scale(f"{ROOT}/com/line/bar", [1.0, 1.0, height])


def add_views(builder, built_station_system, station: RobotStation, meshcat, *,
              period: float, pipeline=None, camera=None,
              params: ViewParams | None = None) -> SeikoViews:
    """Adds a :class:`SeikoViews` named ``views`` to ``builder``, wired to the station
    (``built_station_system``: its Diagram in ``builder``) and to the SEIKO ``pipeline``
    (:class:`~seiko_drake.pipeline.SeikoPipeline` or None)."""
    st = built_station_system
    rotations = None
    if pipeline is not None:
        model = pipeline.retargeting.core.model
        lay = EffectorLayout.from_robot(station.robot)
        rotations = {s.name: model.contact_frame_rotation(s.name) for s in lay
                     if not s.is_plane}
    views = builder.AddSystem(SeikoViews(station, meshcat, period=period,
                                         pipeline=pipeline is not None,
                                         contact_rotations=rotations, camera=camera,
                                         params=params))
    views.set_name("views")
    builder.Connect(st.GetOutputPort("plant_state"), views.GetInputPort("plant_state"))
    if pipeline is not None:
        rt, read = pipeline.retargeting, pipeline.read_model
        builder.Connect(rt.GetOutputPort("lambda_d"), views.GetInputPort("lambda_d"))
        builder.Connect(rt.GetOutputPort("contact_state"), views.GetInputPort("contact_state"))
        builder.Connect(rt.GetOutputPort("contact_frames"),
                        views.get_input_port_contact_frames())
        mon = pipeline.health
        for s in views.layout:
            # With the health monitor: what the feedback reads (a bad F/T replaced).
            src = read.GetOutputPort(f"wrench_{s.name}") if mon is None \
                else mon.get_output_port_wrench(s.name)
            builder.Connect(src, views.get_input_port_wrench(s.name))
        if mon is not None:
            builder.Connect(mon.get_output_port_status(), views.get_input_port_health_status())
    else:
        for s in views.layout:
            builder.Connect(st.GetOutputPort(f"wrench_{s.name}"),
                            views.GetInputPort(f"wrench_{s.name}"))
    return views
