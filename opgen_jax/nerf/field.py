"""The radiance field: hash encoding + density MLP + colour MLP, and its occupancy grid."""

from __future__ import annotations

from functools import partial

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from opgen_jax.nerf.config import NerfConfig
from opgen_jax.nerf.encoding import hash_encode, init_table, level_resolutions

__all__ = [
    "Field",
    "NerfNet",
    "init_field",
    "density",
    "radiance",
    "to_unit",
    "occupancy_threshold",
]


def _dtype(cfg: NerfConfig):
    return jnp.bfloat16 if cfg.compute_dtype == "bfloat16" else jnp.float32


@jax.custom_jvp
def _trunc_exp(x):
    # exp with a clipped gradient (as in torch-ngp): keeps early density spikes from blowing up Adam.
    return jnp.exp(x)


@_trunc_exp.defjvp
def _trunc_exp_jvp(primals, tangents):
    (x,), (t,) = primals, tangents
    return jnp.exp(x), t * jnp.exp(jnp.clip(x, -15.0, 15.0))


def _sh4(d: jax.Array) -> jax.Array:
    """Real spherical harmonics up to degree 3 (16 coefficients) of unit directions `(P, 3)`."""
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    xx, yy, zz = x * x, y * y, z * z
    return jnp.stack([
        0.28209479177387814 * jnp.ones_like(x),
        -0.48860251190291987 * y, 0.48860251190291987 * z, -0.48860251190291987 * x,
        1.0925484305920792 * x * y, -1.0925484305920792 * y * z,
        0.94617469575755997 * zz - 0.31539156525251999,
        -1.0925484305920792 * x * z, 0.54627421529603959 * (xx - yy),
        0.59004358992664352 * y * (-3.0 * xx + yy), 2.8906114426405538 * x * y * z,
        0.45704579946446572 * y * (1.0 - 5.0 * zz), 0.3731763325901154 * z * (5.0 * zz - 3.0),
        0.45704579946446572 * x * (1.0 - 5.0 * zz), 1.4453057213202769 * z * (xx - yy),
        0.59004358992664352 * x * (-xx + 3.0 * yy),
    ], axis=-1)


class NerfNet(nn.Module):
    """Hash grid -> density MLP (sigma + geometric features) -> colour MLP."""

    cfg: NerfConfig

    def setup(self):
        c = self.cfg
        dt = _dtype(c)
        self.table = self.param(
            "hash_table", lambda k: init_table(k, c.n_levels, 2**c.log2_table_size, c.n_features))
        self.d0 = nn.Dense(c.hidden_dim, dtype=dt)
        self.d1 = nn.Dense(1 + c.n_geo_features, dtype=dt)
        self.c0 = nn.Dense(c.hidden_dim, dtype=dt)
        self.c1 = nn.Dense(c.hidden_dim, dtype=dt)
        self.c2 = nn.Dense(3, dtype=dt)

    def density_and_geo(self, x_unit: jax.Array) -> tuple[jax.Array, jax.Array]:
        """Density per world metre `(P,)` and geometric features `(P, G)` at unit-cube points."""
        table = self.table.astype(_dtype(self.cfg))
        c = self.cfg
        res = level_resolutions(c.n_levels, c.base_resolution, c.finest_resolution)
        h = hash_encode(table, x_unit, res)
        h = self.d1(nn.relu(self.d0(h)))
        # Densities are learned in box-normalised units; divide by the box edge for world units.
        sigma = _trunc_exp(h[:, 0].astype(jnp.float32)) / (2.0 * self.cfg.half_size)
        return sigma, h[:, 1:]

    def colour(self, geo: jax.Array, dirs: jax.Array | None) -> jax.Array:
        """RGB `(P, 3)` in [0, 1] from geometric features and (optional) unit view directions."""
        h = geo
        if self.cfg.view_dependent:
            h = jnp.concatenate([h, _sh4(dirs).astype(h.dtype)], axis=-1)
        h = nn.relu(self.c1(nn.relu(self.c0(h))))
        return nn.sigmoid(self.c2(h).astype(jnp.float32))

    def __call__(self, x_unit: jax.Array, dirs: jax.Array | None = None):
        sigma, geo = self.density_and_geo(x_unit)
        return sigma, self.colour(geo, dirs)


@struct.dataclass
class Field:
    """A fitted radiance field.

    Attributes:
      params: flax parameters of `NerfNet(cfg)`.
      occ_density: `(R, R, R)` float32 EMA of the density per occupancy cell (world units).
      occ_bits: `(R, R, R)` bool occupancy bitfield used for empty-space skipping (dilated).
      cfg: the static config that built it.
    """

    params: dict
    occ_density: jax.Array
    occ_bits: jax.Array
    cfg: NerfConfig = struct.field(pytree_node=False)

    @property
    def net(self) -> NerfNet:
        return NerfNet(self.cfg)


def init_field(cfg: NerfConfig, key: jax.Array) -> Field:
    """A fresh field: random hash table and MLPs, every occupancy cell occupied."""
    net = NerfNet(cfg)
    dirs = jnp.zeros((1, 3), jnp.float32).at[:, 2].set(1.0)
    params = net.init(key, jnp.zeros((1, 3), jnp.float32), dirs)
    R = cfg.occ_resolution
    return Field(
        params=params,
        occ_density=jnp.zeros((R, R, R), jnp.float32),
        occ_bits=jnp.ones((R, R, R), bool),
        cfg=cfg,
    )


def to_unit(cfg: NerfConfig, points: jax.Array) -> tuple[jax.Array, jax.Array]:
    """World points `(..., 3)` -> unit-cube coordinates `(..., 3)` and an inside-the-box mask `(...)`."""
    c = jnp.asarray(cfg.center, jnp.float32)
    u = (points - c) / (2.0 * cfg.half_size) + 0.5
    inside = jnp.all((u >= 0.0) & (u <= 1.0), axis=-1)
    return u, inside


def occupancy_threshold(cfg: NerfConfig) -> float:
    """Density (world units) whose opacity over one occupancy cell edge is `occ_alpha_threshold`."""
    cell = 2.0 * cfg.half_size / cfg.occ_resolution
    return float(-np.log1p(-cfg.occ_alpha_threshold) / cell)


@partial(jax.jit, static_argnames=("chunk",))
def _density_chunked(field: Field, points: jax.Array, chunk: int) -> jax.Array:
    n = points.shape[0]
    pad = (-n) % chunk
    pts = jnp.pad(points, ((0, pad), (0, 0))).reshape(-1, chunk, 3)

    def one(p):
        u, inside = to_unit(field.cfg, p)
        s, _ = field.net.apply(field.params, u, method=NerfNet.density_and_geo)
        return jnp.where(inside, s, 0.0)

    return jax.lax.map(one, pts).reshape(-1)[:n]


def density(field: Field, points, *, chunk: int = 2**16) -> jax.Array:
    """Volume density (1/metre) at world points; 0 outside the scene box.

    Args:
      field: a fitted field.
      points: `(P, 3)` world points.
      chunk: points per network call (memory bound).

    Returns:
      `(P,)` float32 densities.
    """
    points = jnp.asarray(points, jnp.float32).reshape(-1, 3)
    chunk = int(min(chunk, max(points.shape[0], 1)))
    return _density_chunked(field, points, chunk)


@partial(jax.jit, static_argnames=("chunk",))
def _radiance_chunked(field: Field, points: jax.Array, dirs: jax.Array, chunk: int) -> jax.Array:
    n = points.shape[0]
    pad = (-n) % chunk
    pts = jnp.pad(points, ((0, pad), (0, 0))).reshape(-1, chunk, 3)
    ds = jnp.pad(dirs, ((0, pad), (0, 0))).reshape(-1, chunk, 3)

    def one(args):
        p, d = args
        u, _ = to_unit(field.cfg, p)
        return field.net.apply(field.params, u, d)[1]

    return jax.lax.map(one, (pts, ds)).reshape(-1, 3)[:n]


def radiance(field: Field, points, dirs=None, *, chunk: int = 2**16) -> jax.Array:
    """Emitted colour in [0, 1] at world points.

    Args:
      field: a fitted field.
      points: `(P, 3)` world points.
      dirs: optional `(P, 3)` unit view directions (ignored unless `cfg.view_dependent`);
        defaults to looking down (-z).
      chunk: points per network call.

    Returns:
      `(P, 3)` float32 RGB.
    """
    points = jnp.asarray(points, jnp.float32).reshape(-1, 3)
    if dirs is None:
        dirs = jnp.broadcast_to(jnp.array([0.0, 0.0, -1.0], jnp.float32), points.shape)
    dirs = jnp.asarray(dirs, jnp.float32).reshape(-1, 3)
    chunk = int(min(chunk, max(points.shape[0], 1)))
    return _radiance_chunked(field, points, dirs, chunk)
