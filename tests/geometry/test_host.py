"""Host-side pose conversions against closed forms and jaxlie in float64."""

import jax
import jaxlie
import numpy as np
import pytest

from opgen_jax.geometry import matrix_to_pose, pose_to_matrix, quat_to_rotation


def _random_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.concatenate([q, rng.normal(size=(n, 3))], axis=1)


def test_closed_forms():
    # 90 degrees about z: x -> y, y -> -x
    c = np.cos(np.pi / 4)
    T = pose_to_matrix([c, 0.0, 0.0, c, 1.0, 2.0, 3.0])
    want = np.array([[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]], np.float64)
    np.testing.assert_allclose(T, want, atol=1e-15)
    np.testing.assert_array_equal(pose_to_matrix([1, 0, 0, 0, 0, 0, 0]), np.eye(4))
    # pi about x: diag(1, -1, -1)
    np.testing.assert_allclose(quat_to_rotation([0.0, 1.0, 0.0, 0.0]), np.diag([1.0, -1.0, -1.0]), atol=1e-15)


def test_matches_jaxlie_float64_and_round_trips():
    poses = _random_poses(50)
    with jax.enable_x64(True):
        ref = np.asarray(jaxlie.SE3(poses).as_matrix())
    T = pose_to_matrix(poses)
    np.testing.assert_allclose(T, ref, atol=1e-12)
    back = matrix_to_pose(T)
    sign = np.sign(np.sum(back[:, :4] * poses[:, :4], axis=1))[:, None]  # q and -q: one rotation
    np.testing.assert_allclose(back[:, :4] * sign, poses[:, :4], atol=1e-12)
    np.testing.assert_array_equal(back[:, 4:], poses[:, 4:])


def test_batch_shapes_and_denormalised_quaternions():
    poses = _random_poses(6).reshape(2, 3, 7)
    T = pose_to_matrix(poses)
    assert T.shape == (2, 3, 4, 4) and matrix_to_pose(T).shape == (2, 3, 7)
    np.testing.assert_array_equal(T[1, 2], pose_to_matrix(poses[1, 2]))
    scaled = poses.copy()
    scaled[..., :4] *= 1.001  # float32 maths leaves quaternions slightly off unit length
    np.testing.assert_allclose(pose_to_matrix(scaled), T, atol=1e-12)
    assert pose_to_matrix(np.zeros((0, 7))).shape == (0, 4, 4)
    assert matrix_to_pose(np.zeros((0, 4, 4))).shape == (0, 7)


def test_bad_shapes():
    with pytest.raises(ValueError, match="wxyz_xyz"):
        pose_to_matrix(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="wxyz"):
        quat_to_rotation(np.zeros(3))
    with pytest.raises(ValueError, match="4, 4"):
        matrix_to_pose(np.eye(3))
