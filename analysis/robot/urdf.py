"""A URDF file read and checked before Pinocchio (urdfdom) ever sees it.

What a URDF declares sizes the work: Pinocchio's ``createData`` grows about as the cube of the
degrees of freedom (400 revolute joints took 4.6 GiB, 3,000 a MemoryError, 10,000 a SIGSEGV),
and loading is quadratic in the links (10^5 fixed links: minutes per load). urdfdom's own
checks print to stderr, do not name a cycle, and accept a joint whose parent is its child or a
link with two parents. So :func:`read_urdf` bounds every count first (one line naming the file
and the bound), then checks that the links and joints form one tree, naming what breaks it.

Bounds (fit real robots: humanoids and mobile manipulators have ~50-100 joints, a few hundred
links counting sensor frames):

- :data:`MAX_URDF_BYTES` the file, :data:`MAX_URDF_LINKS` links, :data:`MAX_URDF_JOINTS`
  joints, :data:`MAX_URDF_DOF` degrees of freedom of the movable joints (the root's free flyer
  not counted). The measured cost at each bound is in RELIABILITY.md ("Robot models").
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from analysis.errors import CheckinError

#: A URDF larger than this is refused before it is parsed (a robot's kinematics is kilobytes;
#: meshes live in files of their own, which are never read).
MAX_URDF_BYTES = 32 << 20
#: Most ``<link>`` elements (loading is quadratic in them: 1,000 load in ~0.02 s).
MAX_URDF_LINKS = 1000
#: Most ``<joint>`` elements (a tree has one fewer than links).
MAX_URDF_JOINTS = 1000
#: Most degrees of freedom of the movable joints together (Pinocchio's data grows ~ dof^3).
MAX_URDF_DOF = 128

#: degrees of freedom (Pinocchio's nv) of each URDF joint type
JOINT_DOF = {"fixed": 0, "revolute": 1, "continuous": 1, "prismatic": 1, "planar": 3, "floating": 6}


class UrdfError(CheckinError):
    """A URDF file that cannot be read, exceeds a bound, or whose links do not form one tree."""


def _bound(path: Path, count: int, bound: int, what: str, name: str) -> None:
    if count > bound:
        raise UrdfError(f"{path}: {count} {what}, more than the {bound} a robot model may have "
                        f"(analysis.robot.urdf.{name})")


def read_urdf(path: Path) -> ET.Element:
    """The ``<robot>`` element of ``path``, bounded and checked to be one tree of links.

    Raises:
        UrdfError: missing, not a regular file, too large, not XML, not a ``<robot>``; more
            links, joints or degrees of freedom than the bounds; a duplicate link or joint
            name, a joint naming a link that does not exist, a joint whose parent is its
            child, a link with two parent joints, a cycle of joints (named in order), or not
            exactly one root link.
    """
    if not path.exists():
        raise UrdfError(f"{path}: URDF not found")
    if not path.is_file():
        raise UrdfError(f"{path}: not a regular file (a folder, FIFO or device); a URDF file is needed")
    size = path.stat().st_size
    if size > MAX_URDF_BYTES:
        raise UrdfError(f"{path}: {size} bytes, larger than the {MAX_URDF_BYTES >> 20} MiB "
                        "a URDF may be (analysis.robot.urdf.MAX_URDF_BYTES)")
    # Parse the XML first: a clear line/column for broken files, and urdfdom (which prints
    # its own errors to stderr) only ever sees well-formed <robot> documents.
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as err:
        raise UrdfError(f"{path}: not a readable XML file: {err}") from err
    if root.tag != "robot":
        raise UrdfError(f"{path}: not a URDF: the root element is <{root.tag}>, expected <robot>")
    links = root.findall("link")  # direct children only: <transmission> holds <joint> elements too
    joints = root.findall("joint")
    _bound(path, len(links), MAX_URDF_LINKS, "links", "MAX_URDF_LINKS")
    _bound(path, len(joints), MAX_URDF_JOINTS, "joints", "MAX_URDF_JOINTS")
    dof = sum(JOINT_DOF.get(j.get("type", ""), 0) for j in joints)
    _bound(path, dof, MAX_URDF_DOF, "degrees of freedom in its movable joints", "MAX_URDF_DOF")
    check_tree(path, [link.get("name", "") for link in links], joints)
    return root


def _link_of(joint: ET.Element, end: str) -> str | None:
    el = joint.find(end)
    return None if el is None else el.get("link")


def check_tree(path: Path, links: list[str], joints: list[ET.Element]) -> None:
    """The links and joints form one tree: each link named once, each joint from one existing
    link to another, each link the child of at most one joint, no cycle, one root.

    Raises:
        UrdfError: naming the links and joints that break it (see :func:`read_urdf`).
    """
    known: set[str] = set()
    for name in links:
        if name in known:
            raise UrdfError(f"{path}: two links are named {name!r} (a link name must be unique)")
        known.add(name)
    parent_of: dict[str, tuple[str, str]] = {}  # child link -> (joint, parent link)
    names: set[str] = set()
    for joint in joints:
        name = joint.get("name", "")
        if name in names:
            raise UrdfError(f"{path}: two joints are named {name!r} (a joint name must be unique)")
        names.add(name)
        parent, child = _link_of(joint, "parent"), _link_of(joint, "child")
        for end, link in (("parent", parent), ("child", child)):
            if link is None:
                raise UrdfError(f"{path}: joint {name!r} has no <{end} link=...>")
            if link not in known:
                raise UrdfError(f"{path}: joint {name!r}: its {end} link {link!r} is not a link of the URDF")
        assert parent is not None and child is not None
        if parent == child:
            raise UrdfError(f"{path}: joint {name!r}: its parent and child are the same link {child!r}")
        if child in parent_of:
            raise UrdfError(f"{path}: link {child!r} is the child of two joints, {parent_of[child][0]!r} and "
                            f"{name!r} (a URDF is a tree: one parent joint per link)")
        parent_of[child] = (name, parent)
    _check_acyclic(path, parent_of)
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        shown = ", ".join(repr(r) for r in roots[:5]) + (" ..." if len(roots) > 5 else "")
        raise UrdfError(f"{path}: {len(roots)} root links ({shown or 'none'}); a URDF is one tree with one root link")


def _check_acyclic(path: Path, parent_of: dict[str, tuple[str, str]]) -> None:
    """Follow each link's parents (each link has at most one): a walk that meets itself is a cycle."""
    state: dict[str, int] = {}  # 1: on the current walk, 2: leads to a root
    for start in parent_of:
        walk: list[str] = []
        link = start
        while link in parent_of and state.get(link) is None:
            state[link] = 1
            walk.append(link)
            link = parent_of[link][1]
        if state.get(link) == 1:  # back on this walk: the cycle is the walk from ``link`` on
            down = list(reversed(walk[walk.index(link):]))  # the cycle's links, parent before child
            order = list(parent_of)  # file order: the cycle is said from its joint written first
            k = min(range(len(down)), key=lambda i: order.index(down[i]))
            down = down[k:] + down[:k]
            chain = " -> ".join(repr(parent_of[c][0]) for c in down)
            loop = " -> ".join(repr(parent_of[c][1]) for c in down) + f" -> {parent_of[down[0]][1]!r}"
            raise UrdfError(f"{path}: joints {chain} form a cycle (links {loop}); a URDF is a tree")
        for w in walk:
            state[w] = 2
