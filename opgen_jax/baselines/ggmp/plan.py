"""GGMP's plan -> actions: the ATG plan resampled into relative moves, then the close command."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import jaxlie

from opgen_jax.atg.curves import eval_curve, make_curve
from opgen_jax.geometry import relative, se3_to_pose6

__all__ = ["plan_actions", "where_rows"]


def _path_actions(curve, ctx, cfg, spec, step_m: float, step_rad: float, max_moves: int, horizon: int):
    """Resamples one planned curve at ~`step_m` / `step_rad` per step; `(max_moves + horizon, 7)`
    actions (relative moves with g = 0, then close rows `[0, ..., 0, 1]`), the move count and poses."""
    L = curve.length
    q = curve.key_rot
    turn = jnp.sum(jnp.linalg.norm((jaxlie.SO3(q[:-1]).inverse() @ jaxlie.SO3(q[1:])).log(), axis=-1))
    n = jnp.clip(jnp.ceil(jnp.maximum(L / step_m, turn / step_rad)), 1, max_moves).astype(jnp.int32)
    j = jnp.arange(max_moves + 1)
    s = jnp.minimum(j / n, 1.0) * L
    poses = jax.vmap(lambda sj, i: eval_curve(curve, sj, i, ctx, cfg, spec))(s, j)
    a6 = se3_to_pose6(relative(jaxlie.SE3(poses[:-1]), jaxlie.SE3(poses[1:])))
    move = (j[:-1] < n)[:, None]
    acts = jnp.where(move, jnp.concatenate([a6, jnp.zeros((max_moves, 1))], -1),
                     jnp.array([0, 0, 0, 0, 0, 0, 1.0]))
    tail = jnp.broadcast_to(jnp.array([0, 0, 0, 0, 0, 0, 1.0]), (horizon, 7))
    return jnp.concatenate([acts, tail], 0), n, poses


@functools.partial(jax.jit, static_argnames=("cfg", "spec", "max_moves", "horizon"))
def plan_actions(positions, omega, starts, goal, keys, ctx, cfg, spec, step_m, step_rad, max_moves, horizon):
    """Actions of a batch of ATG plans (`plan_batch` / `linear_paths` outputs), one curve each.

    Args:
      positions, omega: `(B, ...)` the plans' waypoints and rotation parameters.
      starts: `(B, 7)` start EEF poses; goal: `(7,)` the bottleneck.
      keys: `(B,)` PRNG keys of the curves.
      ctx, cfg, spec: the planner context, `ATGConfig` and variant spec.
      step_m, step_rad: largest translation / rotation of one move.
      max_moves, horizon: static; rows of moves and of trailing close commands.

    Returns:
      actions `(B, max_moves + horizon, 7)`, move counts `(B,)`, poses `(B, max_moves + 1, 7)`.
    """
    def one(x, om, s, k):
        curve = make_curve(x, om, s, goal, k, cfg, spec, ctx)
        return _path_actions(curve, ctx, cfg, spec, step_m, step_rad, max_moves, horizon)

    return jax.vmap(one)(positions, omega, starts, keys)


def where_rows(mask, a, b):
    """Per-row `where(mask, a, b)` for batched arrays `(B, ...)`."""
    return jnp.where(mask.reshape(-1, *[1] * (a.ndim - 1)), a, b)
