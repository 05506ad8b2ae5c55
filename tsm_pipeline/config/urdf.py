"""What a URDF arm's files say, read with the standard library: its joints in chain order, their limits, its frames,
and the SRDF's named postures; where a packaged model's files are; the error that names the optional extra.

The schemas (``config.schemas.UrdfArm``) validate a URDF arm with this alone, so that a spec, ``tsm validate`` and a
stored run need no Pinocchio; the chain itself is built by Pinocchio at compile time (``sim.urdf_chain``), and
``tests/test_urdf.py`` checks that both read the same joints, limits and postures.

- ``PACKAGED``: the models known by name (``robot: {kind: urdf, model: panda}``), with the files of their Python
  distribution and their defaults (the joints locked, the end-effector frame, the reference posture).
- ``describe(urdf, srdf)``: a ``Description`` of the files (cached per file and modification time).
- ``Description.frame_position``: forward kinematics of the joint origins (``<origin xyz rpy>``, ``<axis>``), so
  that a URDF arm's default trajectory is placed from its start posture at validation (``config.schemas``).
- ``MissingExtra``: raised when the optional extra ``[robots]`` (Pinocchio, example-robot-data) is not installed.
"""

from __future__ import annotations

import functools
import importlib.metadata
import importlib.util
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

EXTRA = "pip install 'tsm-pipeline[robots]'"
MOVING = ("revolute", "continuous", "prismatic")  # the URDF joint types that move (fixed, floating, planar: not)


class MissingExtra(ValueError):
    """A URDF arm needs the optional extra [robots] (Pinocchio, example-robot-data), which is not installed."""

    def __init__(self, missing: str):
        super().__init__(f"robot: {{kind: urdf}} needs {missing}, which is not installed: it comes with the optional "
                         f"extra [robots] (Pinocchio and example-robot-data); install it with {EXTRA}")


@dataclass(frozen=True)
class Packaged:
    """A URDF model shipped by a Python distribution, and its defaults."""

    distribution: str  # the pip distribution that holds the files
    urdf: str  # the file's path under the distribution's data folder (``data_root``)
    srdf: str
    lock: tuple[str, ...]  # the joints fixed by default (at the reference posture)
    ee_frame: str  # the end-effector frame by default
    posture: str  # the SRDF group state of q(0) by default


# example-robot-data 6.0.0 installs data only (no Python module): the files lie under
# site-packages/cmeel.prefix/share/example-robot-data/robots/, listed in the distribution's RECORD.
PACKAGED = {
    "panda": Packaged(
        distribution="example-robot-data", urdf="robots/panda_description/urdf/panda.urdf",
        srdf="robots/panda_description/srdf/panda.srdf",
        lock=("panda_finger_joint1", "panda_finger_joint2"),  # the gripper: the 7-DOF arm remains
        ee_frame="panda_hand_tcp",  # the SRDF's end effector (parent_link of <end_effector>): the tool centre point
        posture="default",  # the SRDF's only group state: (0, -pi/4, 0, -3 pi/4, 0, pi/2, pi/4), fingers 0.001 m
    ),
}


def module_available(name: str) -> bool:
    """Whether a module can be imported, without importing it."""
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):  # ValueError: a module in sys.modules without a spec (or set to None)
        return False


def require_pinocchio() -> None:
    """MissingExtra unless Pinocchio can be imported."""
    if not module_available("pinocchio"):
        raise MissingExtra("Pinocchio (the Python module pinocchio, pip distribution pin)")


def packaged_files(name: str) -> tuple[Path, Path]:
    """(URDF, SRDF) of a packaged model, located through the files its distribution installed; MissingExtra if the
    distribution is not installed."""
    spec = PACKAGED[name]
    try:
        root = str(importlib.metadata.distribution(spec.distribution).locate_file(""))
    except importlib.metadata.PackageNotFoundError:
        raise MissingExtra(f"the model files of {spec.distribution}") from None
    return _installed_file(spec.distribution, root, spec.urdf), _installed_file(spec.distribution, root, spec.srdf)


@functools.cache
def _installed_file(distribution: str, root: str, rel: str) -> Path:
    """The installed file of ``distribution`` (at ``root``) whose path ends in ``rel``. Cached per install: its list
    of 58k files takes 0.1 s to read, and validating one config of a packaged arm asks for its files 28 times."""
    dist = importlib.metadata.distribution(distribution)
    hits = [f for f in dist.files or () if str(f).replace(os.sep, "/").endswith(f"/{rel}")]
    found = [p for p in (Path(dist.locate_file(f)) for f in hits) if p.is_file()]
    if not found:
        raise MissingExtra(f"{rel} of {distribution} (the distribution is installed, the file is not)")
    return found[0]


@dataclass(frozen=True)
class Joint:
    """One joint of a URDF, as its <joint> element gives it (limits: <limit>; inf where the element has none)."""

    name: str
    type: str
    parent: str  # parent link
    child: str  # child link
    lower: float  # [rad] or [m]
    upper: float
    velocity: float  # [rad/s] or [m/s]
    effort: float  # [N m] or [N]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)  # <origin>: the child link's frame in the parent's [m]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [rad], roll-pitch-yaw about the fixed x, y, z axes
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)  # <axis> in the joint's frame (the URDF default is x)


@dataclass(frozen=True)
class Description:
    """A URDF (and SRDF) as read by ``describe``."""

    urdf: Path
    srdf: Path | None
    name: str
    joints: tuple[Joint, ...]  # every joint, depth first from the root link (Pinocchio's order on a chain)
    links: tuple[str, ...]
    postures: dict[str, dict[str, float]]  # SRDF group states: name -> {joint: value}
    end_effector: str | None  # the SRDF's <end_effector parent_link>, if any

    def moving(self) -> tuple[Joint, ...]:
        """The joints that move (revolute, continuous, prismatic), in chain order."""
        return tuple(j for j in self.joints if j.type in MOVING)

    def joint(self, name: str) -> Joint:
        return next(j for j in self.joints if j.name == name)

    def frames(self) -> tuple[str, ...]:
        """The frame names Pinocchio gives the model: its links and its joints."""
        return (*self.links, *(j.name for j in self.joints))

    def ancestors(self, link: str) -> list[str]:
        """The joints from the root down to ``link``, root first."""
        by_child = {j.child: j for j in self.joints}
        path = []
        while link in by_child:
            path.append(by_child[link].name)
            link = by_child[link].parent
        return path[::-1]

    def link_of(self, frame: str) -> str:
        """The link a frame moves with (a joint's frame moves with its child link)."""
        return frame if frame in self.links else self.joint(frame).child

    def frame_position(self, frame: str, positions: dict[str, float]) -> np.ndarray:
        """The origin of a frame in the root link's frame [m], every moving joint at ``positions`` (0 if absent).

        Along the joints from the root: T <- T Origin(xyz, R(rpy)) Motion(axis, q), with R(rpy) = Rz(yaw) Ry(pitch)
        Rx(roll) (the URDF's convention), a revolute joint turning about its axis and a prismatic one sliding along
        it; a frame is its link's frame.
        """
        R, p = np.eye(3), np.zeros(3)
        for name in self.ancestors(self.link_of(frame)):
            j = self.joint(name)
            p = p + R @ np.array(j.xyz)
            R = R @ _rpy(*j.rpy)
            q = positions.get(name, 0.0) if j.type in MOVING else 0.0
            axis = np.array(j.axis) / np.linalg.norm(j.axis)
            if j.type == "prismatic":
                p = p + R @ (q * axis)
            elif j.type in ("revolute", "continuous"):
                R = R @ _rotation(axis, q)
        return p


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return _rotation(np.array([0.0, 0.0, 1.0]), yaw) @ _rotation(np.array([0.0, 1.0, 0.0]), pitch) @ _rotation(
        np.array([1.0, 0.0, 0.0]), roll)


def _rotation(k: np.ndarray, angle: float) -> np.ndarray:
    """Rot(k, angle) by Rodrigues' formula, k a unit vector."""
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _float(element, key: str, default: float) -> float:
    value = element.get(key) if element is not None else None
    return default if value is None else float(value)


def _triple(element, key: str, default: tuple[float, float, float]) -> tuple[float, float, float]:
    value = element.get(key) if element is not None else None
    return default if value is None else tuple(float(x) for x in value.split())


def _read_urdf(path: Path) -> tuple[str, tuple[Joint, ...], tuple[str, ...]]:
    root = ET.parse(path).getroot()
    if root.tag != "robot":
        raise ValueError(f"{path} is not a URDF: its root element is <{root.tag}>, not <robot>")
    links = tuple(link.get("name") for link in root.findall("link"))
    joints = {}
    for el in root.findall("joint"):
        limit, origin, axis = el.find("limit"), el.find("origin"), el.find("axis")
        kind = el.get("type")
        bounded = kind in ("revolute", "prismatic")
        joints[el.get("name")] = Joint(
            name=el.get("name"), type=kind, parent=el.find("parent").get("link"), child=el.find("child").get("link"),
            lower=_float(limit, "lower", 0.0) if bounded else -math.inf,
            upper=_float(limit, "upper", 0.0) if bounded else math.inf,
            velocity=_float(limit, "velocity", math.inf), effort=_float(limit, "effort", math.inf),
            xyz=_triple(origin, "xyz", (0.0, 0.0, 0.0)), rpy=_triple(origin, "rpy", (0.0, 0.0, 0.0)),
            axis=_triple(axis, "xyz", (1.0, 0.0, 0.0)))
    children = {}
    for j in joints.values():
        children.setdefault(j.parent, []).append(j)
    roots = [link for link in links if link not in {j.child for j in joints.values()}]
    if len(roots) != 1:
        raise ValueError(f"{path}: a URDF has one root link (a link no joint moves); this one has {roots}")
    order: list[Joint] = []

    def visit(link: str) -> None:  # depth first; Pinocchio's parser visits the child joints by name (urdfdom's map)
        for j in sorted(children.get(link, ()), key=lambda j: j.name):
            order.append(j)
            visit(j.child)

    visit(roots[0])
    return root.get("name", path.stem), tuple(order), links


def _read_srdf(path: Path) -> tuple[dict[str, dict[str, float]], str | None]:
    root = ET.parse(path).getroot()
    postures = {gs.get("name"): {j.get("name"): float(j.get("value")) for j in gs.findall("joint")}
                for gs in root.findall("group_state")}
    ee = root.find("end_effector")
    return postures, (ee.get("parent_link") if ee is not None else None)


_CACHE: dict[tuple, Description] = {}


def describe(urdf: str | Path, srdf: str | Path | None = None) -> Description:
    """The Description of a URDF file and, if given, its SRDF (cached on the paths and their modification times).

    ValueError naming the file if a file does not exist or is not a URDF (SRDF).
    """
    paths = [Path(urdf).expanduser().resolve()] + ([Path(srdf).expanduser().resolve()] if srdf is not None else [])
    for p in paths:
        if not p.is_file():
            raise ValueError(f"the file {p} does not exist")
    key = tuple((str(p), p.stat().st_mtime_ns) for p in paths)
    if key not in _CACHE:
        name, joints, links = _read_urdf(paths[0])
        postures, ee = _read_srdf(paths[1]) if len(paths) > 1 else ({}, None)
        _CACHE[key] = Description(paths[0], paths[1] if len(paths) > 1 else None, name, joints, links, postures, ee)
    return _CACHE[key]
