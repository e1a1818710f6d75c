"""The MuJoCo model of a station: the robot's adapted URDF, its contact geometry, the
props, the loads, the PD servos and the F/T sites, built in memory at run time.

The robot comes from the same adapted URDF as the Drake station
(:func:`seiko_drake.urdf_adapter.adapted_urdf`, nothing of the robot written to disk),
read by MuJoCo's URDF importer with ``fusestatic`` off so that every link, the welded
effector links included, stays a body of its own (its name the link's). The rest is
added through ``mujoco.MjSpec`` from the robot file and the station config, mirroring
:class:`seiko_drake.station.RobotStation` (docs/decisions.md#mujoco-station):

- a free joint on the base body; the ground is the plane z = 0, the props the boxes and
  cylinders of :func:`seiko_drake.world.prop_boxes`;
- the soles and ball hands of the robot file's ``contact:`` / ``added_links`` as box and
  sphere geoms, MuJoCo soft contacts of :class:`MujocoConfig`'s ``solref`` / ``solimp``,
  every surface with the Coulomb friction ``model_errors.friction``;
- one affine actuator per controlled joint, force = K theta_cmd + d theta_dot_cmd
  - K theta - d theta_dot (the gain 1 on the control, the bias [0, -K, -d]), clamped to
  the joint's effort: Drake's PD actuator law, with K and d = servo_damping_s K scaled
  by ``model_errors.stiffness_scale``;
- a site at each effector frame carrying a force and a torque sensor (the F/T).
"""

import dataclasses
import math
import typing

import numpy as np
from pydrake.geometry import Box, Cylinder

from seiko_drake.errors import ConfigError, ModelError
from seiko_drake.urdf_adapter import adapted_urdf
from seiko_drake.world import prop_boxes

__all__ = ["MujocoConfig", "build_mujoco_model", "import_mujoco"]

#: Load bodies are solid spheres of this radius (m), as the Drake station's.
_LOAD_RADIUS_M = 0.05


@dataclasses.dataclass
class MujocoConfig:
    """MuJoCo's soft-contact and solver parameters (docs/decisions.md#mujoco-contacts).

    ``solref`` = [time constant (s), damping ratio] of every contact; ``solimp`` =
    [d0, d_width, width (m), midpoint, power]. The default time constant 5 ms (5 steps of
    1 ms, above MuJoCo's 2-step stability floor) with the default impedance gives a
    static sink under the robot's weight of the same order as the hydroelastic soles'.
    """
    solref: typing.List[float] = dataclasses.field(default_factory=lambda: [0.005, 1.0])
    solimp: typing.List[float] = dataclasses.field(
        default_factory=lambda: [0.9, 0.95, 0.001, 0.5, 2.0])
    cone: str = "elliptic"
    # Friction-to-normal impedance ratio: > 1 makes the (soft) friction stiffer, so that a
    # sole or hand under a steady tangential load does not creep (docs/decisions.md).
    impratio: float = 10.0
    # Iterations of MuJoCo's no-slip post-solve of the friction forces (0: none).
    noslip_iterations: int = 5
    integrator: str = "implicitfast"

    def validate(self) -> None:
        if len(self.solref) != 2 or not all(math.isfinite(x) and x > 0 for x in self.solref):
            raise ConfigError("station.mujoco.solref must be [time constant > 0, damping "
                              f"ratio > 0], got {self.solref!r}")
        s = self.solimp
        if len(s) != 5 or not all(math.isfinite(x) for x in s) or not (
                0 < s[0] <= s[1] < 1 and s[2] > 0 and 0 < s[3] < 1 and s[4] >= 1):
            raise ConfigError("station.mujoco.solimp must be [d0, d_width, width, midpoint, "
                              "power] with 0 < d0 <= d_width < 1, width > 0, 0 < midpoint "
                              f"< 1, power >= 1, got {s!r}")
        if not (math.isfinite(self.impratio) and self.impratio >= 1.0):
            raise ConfigError(f"station.mujoco.impratio must be >= 1, got {self.impratio!r}")
        if not (isinstance(self.noslip_iterations, int) and self.noslip_iterations >= 0):
            raise ConfigError("station.mujoco.noslip_iterations must be an integer >= 0, "
                              f"got {self.noslip_iterations!r}")
        if self.cone not in ("elliptic", "pyramidal"):
            raise ConfigError(f"station.mujoco.cone must be 'elliptic' or 'pyramidal', "
                              f"got {self.cone!r}")
        if self.integrator not in ("implicitfast", "implicit"):
            raise ConfigError("station.mujoco.integrator must be 'implicitfast' or 'implicit' "
                              f"(the servos' damping is integrated implicitly), got "
                              f"{self.integrator!r}")


def import_mujoco():
    """The ``mujoco`` module, or a ConfigError saying how to install it."""
    try:
        import mujoco
    except ImportError as e:  # pragma: no cover - mujoco is in the test extra
        raise ConfigError("station.engine: mujoco needs the 'mujoco' package: "
                          "pip install -e '.[mujoco]'") from e
    return mujoco


def _urdf_spec(mujoco, robot):
    xml = adapted_urdf(robot, with_visuals=False)
    start = xml.index("<robot")
    head_end = xml.index(">", start) + 1
    # Every link a body (no static fusion: the F/T sites sit on the welded effector links).
    ext = '<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>'
    try:
        return mujoco.MjSpec.from_string(xml[:head_end] + ext + xml[head_end:])
    except ValueError as e:
        raise ModelError(f"MuJoCo cannot read the adapted URDF of {robot.name!r}: {e}") from e


def _quat_wxyz(R) -> list[float]:
    q = R.ToQuaternion()
    return [q.w(), q.x(), q.y(), q.z()]


def _set_contact(geom, mu: float, cfg: MujocoConfig) -> None:
    geom.friction = [mu, 0.0, 0.0]
    geom.condim = 3
    geom.solref = list(cfg.solref)
    geom.solimp = list(cfg.solimp)


def _add_world(mujoco, spec, props, mu: float, cfg: MujocoConfig) -> None:
    world = spec.worldbody
    ground = world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE,
                            size=[10.0, 10.0, 0.1])
    _set_contact(ground, mu, cfg)
    for i, prop in enumerate(props):
        for name, shape, X_WG in prop_boxes(prop):
            if isinstance(shape, Box):
                kind = mujoco.mjtGeom.mjGEOM_BOX
                size = [shape.width() / 2, shape.depth() / 2, shape.height() / 2]
            else:
                assert isinstance(shape, Cylinder)
                kind = mujoco.mjtGeom.mjGEOM_CYLINDER
                size = [shape.radius(), shape.length() / 2, 0.0]
            g = world.add_geom(name=f"{name}_{i}", type=kind, size=size,
                               pos=list(X_WG.translation()), quat=_quat_wxyz(X_WG.rotation()))
            _set_contact(g, mu, cfg)


def _add_effectors(mujoco, spec, robot, mu: float, cfg: MujocoConfig) -> None:
    sole = robot.contact.sole_size
    for eff in robot.effectors:
        body = spec.body(eff.frame)
        if eff.type == "plane":
            g = body.add_geom(name=f"{eff.name}_contact", type=mujoco.mjtGeom.mjGEOM_BOX,
                              size=[s / 2 for s in sole], pos=[0.0, 0.0, sole[2] / 2])
        else:
            radius = next(a.ball_radius for a in robot.added_links if a.name == eff.frame)
            g = body.add_geom(name=f"{eff.name}_contact", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                              size=[radius, 0.0, 0.0])
        g.mass = 0.0   # the link's inertia is the URDF's, as in the Drake plant
        _set_contact(g, mu, cfg)
        site = body.add_site(name=f"{eff.name}_ft")
        for kind, tag in ((mujoco.mjtSensor.mjSENS_FORCE, "force"),
                          (mujoco.mjtSensor.mjSENS_TORQUE, "torque")):
            spec.add_sensor(name=f"{eff.name}_{tag}", type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE,
                            objname=site.name)


def _add_load(spec, parent: str, name: str, X_PL, mass: float) -> None:
    body = spec.body(parent).add_body(name=name, pos=list(X_PL.translation()),
                                      quat=_quat_wxyz(X_PL.rotation()))
    body.explicitinertial = True
    set_load_inertia(body, mass)


def set_load_inertia(body, mass: float) -> None:
    """A compact load (a solid sphere, radius _LOAD_RADIUS_M) on an MjSpec body or an
    MjModel body view (``.mass`` / ``.inertia``)."""
    i = 0.4 * mass * _LOAD_RADIUS_M ** 2
    body.mass = mass
    body.inertia = [i, i, i]


def _add_loads(spec, station) -> None:
    """The torso load and the hand loads, at the Drake station's frames (their masses at
    t = 0; a later load is attached by the plant system)."""
    plant = station.plant
    for load_body in [plant.GetBodyByName("torso_load", station.instance)] + [
            b for _, b in station.hand_load_bodies]:
        joint = next(plant.get_joint(j) for j in plant.GetJointIndices(station.instance)
                     if plant.get_joint(j).child_body().index() == load_body.index())
        F = joint.frame_on_parent()      # the weld: X_PL = X_PF X_FM (its child frame: L)
        X_PL = F.GetFixedPoseInBodyFrame().multiply(joint.X_FM())
        mass = load_body.default_mass() if not math.isnan(load_body.default_mass()) else 0.0
        _add_load(spec, F.body().name(), load_body.name(), X_PL, mass)


def _add_servos(mujoco, spec, robot, scale: float) -> None:
    for spec_j, K, d in zip(robot.joints, robot.K, robot.damping):
        a = spec.add_actuator(name=f"{spec_j.name}_servo", target=spec_j.name,
                              trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        gain = np.zeros(len(a.gainprm))
        gain[0] = 1.0
        bias = np.zeros(len(a.biasprm))
        bias[1], bias[2] = -scale * K, -scale * d
        a.gainprm, a.biasprm = gain, bias
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-spec_j.effort, spec_j.effort]


def build_mujoco_model(station, cfg: MujocoConfig):
    """The compiled ``mujoco.MjModel`` of a :class:`~seiko_drake.mujoco_station.
    MujocoStation` (its robot, config and finalized Drake plant, read for the loads'
    frames)."""
    mujoco = import_mujoco()
    robot, sc = station.robot, station.config
    mu = sc.model_errors.friction
    spec = _urdf_spec(mujoco, robot)
    spec.modelname = f"{robot.name}_station"
    spec.option.timestep = sc.time_step
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{cfg.integrator.upper()}")
    spec.option.cone = getattr(mujoco.mjtCone, f"mjCONE_{cfg.cone.upper()}")
    spec.option.impratio = cfg.impratio
    spec.option.noslip_iterations = cfg.noslip_iterations
    spec.option.gravity = list(station.plant.gravity_field().gravity_vector())
    spec.body(robot.base_body).add_freejoint(name=f"{robot.base_body}_free")
    _add_world(mujoco, spec, sc.props, mu, cfg)
    _add_effectors(mujoco, spec, robot, mu, cfg)
    _add_loads(spec, station)
    _add_servos(mujoco, spec, robot, sc.model_errors.stiffness_scale)
    try:
        return spec.compile()
    except ValueError as e:
        raise ModelError(f"MuJoCo cannot compile the station of {robot.name!r}: {e}") from e
