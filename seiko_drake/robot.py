"""The robot description (models/<robot>.yaml): URDF, joints, limits, stiffness, effectors.

One file read by both the simulated plant and the controller's own model, so that they
agree on every number. Its schema is docs/robots.md (and docs/algorithm.md#robot-model);
the packaged default is named in models/__init__.py.
"""
from __future__ import annotations

import dataclasses
import importlib
import math
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from seiko_drake.errors import ConfigError


#: Where an effector's measured wrench comes from (docs/robots.md#wrench-source).
WRENCH_SOURCES = ("ft", "joint_torques")
#: An effector's contact role (docs/robots.md#schema).
ROLES = ("foot", "hand")
_LIMIT_FIELDS = ("lower", "upper", "velocity", "effort")


@dataclasses.dataclass(frozen=True)
class JointSpec:
    name: str
    lower: float
    upper: float
    velocity: float
    effort: float
    K: float
    default: float
    margin_scale: float = 1.0
    damping: float | None = None   # N m s/rad; None: servo_damping_s * K


@dataclasses.dataclass(frozen=True)
class EffectorSpec:
    name: str
    frame: str
    type: str  # "plane" or "point"
    sensor_joint: str
    contact_rpy: tuple[float, float, float] | None = None
    wrench_source: str | None = None   # "ft" | "joint_torques"; None: the robot's default
    role: str | None = None            # "foot" | "hand"; None: plane -> foot, point -> hand

    @property
    def wrench_size(self) -> int:
        return 6 if self.type == "plane" else 3

    @property
    def contact_role(self) -> str:
        """``foot`` (a support: the Retargeting's foot limits and weights) or ``hand``;
        by default a plane contact is a foot and a point contact a hand."""
        if self.role is not None:
            return self.role
        return "foot" if self.type == "plane" else "hand"


@dataclasses.dataclass(frozen=True)
class AddedLinkSpec:
    name: str
    parent: str
    joint: str
    xyz: tuple[float, float, float]
    mass: float
    ball_radius: float = 0.0           # 0: no ball (e.g. a sole frame)


@dataclasses.dataclass(frozen=True)
class ContactSpec:
    hydroelastic_modulus: float
    hunt_crossley_dissipation: float
    hand_hydroelastic_modulus: float
    margin: float
    friction: float
    sole_size: tuple[float, float, float] = (0.0, 0.0, 0.0)   # required with a plane contact


@dataclasses.dataclass(frozen=True)
class RobotDescription:
    name: str
    urdf_package: str
    urdf_path: str
    base_body: str
    imu_body: str
    torso_body: str
    servo_damping_s: float
    position_margin_rad: float
    joints: tuple[JointSpec, ...]
    locked_joints: dict
    removed_links: tuple[str, ...]
    effectors: tuple[EffectorSpec, ...]
    added_links: tuple[AddedLinkSpec, ...]
    contact: ContactSpec
    urdf_file: str = ""                # a URDF file instead of (urdf_package, urdf_path)
    expected_mass_kg: float | None = None
    wrench_source: str = "ft"          # default of the effectors' wrench_source
    limits_source: str = ""            # where the joint limits come from (documentation)
    licence: str = ""                  # of the URDF and meshes (documentation)

    # ---- vector views, in the controlled-joint order --------------------------------
    @property
    def n(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    def _vec(self, field: str) -> np.ndarray:
        return np.array([getattr(j, field) for j in self.joints], dtype=float)

    @property
    def K(self) -> np.ndarray:
        return self._vec("K")

    @property
    def damping(self) -> np.ndarray:
        """Servo damping per joint: its ``damping`` if given, else servo_damping_s * K."""
        d = self.servo_damping_s * self.K
        for i, j in enumerate(self.joints):
            if j.damping is not None:
                d[i] = j.damping
        return d

    def effector_wrench_source(self, name: str) -> str:
        """``ft`` or ``joint_torques`` (docs/robots.md#wrench-source)."""
        e = self.effector(name)
        return e.wrench_source if e.wrench_source is not None else self.wrench_source

    @property
    def effort(self) -> np.ndarray:
        return self._vec("effort")

    @property
    def velocity_limit(self) -> np.ndarray:
        return self._vec("velocity")

    @property
    def lower(self) -> np.ndarray:
        return self._vec("lower")

    @property
    def upper(self) -> np.ndarray:
        return self._vec("upper")

    @property
    def default_posture(self) -> np.ndarray:
        return self._vec("default")

    @property
    def reduced_lower(self) -> np.ndarray:
        """Retargeting limits: URDF bound + margin (15 deg, torso_2 x0.7;
        docs/algorithm.md#retargeting-constraints)."""
        return self.lower + self.position_margin_rad * self._vec("margin_scale")

    @property
    def reduced_upper(self) -> np.ndarray:
        return self.upper - self.position_margin_rad * self._vec("margin_scale")

    def effector(self, name: str) -> EffectorSpec:
        for e in self.effectors:
            if e.name == name:
                return e
        raise ConfigError(
            f"unknown effector {name!r}; known: {[e.name for e in self.effectors]}")

    @property
    def effector_names(self) -> list[str]:
        return [e.name for e in self.effectors]

    def ball_radius(self, frame: str) -> float:
        """The radius of the ball at ``frame``: its added link's ``ball_radius``, or the
        ball of an added link welded at its origin (two effectors on one ball); 0: none."""
        for a in self.added_links:
            if a.name == frame and a.ball_radius > 0:
                return a.ball_radius
        for a in self.added_links:
            if a.parent == frame and not any(a.xyz):
                return self.ball_radius(a.name)
        return 0.0

    def point_root(self, frame: str) -> str:
        """The frame ``frame`` coincides with at every configuration: up its chain of
        added links welded at zero offset (two effectors on one ball share it)."""
        by_name = {a.name: a for a in self.added_links}
        while frame in by_name and not any(by_name[frame].xyz):
            frame = by_name[frame].parent
        return frame

    def has_own_ball(self, frame: str) -> bool:
        """Whether ``frame``'s added link carries the ball geometry itself."""
        return any(a.name == frame and a.ball_radius > 0 for a in self.added_links)


def _require(d: dict, key: str, where: str):
    if key not in d:
        raise ConfigError(f"{where}: missing field {key!r}")
    return d[key]


def _build(cls, d: dict, where: str):
    if not isinstance(d, dict):
        raise ConfigError(f"{where}: expected a mapping, got {d!r}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(d) - names
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {sorted(unknown)}")
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name in d:
            v = d[f.name]
            if isinstance(v, list):
                v = tuple(v)
            if f.type in ("float", "float | None") and v is not None:
                # PyYAML reads '5.0e6' (no exponent sign) as a string: coerce, naming the field.
                try:
                    v = float(v)
                except (TypeError, ValueError):
                    raise ConfigError(f"{where}: field {f.name!r} = {v!r} is not a number")
            kwargs[f.name] = v
        elif f.default is dataclasses.MISSING:
            raise ConfigError(f"{where}: missing field {f.name!r}")
    return cls(**kwargs)


def default_robot_file() -> Path:
    # models/ is mapped onto seiko_drake.models by pyproject's package-dir.
    name = importlib.import_module("seiko_drake.models").DEFAULT_ROBOT_FILE
    return Path(str(resources.files("seiko_drake.models").joinpath(name)))


def _urdf_source(raw: dict, path: Path, where: str) -> tuple[str, str, str]:
    """(package, path in it, file) from ``urdf: {package, path}`` or ``urdf: {file}``
    (a file relative to the robot file's folder)."""
    src = _require(raw, "urdf", where)
    if not isinstance(src, dict) or not (set(src) == {"package", "path"}
                                         or set(src) == {"file"}):
        raise ConfigError(f"{where}: urdf must be {{package: ..., path: ...}} or "
                          f"{{file: ...}}, got {src!r}")
    if "file" in src:
        return "", "", str((path.parent / str(src["file"])).resolve())
    return str(src["package"]), str(src["path"]), ""


def _joint_specs(raw: dict, urdf: tuple[str, str, str], where: str) -> tuple[JointSpec, ...]:
    """The controlled joints; a limit a joint does not give is read from the URDF."""
    entries = _require(raw, "joints", where)
    if not isinstance(entries, list):
        raise ConfigError(f"{where}: joints must be a list")
    urdf_limits = None
    joints = []
    for i, j in enumerate(entries):
        j = dict(j) if isinstance(j, dict) else j
        if isinstance(j, dict) and any(f not in j for f in _LIMIT_FIELDS):
            if urdf_limits is None:
                from seiko_drake.urdf_adapter import urdf_joint_limits, urdf_location
                stub = dataclasses.replace(_STUB, urdf_package=urdf[0], urdf_path=urdf[1],
                                           urdf_file=urdf[2])
                urdf_limits = urdf_joint_limits(urdf_location(stub)[0])
            lim = urdf_limits.get(str(j.get("name")), {})
            for f in _LIMIT_FIELDS:
                if f not in j and f in lim:
                    j[f] = lim[f]
        joints.append(_build(JointSpec, j, f"{where}: joints[{i}]"))
    return tuple(joints)


def _check_joints(joints: tuple[JointSpec, ...], where: str) -> None:
    for j in joints:
        for field in ("lower", "upper", "velocity", "effort", "K", "default"):
            v = getattr(j, field)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"{where}: joint {j.name!r} field {field!r} = {v!r} "
                                  "is not a finite number")
        if not j.lower < j.upper:
            raise ConfigError(f"{where}: joint {j.name!r}: lower {j.lower} >= upper {j.upper}")
        if j.K <= 0 or j.effort <= 0 or j.velocity <= 0:
            raise ConfigError(f"{where}: joint {j.name!r}: K, effort, velocity must be > 0")
        if j.damping is not None and not (math.isfinite(j.damping) and j.damping >= 0):
            raise ConfigError(f"{where}: joint {j.name!r}: damping must be >= 0")
        if not j.lower <= j.default <= j.upper:
            raise ConfigError(f"{where}: joint {j.name!r}: default {j.default} outside "
                              f"[{j.lower}, {j.upper}]")
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise ConfigError(f"{where}: duplicate joint names")


def _effector_specs(raw: dict, where: str) -> tuple[EffectorSpec, ...]:
    effectors = []
    for name, fields in _require(raw, "effectors", where).items():
        spec = _build(EffectorSpec, dict(fields, name=name), f"{where}: effectors.{name}")
        if spec.type not in ("plane", "point"):
            raise ConfigError(f"{where}: effectors.{name}.type = {spec.type!r}; "
                              "expected 'plane' or 'point'")
        if spec.type == "point" and (spec.contact_rpy is None or len(spec.contact_rpy) != 3):
            raise ConfigError(f"{where}: effectors.{name}: a point contact needs contact_rpy")
        if spec.role is not None and spec.role not in ROLES:
            raise ConfigError(f"{where}: effectors.{name}.role = {spec.role!r}; "
                              f"expected one of {ROLES}")
        if spec.wrench_source is not None and spec.wrench_source not in WRENCH_SOURCES:
            raise ConfigError(f"{where}: effectors.{name}.wrench_source = "
                              f"{spec.wrench_source!r}; expected one of {WRENCH_SOURCES}")
        effectors.append(spec)
    return tuple(effectors)


_TOP_LEVEL = ("name", "urdf", "base_body", "imu_body", "torso_body", "servo_damping_s",
              "position_margin_rad", "joints", "locked_joints", "removed_links", "effectors",
              "added_links", "contact", "expected_mass_kg", "wrench_source", "limits_source",
              "licence")


def resolve_robot_file(path: str | Path | None) -> Path:
    """A robot file: a path to a YAML file, or a packaged robot's name (``NAME``,
    ``NAME.yaml`` or ``models/NAME.yaml``); None: the default robot (models/__init__.py)."""
    if path is None or str(path) == "":
        return default_robot_file()
    path = Path(path)
    if path.is_file():
        return path
    name = path.name if path.suffix == ".yaml" else f"{path.name}.yaml"
    packaged = Path(str(resources.files("seiko_drake.models").joinpath(name)))
    if path.parent in (Path("."), Path("models")) and packaged.is_file():
        return packaged
    return path


def load_robot_description(path: str | Path | None = None) -> RobotDescription:
    """Reads and validates a robot description YAML (default: models/__init__.py; a
    packaged robot by name, see :func:`resolve_robot_file`; the schema: docs/robots.md)."""
    path = resolve_robot_file(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except FileNotFoundError as e:
        raise ConfigError(f"robot description not found: {str(path)!r}") from e
    where = str(path)
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a mapping")
    unknown = set(raw) - set(_TOP_LEVEL)
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {sorted(unknown)}")
    urdf = _urdf_source(raw, path, where)
    joints = _joint_specs(raw, urdf, where)
    _check_joints(joints, where)
    effectors = _effector_specs(raw, where)
    added = tuple(_build(AddedLinkSpec, a, f"{where}: added_links[{i}]")
                  for i, a in enumerate(raw.get("added_links", [])))
    contact = _build(ContactSpec, _require(raw, "contact", where), f"{where}: contact")
    if any(e.type == "plane" for e in effectors) and (
            len(contact.sole_size) != 3 or min(contact.sole_size) <= 0):
        raise ConfigError(f"{where}: contact.sole_size must be 3 positive sizes (m) with "
                          f"a plane effector, got {contact.sole_size!r}")
    if not any(e.contact_role == "foot" for e in effectors):
        raise ConfigError(f"{where}: effectors: no foot (a plane effector, or role: foot)")
    wrench_source = str(raw.get("wrench_source", "ft"))
    if wrench_source not in WRENCH_SOURCES:
        raise ConfigError(f"{where}: wrench_source = {wrench_source!r}; expected one of "
                          f"{WRENCH_SOURCES}")
    mass = raw.get("expected_mass_kg")
    return RobotDescription(
        name=_require(raw, "name", where),
        urdf_package=urdf[0],
        urdf_path=urdf[1],
        urdf_file=urdf[2],
        base_body=_require(raw, "base_body", where),
        imu_body=_require(raw, "imu_body", where),
        torso_body=_require(raw, "torso_body", where),
        servo_damping_s=float(_require(raw, "servo_damping_s", where)),
        position_margin_rad=float(_require(raw, "position_margin_rad", where)),
        joints=joints,
        locked_joints=dict(raw.get("locked_joints", {})),
        removed_links=tuple(raw.get("removed_links", [])),
        effectors=effectors,
        added_links=added,
        contact=contact,
        expected_mass_kg=None if mass is None else float(mass),
        wrench_source=wrench_source,
        limits_source=str(raw.get("limits_source", "")),
        licence=str(raw.get("licence", "")),
    )


#: A placeholder description, only to locate a URDF before the joints are read.
_STUB = RobotDescription(
    name="", urdf_package="", urdf_path="", base_body="", imu_body="", torso_body="",
    servo_damping_s=0.0, position_margin_rad=0.0, joints=(), locked_joints={},
    removed_links=(), effectors=(), added_links=(),
    contact=ContactSpec(0.0, 0.0, 0.0, 0.0, 0.0))
