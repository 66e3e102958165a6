"""The skill maths shared by every task: EEF orientations, minimum-jerk moves, the skill from a
grasp pose, and the step from a builder's `TaskSpec` to a `Task` (bottleneck threshold, workspace).

EEF frame (task.py): origin at the tool centre point (TCP), +z approach, +y finger opening. Each
task fixes a *grasp pose* (TCP where the gripper closes, or releases for "place"); the bottleneck
is that pose backed off along its own -z by `approach` metres, and the skill replays
approach -> close -> lift / pull / (open, retreat) at 20 Hz with minimum-jerk timing.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from opgen_jax.world.task import PhysicsPart, Skill, Task, Workspace

__all__ = ["FPS", "FINGER_MAX_OPENING", "TaskSpec", "eef_quat", "finish_task", "grasp_pose", "min_jerk",
           "skill_from_grasp"]

FPS = 20.0
THRESHOLD_MARGIN = 0.002  # bottleneck_threshold - (largest skill distance to the centre), m
WORKSPACE_GAP = 0.10  # workspace radius min - bottleneck_threshold, at least, m
APPROACH_SPEED = 0.10  # m/s over the last centimetres before the grasp
FINGER_MAX_OPENING = 0.08  # Franka hand


def eef_quat(approach, opening) -> np.ndarray:
    """wxyz quaternion of an EEF frame with +z along `approach` and +y along `opening`.

    Args:
      approach: `(3,)` world direction of the EEF +z.
      opening: `(3,)` world direction of the finger opening (+y); its component along `approach`
        is removed.

    Returns:
      `(4,)` unit quaternion, w >= 0.
    """
    z = np.asarray(approach, np.float64)
    z = z / np.linalg.norm(z)
    y = np.asarray(opening, np.float64)
    y = y - np.dot(y, z) * z
    y = y / np.linalg.norm(y)
    x = np.cross(y, z)
    q = Rotation.from_matrix(np.stack([x, y, z], axis=1)).as_quat(scalar_first=True)
    return q if q[0] >= 0 else -q



def min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk time scaling 10s^3 - 15s^4 + 6s^5 on [0, 1] (Flash & Hogan 1985)."""
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def _move(p0: np.ndarray, p1: np.ndarray, seconds: float, fps: float) -> np.ndarray:
    """Positions from p0 (excluded) to p1 (included) with minimum-jerk timing, `(n, 3)`."""
    n = max(1, int(round(seconds * fps)))
    s = min_jerk(np.arange(1, n + 1) / n)[:, None]
    return p0 + s * (p1 - p0)


def skill_from_grasp(kind: str, grasp: np.ndarray, *, approach: float, motion: float,
                     fps: float = FPS) -> tuple[np.ndarray, Skill]:
    """The bottleneck and the skill from the grasp (or release) pose.

    grasp / drawer: approach `approach` m along +z (1 s per 10 cm), close (0.5 s), then lift
    `motion` m along world +z ("grasp") or pull it back along the EEF -z ("drawer") in 1 s, hold
    0.25 s. place: descend `approach` m onto the release pose holding (gripper 1), open (0.5 s),
    retreat `motion` m along -z (1 s).

    Args:
      kind: "grasp", "place" or "drawer".
      grasp: `(7,)` wxyz_xyz T_world_eef at the grasp / release point.
      approach: bottleneck-to-grasp distance along the EEF z, m.
      motion: lift height, pull distance or retreat distance, m.
      fps: control rate.

    Returns:
      bottleneck `(7,)` and the `Skill` (eef_poses `(S, 7)` from the bottleneck, gripper `(S,)`).
    """
    q = np.asarray(grasp[:4], np.float64)
    p_grasp = np.asarray(grasp[4:], np.float64)
    z = Rotation.from_quat(q, scalar_first=True).as_matrix()[:, 2]
    p_b = p_grasp - approach * z
    t_app = max(0.5, approach / APPROACH_SPEED)
    segs, grips = [p_b[None]], [np.array([1.0 if kind == "place" else 0.0])]
    a = _move(p_b, p_grasp, t_app, fps)
    segs.append(a)
    grips.append(np.full(len(a), 1.0 if kind == "place" else 0.0))
    hold = np.repeat(p_grasp[None], int(round(0.5 * fps)), axis=0)
    segs.append(hold)
    grips.append(np.full(len(hold), 0.0 if kind == "place" else 1.0))
    if kind == "grasp":
        end = p_grasp + np.array([0.0, 0.0, motion])
    elif kind == "drawer":
        end = p_grasp - motion * z
    elif kind == "place":
        end = p_grasp - motion * z
    else:
        raise ValueError(f"unknown task kind {kind!r}")
    m = _move(p_grasp, end, 1.0, fps)
    segs.append(m)
    segs.append(np.repeat(end[None], int(round(0.25 * fps)), axis=0))
    g_after = 0.0 if kind == "place" else 1.0
    grips.extend([np.full(len(m), g_after), np.full(int(round(0.25 * fps)), g_after)])
    pos = np.concatenate(segs)
    poses = np.concatenate([np.broadcast_to(q, (len(pos), 4)), pos], axis=1)
    bottleneck = poses[0].copy()
    return bottleneck, Skill(eef_poses=poses, gripper=np.concatenate(grips))


@dataclasses.dataclass(frozen=True)
class TaskSpec:
    """What a task builder returns; `finish_task` turns it into a `Task`.

    Attributes:
      name: registry name.
      kind: "grasp", "place" or "drawer".
      mesh: the object, standing on the table (min z = 0).
      grasp: `(7,)` wxyz_xyz TCP pose where the gripper closes (releases for "place").
      approach: bottleneck-to-grasp distance along the EEF z, m.
      motion: lift height, pull distance or retreat distance, m.
      physics_parts: primitives of the MuJoCo scene.
      success: parameters of the physical condition.
      demo_azimuth_deg: azimuth of the demonstration's start.
    """

    name: str
    kind: str
    mesh: trimesh.Trimesh
    grasp: np.ndarray  # (7,) wxyz_xyz
    approach: float
    motion: float
    physics_parts: tuple[PhysicsPart, ...]
    success: dict
    demo_azimuth_deg: float


def finish_task(spec: TaskSpec) -> Task:
    """The `Task` of a spec: its skill and bottleneck (`skill_from_grasp`), the bottleneck threshold
    just above the skill's largest distance to the object centre, and a workspace shell outside it."""
    center = np.asarray(spec.mesh.bounds, np.float64).mean(axis=0)
    bottleneck, skill = skill_from_grasp(spec.kind, spec.grasp, approach=spec.approach,
                                         motion=spec.motion)
    d_b = float(np.linalg.norm(bottleneck[4:] - center))
    d_skill = float(np.linalg.norm(skill.eef_poses[:, 4:] - center, axis=1).max())
    threshold = max(d_b, d_skill) + THRESHOLD_MARGIN
    r_min = max(0.28, float(np.ceil((threshold + WORKSPACE_GAP) * 100.0) / 100.0))
    return Task(
        name=spec.name,
        kind=spec.kind,
        mesh=spec.mesh,
        object_center=center,
        bottleneck=bottleneck,
        skill=skill,
        workspace=Workspace(radius=(r_min, r_min + 0.14), elevation_deg=(25.0, 55.0),
                            demo_azimuth_deg=spec.demo_azimuth_deg),
        bottleneck_threshold=threshold,
        physics_parts=spec.physics_parts,
        success=spec.success,
    )


def grasp_pose(approach, opening, tcp) -> np.ndarray:
    """`(7,)` wxyz_xyz EEF pose at `tcp` with +z along `approach` and +y along `opening` (`eef_quat`)."""
    return np.concatenate([eef_quat(approach, opening), np.asarray(tcp, np.float64)])
