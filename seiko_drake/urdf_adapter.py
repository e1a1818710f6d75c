"""Any robot from a URDF and its robot file (models/<robot>.yaml), adapted in memory.

The URDF is read at run time (from an installed package, ``urdf: {package, path}``, or a
file, ``urdf: {file}``) and changed only in memory, never written into this repository
(docs/robots.md; a robot's licence is in its robot file):
- ``<transmission>``, ``<gazebo>``, ``<collision>`` and ``<mimic>`` are dropped (Drake makes
  actuators only from SimpleTransmission; we add ours in code, and all contact geometry is
  the project's own, see seiko_drake.station);
- locked joints become fixed joints at their locked angle; removed links go with their
  whole subtree;
- the controlled joints get the limits of the robot description;
- the project's effector links (sole frames, hand frames, ball hands) are added;
- visual STL meshes are converted to cached OBJ files (Meshcat cannot show STL).
"""
from __future__ import annotations

import importlib.metadata
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RollPitchYaw, RotationMatrix

from seiko_drake.errors import ModelError
from seiko_drake.meshes import stl_to_cached_obj
from seiko_drake.robot import RobotDescription



def package_share_dir(package: str) -> Path:
    """The share folder of an installed Python package that ships robot data in a cmeel
    prefix (e.g. example-robot-data)."""
    try:
        dist = importlib.metadata.distribution(package)
    except importlib.metadata.PackageNotFoundError as e:
        raise ModelError(f"the Python package {package!r} is not installed; "
                         "install the project with pip (see README)") from e
    share = Path(str(dist.locate_file(f"cmeel.prefix/share/{package}")))
    if not share.is_dir():
        raise ModelError(f"{package!r} is installed but {str(share)!r} does not exist")
    return share


def _floats(text: str | None, n: int = 3) -> np.ndarray:
    if not text:
        return np.zeros(n)
    return np.array([float(x) for x in text.split()])


def _fmt(v) -> str:
    return " ".join(f"{x:.12g}" for x in v)


def _attr(el: ET.Element, path: str | None, name: str) -> str:
    """Attribute ``name`` of ``el`` (or of its child at ``path``); a ModelError names what
    the URDF lacks."""
    node = el if path is None else el.find(path)
    value = None if node is None else node.get(name)
    if value is None:
        where = f"{path}/@{name}" if path else f"@{name}"
        raise ModelError(f"URDF <{el.tag} name={el.get('name')!r}> has no {where}")
    return value


def _child(el: ET.Element, path: str) -> ET.Element:
    node = el.find(path)
    if node is None:
        raise ModelError(f"URDF <{el.tag} name={el.get('name')!r}> has no <{path}>")
    return node


def _subtree_links(root: ET.Element, link: str) -> set[str]:
    children: dict[str, list[str]] = {}
    for j in root.findall("joint"):
        children.setdefault(_attr(j, "parent", "link"), []).append(_attr(j, "child", "link"))
    out, stack = set(), [link]
    while stack:
        name = stack.pop()
        if name not in out:
            out.add(name)
            stack.extend(children.get(name, []))
    return out


def urdf_location(robot: RobotDescription) -> tuple[Path, Path | None, str | None]:
    """(URDF file, package share folder or None, package URI prefix or None)."""
    if robot.urdf_file:
        urdf_file = Path(robot.urdf_file)
        if not urdf_file.is_file():
            raise ModelError(f"urdf.file not found: {str(urdf_file)!r}")
        return urdf_file, None, None
    share = package_share_dir(robot.urdf_package)
    urdf_file = share / robot.urdf_path
    if not urdf_file.is_file():
        raise ModelError(f"URDF not found in {robot.urdf_package!r}: {str(urdf_file)!r}")
    return urdf_file, share, f"package://{robot.urdf_package}/"


def urdf_joint_limits(urdf_file: str | Path) -> dict[str, dict[str, float]]:
    """The <limit> of every revolute/continuous joint of a URDF file, by joint name:
    {lower, upper, effort, velocity} (only the attributes present)."""
    root = ET.parse(urdf_file).getroot()
    out = {}
    for j in root.findall("joint"):
        lim = j.find("limit")
        name = j.get("name")
        if j.get("type") in ("revolute", "continuous") and lim is not None and name:
            out[name] = {k: float(v) for k, v in lim.attrib.items()
                                  if k in ("lower", "upper", "effort", "velocity")}
    return out


def adapted_urdf(robot: RobotDescription, *, with_visuals: bool = True) -> str:
    """Returns the adapted URDF text (in memory only)."""
    urdf_file, share, prefix = urdf_location(robot)
    root = ET.parse(urdf_file).getroot()

    for tag in ("transmission", "gazebo"):
        for el in root.findall(tag):
            root.remove(el)
    links = {l.get("name"): l for l in root.findall("link")}
    joints = {j.get("name"): j for j in root.findall("joint")}

    _remove_subtrees(root, links, joints, robot.removed_links, urdf_file.name)
    _lock_joints(joints, robot.locked_joints, urdf_file.name)
    _strip_joint_tags(joints)
    _set_joint_limits(joints, robot, urdf_file.name)
    _adapt_visuals(links, urdf_file.parent, share, prefix, with_visuals)
    _add_effector_links(root, links, robot, with_visuals)
    return ET.tostring(root, encoding="unicode")


def _remove_subtrees(root: ET.Element, links: dict, joints: dict, removed_links,
                     urdf_name: str) -> None:
    """Drops each removed link with its whole subtree (links and joints, also from the maps)."""
    removed: set[str] = set()
    for name in removed_links:
        if name not in links:
            raise ModelError(f"removed_links: no link {name!r} in {urdf_name}")
        removed |= _subtree_links(root, name)
    for name in removed:
        root.remove(links.pop(name))
    for jname, j in list(joints.items()):
        if _attr(j, "child", "link") in removed:
            root.remove(j)
            del joints[jname]


def _lock_joints(joints: dict, locked_joints, urdf_name: str) -> None:
    """Locked joints -> fixed, their angle baked into the origin rotation (the locked pose)."""
    for jname, angle in locked_joints.items():
        if jname not in joints:
            raise ModelError(f"locked_joints: no joint {jname!r} in {urdf_name}")
        j = joints[jname]
        if j.get("type") != "fixed" and angle != 0.0:
            origin = _child(j, "origin")
            axis_el = j.find("axis")  # URDF defaults: axis 1 0 0, rpy 0 0 0
            axis = _floats(axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0")
            R = RotationMatrix(RollPitchYaw(_floats(origin.get("rpy", "0 0 0")))).multiply(
                RotationMatrix(AngleAxis(angle, axis / np.linalg.norm(axis))))
            origin.set("rpy", _fmt(RollPitchYaw(R).vector()))
        j.set("type", "fixed")


def _strip_joint_tags(joints: dict) -> None:
    """Drops <mimic> and <dynamics> everywhere, and the motion tags of the fixed joints."""
    for j in joints.values():
        # <dynamics> (URDF joint friction/damping) is dropped: the PD servo of the station
        # is the only joint damping, so the controller's spring model stays exact.
        for tag in ("mimic", "dynamics"):
            for el in j.findall(tag):
                j.remove(el)
        if j.get("type") == "fixed":
            for tag in ("limit", "axis", "dynamics", "safety_controller"):
                for el in j.findall(tag):
                    j.remove(el)


def _set_joint_limits(joints: dict, robot: RobotDescription, urdf_name: str) -> None:
    """Controlled joints become revolute with the limits of the robot description."""
    for spec in robot.joints:
        if spec.name not in joints:
            raise ModelError(f"joints: no joint {spec.name!r} in {urdf_name}")
        j = joints[spec.name]
        if j.get("type") not in ("revolute", "continuous"):
            raise ModelError(f"joint {spec.name!r} is {j.get('type')!r}, not revolute")
        j.set("type", "revolute")
        for el in j.findall("limit"):
            j.remove(el)
        ET.SubElement(j, "limit", lower=repr(spec.lower), upper=repr(spec.upper),
                      effort=repr(spec.effort), velocity=repr(spec.velocity))


def _mesh_path(fn: str, urdf_dir: Path, share: Path | None, prefix: str | None) -> Path:
    """A mesh URI of the URDF -> its file: ``package://<the robot's package>/...`` in the
    package's share folder, ``file://`` absolute, anything else relative to the URDF."""
    if prefix is not None and share is not None and fn.startswith(prefix):
        return share / fn[len(prefix):]
    if fn.startswith("file://"):
        return Path(fn[len("file://"):])
    if "://" in fn:
        raise ModelError(f"unexpected mesh URI {fn!r}")
    return urdf_dir / fn


def _primitive_collision(link: ET.Element) -> ET.Element | None:
    """The link's first collision of a primitive shape (box, cylinder, sphere), if any."""
    for c in link.findall("collision"):
        geo = c.find("geometry")
        if geo is not None and any(geo.find(t) is not None
                                   for t in ("box", "cylinder", "sphere")):
            return c
    return None


def _adapt_visuals(links: dict, urdf_dir: Path, share: Path | None, prefix: str | None,
                   with_visuals: bool) -> None:
    """Drops the collisions (ours are in code); STL visuals -> cached OBJ for Meshcat, or
    none. A visual mesh Drake cannot read (e.g. COLLADA ``.dae``) becomes the link's
    primitive collision shape (a box, cylinder or sphere), or is dropped."""
    for link in links.values():
        primitive = _primitive_collision(link)
        for c in link.findall("collision"):
            link.remove(c)
        for vis in link.findall("visual"):
            mesh = vis.find("geometry/mesh")
            if not with_visuals:
                link.remove(vis)
            elif mesh is not None and Path(_attr(mesh, None, "filename")).suffix.lower() \
                    not in (".stl", ".obj"):
                link.remove(vis)
                if primitive is not None:
                    primitive.tag = "visual"
                    link.append(primitive)
                    primitive = None
            elif mesh is not None and _attr(mesh, None, "filename").lower().endswith(".obj"):
                fn = _attr(mesh, None, "filename")
                mesh.set("filename", _mesh_path(fn, urdf_dir, share, prefix).as_uri())
            elif mesh is not None:
                fn = _attr(mesh, None, "filename")
                scale = _floats(mesh.get("scale") or "1 1 1")
                obj = stl_to_cached_obj(_mesh_path(fn, urdf_dir, share, prefix), scale)
                mesh.set("filename", obj.as_uri())
                if "scale" in mesh.attrib:
                    del mesh.attrib["scale"]


def _add_effector_links(root: ET.Element, links: dict, robot: RobotDescription,
                        with_visuals: bool) -> None:
    """Adds the project's effector links (hand frames, ball hand), each on a fixed joint."""
    for add in robot.added_links:
        if add.parent not in links:
            raise ModelError(f"added_links: parent link {add.parent!r} does not exist")
        link = ET.SubElement(root, "link", name=add.name)
        if add.mass > 0:
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
            ET.SubElement(inertial, "mass", value=repr(add.mass))
            I = 0.4 * add.mass * add.ball_radius ** 2  # solid sphere
            ET.SubElement(inertial, "inertia", ixx=repr(I), iyy=repr(I), izz=repr(I),
                          ixy="0", ixz="0", iyz="0")
        if with_visuals and add.ball_radius > 0:
            vis = ET.SubElement(link, "visual")
            ET.SubElement(vis, "origin", xyz="0 0 0", rpy="0 0 0")
            geo = ET.SubElement(vis, "geometry")
            ET.SubElement(geo, "sphere", radius=repr(add.ball_radius))
        joint = ET.SubElement(root, "joint", name=add.joint, type="fixed")
        ET.SubElement(joint, "parent", link=add.parent)
        ET.SubElement(joint, "child", link=add.name)
        ET.SubElement(joint, "origin", xyz=_fmt(add.xyz), rpy="0 0 0")
        links[add.name] = link  # a later added link may hang from this one


def add_robot_to_plant(plant, robot: RobotDescription, *, with_visuals: bool = True,
                       model_name: str | None = None):
    """Parses the adapted URDF into ``plant`` and returns its model instance.

    No actuators are created (the URDF transmissions are dropped): the simulated station
    adds its PD-controlled actuators itself; the controller's model needs none.
    """
    from pydrake.multibody.parsing import Parser

    parser = Parser(plant, model_name or robot.name)
    parser.SetAutoRenaming(True)
    (instance,) = parser.AddModelsFromString(adapted_urdf(robot, with_visuals=with_visuals),
                                             "urdf")
    return instance
