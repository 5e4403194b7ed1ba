"""Rigid transforms, the URDF's kinematic tree and a small transform buffer. Pure NumPy.

The URDF (``urdf/tractor_trailer.urdf``, generated from ``config/vehicle.yaml``) is the one
description of where every frame sits; the state publisher, the localizer and the tests read
it through :class:`RobotTree`, so a frame cannot be placed twice in two ways.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
import xml.etree.ElementTree as ET

import numpy as np


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def homogeneous(rotation: np.ndarray | None = None, translation=(0.0, 0.0, 0.0)) -> np.ndarray:
    t = np.eye(4)
    if rotation is not None:
        t[:3, :3] = rotation
    t[:3, 3] = translation
    return t


def planar(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """The transform of a pose (x, y, z, yaw) in the plane."""
    return homogeneous(rpy_matrix(0.0, 0.0, yaw), (x, y, z))


def inverse(t: np.ndarray) -> np.ndarray:
    r = t[:3, :3]
    return homogeneous(r.T, -r.T @ t[:3, 3])


def quaternion_of(r: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix, w >= 0."""
    w = math.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2.0
    x = math.copysign(math.sqrt(max(0.0, 1.0 + r[0, 0] - r[1, 1] - r[2, 2])) / 2.0, r[2, 1] - r[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - r[0, 0] + r[1, 1] - r[2, 2])) / 2.0, r[0, 2] - r[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - r[0, 0] - r[1, 1] + r[2, 2])) / 2.0, r[1, 0] - r[0, 1])
    return float(x), float(y), float(z), float(w)


def matrix_of(translation, quaternion) -> np.ndarray:
    """The 4x4 transform of a translation (x, y, z) and a quaternion (x, y, z, w), normalised."""
    x, y, z, w = (float(v) for v in quaternion)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 0 or not math.isfinite(n):
        raise ValueError("quaternion: zero or not finite")
    x, y, z, w = x / n, y / n, z / n, w / n
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return homogeneous(r, translation)


@dataclasses.dataclass(frozen=True)
class Joint:
    name: str
    type: str
    """fixed, revolute, continuous or prismatic."""
    parent: str
    child: str
    origin: np.ndarray
    """Transform of the joint frame in the parent link at zero position."""
    axis: np.ndarray

    @property
    def moving(self) -> bool:
        return self.type != "fixed"

    def transform(self, position: float = 0.0) -> np.ndarray:
        """The child link's frame in the parent link's at ``position`` [rad or m]."""
        if self.type in ("revolute", "continuous"):
            return self.origin @ homogeneous(axis_angle_matrix(self.axis, position))
        if self.type == "prismatic":
            return self.origin @ homogeneous(None, self.axis / np.linalg.norm(self.axis) * position)
        return self.origin


class RobotTree:
    """The links and joints of a URDF: which joint moves which link, and chains between links."""

    SUPPORTED = ("fixed", "revolute", "continuous", "prismatic")

    def __init__(self, urdf_text: str):
        try:
            root = ET.fromstring(urdf_text)
        except ET.ParseError as exc:
            raise ValueError(f"URDF: not XML ({exc})") from None
        if root.tag != "robot":
            raise ValueError(f"URDF: the root element is <{root.tag}>, not <robot>")
        self.name = root.get("name", "")
        self.links = [link.get("name") for link in root.findall("link")]
        self.joints: dict[str, Joint] = {}
        self.parent_joint: dict[str, Joint] = {}
        for j in root.findall("joint"):
            kind = j.get("type")
            if kind not in self.SUPPORTED:
                raise ValueError(f"URDF joint {j.get('name')!r}: type {kind!r} is not one of {self.SUPPORTED}")
            o = j.find("origin")
            xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
            rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
            a = j.find("axis")
            axis = np.array([float(v) for v in (a.get("xyz", "1 0 0") if a is not None else "1 0 0").split()])
            joint = Joint(j.get("name"), kind, j.find("parent").get("link"), j.find("child").get("link"),
                          homogeneous(rpy_matrix(*rpy), xyz), axis)
            self.joints[joint.name] = joint
            if joint.child in self.parent_joint:
                raise ValueError(f"URDF link {joint.child!r}: two parent joints")
            self.parent_joint[joint.child] = joint
        roots = [link for link in self.links if link not in self.parent_joint]
        if len(roots) != 1:
            raise ValueError(f"URDF: expected one root link, found {roots}")
        self.root = roots[0]

    def fixed_joints(self) -> list[Joint]:
        return [j for j in self.joints.values() if not j.moving]

    def moving_joints(self) -> list[Joint]:
        return [j for j in self.joints.values() if j.moving]

    def in_root(self, link: str, positions: dict[str, float]) -> np.ndarray:
        """``link``'s frame in the root link's, with the moving joints at ``positions`` (missing: 0)."""
        if link not in self.links:
            raise KeyError(f"link {link!r} is not in the URDF")
        t = np.eye(4)
        while link != self.root:
            j = self.parent_joint[link]
            t = j.transform(positions.get(j.name, 0.0)) @ t
            link = j.parent
        return t

    def between(self, target: str, source: str, positions: dict[str, float]) -> np.ndarray:
        """``source``'s frame in ``target``'s (maps points given in source to target)."""
        return inverse(self.in_root(target, positions)) @ self.in_root(source, positions)


class TransformBuffer:
    """Time-stamped transforms of a frame tree, as a tf2 buffer keeps them (a small Python one).

    Each edge (parent -> child) holds a history; a lookup takes, per edge, the transform nearest
    in time within ``tolerance`` (static edges hold at all times). Used to check and replay the
    stack's ``/tf`` without tf2_ros.
    """

    def __init__(self, tolerance: float = 0.06):
        self.tolerance = tolerance
        self.parent: dict[str, str] = {}
        self.static: dict[str, np.ndarray] = {}
        self.history: dict[str, tuple[list[float], list[np.ndarray]]] = {}

    def add(self, parent: str, child: str, t: float, transform: np.ndarray, static: bool = False) -> None:
        known = self.parent.get(child)
        if known is not None and known != parent:
            raise ValueError(f"frame {child!r} has two parents: {known!r} and {parent!r}")
        self.parent[child] = parent
        if static:
            self.static[child] = transform
            return
        times, values = self.history.setdefault(child, ([], []))
        i = bisect.bisect_right(times, t)
        times.insert(i, t)
        values.insert(i, transform)

    def frames(self) -> set[str]:
        return set(self.parent) | set(self.parent.values())

    def _edge(self, child: str, t: float) -> np.ndarray:
        if child in self.static:
            return self.static[child]
        times, values = self.history[child]
        i = bisect.bisect_left(times, t)
        best = min((k for k in (i - 1, i) if 0 <= k < len(times)), key=lambda k: abs(times[k] - t))
        if abs(times[best] - t) > self.tolerance:
            raise LookupError(f"{self.parent[child]} -> {child}: nothing within {self.tolerance} s of {t:.3f} s "
                              f"(nearest {times[best]:.3f} s)")
        return values[best]

    def _to_top(self, frame: str, t: float) -> tuple[str, np.ndarray]:
        m = np.eye(4)
        while frame in self.parent:
            m = self._edge(frame, t) @ m
            frame = self.parent[frame]
        return frame, m

    def lookup(self, target: str, source: str, t: float) -> np.ndarray:
        """``source``'s frame in ``target``'s at time ``t`` [s]."""
        top_t, t_m = self._to_top(target, t)
        top_s, s_m = self._to_top(source, t)
        if top_t != top_s:
            raise LookupError(f"{target!r} and {source!r} are not connected (roots {top_t!r}, {top_s!r})")
        return inverse(t_m) @ s_m
