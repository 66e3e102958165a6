"""Augmentation: labels compose back to the trajectories, chunks, gripper balance, the dataset."""

import jax.numpy as jnp
import numpy as np
import pytest

from opgen_jax.augment.config import AugmentConfig
from opgen_jax.augment.dataset import load_dataset
from opgen_jax.augment.labels import action_chunks, gripper_labels, oversampling_weights
from opgen_jax.augment.stage import build_dataset, camera_poses
from opgen_jax.demo import compose_actions, segment_object
from opgen_jax.geometry import Cameras, Intrinsics, look_at, slerp
from opgen_jax.pipeline import gt_segmented_renderer
from opgen_jax.world.render import build_scene, render
from opgen_jax.world.task import default_T_eef_cam
from tests.world.synthetic import box_task


def straight_episodes(n_ep=3, length=(9, 14, 20), seed=0):
    """Episodes from random starts to the box task's bottleneck, SLERPed (an oracle trajectory)."""
    task = box_task()
    rng = np.random.default_rng(seed)
    goal = jnp.asarray(task.bottleneck, jnp.float32)
    poses = []
    for i in range(n_ep):
        eye = np.array([0.35 * np.cos(2.0 * i), 0.35 * np.sin(2.0 * i), 0.25]) + rng.normal(0, 0.01, 3)
        start = look_at(jnp.asarray(eye), jnp.asarray(task.object_center))
        t = jnp.linspace(0.0, 1.0, length[i])
        n = length[i]
        T = slerp(type(start)(jnp.broadcast_to(start.wxyz_xyz, (n, 7))), type(start)(jnp.broadcast_to(goal, (n, 7))), t)
        poses.append(np.asarray(T.wxyz_xyz, np.float64))
    ends = np.cumsum([len(p) for p in poses])
    return task, np.concatenate(poses), ends


def test_first_actions_compose_to_each_trajectory():
    task, poses, ends = straight_episodes()
    g = gripper_labels(poses, task.bottleneck)
    chunks = action_chunks(poses, ends, g, 4)
    start = 0
    for end in ends:
        composed = compose_actions(poses[start], chunks[start:end - 1, 0])
        np.testing.assert_allclose(composed[:, 4:], poses[start:end, 4:], atol=1e-5)
        start = end


def test_chunks_are_shifted_actions_padded_at_the_end():
    task, poses, ends = straight_episodes()
    g = gripper_labels(poses, task.bottleneck)
    chunks = action_chunks(poses, ends, g, 4)
    np.testing.assert_array_equal(chunks[2, 1], chunks[3, 0])
    last = ends[0] - 1
    np.testing.assert_array_equal(chunks[last, :, :6], 0.0)  # at the bottleneck: rest
    assert np.all(chunks[last, :, 6] == 1.0)  # and command the skill
    np.testing.assert_array_equal(chunks[last - 1, 1:], np.repeat(chunks[last, :1], 3, axis=0))
    assert not np.allclose(chunks[ends[0], 0, :6], 0.0)  # the next episode starts afresh


def test_gripper_labels_and_oversampling():
    task, poses, _ = straight_episodes()
    g = gripper_labels(poses, task.bottleneck, 0.01)
    d = np.linalg.norm(poses[:, 4:] - task.bottleneck[4:], axis=-1)
    np.testing.assert_array_equal(g, (d < 0.01).astype(np.float32))
    w = oversampling_weights(g > 0.5, 0.25)
    assert w.mean() == pytest.approx(1.0, rel=1e-6)
    assert (w * (g > 0.5)).sum() / w.sum() == pytest.approx(0.25, rel=1e-6)
    np.testing.assert_array_equal(oversampling_weights(g > 0.5, 0.0), 1.0)


def test_build_dataset_with_gt_renderer(tmp_path):
    task, poses, ends = straight_episodes()
    intr = Intrinsics.from_fov(70.0, 32, 32)
    scene = build_scene(task.mesh, device="cpu")

    def oracle(cams):  # the host-side segmentation the device-composed render_fn replaces
        out = render(scene, cams)
        return segment_object(out.rgb, out.mask)

    T_ec = default_T_eef_cam()
    # The `augment.renderer=gt` render_fn (world.render.render_segmented).
    summary = build_dataset(tmp_path / "dataset.zarr", poses, ends, bottleneck=task.bottleneck, T_eef_cam=T_ec,
                            intrinsics=intr, render_fn=gt_segmented_renderer(task.mesh, "cpu"),
                            cfg=AugmentConfig(render_batch=16, oversample_fraction=0.2), progress=False)
    ds = load_dataset(tmp_path / "dataset.zarr")
    K = len(poses)
    assert summary["num_points"] == K and ds.img.shape == (K, 32, 32, 3) and ds.action.shape == (K, 4, 7)
    np.testing.assert_array_equal(ds.episode_ends, ends)
    direct = oracle(Cameras(poses=jnp.asarray(camera_poses(poses, T_ec)), intrinsics=intr))
    np.testing.assert_array_equal(ds.img, direct)
    assert ds.img.max() > 0
    assert summary["near_mass"] == pytest.approx(0.2, rel=1e-5)
    # outside the mask the images are the constant segmentation background
    assert ds.img[0][~render(scene, Cameras(poses=jnp.asarray(camera_poses(poses[:1], T_ec)), intrinsics=intr)).mask[0]].max() == 0
