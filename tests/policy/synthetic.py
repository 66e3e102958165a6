"""A synthetic augmented dataset whose action is a deterministic function of the image."""

import numpy as np

from opgen_jax.augment.dataset import save_dataset

# colour of the square -> constant action chunk (7-D; last dim is the gripper in {0, 1})
COLOURS = np.array([[230, 30, 30], [30, 230, 30], [30, 30, 230]], np.uint8)
ACTIONS = np.array([
    [0.02, -0.01, 0.00, 0.1, 0.0, -0.1, 0.0],
    [-0.02, 0.01, 0.01, -0.1, 0.1, 0.0, 0.0],
    [0.00, 0.02, -0.01, 0.0, -0.1, 0.1, 1.0],
], np.float32)


def make_images(labels, rng, size=32):
    """(K, size, size, 3) grey images with a (size/2)-pixel square of the label's colour at a random place."""
    k, s = len(labels), size // 2
    img = np.full((k, size, size, 3), 120, np.uint8)
    for i, c in enumerate(labels):
        y, x = rng.integers(0, size - s + 1, 2)
        img[i, y:y + s, x:x + s] = COLOURS[c]
    return img


def write_synthetic(path, k=240, episode_len=8, seed=0, size=32):
    """Writes a dataset of K samples in episodes of `episode_len`; returns the labels."""
    rng = np.random.default_rng(seed)
    labels = rng.integers(0, 3, k)
    action = np.repeat(ACTIONS[labels][:, None, :], 4, axis=1)
    weight = np.where(labels == 2, 2.0, 1.0).astype(np.float32)  # exercise oversampling
    save_dataset(
        path, img=make_images(labels, rng, size), action=action,
        eef_pose=np.tile([1, 0, 0, 0, 0, 0, 0.3], (k, 1)).astype(np.float32),
        cam_pose=np.tile([1, 0, 0, 0, 0, 0, 0.3], (k, 1)).astype(np.float32),
        gripper=action[:, 0, 6].copy(), weight=weight,
        episode_ends=np.arange(episode_len, k + 1, episode_len),
    )
    return labels
