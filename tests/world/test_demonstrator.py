"""The scripted demonstrator: labels compose back to the poses, the path is smooth and human-like."""

import jax
import numpy as np
import pytest

from opgen_jax.demo import compose_actions, load_demo, save_demo, segment_bottleneck
from opgen_jax.world.demonstrator import DemoConfig, record_demo, scripted_eef_poses
from opgen_jax.world.task import default_T_eef_cam
from opgen_jax.world.tasks import min_jerk
from tests.world.synthetic import box_task


@pytest.fixture(scope="module")
def demo():
    return record_demo(jax.random.PRNGKey(0), box_task(), DemoConfig(image_size=32), device="cpu")


def test_actions_compose_to_every_pose(demo):
    composed = compose_actions(demo.eef_poses[0], demo.actions[:-1])
    np.testing.assert_allclose(composed[:, 4:], demo.eef_poses[:, 4:], atol=1e-5)
    # rotations: compare as matrices-equivalent quaternions (sign-invariant)
    dots = np.abs(np.sum(composed[:, :4] * demo.eef_poses[:, :4], axis=-1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-5)


def test_timing_and_phases(demo):
    task = box_task()
    assert demo.fps == 20.0
    assert 8.0 <= demo.num_frames / demo.fps <= 12.0  # about 10 s
    np.testing.assert_allclose(demo.eef_poses[demo.bottleneck_index], task.bottleneck, atol=1e-6)
    seg = segment_bottleneck(demo.eef_poses, demo.object_center, demo.bottleneck_threshold)
    # the threshold ball is entered shortly before the bottleneck, during the slow final approach
    assert 0 <= demo.bottleneck_index - seg <= 40
    assert np.linalg.norm(demo.eef_poses[seg, 4:] - task.bottleneck[4:]) < 0.03
    # gripper label: 1 within 1 cm of the bottleneck and during the skill, else 0
    d = np.linalg.norm(demo.eef_poses[: demo.bottleneck_index, 4:] - task.bottleneck[4:], axis=-1)
    np.testing.assert_array_equal(demo.actions[: demo.bottleneck_index, 6], (d < 0.01).astype(np.float32))
    assert np.all(demo.actions[demo.bottleneck_index:, 6] == 1)
    np.testing.assert_array_equal(demo.gripper[demo.bottleneck_index:], task.skill.gripper)


def test_path_is_smooth_and_not_straight():
    task = box_task()
    poses, *_ , b = scripted_eef_poses(jax.random.PRNGKey(1), task, DemoConfig(), default_T_eef_cam())
    p = poses[: b + 1, 4:]
    v = np.linalg.norm(np.diff(p, axis=0), axis=-1) * 20.0
    assert v[0] < 0.02 and v[-1] < 0.02  # starts and ends at rest
    assert v.max() < 0.5  # m/s: a calm hand
    acc = np.linalg.norm(np.diff(p, 2, axis=0), axis=-1) * 400.0
    assert acc.max() < 3.0  # m/s^2, no jerks
    chord = p[-1] - p[0]
    off = np.linalg.norm(np.cross(p - p[0], chord / np.linalg.norm(chord)), axis=-1)
    assert off.max() > 0.01  # bowed: not a straight line


def test_min_jerk_closed_form():
    s = np.linspace(0, 1, 101)
    y = min_jerk(s)
    assert y[0] == 0 and y[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(np.gradient(y, s)[[0, -1]], 0.0, atol=1e-2)


def test_object_in_view_and_masks(demo):
    frac = demo.masks.reshape(demo.num_frames, -1).mean(axis=1)
    assert frac[0] > 0.005  # the object is visible from the start
    assert np.all(frac[: demo.bottleneck_index] > 0)  # and never lost on the approach
    assert demo.depth is not None and np.all(demo.depth[demo.masks] > 0)


def test_deterministic_and_round_trips(demo, tmp_path):
    again = record_demo(jax.random.PRNGKey(0), box_task(), DemoConfig(image_size=32), device="cpu")
    np.testing.assert_array_equal(again.images, demo.images)
    np.testing.assert_array_equal(again.eef_poses, demo.eef_poses)
    back = load_demo(save_demo(demo, tmp_path / "d.zarr"))
    np.testing.assert_array_equal(back.actions, demo.actions)
    other = record_demo(jax.random.PRNGKey(5), box_task(), DemoConfig(image_size=32), device="cpu")
    assert not np.allclose(other.eef_poses[0], demo.eef_poses[0])
