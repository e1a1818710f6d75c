"""The robot description (models/talos.yaml): joints, limits, stiffness, effectors.

One file read by both the simulated plant and the controller's own model, so that they
agree on every number (see docs/algorithm.md#robot-model).
"""
from __future__ import annotations

import dataclasses
import math
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from seiko_drake.errors import ConfigError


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


@dataclasses.dataclass(frozen=True)
class EffectorSpec:
    name: str
    frame: str
    type: str  # "plane" or "point"
    sensor_joint: str
    contact_rpy: tuple[float, float, float] | None = None

    @property
    def wrench_size(self) -> int:
        return 6 if self.type == "plane" else 3


@dataclasses.dataclass(frozen=True)
class AddedLinkSpec:
    name: str
    parent: str
    joint: str
    xyz: tuple[float, float, float]
    mass: float
    ball_radius: float


@dataclasses.dataclass(frozen=True)
class ContactSpec:
    sole_size: tuple[float, float, float]
    hydroelastic_modulus: float
    hunt_crossley_dissipation: float
    hand_hydroelastic_modulus: float
    margin: float
    friction: float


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
        return self.servo_damping_s * self.K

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
            if f.type == "float":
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
    return Path(str(resources.files("seiko_drake.models").joinpath("talos.yaml")))


def load_robot_description(path: str | Path | None = None) -> RobotDescription:
    """Reads and validates a robot description YAML (default: models/talos.yaml)."""
    path = Path(path) if path is not None else default_robot_file()
    try:
        raw = yaml.safe_load(path.read_text())
    except FileNotFoundError as e:
        raise ConfigError(f"robot description not found: {str(path)!r}") from e
    where = str(path)
    joints = tuple(
        _build(JointSpec, j, f"{where}: joints[{i}]")
        for i, j in enumerate(_require(raw, "joints", where)))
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
        if not j.lower <= j.default <= j.upper:
            raise ConfigError(f"{where}: joint {j.name!r}: default {j.default} outside "
                              f"[{j.lower}, {j.upper}]")
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise ConfigError(f"{where}: duplicate joint names")
    effectors = []
    for name, fields in _require(raw, "effectors", where).items():
        spec = _build(EffectorSpec, dict(fields, name=name), f"{where}: effectors.{name}")
        if spec.type not in ("plane", "point"):
            raise ConfigError(f"{where}: effectors.{name}.type = {spec.type!r}; "
                              "expected 'plane' or 'point'")
        if spec.type == "point" and (spec.contact_rpy is None or len(spec.contact_rpy) != 3):
            raise ConfigError(f"{where}: effectors.{name}: a point contact needs contact_rpy")
        effectors.append(spec)
    added = tuple(_build(AddedLinkSpec, a, f"{where}: added_links[{i}]")
                  for i, a in enumerate(raw.get("added_links", [])))
    contact = _build(ContactSpec, _require(raw, "contact", where), f"{where}: contact")
    top = {k: v for k, v in raw.items()
           if k not in ("joints", "effectors", "added_links", "contact")}
    known = {f.name for f in dataclasses.fields(RobotDescription)}
    unknown = set(top) - known
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {sorted(unknown)}")
    return RobotDescription(
        name=_require(raw, "name", where),
        urdf_package=_require(raw, "urdf_package", where),
        urdf_path=_require(raw, "urdf_path", where),
        base_body=_require(raw, "base_body", where),
        imu_body=_require(raw, "imu_body", where),
        torso_body=_require(raw, "torso_body", where),
        servo_damping_s=float(_require(raw, "servo_damping_s", where)),
        position_margin_rad=float(_require(raw, "position_margin_rad", where)),
        joints=joints,
        locked_joints=dict(raw.get("locked_joints", {})),
        removed_links=tuple(raw.get("removed_links", [])),
        effectors=tuple(effectors),
        added_links=added,
        contact=contact,
    )
