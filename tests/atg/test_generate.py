"""End-to-end ATG on a box between the starts and the bottleneck: clearance, focus, variants."""

import dataclasses

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
import pytest

from opgen_jax.atg import ATGConfig, generate_trajectories
from opgen_jax.collision import WarpMesh, bake_sdf, eef_sphere_centres, eef_spheres
from opgen_jax.geometry import optical_axis_distance
from opgen_jax.world.task import Workspace, default_T_eef_cam

from .scene import CENTRE, box_task

# Starts behind the box (+y side), the bottleneck in front of it (-y): straight lines cross it.
CFG = ATGConfig(
    variant="op",
    num_points=400,
    num_trajectories=6,
    num_seeds=4,
    num_waypoints=12,
    num_iters=60,
    num_anchors=4,
    check_points=32,
    azimuth_range_deg=(60.0, 120.0),
)
T_EC = jaxlie.SE3(jnp.asarray(default_T_eef_cam(), jnp.float32))
POSE_TOL = 1e-6  # endpoints are copied, not computed


@pytest.fixture(scope="module")
def scene():
    task = box_task()
    handle = WarpMesh(task.mesh, device="cpu")
    return task, handle, bake_sdf(handle, voxel_size=0.01, padding=0.05)


@pytest.fixture(scope="module")
def runs(scene):
    task, handle, sdf = scene
    out = {}
    for v in ("op", "linear", "mp_vrf"):
        out[v] = generate_trajectories(jax.random.key(0), task, sdf, handle, dataclasses.replace(CFG, variant=v))
    return out


def test_op_clears_the_mesh_by_the_margin(scene, runs):
    task, handle, _ = scene
    traj, stats = runs["op"]
    centres = np.asarray(eef_sphere_centres(jnp.asarray(traj.poses), eef_spheres()))
    clear = handle.query(centres) - np.asarray(eef_spheres().radii)
    far = np.linalg.norm(traj.poses[:, 4:] - task.bottleneck[4:], axis=-1) > CFG.goal_exempt_radius
    assert far.mean() > 0.75  # the rest: the straight approach and the end of the plan (exempt zone)
    assert clear[far].min() >= CFG.collision_margin
    assert stats["collision_fraction"] == 0.0 and stats["margin_violation_fraction"] == 0.0
    assert np.all(centres[..., 2] - np.asarray(eef_spheres().radii) >= CFG.table_height)
    assert stats["num_trajectories"] + stats["dropped"] == CFG.num_trajectories
    assert stats["num_trajectories"] >= CFG.num_trajectories // 2


def test_op_anchors_look_at_the_object(runs):
    traj, _ = runs["op"]
    A = traj.anchors.reshape(-1, 7)
    assert traj.anchors.shape[1] == CFG.num_anchors
    dist = np.asarray(optical_axis_distance(jaxlie.SE3(jnp.asarray(A)) @ T_EC, jnp.asarray(CENTRE)))
    # After an exact re-focus only the perturbation (<= vrf_perturb_deg about the EEF origin)
    # moves the axis: by at most (|p - c| + camera lever arm) * sin(angle).
    r = np.linalg.norm(A[:, 4:] - CENTRE, axis=-1) + np.linalg.norm(default_T_eef_cam()[4:])
    assert np.all(dist <= r * np.sin(np.deg2rad(CFG.vrf_perturb_deg)) + 1e-4)


def test_linear_collides_op_does_not(runs):
    assert runs["linear"][1]["collision_fraction"] > 0.0
    assert runs["linear"][1]["dropped"] == 0  # linear keeps everything: no collision avoidance
    assert runs["op"][1]["collision_fraction"] == 0.0


def test_mp_vrf_rotates_more_abruptly_than_op(runs):
    assert runs["mp_vrf"][1]["max_step_rotation_deg"] > runs["op"][1]["max_step_rotation_deg"]


@pytest.mark.parametrize("variant", ["op", "linear", "mp_vrf"])
def test_endpoints_exact_k_reached_and_smooth(scene, runs, variant):
    task, _, _ = scene
    traj, stats = runs[variant]
    assert traj.poses.shape == (CFG.num_points, 7) and int(traj.episode_ends[-1]) == CFG.num_points
    assert stats["num_points"] == CFG.num_points
    steps = []
    for j in range(traj.num_trajectories):
        ep = traj.episode(j)
        np.testing.assert_allclose(ep[0], traj.starts[j], atol=POSE_TOL)
        np.testing.assert_allclose(ep[-1], task.bottleneck, atol=POSE_TOL)
        steps.append(np.linalg.norm(np.diff(ep[:, 4:], axis=0), axis=-1))
    # One step length for all trajectories (arc length / points), up to one point of rounding.
    h = traj.lengths.sum() / (CFG.num_points - traj.num_trajectories)
    steps = np.concatenate(steps)
    assert steps.max() <= 1.2 * h and stats["max_step_length"] <= 1.2 * h
    np.testing.assert_allclose(stats["mean_path_length"], traj.lengths.mean(), rtol=1e-6)


def test_same_key_same_trajectories(scene, runs):
    task, handle, sdf = scene
    traj, _ = generate_trajectories(jax.random.key(0), task, sdf, handle, CFG)
    np.testing.assert_array_equal(traj.poses, runs["op"][0].poses)
    np.testing.assert_array_equal(traj.episode_ends, runs["op"][0].episode_ends)


def test_every_trajectory_ends_with_the_straight_approach(scene, runs):
    """The last `approach_points` poses descend the bottleneck's approach axis (EEF +z) from the
    pre-grasp pose `approach_m` back, orientation fixed, ending exactly on the bottleneck."""
    task, _, _ = scene
    traj, stats = runs["op"]
    n_app = stats["approach_points"]
    assert n_app >= 2
    g = np.asarray(task.bottleneck, np.float64)
    z = np.asarray(jaxlie.SO3(jnp.asarray(g[:4])).as_matrix())[:, 2]
    starts = np.concatenate([[0], traj.episode_ends[:-1]])
    for s, e in zip(starts, traj.episode_ends, strict=True):
        ep = traj.poses[s:e].astype(np.float64)
        seg = ep[-(n_app + 1):]  # the plan's last pose (the pre-grasp) and the approach
        off = seg[:, 4:7] - g[4:7]
        along = off @ z
        np.testing.assert_allclose(off - along[:, None] * z, 0.0, atol=1e-5)  # on the axis
        np.testing.assert_allclose(along[0], -CFG.approach_m, atol=1e-4)  # starts at the pre-grasp
        assert np.all(np.diff(along) > 0) and abs(along[-1]) < 1e-6  # moves forward, ends on it
        dots = np.abs(seg[:, :4] @ g[:4])
        np.testing.assert_allclose(dots, 1.0, atol=1e-5)  # the bottleneck orientation throughout
    assert len(traj.poses) == CFG.num_points


def test_no_approach_plans_to_the_bottleneck(scene):
    task, handle, sdf = scene
    cfg = dataclasses.replace(CFG, approach_m=0.0, num_trajectories=3, num_points=120)
    traj, stats = generate_trajectories(jax.random.key(1), task, sdf, handle, cfg)
    assert stats["approach_points"] == 0 and len(traj.poses) == 120
    np.testing.assert_allclose(traj.poses[traj.episode_ends - 1], np.broadcast_to(task.bottleneck, (len(traj.episode_ends), 7)),
                               atol=1e-6)


def test_approach_pre_grasps_lie_in_the_cone_and_turn_within_the_bound():
    """`approach_m` back from the bottleneck, at most `approach_cone_deg` off its approach axis,
    at most `approach_rot_deg` turned, spread over the cone (not all on one line), and the same
    for the same key; both options 0: the one pre-grasp on the axis."""
    from opgen_jax.atg.generate import approach_pre_grasps

    task = box_task()
    b = np.asarray(task.bottleneck, np.float64)
    z = np.asarray(jaxlie.SO3(jnp.asarray(b[:4])).as_matrix())[:, 2]
    cfg = dataclasses.replace(CFG, approach_cone_deg=20.0, approach_rot_deg=10.0)
    pre = approach_pre_grasps(jax.random.key(3), b, 400, cfg)
    back = b[4:7] - pre[:, 4:7]
    np.testing.assert_allclose(np.linalg.norm(back, axis=1), cfg.approach_m, rtol=1e-9)
    tilt = np.degrees(np.arccos(np.clip(back @ z / cfg.approach_m, -1, 1)))
    assert tilt.max() <= 20.0 + 1e-9 and tilt.max() > 18.0 and np.median(tilt) > 10.0  # the cap's median: 14.1
    turn = np.degrees(2 * np.arccos(np.clip(np.abs(pre[:, :4] @ b[:4]), 0, 1)))
    assert turn.max() <= 10.0 + 1e-6 and turn.max() > 9.0
    np.testing.assert_array_equal(pre, approach_pre_grasps(jax.random.key(3), b, 400, cfg))
    off = approach_pre_grasps(jax.random.key(3), b, 4, CFG)
    np.testing.assert_allclose(off[:, 4:7], np.broadcast_to(b[4:7] - CFG.approach_m * z, (4, 3)), atol=1e-12)
    np.testing.assert_array_equal(off[:, :4], np.broadcast_to(b[:4], (4, 4)))


def test_coned_and_turned_approaches_end_on_the_bottleneck_from_their_own_pre_grasps(scene):
    """With `approach_cone_deg` and `approach_rot_deg`, each trajectory's last poses run straight
    from its own pre-grasp (the plan's last pose) to the bottleneck, turning (SLERP) to its
    orientation; the approaches differ between trajectories; the exact collision check holds."""
    from opgen_jax.geometry import rotation_angle

    task, handle, sdf = scene
    cfg = dataclasses.replace(CFG, approach_cone_deg=15.0, approach_rot_deg=8.0)
    traj, stats = generate_trajectories(jax.random.key(0), task, sdf, handle, cfg)
    assert stats["collision_fraction"] == 0.0 and stats["margin_violation_fraction"] == 0.0
    n_app = stats["approach_points"]
    g = np.asarray(task.bottleneck, np.float64)
    z = np.asarray(jaxlie.SO3(jnp.asarray(g[:4])).as_matrix())[:, 2]
    begins = np.concatenate([[0], traj.episode_ends[:-1]])
    dirs = []
    for s, e in zip(begins, traj.episode_ends, strict=True):
        seg = traj.poses[s:e][-(n_app + 1):].astype(np.float64)  # the pre-grasp and the approach
        off = seg[:, 4:7] - g[4:7]
        d = -off[0] / np.linalg.norm(off[0])
        np.testing.assert_allclose(np.linalg.norm(off[0]), cfg.approach_m, atol=1e-4)
        np.testing.assert_allclose(off - (off @ -d)[:, None] * -d, 0.0, atol=1e-5)  # on its own line
        np.testing.assert_allclose(seg[-1], g, atol=1e-5)  # ends on the bottleneck
        assert np.degrees(np.arccos(d @ z)) <= 15.0 + 1e-3
        ang = np.degrees(np.asarray(rotation_angle(jaxlie.SE3(jnp.asarray(seg, jnp.float32)),
                                                   jaxlie.SE3(jnp.asarray(g, jnp.float32)))))
        assert ang[0] <= 8.0 + 1e-3 and np.all(np.diff(ang) < 1e-3)  # turns back to the bottleneck's
        dirs.append(d)
    dirs = np.asarray(dirs)
    assert np.degrees(np.arccos(np.clip(dirs @ dirs.T, -1, 1))).max() > 3.0  # not one line
    assert len(traj.poses) == cfg.num_points


def test_start_center_moves_the_starts_not_the_refocus(scene, runs):
    """`start_center` (a diagnostic's option): the start shell lies about it and the starts face it,
    while the anchors still re-focus on the task's centre; the default is the task's centre."""
    task, handle, sdf = scene
    moved = CENTRE + np.array([0.08, 0.0, 0.0])
    traj, _ = generate_trajectories(jax.random.key(0), task, sdf, handle, CFG, start_center=moved)
    ref, _ = runs["op"]
    lever = np.linalg.norm(default_T_eef_cam()[4:])
    bound = np.sin(np.deg2rad(CFG.start_perturb_deg))

    def axis_miss(poses, c):
        r = np.linalg.norm(poses[:, 4:] - c, axis=-1) + lever
        return np.asarray(optical_axis_distance(jaxlie.SE3(jnp.asarray(poses)) @ T_EC, jnp.asarray(c))) / r

    for t, c in ((traj, moved), (ref, CENTRE)):
        d = np.linalg.norm(t.starts[:, 4:] - c, axis=-1)
        assert np.all((d >= Workspace().radius[0] - 1e-5) & (d <= Workspace().radius[1] + 1e-5))
        assert np.all(axis_miss(t.starts, c) <= bound + 1e-4)
    # the moved starts do not face the task's centre (8 cm off, sideways, at ~35 cm: ~13 deg)
    assert np.median(axis_miss(traj.starts, CENTRE)) > bound
    A = traj.anchors.reshape(-1, 7)
    assert np.all(axis_miss(A, CENTRE) <= np.sin(np.deg2rad(CFG.vrf_perturb_deg)) + 1e-4)
