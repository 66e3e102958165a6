"""`oracle`: ground-truth renders at the query poses, with controlled degradation levels.

It reads the true object (`task.mesh`): the ceiling of a perfect generator, and with `scan`
(the Upper Bound) the only generator that does; every other one is built without the task
(`generation.stage.READS_TRUTH`, docs/geometry.md).
"""

from __future__ import annotations

import functools

import cv2
import jax
import jax.numpy as jnp
import numpy as np

from opgen_jax.errors import ConfigError
from opgen_jax.generation.config import OracleConfig
from opgen_jax.generation.protocol import Generator
from opgen_jax.generation.registry import register_generator
from opgen_jax.geometry import Cameras, Views, as_se3, perturb_rotation

__all__ = ["gt_renderer", "degrade", "oracle_generate"]


def gt_renderer(mesh, *, device: str | None = None, table: bool = True):
    """`render(cameras) -> Views` of the true object with the GT renderer (scene built once)."""
    from opgen_jax.world.render import build_scene, render

    scene = build_scene(mesh, table=table, device=device)

    def render_views(cameras: Cameras) -> Views:
        out = render(scene, cameras)
        return out.to_views(cameras)

    return render_views


def jitter_poses(key: jax.Array, poses: np.ndarray, max_deg: float, std_m: float) -> np.ndarray:
    """Poses `(N, 7)` rotated by up to `max_deg` about their own origin and moved by N(0, std_m^2)."""
    k_rot, k_t = jax.random.split(key)
    T = perturb_rotation(k_rot, as_se3(jnp.asarray(poses, jnp.float32)), max_deg)
    out = np.asarray(T.wxyz_xyz, np.float64).copy()
    out[:, 4:7] += std_m * np.asarray(jax.random.normal(k_t, (len(out), 3)))
    return out


def degrade(key: jax.Array, images: np.ndarray, cfg: OracleConfig) -> np.ndarray:
    """Blur, colour shift and noise at `cfg.level` (level 0 returns the images unchanged).

    Args:
      key: randomness of the noise and the per-view colour offsets.
      images: `(N, H, W, 3)` uint8.
      cfg: the degradation amounts per level.

    Returns:
      `(N, H, W, 3)` uint8.
    """
    if cfg.level == 0:
        return np.asarray(images, np.uint8)
    k_noise, k_shift = jax.random.split(key)
    x = np.asarray(images, np.float32)
    sigma = cfg.level * cfg.blur_sigma
    if sigma > 0:
        x = np.stack([cv2.GaussianBlur(im, (0, 0), sigmaX=sigma, borderType=cv2.BORDER_REFLECT) for im in x])
    x = x + cfg.level * cfg.color_shift * np.asarray(jax.random.normal(k_shift, (len(x), 1, 1, 3)))
    x = x + cfg.level * cfg.noise_std * np.asarray(jax.random.normal(k_noise, x.shape))
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)


def oracle_generate(render_views, cfg: OracleConfig, inputs: Views, queries: Cameras, key: jax.Array) -> Views:
    """GT views at the queries, degraded at `cfg.level`. The returned cameras are the queries as
    asked (pose jitter moves the rendering camera, not the reported pose, as a generator's pose
    error would)."""
    del inputs  # the oracle sees the true object, not the demo
    k_pose, k_img = jax.random.split(key)
    poses = np.asarray(queries.poses, np.float64)
    if cfg.level > 0 and (cfg.jitter_deg > 0 or cfg.jitter_m > 0):
        poses = jitter_poses(k_pose, poses, cfg.level * cfg.jitter_deg, cfg.level * cfg.jitter_m)
    out = render_views(Cameras(poses=poses.astype(np.float32), intrinsics=queries.intrinsics))
    images = degrade(k_img, np.asarray(out.images), cfg)
    return Views(images=images, masks=np.asarray(out.masks), cameras=queries, depth=np.asarray(out.depth))


@register_generator("oracle")
def make_oracle(cfg, *, task=None, device: str | None = None) -> Generator:
    if task is None:
        raise ConfigError("generator 'oracle' renders the true object: pass the task (get_generator(..., task=task))")
    return Generator("oracle", functools.partial(oracle_generate, gt_renderer(task.mesh, device=device), cfg.oracle))
