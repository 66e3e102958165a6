"""Fixed-budget ray marching through the occupancy grid, volume rendering, batched camera renders."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np

from opgen_jax.geometry.cameras import Cameras, pixel_rays
from opgen_jax.nerf.config import NerfConfig
from opgen_jax.nerf.field import Field, NerfNet, to_unit
from opgen_jax.nerf.occupancy import lookup

__all__ = [
    "ray_aabb",
    "sample_along_rays",
    "composite",
    "volume_weights",
    "distortion_loss",
    "render_rays",
    "render",
    "to_uint8",
]


def ray_aabb(origins: jax.Array, dirs: jax.Array, lo, hi) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Slab-test entry/exit distances of rays with an axis-aligned box.

    Args:
      origins, dirs: `(B, 3)` rays.
      lo, hi: `(3,)` box corners.

    Returns:
      t_near `(B,)` (>= 0), t_far `(B,)`, hit `(B,)` bool (t_far > t_near).
    """
    inv = 1.0 / jnp.where(jnp.abs(dirs) < 1e-9, jnp.where(dirs < 0, -1e-9, 1e-9), dirs)
    t0 = (jnp.asarray(lo) - origins) * inv
    t1 = (jnp.asarray(hi) - origins) * inv
    t_near = jnp.maximum(jnp.max(jnp.minimum(t0, t1), axis=-1), 0.0)
    t_far = jnp.min(jnp.maximum(t0, t1), axis=-1)
    hit = t_far > t_near
    return t_near, jnp.where(hit, t_far, t_near), hit


def sample_along_rays(
    bits: jax.Array, origins: jax.Array, dirs: jax.Array, cfg: NerfConfig, jitter: jax.Array | None
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Place a fixed number of samples per ray on the occupied part of its box chord.

    The chord is cut into `occ_march_samples` segments, each tested against the occupancy grid.
    The `n_samples` samples are spread evenly (inverse CDF) over the occupied length only, so the
    sample budget follows the grid as it tightens around the object while every shape stays
    static. Sample k stands for the share `(k+1)^p - k^p` / S^p of the occupied length
    (`p = cfg.sample_power`; p = 1 is uniform); empty segments carry zero density, so skipping
    them is exact.

    Args:
      bits: `(R, R, R)` occupancy.
      origins, dirs: `(B, 3)` world rays (unit directions).
      cfg: field config.
      jitter: `(B,)` uniform [0, 1) offsets (training) or None (mid-points, rendering).

    Returns:
      t `(B, S)` sample distances, delta `(B, S)` ray length per sample, valid `(B,)` bool (ray
      hits an occupied cell).
    """
    c = np.asarray(cfg.center, np.float32)
    t_near, t_far, hit = ray_aabb(origins, dirs, c - cfg.half_size, c + cfg.half_size)
    M, S = cfg.occ_march_samples, cfg.n_samples
    seg = (t_far - t_near) / M  # (B,)
    mids = t_near[:, None] + (jnp.arange(M, dtype=jnp.float32) + 0.5)[None] * seg[:, None]
    pts = origins[:, None, :] + mids[..., None] * dirs[:, None, :]
    u, _ = to_unit(cfg, pts)
    occ = lookup(bits, u) & hit[:, None]  # (B, M)
    valid = jnp.any(occ, axis=-1)
    # A ray without occupied cells keeps uniform samples (masked later) so shapes stay static.
    occ = jnp.where(valid[:, None], occ, True)
    counts = jnp.cumsum(occ.astype(jnp.int32), axis=-1)  # occupied segments up to and incl. j
    n_occ = counts[:, -1].astype(jnp.float32)
    # Sample k covers [e_k, e_k+1) of the occupied length, e_k = (k/S)^p: p > 1 packs samples
    # near where the ray enters occupied space (the visible surface of an opaque object).
    e = (jnp.arange(S + 1, dtype=jnp.float32) / S) ** cfg.sample_power  # (S+1,)
    off = 0.5 if jitter is None else jitter[:, None]
    q = (e[None, :-1] + off * jnp.diff(e)[None]) * n_occ[:, None]  # (B, S) in segment units
    # j = index of the occupied segment containing q: the first j with counts[j] > q.
    j = jax.vmap(lambda cnt, qq: jnp.searchsorted(cnt, qq, side="right"))(counts.astype(jnp.float32), q)
    j = jnp.clip(j, 0, M - 1)
    before = jnp.take_along_axis(counts, j, axis=-1) - 1  # occupied segments before j
    t = t_near[:, None] + (j + (q - before)) * seg[:, None]
    delta = jnp.diff(e)[None] * (n_occ * seg)[:, None]  # (B, S)
    return t, delta, valid & hit


def volume_weights(sigma: jax.Array, delta: jax.Array) -> jax.Array:
    """Per-sample weights `T_i (1 - exp(-sigma_i delta_i))`, `(B, S)`; delta `(B,)` or `(B, S)`."""
    delta = jnp.broadcast_to(delta[:, None] if delta.ndim == 1 else delta, sigma.shape)
    tau = sigma * delta
    trans = jnp.exp(-(jnp.cumsum(tau, axis=-1) - tau))  # exclusive: light reaching sample i
    return trans * (1.0 - jnp.exp(-tau))


def distortion_loss(w: jax.Array, t: jax.Array, delta: jax.Array) -> jax.Array:
    """Mip-NeRF 360 distortion regulariser per ray `(B,)`, in O(S) via prefix sums.

    `sum_ij w_i w_j |t_i - t_j| + 1/3 sum_i w_i^2 delta_i`: small when a ray's weight sits in
    one compact interval, i.e. it pulls soft, smeared densities into a sharp surface (needed
    for smooth, weakly textured objects, whose geometry multi-view photo-consistency leaves
    ambiguous).
    """
    delta = jnp.broadcast_to(delta[:, None] if delta.ndim == 1 else delta, w.shape)
    w_before = jnp.cumsum(w, axis=-1) - w
    wt_before = jnp.cumsum(w * t, axis=-1) - w * t
    cross = 2.0 * jnp.sum(w * (t * w_before - wt_before), axis=-1)
    return cross + jnp.sum(w * w * delta, axis=-1) / 3.0


def composite(
    sigma: jax.Array, rgb: jax.Array, t: jax.Array, delta: jax.Array, background: jax.Array
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Emission-absorption quadrature (Max 1995; NeRF eq. 3) over samples in ray order.

    Args:
      sigma: `(B, S)` density at the samples.
      rgb: `(B, S, 3)` colour at the samples.
      t: `(B, S)` sample distances.
      delta: `(B,)` or `(B, S)` ray length each sample stands for.
      background: `(3,)` colour behind the field.

    Returns:
      colour `(B, 3)` composited over the background, opacity `(B,)`, expected distance
      `(B,)` (weights-sum of t, 0 where transparent).
    """
    w = volume_weights(sigma, delta)
    alpha = jnp.sum(w, axis=-1)
    colour = jnp.sum(w[..., None] * rgb, axis=-2) + (1.0 - alpha)[:, None] * background
    return colour, alpha, jnp.sum(w * t, axis=-1)


def render_rays(
    params: dict, bits: jax.Array, origins: jax.Array, dirs: jax.Array, cfg: NerfConfig,
    jitter: jax.Array | None = None,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Render a batch of rays.

    Args:
      params: network parameters.
      bits: `(R, R, R)` occupancy.
      origins, dirs: `(B, 3)` world rays with unit directions.
      cfg: field config.
      jitter: optional `(B,)` uniform offsets for stratified training samples.

    Returns:
      rgb `(B, 3)` over `cfg.background`, alpha `(B,)`, expected distance `(B,)`.
    """
    return _march(params, bits, origins, dirs, cfg, jitter)[:3]


def _march(params, bits, origins, dirs, cfg: NerfConfig, jitter):
    t, delta, valid = sample_along_rays(bits, origins, dirs, cfg, jitter)
    B, S = t.shape
    pts = origins[:, None, :] + t[..., None] * dirs[:, None, :]
    u, inside = to_unit(cfg, pts)
    d = jnp.broadcast_to(dirs[:, None, :], pts.shape).reshape(-1, 3)
    sigma, rgb = NerfNet(cfg).apply(params, u.reshape(-1, 3), d)
    sigma = jnp.where(inside & valid[:, None], sigma.reshape(B, S), 0.0)
    bg = jnp.asarray(cfg.background, jnp.float32)
    colour, alpha, dist = composite(sigma, rgb.reshape(B, S, 3), t, delta, bg)
    return colour, alpha, dist, sigma, t, delta


def _ray_chunks(origins: jax.Array, dirs: jax.Array, chunk: int) -> tuple[jax.Array, jax.Array]:
    """`(B, 3)` rays -> `(ceil(B / chunk), chunk, 3)`, padded with harmless unit directions."""
    pad = (-origins.shape[0]) % chunk
    o = jnp.pad(origins, ((0, pad), (0, 0))).reshape(-1, chunk, 3)
    d = jnp.pad(dirs, ((0, pad), (0, 0)), constant_values=1.0 / np.sqrt(3.0)).reshape(-1, chunk, 3)
    return o, d


@partial(jax.jit, static_argnames=("chunk",))
def _render_flat(field: Field, origins: jax.Array, dirs: jax.Array, chunk: int):
    n = origins.shape[0]
    o, d = _ray_chunks(origins, dirs, chunk)

    def one(args):
        return render_rays(field.params, field.occ_bits, args[0], args[1], field.cfg)

    rgb, alpha, t = jax.lax.map(one, (o, d))
    return rgb.reshape(-1, 3)[:n], alpha.reshape(-1)[:n], t.reshape(-1)[:n]


@partial(jax.jit, static_argnames=("chunk",))
def _valid_flat(field: Field, origins: jax.Array, dirs: jax.Array, chunk: int) -> jax.Array:
    """`(B,)` bool: the ray meets an occupied cell (the only rays the network can colour)."""
    n = origins.shape[0]
    o, d = _ray_chunks(origins, dirs, chunk)

    def one(args):
        return sample_along_rays(field.occ_bits, args[0], args[1], field.cfg, None)[2]

    return jax.lax.map(one, (o, d)).reshape(-1)[:n]


def _render_occupied(field: Field, origins: jax.Array, dirs: jax.Array, chunk: int):
    """`_render_flat` of only the rays that meet occupied cells; the rest are exactly background.

    Such a ray has zero density everywhere (`_march` masks it), so it composites to the background
    with alpha 0 and distance 0: skipping it changes nothing. The occupied rays are gathered,
    padded to a power-of-two number of chunks (few distinct shapes, few compilations), rendered
    and scattered back. On a 64x64 view of a mug most rays miss the object's cells.
    """
    n = origins.shape[0]
    idx = np.flatnonzero(np.asarray(_valid_flat(field, origins, dirs, chunk)))
    bg = jnp.asarray(field.cfg.background, jnp.float32)
    rgb = jnp.broadcast_to(bg, (n, 3))
    alpha = jnp.zeros((n,), jnp.float32)
    dist = jnp.zeros((n,), jnp.float32)
    if len(idx) == 0:
        return rgb, alpha, dist
    n_chunks = 1 << int(np.ceil(np.log2(max(1, -(-len(idx) // chunk)))))
    take = jnp.asarray(np.pad(idx, (0, n_chunks * chunk - len(idx)), mode="edge"))
    c_rgb, c_alpha, c_dist = _render_flat(field, origins[take], dirs[take], chunk)
    k = len(idx)
    sel = take[:k]
    return rgb.at[sel].set(c_rgb[:k]), alpha.at[sel].set(c_alpha[:k]), dist.at[sel].set(c_dist[:k])


def render(field: Field, cameras: Cameras, *, chunk: int = 2**15,
           skip_empty: bool = True) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Render every pixel of every camera (rays processed `chunk` at a time).

    Args:
      field: a fitted field.
      cameras: `N` cameras (OpenCV convention, rays from `geometry.pixel_rays`).
      chunk: rays per network call; bounds memory, does not change the result.
      skip_empty: evaluate the network only on rays that meet an occupied cell (exact: the others
        are background); False renders every ray in one jitted call.

    Returns:
      rgb `(N, H, W, 3)` float32 in [0, 1] composited over `field.cfg.background`, depth
      `(N, H, W)` metres along the camera +z (0 where alpha < 0.5), alpha `(N, H, W)`.
    """
    intr = cameras.intrinsics
    poses = jnp.asarray(cameras.poses, jnp.float32).reshape(-1, 7)
    origins, dirs = pixel_rays(intr, poses)  # (N, H, W, 3)
    N, H, W = dirs.shape[:3]
    n = N * H * W
    chunk = int(max(1, min(chunk, n)))
    flat = _render_occupied if skip_empty else _render_flat
    rgb, alpha, t = flat(field, origins.reshape(-1, 3), dirs.reshape(-1, 3), chunk)
    z_axis = jaxlie.SE3(poses).rotation().as_matrix()[:, :, 2]  # (N, 3) camera +z in world
    dz = jnp.einsum("nhwi,ni->nhw", dirs, z_axis)
    alpha = alpha.reshape(N, H, W)
    t = t.reshape(N, H, W) / jnp.maximum(alpha, 1e-6)
    depth = jnp.where(alpha >= 0.5, t * dz, 0.0)
    return rgb.reshape(N, H, W, 3), depth, alpha


def to_uint8(rgb) -> np.ndarray:
    """Float RGB in [0, 1] `(..., 3)` -> uint8 `(..., 3)` (rounded, clipped)."""
    return np.clip(np.rint(np.asarray(rgb, np.float32) * 255.0), 0, 255).astype(np.uint8)
