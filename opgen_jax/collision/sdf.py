"""Signed distance fields: warp-baked grids, exact warp queries, a differentiable JAX lookup."""

from __future__ import annotations

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
import trimesh

from opgen_jax.collision._warp_sdf import WarpMesh
from opgen_jax.errors import ConfigError

__all__ = ["SDFGrid", "bake_sdf", "sdf_lookup", "query_sdf", "sphere_clearance", "IMPLS"]

IMPLS = ("warp", "jax")


@flax.struct.dataclass
class SDFGrid:
    """Signed distance (m, negative inside) sampled at the nodes of a regular grid.

    Node `(i, j, k)` sits at `origin + (i, j, k) * voxel_size` (world frame).

    Attributes:
      values: `(nx, ny, nz)` float32 signed distances.
      origin: `(3,)` position of node (0, 0, 0).
      voxel_size: `()` node spacing, m (a leaf, so grids of other spacings reuse compiled code).
    """

    values: jax.Array
    origin: jax.Array
    voxel_size: jax.Array

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.values.shape)

    def upper(self) -> jax.Array:
        """`(3,)` position of the last node."""
        return self.origin + (jnp.asarray(self.values.shape) - 1) * self.voxel_size


def bake_sdf(
    mesh: trimesh.Trimesh | WarpMesh,
    *,
    voxel_size: float = 0.005,
    padding: float = 0.05,
    device: str | None = None,
    sign: str = "winding",
) -> SDFGrid:
    """Bakes the exact signed distance of a mesh on a grid covering its bounds plus `padding`.

    Args:
      mesh: the object; a `trimesh.Trimesh` or an existing `WarpMesh` handle.
      voxel_size: node spacing, m.
      padding: margin around the mesh bounds, m (on every side).
      device: warp device (default "cuda:0" if available else "cpu"); ignored for a `WarpMesh`.
      sign: "winding" (robust to holes) or "normal"; ignored for a `WarpMesh`.

    Returns:
      The grid, as JAX arrays on JAX's default device.
    """
    if voxel_size <= 0 or padding < 0:
        raise ConfigError(
            f"collision: voxel_size must be > 0 and padding >= 0, got {voxel_size} and {padding}"
        )
    handle = mesh if isinstance(mesh, WarpMesh) else WarpMesh(mesh, device=device, sign=sign)
    lo = handle.bounds[0] - padding
    hi = handle.bounds[1] + padding
    shape = tuple(int(n) for n in np.ceil((hi - lo) / voxel_size).astype(int) + 1)
    values = handle.bake(lo, shape, voxel_size)
    return SDFGrid(
        values=jnp.asarray(values, jnp.float32),
        origin=jnp.asarray(lo, jnp.float32),
        voxel_size=jnp.asarray(voxel_size, jnp.float32),
    )


def _safe_norm(x: jax.Array) -> jax.Array:
    # The plain norm has a NaN gradient at 0, which is every point inside the grid.
    sq = jnp.sum(x * x, axis=-1)
    pos = sq > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)


def sdf_lookup(grid: SDFGrid, points: jax.Array) -> jax.Array:
    """Trilinear SDF lookup, jit-able and differentiable in `points`.

    Outside the grid the value at the nearest grid point plus the distance to it is returned: an
    upper bound of the true distance (triangle inequality) that grows with distance, so far away is
    positive and the gradient points away from the grid.

    Args:
      grid: the baked grid.
      points: `(*, 3)` world positions.

    Returns:
      `(*,)` signed distances.
    """
    points = jnp.asarray(points, jnp.float32)
    n = jnp.asarray(grid.values.shape)
    idx = (points - grid.origin) / grid.voxel_size
    c = jnp.clip(idx, 0.0, (n - 1).astype(jnp.float32))
    outside = _safe_norm((idx - c) * grid.voxel_size)
    i0 = jnp.clip(jnp.floor(c).astype(jnp.int32), 0, n - 2)
    f = c - i0
    flat = grid.values.reshape(-1)
    stride = jnp.array([n[1] * n[2], n[2], 1], jnp.int32)
    base = jnp.sum(i0 * stride, axis=-1)
    val = jnp.zeros(points.shape[:-1], jnp.float32)
    for dx in (0, 1):
        wx = f[..., 0] if dx else 1.0 - f[..., 0]
        for dy in (0, 1):
            wy = f[..., 1] if dy else 1.0 - f[..., 1]
            for dz in (0, 1):
                wz = f[..., 2] if dz else 1.0 - f[..., 2]
                corner = flat[base + dx * stride[0] + dy * stride[1] + dz]
                val = val + wx * wy * wz * corner
    return val + outside


def query_sdf(
    points,
    source: SDFGrid | WarpMesh | trimesh.Trimesh,
    impl: str | None = None,
    *,
    device: str | None = None,
):
    """Signed distance of `(*, 3)` points, by the exact warp query or the JAX grid lookup.

    Args:
      points: `(*, 3)` world positions (numpy or JAX).
      source: a `WarpMesh` / `trimesh.Trimesh` (exact, `impl="warp"`) or an `SDFGrid`
        (`impl="jax"`, trilinear).
      impl: "warp" or "jax"; default follows the type of `source`.
      device: warp device when `source` is a trimesh.

    Returns:
      `(*,)` distances: numpy float32 for "warp", a JAX array for "jax".
    """
    if impl is None:
        impl = "jax" if isinstance(source, SDFGrid) else "warp"
    if impl not in IMPLS:
        raise ConfigError(f"collision: impl {impl!r} is unknown; use one of {IMPLS}")
    if impl == "jax":
        if not isinstance(source, SDFGrid):
            raise ConfigError("collision: impl='jax' needs an SDFGrid; bake one with bake_sdf(mesh)")
        return sdf_lookup(source, points)
    if isinstance(source, SDFGrid):
        raise ConfigError("collision: impl='warp' needs a WarpMesh or trimesh.Trimesh, not an SDFGrid")
    handle = source if isinstance(source, WarpMesh) else WarpMesh(source, device=device)
    return handle.query(np.asarray(points))


def sphere_clearance(
    centres,
    radii,
    source: SDFGrid | WarpMesh | trimesh.Trimesh,
    impl: str | None = None,
    *,
    device: str | None = None,
):
    """Clearance of spheres from the surface: signed distance of the centre minus the radius.

    Args:
      centres: `(*, S, 3)` sphere centres, world.
      radii: `(S,)` radii (broadcast against `centres[..., 0]`).
      source, impl, device: as in `query_sdf`.

    Returns:
      `(*, S)` clearances, m (negative = penetrating).
    """
    d = query_sdf(centres, source, impl, device=device)
    if isinstance(d, np.ndarray):
        return d - np.asarray(radii, np.float32)
    return d - jnp.asarray(radii, jnp.float32)
