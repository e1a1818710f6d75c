"""World props: flat ground, wall, stairs, slope, table, handrail.

All props are rigid hydroelastic geometry welded to the world, so the robot's compliant
soles and hands make the (soft) contact. Positions are in the world frame W, whose origin
is on the ground midway between the feet at the start, x forward, z up.
Each prop is a dataclass that a scenario lists with a YAML tag, e.g. ``!Wall {distance: 0.6}``.
"""

import dataclasses
import math

import numpy as np
from pydrake.geometry import (
    AddRigidHydroelasticProperties, Box, Cylinder, ProximityProperties,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import CoulombFriction

from seiko_drake.errors import ConfigError

_PROP_COLOR = np.array([0.6, 0.55, 0.5, 1.0])


@dataclasses.dataclass
class Wall:
    """A vertical wall facing the robot: its front face is the plane x = distance."""
    distance: float = 0.6       # m, from the world origin along +x
    height: float = 2.0         # m
    width: float = 2.0          # m, along y, centred on y_center
    y_center: float = 0.0
    thickness: float = 0.1


@dataclasses.dataclass
class SideWall:
    """A vertical wall on one side of the robot: its face is the plane y = y_face.

    y_face < 0 is on the robot's right (the right-hand support of the contact-switch
    experiment, paper Fig. 4, normal +y; docs/algorithm.md#stacked-wrench-layout).
    """
    y_face: float = -0.6
    height: float = 2.0
    length: float = 2.0         # along x, centred on x_center
    x_center: float = 0.0
    thickness: float = 0.1


@dataclasses.dataclass
class Stairs:
    x_start: float = 0.3        # m, front edge of the first step
    step_height: float = 0.1
    step_depth: float = 0.3
    num_steps: int = 3
    width: float = 1.0


@dataclasses.dataclass
class Slope:
    x_start: float = 0.3        # m, where the ramp leaves the ground
    angle_deg: float = 10.0     # rising along +x
    length: float = 1.5
    width: float = 1.0


@dataclasses.dataclass
class Table:
    x: float = 0.55             # centre of the top
    y: float = 0.0
    height: float = 0.8         # top surface height
    size_x: float = 0.4
    size_y: float = 0.8
    thickness: float = 0.05


@dataclasses.dataclass
class Handrail:
    """A bar along x at y whose axis passes through (x_center, height), rising along +x
    at ``pitch_deg`` (0: horizontal; a stair's rail follows its pitch, e.g.
    atan(0.10 / 0.30) = 18.43 deg for 10 cm steps 30 cm deep)."""
    y: float = -0.45
    height: float = 0.9
    x_center: float = 0.2
    length: float = 1.5
    radius: float = 0.02
    pitch_deg: float = 0.0


PROP_TYPES = (Wall, SideWall, Stairs, Slope, Table, Handrail)


def _check_positive(prop, *fields):
    for f in fields:
        v = getattr(prop, f)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigError(f"{type(prop).__name__}.{f} must be a positive number, got {v!r}")


def prop_boxes(prop) -> list[tuple[str, object, RigidTransform]]:
    """The (name, shape, X_WG) list of one prop."""
    name = type(prop).__name__.lower()
    if isinstance(prop, Wall):
        _check_positive(prop, "distance", "height", "width", "thickness")
        return [(name, Box(prop.thickness, prop.width, prop.height),
                 RigidTransform([prop.distance + prop.thickness / 2, prop.y_center,
                                 prop.height / 2]))]
    if isinstance(prop, SideWall):
        _check_positive(prop, "height", "length", "thickness")
        sign = -1.0 if prop.y_face < 0 else 1.0
        return [(name, Box(prop.length, prop.thickness, prop.height),
                 RigidTransform([prop.x_center, prop.y_face + sign * prop.thickness / 2,
                                 prop.height / 2]))]
    if isinstance(prop, Stairs):
        _check_positive(prop, "step_height", "step_depth", "num_steps", "width")
        out = []
        for i in range(int(prop.num_steps)):
            h = (i + 1) * prop.step_height
            out.append((f"{name}_{i}", Box(prop.step_depth, prop.width, h),
                        RigidTransform([prop.x_start + (i + 0.5) * prop.step_depth, 0.0,
                                        h / 2])))
        return out
    if isinstance(prop, Slope):
        _check_positive(prop, "angle_deg", "length", "width")
        a = math.radians(prop.angle_deg)
        t = 0.1
        R = RotationMatrix(RollPitchYaw(0.0, -a, 0.0))
        # Top face passes through (x_start, 0, 0) rising along +x.
        center_top = np.array([prop.x_start + prop.length / 2 * math.cos(a), 0.0,
                               prop.length / 2 * math.sin(a)])
        center = center_top - R.col(2) * t / 2
        return [(name, Box(prop.length, prop.width, t), RigidTransform(R, center))]
    if isinstance(prop, Table):
        _check_positive(prop, "height", "size_x", "size_y", "thickness")
        return [(name, Box(prop.size_x, prop.size_y, prop.thickness),
                 RigidTransform([prop.x, prop.y, prop.height - prop.thickness / 2]))]
    if isinstance(prop, Handrail):
        _check_positive(prop, "height", "length", "radius")
        if not (isinstance(prop.pitch_deg, (int, float)) and abs(prop.pitch_deg) < 80.0):
            raise ConfigError(f"Handrail.pitch_deg must be a number in (-80, 80) deg, "
                              f"got {prop.pitch_deg!r}")
        # The cylinder's z axis onto (cos a, 0, sin a): a pitch of pi/2 - a about y.
        a = math.radians(prop.pitch_deg)
        R = RotationMatrix(RollPitchYaw(0.0, math.pi / 2 - a, 0.0))
        return [(name, Cylinder(prop.radius, prop.length),
                 RigidTransform(R, [prop.x_center, prop.y, prop.height]))]
    raise ConfigError(f"unknown prop type {type(prop).__name__!r}")


def _rigid_props(friction: float, shape=None) -> ProximityProperties:
    props = ProximityProperties()
    if isinstance(shape, Cylinder):  # curved rigid shapes need a mesh resolution
        AddRigidHydroelasticProperties(shape.radius() / 2, props)
    else:
        AddRigidHydroelasticProperties(props)
    props.AddProperty("material", "coulomb_friction", CoulombFriction(friction, friction))
    return props


def add_world(plant, props: list, friction: float) -> None:
    """Registers the ground and the props on the world body."""
    if not (math.isfinite(friction) and friction > 0):
        raise ConfigError(f"friction must be a positive number, got {friction!r}")
    world = plant.world_body()
    # A thick box rather than a HalfSpace (no deformable-contact warning); top face z = 0.
    X_WGround = RigidTransform([0.0, 0.0, -0.5])
    plant.RegisterCollisionGeometry(world, X_WGround, Box(20.0, 20.0, 1.0), "ground",
                                    _rigid_props(friction))
    plant.RegisterVisualGeometry(world, RigidTransform([0, 0, -0.005]),
                                 Box(6.0, 6.0, 0.01), "ground_visual",
                                 np.array([0.8, 0.8, 0.8, 1.0]))
    for i, prop in enumerate(props):
        for name, shape, X_WG in prop_boxes(prop):
            plant.RegisterCollisionGeometry(world, X_WG, shape, f"{name}_{i}",
                                            _rigid_props(friction, shape))
            plant.RegisterVisualGeometry(world, X_WG, shape, f"{name}_{i}_visual",
                                         _PROP_COLOR)


def _top_under(shape, X_WG: RigidTransform, x: float, y: float) -> float | None:
    """Height of the top of a prop's box (a cylinder by its bounding box) above the
    point (x, y), where a vertical line meets it; None if it misses."""
    if isinstance(shape, Box):
        half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
    else:
        half = np.array([shape.radius(), shape.radius(), shape.length() / 2])
    X_GW = X_WG.inverse()
    o = X_GW.multiply(np.array([x, y, 100.0]))
    d = X_GW.rotation().multiply(np.array([0.0, 0.0, -1.0]))
    t_in, t_out = -math.inf, math.inf
    for i in range(3):                      # slab intersection of the line with the box
        if abs(d[i]) < 1e-12:
            if abs(o[i]) > half[i]:
                return None
            continue
        t0, t1 = sorted(((-half[i] - o[i]) / d[i], (half[i] - o[i]) / d[i]))
        t_in, t_out = max(t_in, t0), min(t_out, t1)
    if t_in > t_out:
        return None
    return 100.0 - t_in


def surface_under(props: list, x: float, y: float) -> tuple[float, str]:
    """(height, what) of the highest surface above (x, y): a prop's top or the ground
    (0, "ground"); ``what`` names the prop as ``props[i] (Type)``."""
    best, what = 0.0, "ground"
    for i, prop in enumerate(props):
        for _, shape, X_WG in prop_boxes(prop):
            z = _top_under(shape, X_WG, x, y)
            if z is not None and z > best:
                best, what = z, f"props[{i}] ({type(prop).__name__})"
    return best, what


def _closest_on_shape(shape, o: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(closest point, outward normal) on a box or cylinder (frame G) to the point o
    (G): the normal is along o - closest outside, the least-penetrated face's inside."""
    if isinstance(shape, Box):
        half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
        c = np.clip(o, -half, half)
        if np.any(c != o):
            return c, (o - c) / np.linalg.norm(o - c)
        i = int(np.argmax(np.abs(o) - half))
        n = np.zeros(3)
        n[i] = 1.0 if o[i] >= 0.0 else -1.0
        c = o.copy()
        c[i] = n[i] * half[i]
        return c, n
    r, h = shape.radius(), shape.length() / 2
    rho = math.hypot(o[0], o[1])
    s = min(1.0, r / rho) if rho > 0.0 else 0.0
    c = np.array([o[0] * s, o[1] * s, min(h, max(-h, o[2]))])
    if np.any(c != o):
        return c, (o - c) / np.linalg.norm(o - c)
    radial = np.array([o[0], o[1], 0.0]) / max(rho, 1e-12)   # inside: out radially
    return np.array([r * radial[0], r * radial[1], o[2]]), radial


def nearest_surface(props: list, p_W) -> tuple[float, np.ndarray, str]:
    """(distance, outward unit normal n_W, what) of the surface nearest to the point
    p_W: a face of a prop's box, a cylinder's side or caps, or the ground (z = 0, normal
    +z, "ground"); ``what`` names the prop as ``props[i] (Type)``. A point inside a
    prop is at distance 0 with the normal of its least-penetrated face."""
    p = np.asarray(p_W, dtype=float)
    best = (abs(float(p[2])), np.array([0.0, 0.0, 1.0]), "ground")
    for i, prop in enumerate(props):
        for _, shape, X_WG in prop_boxes(prop):
            o = X_WG.inverse().multiply(p)
            c, n_G = _closest_on_shape(shape, o)
            d = float(np.linalg.norm(o - c))
            if d < best[0]:
                n_W = X_WG.rotation().multiply(n_G)
                best = (d, n_W, f"props[{i}] ({type(prop).__name__})")
    return best
