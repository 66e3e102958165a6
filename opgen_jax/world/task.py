"""The Task: what one demonstration is about (object assets, bottleneck, skill, workspace).

Frames (docs/architecture.md §1): world metres, z up, table top at z = 0, the target object's centre near the
origin. The end-effector (EEF) frame has its origin at the tool centre point between the fingertips,
+z along the approach direction (wrist -> fingers) and +y along the finger-opening direction; the
wrist camera sits behind the TCP and looks along +z (see `default_T_eef_cam`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import trimesh

__all__ = [
    "Workspace",
    "Skill",
    "PhysicsPart",
    "Task",
    "TASK_KINDS",
    "default_T_eef_cam",
]

TASK_KINDS = ("grasp", "place", "drawer")


@dataclasses.dataclass(frozen=True)
class Workspace:
    """Where start poses are drawn: a shell around the object centre.

    Attributes:
      radius: (min, max) camera-free EEF distance to the object centre, metres.
      elevation_deg: (min, max) elevation of the EEF above the object centre, degrees.
      demo_azimuth_deg: azimuth (world, about +z, from +x) of the demonstration's start; the
        "Narrow" start set lies within ±45° of it, "Omni" outside.
    """

    radius: tuple[float, float] = (0.30, 0.42)
    elevation_deg: tuple[float, float] = (25.0, 55.0)
    demo_azimuth_deg: float = -90.0


@dataclasses.dataclass(frozen=True)
class Skill:
    """The skill phase: EEF poses from the bottleneck on, in world, with the gripper command.

    Attributes:
      eef_poses: `(S, 7)` wxyz_xyz, `eef_poses[0]` is the bottleneck.
      gripper: `(S,)` float in {0, 1}; 1 = closed.
    """

    eef_poses: np.ndarray
    gripper: np.ndarray


@dataclasses.dataclass(frozen=True)
class PhysicsPart:
    """A primitive for the MuJoCo scene (the object is approximated by boxes/cylinders/capsules).

    Attributes:
      kind: MuJoCo geom type name: "box", "cylinder", "capsule" or "sphere".
      size: MuJoCo size parameters (half-extents for a box).
      pos: (3,) position in the object's body frame.
      quat: (4,) wxyz orientation in the object's body frame.
      body: which body it belongs to ("object", "drawer", "trash", "fixed").
    """

    kind: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    body: str = "object"


@dataclasses.dataclass(frozen=True)
class Task:
    """One task of the benchmark.

    Attributes:
      name: registry name (e.g. "mug").
      kind: one of `TASK_KINDS`: "grasp" (grasp and lift), "place" (drop what the gripper holds
        into the object), "drawer" (grasp a handle and pull).
      mesh: the target object in world coordinates, with texture (UV) or vertex colours; the true
        geometry for collisions and the ground-truth renderer.
      object_center: `(3,)` centre of the object's bounding box, world.
      bottleneck: `(7,)` wxyz_xyz `T_world_eef` at the motion/skill transition.
      skill: the skill segment from the bottleneck on.
      workspace: shell for start poses.
      bottleneck_threshold: EEF-to-object-centre distance (m) under which a demo frame belongs to the
        skill phase; the bottleneck's own distance lies just under it.
      physics_parts: primitives for the MuJoCo physics check.
      success: parameters of the physical condition (e.g. {"lift_height": 0.05}).
    """

    name: str
    kind: str
    mesh: trimesh.Trimesh
    object_center: np.ndarray
    bottleneck: np.ndarray
    skill: Skill
    workspace: Workspace
    bottleneck_threshold: float
    physics_parts: tuple[PhysicsPart, ...] = ()
    success: dict = dataclasses.field(default_factory=dict)

    def bottleneck_distance(self) -> float:
        """Distance from the bottleneck EEF position to the object centre (m)."""
        return float(np.linalg.norm(self.bottleneck[4:7] - self.object_center))


def default_T_eef_cam(
    back: float = 0.10, up: float = 0.045, look_ahead: float = 0.06
) -> np.ndarray:
    """Wrist-camera calibration `T_eef_cam` (wxyz_xyz): behind the TCP, above it, tilted to look
    at a point `look_ahead` metres in front of the TCP along the approach axis.

    The camera sits at `(0, -up, -back)` in the EEF frame (EEF -y is "above" the fingers in the
    image), OpenCV axes: camera +z close to EEF +z, camera +y close to EEF +y.
    """
    pos = np.array([0.0, -up, -back])
    target = np.array([0.0, 0.0, look_ahead])
    z = target - pos
    z = z / np.linalg.norm(z)
    x = np.array([1.0, 0.0, 0.0])
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=1)
    q = trimesh.transformations.quaternion_from_matrix(np.block([[R, np.zeros((3, 1))], [np.zeros((1, 3)), 1]]))
    return np.concatenate([q, pos]).astype(np.float64)


TaskBuilder = Callable[..., Task]
