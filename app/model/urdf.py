"""Read a URDF file (untrusted XML) into the serial chain from its root link to a tip link.

URDF (the ROS robot description) is a tree of links joined by joints; each
joint places its child link at ``origin`` (xyz, then roll-pitch-yaw) in its
parent link's frame and moves it about (revolute, continuous) or along
(prismatic) its ``axis``.  This module only reads and checks the file; the DH
frames are assigned by :mod:`app.symbolic.frames`.

The XML is parsed by defusedxml with DTDs forbidden (so no entity, internal
or external, can be declared: no billion laughs, nothing fetched), after a
size cap, and the element tree is then checked for depth and element count.
Mesh or file references (``package://…``, ``file://…``) are reported, never
opened.  Every problem names where it is (``joint 'elbow'``, ``link
'wrist_3'``), as a :class:`UrdfError` (a :class:`~app.model.spec.SpecError`,
so the API answers 422 with the locations).

>>> chain = read_urdf('''<robot name="r">
...   <link name="base"/><link name="arm"/>
...   <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
...     <origin xyz="0 0 0.5"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>
... </robot>''')
>>> [j.name for j in chain.joints], chain.tip, chain.joints[0].limits
(['j1'], 'arm', (-1.0, 1.0))
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from xml.etree.ElementTree import Element, ParseError

import numpy as np
from defusedxml import DefusedXmlException
from defusedxml.ElementTree import fromstring

from app.model.spec import MAX_JOINTS, Problem, SpecError

MAX_URDF_BYTES = 1 << 20
MAX_DEPTH = 16
MAX_ELEMENTS = 20000
MOVABLE = {"revolute": "R", "continuous": "R", "prismatic": "P"}
UNSUPPORTED = {"floating", "planar"}
JOINT_TYPES = set(MOVABLE) | UNSUPPORTED | {"fixed"}


class UrdfError(SpecError):
    """A URDF that cannot be read as a serial chain; ``problems`` says where."""


@dataclass(frozen=True)
class Inertia:
    """A URDF link's ``<inertial>``: mass, and the pose of its COM frame in the link frame, inertia about it."""

    mass: float
    origin: np.ndarray  # 4×4, link frame → inertial frame
    tensor: np.ndarray  # 3×3 about the COM, in the inertial frame


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str  # a URDF type
    parent: str
    child: str
    origin: np.ndarray  # 4×4, parent link frame → joint frame (= child link frame at q = 0)
    axis: np.ndarray  # unit vector in the joint frame
    limits: tuple[float, float] | None
    mimic: str | None

    @property
    def movable(self) -> bool:
        return self.type in MOVABLE


@dataclass(frozen=True)
class UrdfChain:
    """The chain root → tip: its movable joints, and every joint and inertial on the way or hanging off it."""

    name: str
    root: str
    tip: str
    path: tuple[UrdfJoint, ...]  # every joint root → tip, fixed ones included
    links: dict[str, Inertia | None]
    tree: dict[str, UrdfJoint]  # child link → its parent joint (every joint of the file)
    warnings: tuple[str, ...] = field(default=())

    @property
    def joints(self) -> tuple[UrdfJoint, ...]:
        return tuple(joint for joint in self.path if joint.movable)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's rotation of an ``rpy`` triple: R = Rot_z(yaw) Rot_y(pitch) Rot_x(roll) (fixed axes x, y, z).

    >>> np.round(rpy_matrix(0, 0, math.pi / 2) @ [1, 0, 0], 12).tolist()
    [0.0, 1.0, 0.0]
    """
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def pose(xyz, rpy) -> np.ndarray:
    """The 4×4 homogeneous transform of a URDF ``<origin xyz rpy>``."""
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(*rpy)
    T[:3, 3] = xyz
    return T


def _numbers(text: str | None, count: int, where: tuple, what: str, problems: list[Problem], default) -> list[float]:
    if text is None:
        return list(default)
    parts = text.split()
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) and abs(v) < 1e6 for v in values):
        problems.append(Problem(where, f"{what} must be {count} finite numbers, not {text[:60]!r}"))
        return list(default)
    return values


def _origin(element: Element | None, where: tuple, problems: list[Problem]) -> np.ndarray:
    if element is None:
        return np.eye(4)
    xyz = _numbers(element.get("xyz"), 3, where + ("origin", "xyz"), "xyz", problems, (0, 0, 0))
    rpy = _numbers(element.get("rpy"), 3, where + ("origin", "rpy"), "rpy", problems, (0, 0, 0))
    return pose(xyz, rpy)


def _parse_xml(text: str) -> Element:
    if len(text.encode("utf-8", "replace")) > MAX_URDF_BYTES:
        raise UrdfError([Problem(("urdf",), f"the URDF is larger than {MAX_URDF_BYTES} bytes")])
    try:
        root = fromstring(text, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as error:
        raise UrdfError([Problem(("urdf",), f"the URDF declares a DTD or entities, which are not accepted ({type(error).__name__})")]) from None
    except ParseError as error:
        raise UrdfError([Problem(("urdf",), f"the URDF is not well-formed XML: {error}")]) from None
    count, stack = 0, [(root, 1)]
    while stack:
        element, depth = stack.pop()
        count += 1
        if depth > MAX_DEPTH or count > MAX_ELEMENTS:
            limit = f"nested deeper than {MAX_DEPTH} elements" if depth > MAX_DEPTH else f"more than {MAX_ELEMENTS} elements"
            raise UrdfError([Problem(("urdf",), f"the URDF has {limit}")])
        stack.extend((child, depth + 1) for child in element)
    if root.tag != "robot":
        raise UrdfError([Problem(("urdf",), f"the root element is <{root.tag}>, not <robot>")])
    return root


def _file_references(root: Element) -> list[str]:
    found = sorted({el.get("filename") for el in root.iter() if el.get("filename")})
    if not found:
        return []
    shown = ", ".join(repr(name[:80]) for name in found[:3]) + (f" and {len(found) - 3} more" if len(found) > 3 else "")
    return [f"{len(found)} file reference(s) ({shown}) were not fetched or opened: meshes are not drawn, the DH skeleton is"]


def _inertial(link: Element, name: str, problems: list[Problem]) -> Inertia | None:
    element = link.find("inertial")
    if element is None:
        return None
    where = ("urdf", f"link '{name}'", "inertial")
    mass_element = element.find("mass")
    mass = _numbers(mass_element.get("value") if mass_element is not None else "0", 1, where + ("mass",), "mass", problems, (0,))[0]
    if mass < 0:
        problems.append(Problem(where + ("mass",), f"the mass of link '{name}' is negative"))
    tensor = np.zeros((3, 3))
    inertia = element.find("inertia")
    if inertia is not None:
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        ixx, ixy, ixz, iyy, iyz, izz = (_numbers(inertia.get(k, "0"), 1, where + ("inertia", k), k, problems, (0,))[0] for k in keys)
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return Inertia(mass, _origin(element.find("origin"), where, problems), tensor)


def _joint(element: Element, links: set[str], problems: list[Problem]) -> UrdfJoint | None:
    name = element.get("name") or ""
    where = ("urdf", f"joint '{name}'")
    kind = element.get("type") or ""
    if kind not in JOINT_TYPES:
        problems.append(Problem(where + ("type",), f"joint '{name}' has an unknown type {kind!r}"))
        return None
    ends = {}
    for end in ("parent", "child"):
        tag = element.find(end)
        link = tag.get("link") if tag is not None else None
        if link is None:
            problems.append(Problem(where + (end,), f"joint '{name}' has no <{end} link=…>"))
        elif link not in links:
            problems.append(Problem(where + (end,), f"joint '{name}' names the {end} link '{link}', which is not defined"))
        ends[end] = link
    axis = np.array(_numbers((element.find("axis").get("xyz") if element.find("axis") is not None else None), 3,
                             where + ("axis",), "axis", problems, (1, 0, 0)))
    if kind in MOVABLE:
        norm = float(np.linalg.norm(axis))
        if norm < 1e-9:
            problems.append(Problem(where + ("axis",), f"the axis of joint '{name}' is zero"))
        else:
            axis = axis / norm
    limits = None
    limit = element.find("limit")
    if kind in ("revolute", "prismatic") and limit is not None:
        lower = _numbers(limit.get("lower", "0"), 1, where + ("limit", "lower"), "lower", problems, (0,))[0]
        upper = _numbers(limit.get("upper", "0"), 1, where + ("limit", "upper"), "upper", problems, (0,))[0]
        limits = (lower, upper) if lower < upper else None
    mimic = element.find("mimic")
    return UrdfJoint(name, kind, ends["parent"], ends["child"], _origin(element.find("origin"), where, problems),
                     axis, limits, mimic.get("joint") if mimic is not None else None)


def parse_tree(text: str) -> tuple[str, dict[str, Inertia | None], dict[str, UrdfJoint], list[str]]:
    """The robot name, links (name → inertial), joints by child link, and warnings; checks it is one tree."""
    root = _parse_xml(text)
    problems: list[Problem] = []
    links: dict[str, Inertia | None] = {}
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            problems.append(Problem(("urdf", "link"), "a <link> has no name"))
        elif name in links:
            problems.append(Problem(("urdf", f"link '{name}'"), f"link '{name}' is defined twice"))
        else:
            links[name] = _inertial(element, name, problems)
    if not links:
        problems.append(Problem(("urdf",), "the URDF defines no <link>"))
    tree: dict[str, UrdfJoint] = {}
    names: set[str] = set()
    for element in root.findall("joint"):
        joint = _joint(element, set(links), problems)
        if joint is None or joint.parent is None or joint.child is None:
            continue
        where = ("urdf", f"joint '{joint.name}'")
        if joint.name in names:
            problems.append(Problem(where, f"joint '{joint.name}' is defined twice"))
        names.add(joint.name)
        if joint.child in tree:
            problems.append(Problem(where + ("child",), f"link '{joint.child}' has two parent joints ('{tree[joint.child].name}' and '{joint.name}'): a URDF is a tree"))
            continue
        tree[joint.child] = joint
    if problems:
        raise UrdfError(problems)
    roots = [name for name in links if name not in tree]
    if len(roots) != 1:
        if not roots:
            raise UrdfError([Problem(("urdf",), "every link has a parent joint: the joints form a cycle and there is no root link")])
        raise UrdfError(
            [Problem(("urdf", f"link '{roots[1]}'"), f"links {', '.join(repr(r) for r in roots[:4])} have no parent joint: a URDF has one root link")]
        )
    reached, frontier = {roots[0]}, [roots[0]]  # one root and one parent each: a cycle is what the root never reaches
    children: dict[str, list[str]] = {}
    for joint in tree.values():
        children.setdefault(joint.parent, []).append(joint.child)
    while frontier:
        for child in children.get(frontier.pop(), []):
            reached.add(child)
            frontier.append(child)
    stray = [link for link in links if link not in reached]
    if stray:
        raise UrdfError([Problem(("urdf", f"link '{stray[0]}'"), f"the joints above link '{stray[0]}' form a cycle")])
    return root.get("name") or "URDF robot", links, tree, _file_references(root)


def _path(tree: dict[str, UrdfJoint], tip: str) -> list[UrdfJoint]:
    path = []
    while tip in tree:
        path.append(tree[tip])
        tip = tree[tip].parent
    return path[::-1]


def default_tip(links: dict, tree: dict[str, UrdfJoint]) -> str:
    """The end of the longest serial chain: the leaf with the most movable joints above it.

    When several leaves tie, their deepest common link is the tip if nothing movable lies below it on their
    ways (a flange with tool frames hanging off it); otherwise the choice is the user's.
    """
    children: dict[str, list[UrdfJoint]] = {}
    for joint in tree.values():
        children.setdefault(joint.parent, []).append(joint)
    leaves = [link for link in links if link not in children]
    counts = {leaf: sum(j.movable for j in _path(tree, leaf)) for leaf in leaves}
    best = max(counts.values())
    longest = [leaf for leaf in leaves if counts[leaf] == best]
    if len(longest) == 1:
        return longest[0]
    paths = [_path(tree, leaf) for leaf in longest]
    common = 0
    while all(len(p) > common for p in paths) and len({p[common].name for p in paths}) == 1:
        common += 1
    branch = paths[0][common].parent
    if all(not j.movable for p in paths for j in p[common:]):
        return branch
    names = sorted({p[common].name for p in paths})
    raise UrdfError(
        [
            Problem(
                ("urdf", f"link '{branch}'"),
                f"link '{branch}' has {len(children[branch])} child joints ({', '.join(repr(n) for n in names)}) "
                f"leading to equally long chains: choose a tip (one of {', '.join(repr(l) for l in longest[:4])})",
            )
        ]
    )


def read_urdf(text: str, tip: str | None = None) -> UrdfChain:
    """The serial chain of a URDF from its root link to ``tip`` (default: :func:`default_tip`)."""
    name, links, tree, warnings = parse_tree(text)
    if tip is not None and tip not in links:
        shown = ", ".join(repr(link) for link in list(links)[:12])
        raise UrdfError([Problem(("tip",), f"there is no link {tip!r} in the URDF; links: {shown}")])
    tip = tip if tip is not None else default_tip(links, tree)
    path = _path(tree, tip)
    root = path[0].parent if path else tip
    problems = []
    on_path = {joint.name for joint in path}
    for joint in path:
        where = ("urdf", f"joint '{joint.name}'")
        if joint.type in UNSUPPORTED:
            problems.append(
                Problem(
                    where + ("type",), f"joint '{joint.name}' is {joint.type}: only revolute, continuous, prismatic and fixed joints can be written as DH rows"
                )
            )
        if joint.mimic is not None:
            problems.append(
                Problem(where + ("mimic",), f"joint '{joint.name}' mimics '{joint.mimic}': coupled URDF joints are not imported; choose a tip before it")
            )
    movable = [joint for joint in path if joint.movable]
    if not movable and not problems:
        problems.append(Problem(("tip",), f"there is no revolute, continuous or prismatic joint between the root link '{root}' and the tip '{tip}'"))
    if len(movable) > MAX_JOINTS:
        problems.append(Problem(("tip",), f"the chain from '{root}' to '{tip}' has {len(movable)} joints, more than {MAX_JOINTS}: choose a nearer tip"))
    if problems:
        raise UrdfError(problems)
    locked = sorted(j.name for j in tree.values() if j.name not in on_path and (j.movable or j.type in UNSUPPORTED))
    if locked:
        shown = ", ".join(repr(n) for n in locked[:6]) + (f" and {len(locked) - 6} more" if len(locked) > 6 else "")
        warnings = warnings + [f"joints off the chain to '{tip}' ({shown}) are held at zero: their links count as rigid parts of the chain's links"]
    return UrdfChain(name, root, tip, tuple(path), links, tree, tuple(warnings))


def link_poses(chain: UrdfChain, q=None) -> dict[str, np.ndarray]:
    """Every link's pose in the root frame with the chain's joints at ``q`` (default zero) and every other joint at zero."""
    values = {joint.name: float(v) for joint, v in zip(chain.joints, q if q is not None else [0.0] * len(chain.joints))}
    poses: dict[str, np.ndarray] = {}
    for link in chain.links:
        ancestors = []
        while link not in poses and link in chain.tree:
            ancestors.append(link)
            link = chain.tree[link].parent
        poses.setdefault(link, np.eye(4))
        for child in reversed(ancestors):
            joint = chain.tree[child]
            poses[child] = poses[joint.parent] @ joint.origin @ joint_motion(joint, values.get(joint.name, 0.0))
    return poses


def joint_motion(joint: UrdfJoint, value: float) -> np.ndarray:
    """The motion of a joint by ``value``: a rotation about its axis (Rodrigues) or a translation along it."""
    T = np.eye(4)
    if joint.type in ("revolute", "continuous"):
        k = joint.axis
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        T[:3, :3] = np.eye(3) + math.sin(value) * K + (1 - math.cos(value)) * (K @ K)
    elif joint.type == "prismatic":
        T[:3, 3] = joint.axis * value
    return T
