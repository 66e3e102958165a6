"""The scripted demonstrator: a smooth, human-like approach to the bottleneck, then the skill.

The approach is a cubic Bézier curve from the start pose to the bottleneck, timed with a
minimum-jerk profile (Flash & Hogan 1985), arriving along the bottleneck's approach axis, bowed
outwards and upwards, with a small seeded low-frequency wobble that vanishes at both ends: a hand
moving to a grasp, not a straight line at constant speed. The orientation is SLERPed from the start
(camera looking at the object) to the bottleneck with the same timing, slightly ahead of the
position so the gripper is aligned before the last centimetres.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np

from opgen_jax.demo.demo import GRIPPER_RADIUS, Demo, label_actions
from opgen_jax.geometry import Cameras, Intrinsics, aim_camera, as_se3, perturb_rotation, slerp
from opgen_jax.world.task import Task
from opgen_jax.world.tasks.skills import min_jerk

__all__ = ["DemoConfig", "demo_start_pose", "scripted_eef_poses", "record_demo"]


@dataclasses.dataclass
class DemoConfig:
    """How the scripted demonstration is recorded.

    Attributes:
      fps: control and camera rate (the paper: 20 Hz).
      motion_seconds: duration of the approach (motion phase).
      image_size: square image side in pixels (the paper: 64).
      fov_deg: horizontal field of view of the wrist camera.
      azimuth_jitter_deg: random offset of the start azimuth around the task's demo azimuth.
      rotation_noise_deg: random tilt of the start orientation.
      bow: lateral/upward bow of the path as a fraction of the start-goal distance.
      wobble: amplitude (m) of the hand's low-frequency wobble.
      T_eef_cam: wxyz_xyz camera calibration, or None for `default_T_eef_cam()`.
    """

    fps: float = 20.0
    motion_seconds: float = 7.5
    image_size: int = 64
    fov_deg: float = 70.0
    azimuth_jitter_deg: float = 10.0
    rotation_noise_deg: float = 3.0
    bow: float = 0.25
    wobble: float = 0.004
    T_eef_cam: list[float] | None = None


def demo_start_pose(key: jax.Array, task: Task, cfg: DemoConfig, T_eef_cam: np.ndarray) -> np.ndarray:
    """A start EEF pose on the demo side of the task's workspace, the camera on the object."""
    k_az, k_r, k_el, k_rot = jax.random.split(key, 4)
    ws = task.workspace
    az = np.deg2rad(ws.demo_azimuth_deg + float(jax.random.uniform(k_az, minval=-1, maxval=1)) * cfg.azimuth_jitter_deg)
    r = float(jax.random.uniform(k_r, minval=ws.radius[0], maxval=ws.radius[1]))
    el = np.deg2rad(float(jax.random.uniform(k_el, minval=ws.elevation_deg[0], maxval=ws.elevation_deg[1])))
    c = np.asarray(task.object_center, np.float64)
    eye = c + r * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    pose = aim_camera(np.concatenate([[1.0, 0.0, 0.0, 0.0], eye]), c, T_eef_cam)
    return np.asarray(perturb_rotation(k_rot, as_se3(jnp.asarray(pose, jnp.float32)), cfg.rotation_noise_deg).wxyz_xyz)


def scripted_eef_poses(key: jax.Array, task: Task, cfg: DemoConfig, T_eef_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The demo's EEF poses and gripper states: approach then skill.

    Returns:
      eef_poses `(T, 7)`, the physical gripper state `(T,)`, the action's gripper label `(T,)`,
      and the index of the bottleneck frame.
    """
    k_start, k_bow, k_wob = jax.random.split(key, 3)
    start = demo_start_pose(k_start, task, cfg, T_eef_cam)
    goal = np.asarray(task.bottleneck, np.float64)
    n = int(round(cfg.motion_seconds * cfg.fps)) + 1
    s = min_jerk(np.linspace(0.0, 1.0, n))

    p0, p3 = start[4:7].astype(np.float64), goal[4:7]
    dist = np.linalg.norm(p3 - p0)
    approach = np.asarray(jaxlie.SO3(jnp.asarray(goal[:4])).as_matrix())[:, 2]  # EEF +z at the goal
    outward = p0 - np.asarray(task.object_center)
    outward[2] = 0.0
    outward /= np.linalg.norm(outward) + 1e-9
    side = np.cross(np.array([0.0, 0.0, 1.0]), outward)
    bow = np.asarray(jax.random.uniform(k_bow, (2,), minval=-1.0, maxval=1.0))
    p1 = p0 + cfg.bow * dist * (0.5 * bow[0] * side + 0.5 * np.array([0.0, 0.0, 1.0]))
    p2 = p3 - 0.35 * dist * approach  # arrive along the approach axis
    B = lambda u: ((1 - u) ** 3)[:, None] * p0 + (3 * (1 - u) ** 2 * u)[:, None] * p1 + (3 * (1 - u) * u**2)[:, None] * p2 + (u**3)[:, None] * p3  # noqa: E731
    pos = B(s)
    phases = np.asarray(jax.random.uniform(k_wob, (3,), maxval=2 * np.pi))
    t = np.linspace(0.0, 1.0, n)
    envelope = np.sin(np.pi * t) ** 2
    pos = pos + cfg.wobble * envelope[:, None] * np.sin(2 * np.pi * 1.3 * t[:, None] * 3 + phases[None])

    s_rot = np.clip(min_jerk(np.clip(t / 0.85, 0.0, 1.0)), 0.0, 1.0)
    rot = slerp(as_se3(jnp.asarray(start, jnp.float32)), as_se3(jnp.asarray(goal, jnp.float32)), jnp.asarray(s_rot))
    motion = np.concatenate([np.asarray(rot.rotation().wxyz), pos], axis=-1)
    motion[-1] = goal

    skill_poses = np.asarray(task.skill.eef_poses, np.float64)
    poses = np.concatenate([motion[:-1], skill_poses], axis=0)
    # physical gripper state: as at the bottleneck during the approach (closed when carrying trash)
    skill_grip = np.asarray(task.skill.gripper, np.float32)
    state = np.concatenate([np.full(n - 1, skill_grip[0], np.float32), skill_grip])
    # action label g_t (docs/architecture.md §1): 1 within 1 cm of the bottleneck, and throughout the skill
    d_goal = np.linalg.norm(motion[:-1, 4:7] - p3, axis=-1)
    label = np.concatenate([(d_goal < GRIPPER_RADIUS).astype(np.float32), np.ones(len(skill_poses), np.float32)])
    q = poses[:, :4] / np.linalg.norm(poses[:, :4], axis=-1, keepdims=True)
    poses = np.concatenate([q, poses[:, 4:7]], axis=-1)
    return poses.astype(np.float64), state, label, n - 1


def record_demo(
    key: jax.Array,
    task: Task,
    cfg: DemoConfig | None = None,
    *,
    device: str | None = None,
) -> Demo:
    """Records one scripted demonstration of `task`, rendered with the ground-truth renderer.

    Args:
      key: randomness for the start pose and the path's shape.
      task: what to demonstrate.
      cfg: recording options.
      device: warp device for rendering ("cpu", "cuda:0"), default the best available.

    Returns:
      A validated-by-construction `Demo` with images, masks, depth, poses, actions and gripper.
    """
    from opgen_jax.world.render import build_scene, render  # the renderer needs warp

    cfg = cfg or DemoConfig()
    from opgen_jax.world.task import default_T_eef_cam

    T_eef_cam = np.asarray(cfg.T_eef_cam if cfg.T_eef_cam is not None else default_T_eef_cam(), np.float64)
    eef, gripper, label, b_index = scripted_eef_poses(key, task, cfg, T_eef_cam)
    cam = np.asarray((as_se3(jnp.asarray(eef, jnp.float32)) @ as_se3(jnp.asarray(T_eef_cam, jnp.float32))).wxyz_xyz)
    intr = Intrinsics.from_fov(cfg.fov_deg, cfg.image_size, cfg.image_size)
    scene = build_scene(task.mesh, device=device)
    out = render(scene, Cameras(poses=jnp.asarray(cam), intrinsics=intr))
    return Demo(
        images=np.asarray(out.rgb, np.uint8),
        masks=np.asarray(out.mask, bool),
        depth=np.asarray(out.depth, np.float32),
        eef_poses=eef.astype(np.float32),
        cam_poses=cam.astype(np.float32),
        actions=label_actions(eef, label),
        gripper=gripper.astype(np.float32),
        intrinsics=intr,
        T_eef_cam=T_eef_cam,
        object_center=np.asarray(task.object_center, np.float64),
        bottleneck_index=b_index,
        bottleneck_threshold=float(task.bottleneck_threshold),
        fps=cfg.fps,
        task=task.name,
    )
