"""The A1's kinematic tree read from its URDF: batched forward kinematics and the robot
descriptions that a viewer loads. No ROS, no MuJoCo: URDF text and arrays in, arrays and text out.

Transforms are (..., 4, 4) homogeneous matrices, parent <- child. A joint's transform is its
origin times a rotation about its axis by q, as robot_state_publisher computes it. Frames are the
URDF's link names; MuJoCo merges the fixed links into their parents, so only the URDF knows
them all.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import PurePosixPath

import numpy as np

MOVABLE_TYPES = ("revolute", "continuous")


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str               # URDF joint type: revolute, continuous or fixed
    parent: str
    child: str
    origin: np.ndarray      # (4, 4) parent <- joint frame at q = 0
    axis: np.ndarray        # (3,) unit rotation axis in the joint frame

    @property
    def movable(self) -> bool:
        return self.kind in MOVABLE_TYPES


@dataclass(frozen=True)
class RobotTree:
    root: str                       # the link no joint has as child (the A1's trunk)
    joints: tuple[UrdfJoint, ...]   # parents before children
    movable_joints: tuple[str, ...]  # the joints q sets, in the URDF's order (MuJoCo's qpos order)

    @property
    def links(self) -> tuple[str, ...]:
        return (self.root, *(j.child for j in self.joints))

    @property
    def fixed_joints(self) -> tuple[UrdfJoint, ...]:
        return tuple(j for j in self.joints if not j.movable)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def _floats(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()])


def parse_urdf(text: str) -> RobotTree:
    """The joints of a URDF as a tree; raises ValueError if it is not a single tree."""
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as error:
        raise ValueError(f"not a URDF (XML error: {error})") from None
    joints = {}
    for element in robot.findall("joint"):
        name, kind = element.get("name"), element.get("type")
        if kind not in (*MOVABLE_TYPES, "fixed"):
            raise ValueError(f"joint {name}: type {kind!r} is not supported (revolute, continuous, fixed)")
        origin = element.find("origin")
        transform = np.eye(4)
        if origin is not None:
            transform[:3, :3] = rpy_matrix(*_floats(origin.get("rpy"), "0 0 0"))
            transform[:3, 3] = _floats(origin.get("xyz"), "0 0 0")
        axis_element = element.find("axis")
        axis = _floats(axis_element.get("xyz") if axis_element is not None else None, "1 0 0")
        joints[name] = UrdfJoint(name, kind, element.find("parent").get("link"),
                                 element.find("child").get("link"), transform, axis / np.linalg.norm(axis))
    links = [link.get("name") for link in robot.findall("link")]
    children = {j.child for j in joints.values()}
    roots = [link for link in links if link not in children]
    if len(roots) != 1:
        raise ValueError(f"a URDF tree has one root link, this one has {roots}")
    ordered, reached = [], {roots[0]}
    pending = list(joints.values())
    while pending:
        ready = [j for j in pending if j.parent in reached]
        if not ready:
            raise ValueError(f"joints not connected to {roots[0]}: {[j.name for j in pending]}")
        for joint in ready:
            ordered.append(joint)
            reached.add(joint.child)
            pending.remove(joint)
    return RobotTree(roots[0], tuple(ordered), tuple(j.name for j in joints.values() if j.movable))


def axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations about the unit ``axis`` by ``angle`` (...,) (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def joint_transforms(tree: RobotTree, q: np.ndarray) -> dict[str, np.ndarray]:
    """Each joint's parent <- child transform (T, 4, 4) for joint angles q (T, movable joints),
    columns in ``tree.movable_joints`` order; fixed joints give their origin."""
    q = np.asarray(q, dtype=float)
    names = tree.movable_joints
    if q.ndim != 2 or q.shape[1] != len(names):
        raise ValueError(f"q has shape {q.shape}, expected (T, {len(names)}) for joints {names}")
    column = {name: i for i, name in enumerate(names)}
    out = {}
    for joint in tree.joints:
        transform = np.broadcast_to(joint.origin, (len(q), 4, 4)).copy()
        if joint.movable:
            transform[:, :3, :3] = joint.origin[:3, :3] @ axis_rotation(joint.axis, q[:, column[joint.name]])
        out[joint.name] = transform
    return out


def link_poses(tree: RobotTree, base: np.ndarray, q: np.ndarray) -> dict[str, np.ndarray]:
    """World <- link (T, 4, 4) of every link, from the root's pose ``base`` (T, 4, 4) and q."""
    poses = {tree.root: np.asarray(base, dtype=float)}
    transforms = joint_transforms(tree, q)
    for joint in tree.joints:
        poses[joint.child] = poses[joint.parent] @ transforms[joint.name]
    return poses


def quaternion_matrix(wxyz: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation of unit quaternions (..., 4) in MuJoCo's order w, x, y, z."""
    q = np.asarray(wxyz, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def matrix_quaternion(rotation: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions w, x, y, z (w >= 0) of rotations (..., 3, 3)."""
    r = np.asarray(rotation, dtype=float)
    # Shepperd's method, batched: each row is 4 q_k times (w, x, y, z) for k = w, x, y, z; the
    # row of the largest q_k is accurate, the others may divide by nearly zero.
    trace = np.trace(r, axis1=-2, axis2=-1)
    xx, yy, zz = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    zy, yz, xz, zx, yx, xy = r[..., 2, 1], r[..., 1, 2], r[..., 0, 2], r[..., 2, 0], r[..., 1, 0], r[..., 0, 1]
    candidates = np.stack([
        np.stack([1 + trace, zy - yz, xz - zx, yx - xy], -1),
        np.stack([zy - yz, 1 + 2 * xx - trace, xy + yx, xz + zx], -1),
        np.stack([xz - zx, xy + yx, 1 + 2 * yy - trace, yz + zy], -1),
        np.stack([yx - xy, xz + zx, yz + zy, 1 + 2 * zz - trace], -1),
    ], -2)
    diagonal = np.stack([trace, r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]], -1)
    best = np.take_along_axis(candidates, np.argmax(diagonal, -1)[..., None, None], -2)[..., 0, :]
    best = best / np.linalg.norm(best, axis=-1, keepdims=True)
    return np.where(best[..., :1] < 0, -best, best)


def pose_matrix(position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
    """(T, 4, 4) from positions (T, 3) and quaternions (T, 4) w, x, y, z."""
    out = np.zeros((*np.shape(position)[:-1], 4, 4))
    out[..., :3, :3] = quaternion_matrix(wxyz)
    out[..., :3, 3] = position
    out[..., 3, 3] = 1.0
    return out


# --- robot descriptions for a viewer ------------------------------------------------------------

def primitive_urdf(text: str) -> str:
    """The URDF with every link's visuals replaced by its collision shapes (boxes, cylinders,
    spheres), coloured with the link's first visual material: it loads from a topic, where a
    relative mesh path has no base to resolve against."""
    robot = ET.fromstring(text)
    for link in robot.findall("link"):
        visuals = link.findall("visual")
        material = next((v.find("material") for v in visuals if v.find("material") is not None), None)
        for visual in visuals:
            link.remove(visual)
        for index, collision in enumerate(link.findall("collision")):
            geometry = collision.find("geometry")
            if geometry is None or geometry.find("mesh") is not None:
                raise ValueError(f"link {link.get('name')}: a collision mesh has no primitive to show")
            visual = ET.Element("visual")
            for child in (collision.find("origin"), geometry, material):
                if child is not None:
                    visual.append(child)
            link.insert(index, visual)
    return ET.tostring(robot, encoding="unicode")


def package_urdf(text: str, package: str) -> str:
    """The URDF with relative mesh paths made ``package://<package>/<path>`` URIs, for viewers
    that resolve them (Foxglove's desktop app through its ROS package path, or a live server's
    asset handler)."""
    robot = ET.fromstring(text)
    for mesh in robot.iter("mesh"):
        filename = mesh.get("filename", "")
        if "://" not in filename and not filename.startswith("/"):
            mesh.set("filename", f"package://{package}/{PurePosixPath(filename)}")
    return ET.tostring(robot, encoding="unicode")
