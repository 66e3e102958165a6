"""Batched collision-free path optimiser (plays CuRobo's role in the paper, §III-D).

A path is `k` waypoints from the start to the bottleneck, both fixed. The optimiser moves the
interior waypoint positions and, optionally, small rotation residuals: the EEF orientation at
waypoint `i` is the geodesic (SLERP) between the start and goal orientations at `t = i / (k - 1)`,
optionally re-focused on the object (variants whose final orientations are re-focused plan with
those orientations, so the spheres it clears are where they will be), times `exp(omega_i)`.
Positions carry the collision avoidance; the residuals (which no ATG variant uses, see
`atg.variants`) would let the planner turn the wrist where that helps. `refine_batch` re-plans a
path with given orientations (the arm's, for `mp_only` and `mp_vrf`).

Cost = smoothness (velocity and acceleration integrals) + squared hinge of the SDF at the EEF
spheres below `margin + buffer` + squared hinge of the spheres below the table + a small rotation
regulariser, minimised with Adam (optax) for a fixed number of steps (`lax.scan`). Per start,
several seeds run in parallel (straight line, a bow away from the object, random bows); the best
collision-free seed wins.
"""

from __future__ import annotations

import functools

import flax.struct
import jax
import jax.numpy as jnp
import jaxlie
import optax

from opgen_jax.atg.config import ATGConfig
from opgen_jax.atg.vrf import refocus
from opgen_jax.collision import EEFSpheres, SDFGrid, sdf_lookup

__all__ = [
    "PlanContext",
    "PlanResult",
    "initial_paths",
    "planner_rotations",
    "path_cost",
    "plan_one",
    "plan_batch",
    "linear_paths",
    "refine_batch",
]


@flax.struct.dataclass
class PlanContext:
    """What every plan shares.

    Attributes:
      spheres: EEF collision spheres.
      T_eef_cam: `(7,)` wxyz_xyz camera calibration.
      target: `(3,)` object centre (the re-focus target).
      refocus_rotations: plan with re-focused orientations (static).
      optimise_rotation: let the optimiser use rotation residuals (static).
    """

    spheres: EEFSpheres
    T_eef_cam: jax.Array
    target: jax.Array
    refocus_rotations: bool = flax.struct.field(pytree_node=False, default=False)
    optimise_rotation: bool = flax.struct.field(pytree_node=False, default=True)


@flax.struct.dataclass
class PlanResult:
    """One start's best path.

    Attributes:
      positions: `(k, 3)` waypoints, `[0]` the start, `[-1]` the goal.
      omega: `(k, 3)` rotation residuals (zero at the endpoints).
      feasible: `()` bool, the path clears the grid SDF by the margin at every waypoint.
      min_clearance: `()` smallest sphere clearance (grid SDF, goal zone excluded), m.
      cost: `()` smoothness cost of the chosen seed.
    """

    positions: jax.Array
    omega: jax.Array
    feasible: jax.Array
    min_clearance: jax.Array
    cost: jax.Array


def _unit(v):
    return v / (jnp.linalg.norm(v, axis=-1, keepdims=True) + 1e-9)


def initial_paths(key: jax.Array, start_p: jax.Array, goal_p: jax.Array, target: jax.Array, cfg: ATGConfig):
    """Seed paths: the straight line, a bow away from the object, then random lateral bows.

    Bows are `sin(pi t^a)` profiles (peak at a random `t` in [0.3, 0.7]) perpendicular to the line.

    Returns:
      `(num_seeds, k, 3)` paths including the fixed endpoints.
    """
    k, n = cfg.num_waypoints, cfg.num_seeds
    t = jnp.linspace(0.0, 1.0, k)
    line = start_p + t[:, None] * (goal_p - start_p)
    axis = _unit(goal_p - start_p)
    k_dir, k_amp, k_peak = jax.random.split(key, 3)

    def perp(v):
        return v - jnp.sum(v * axis, -1, keepdims=True) * axis

    mid = 0.5 * (start_p + goal_p)
    away = perp(mid - target)
    # If the line runs through the object centre, "away" is undefined: go up instead.
    away = jnp.where(jnp.linalg.norm(away) > 1e-3, away, perp(jnp.array([0.0, 0.0, 1.0])))
    dirs = _unit(perp(jax.random.normal(k_dir, (n, 3))))
    dirs = dirs.at[1 % n].set(_unit(away))
    amp = jax.random.uniform(k_amp, (n,), minval=0.4, maxval=1.0) * cfg.bow_max
    amp = amp.at[0].set(0.0)
    peak = jax.random.uniform(k_peak, (n,), minval=0.3, maxval=0.7)
    expo = jnp.log(0.5) / jnp.log(peak)
    profile = jnp.sin(jnp.pi * t[None, :] ** expo[:, None])
    return line[None] + amp[:, None, None] * profile[..., None] * dirs[:, None, :]


def planner_rotations(
    positions: jax.Array, omega: jax.Array, start: jax.Array, goal: jax.Array, ctx: PlanContext, t=None, guide=None
) -> jaxlie.SO3:
    """The planner's EEF orientations at waypoints (or fractional times `t`), `(k,)` SO3.

    Args:
      positions: `(k, 3)` positions at the times `t`.
      omega: `(k, 3)` residuals at the times `t`.
      start, goal: `(7,)` endpoint poses.
      t: `(k,)` times in [0, 1]; default uniform over the waypoints.
      guide: `(k, 4)` wxyz orientations that replace the geodesic (the arm's, see `refine_batch`).
    """
    k = positions.shape[0]
    if t is None:
        t = jnp.linspace(0.0, 1.0, k)
    R0 = jaxlie.SE3(start).rotation()
    R1 = jaxlie.SE3(goal).rotation()
    delta = (R0.inverse() @ R1).log()
    R = jaxlie.SO3(jnp.broadcast_to(R0.wxyz, (k, 4))) @ jaxlie.SO3.exp(t[:, None] * delta)
    if guide is not None:
        R = jaxlie.SO3(guide)
    if ctx.refocus_rotations:
        T = jaxlie.SE3.from_rotation_and_translation(R, positions)
        R = refocus(T, ctx.target, jaxlie.SE3(ctx.T_eef_cam)).rotation()
    return R @ jaxlie.SO3.exp(omega)


def _clearances(positions, rotations: jaxlie.SO3, sdf: SDFGrid, ctx: PlanContext):
    """`(k, S)` SDF clearances and `(k, S)` heights above the table of the EEF spheres."""
    T = jaxlie.SE3.from_rotation_and_translation(rotations, positions)
    centres = jaxlie.SE3(T.wxyz_xyz[:, None, :]) @ ctx.spheres.centres
    clear = sdf_lookup(sdf, centres) - ctx.spheres.radii
    height = centres[..., 2] - ctx.spheres.radii
    return clear, height


def path_cost(interior, start, goal, sdf: SDFGrid, ctx: PlanContext, cfg: ATGConfig, guide=None):
    """Scalar cost of one path and its smoothness part.

    Args:
      interior: `((k - 2, 3) positions, (k - 2, 3) residuals)`.
      start, goal: `(7,)` fixed endpoint poses.
    """
    pos_in, om_in = interior
    x = jnp.concatenate([start[None, 4:], pos_in, goal[None, 4:]], axis=0)
    z = jnp.zeros((1, 3), x.dtype)
    om = jnp.concatenate([z, om_in, z], axis=0)
    if not ctx.optimise_rotation:
        om = jnp.zeros_like(om)
    k = x.shape[0]
    vel = x[1:] - x[:-1]
    acc = x[2:] - 2.0 * x[1:-1] + x[:-2]
    # Discretised integrals of |x'|^2 and |x''|^2 over t in [0, 1], so weights do not depend on k.
    smooth = cfg.w_vel * (k - 1) * jnp.sum(vel**2) + cfg.w_acc * (k - 1) ** 3 * jnp.sum(acc**2)
    R = planner_rotations(x, om, start, goal, ctx, guide=guide)
    # The orientation model (SLERP + re-focus) is a target, not a variable: no gradients through it
    # beyond the residuals, which keeps the optimisation well conditioned.
    R = jaxlie.SO3(jax.lax.stop_gradient(R.wxyz)) if not ctx.optimise_rotation else R
    clear, height = _clearances(x, R, sdf, ctx)
    active = (jnp.linalg.norm(x - goal[4:], axis=-1) > cfg.goal_exempt_radius)[:, None]
    col = jnp.sum(active * jax.nn.relu(cfg.collision_margin + cfg.plan_buffer - clear) ** 2)
    tab = jnp.sum(active * jax.nn.relu(cfg.table_height + cfg.table_margin + 0.5 * cfg.plan_buffer - height) ** 2)
    rot = jnp.sum(om**2) + (k - 1) * jnp.sum((om[1:] - om[:-1]) ** 2)
    total = smooth + cfg.w_collision * col + cfg.w_table * tab + cfg.w_rot * rot
    return total, smooth


def _optimise(init, start, goal, sdf, ctx, cfg: ATGConfig, guide=None):
    """Adam on one seed path; returns the optimised interior `(positions, residuals)`."""
    sched = optax.cosine_decay_schedule(cfg.learning_rate, cfg.num_iters, alpha=0.1)
    opt = optax.adam(sched)
    params = (init[1:-1], jnp.zeros_like(init[1:-1]))
    grad_fn = jax.grad(lambda p: path_cost(p, start, goal, sdf, ctx, cfg, guide)[0])

    def step(carry, _):
        p, s = carry
        g = grad_fn(p)
        upd, s = opt.update(g, s, p)
        return (optax.apply_updates(p, upd), s), None

    (params, _), _ = jax.lax.scan(step, (params, opt.init(params)), None, length=cfg.num_iters)
    return params


def _assess(interior, start, goal, sdf, ctx, cfg: ATGConfig, guide=None):
    """Full path, residuals, min clearance (goal zone excluded), table ok, smoothness."""
    pos_in, om_in = interior
    x = jnp.concatenate([start[None, 4:], pos_in, goal[None, 4:]], axis=0)
    z = jnp.zeros((1, 3), x.dtype)
    om = jnp.concatenate([z, om_in, z], axis=0)
    if not ctx.optimise_rotation:
        om = jnp.zeros_like(om)
    clear, height = _clearances(x, planner_rotations(x, om, start, goal, ctx, guide=guide), sdf, ctx)
    active = (jnp.linalg.norm(x - goal[4:], axis=-1) > cfg.goal_exempt_radius)[:, None]
    min_clear = jnp.min(jnp.where(active, clear, jnp.inf))
    table_ok = jnp.all(jnp.where(active, height >= cfg.table_height + cfg.table_margin, True))
    _, smooth = path_cost(interior, start, goal, sdf, ctx, cfg, guide)
    return x, om, min_clear, table_ok, smooth


def plan_one(start, goal, sdf: SDFGrid, key: jax.Array, cfg: ATGConfig, ctx: PlanContext) -> PlanResult:
    """Plans one start: optimises `cfg.num_seeds` seeds and keeps the best collision-free one.

    Args:
      start: `(7,)` wxyz_xyz start pose.
      goal: `(7,)` wxyz_xyz bottleneck pose.
      sdf: the object's SDF grid.
      key: PRNG key of the seeds.
      cfg: the config (static).
      ctx: spheres, calibration and target.

    Returns:
      The chosen path; if no seed is collision-free, the one of largest clearance, not feasible.
    """
    inits = initial_paths(key, start[4:], goal[4:], ctx.target, cfg)
    params = jax.vmap(lambda p: _optimise(p, start, goal, sdf, ctx, cfg))(inits)
    x, om, min_clear, table_ok, smooth = jax.vmap(lambda p: _assess(p, start, goal, sdf, ctx, cfg))(params)
    ok = (min_clear >= cfg.collision_margin) & table_ok
    # Feasible seeds by smoothness; if none, the least-colliding one (it will be re-seeded).
    score = jnp.where(ok, smooth, 1e6 - jnp.minimum(min_clear, 1.0))
    best = jnp.argmin(score)
    return PlanResult(
        positions=x[best], omega=om[best], feasible=ok[best], min_clearance=min_clear[best], cost=smooth[best]
    )


@functools.partial(jax.jit, static_argnames=("cfg",))
def plan_batch(starts, goal, sdf: SDFGrid, keys, ctx: PlanContext, cfg: ATGConfig) -> PlanResult:
    """`jit(vmap(plan_one))` over starts `(n, 7)`, goals (`(7,)` shared or `(n, 7)`, one each) and
    keys `(n, 2)`; results batched `(n, ...)`."""
    goals = jnp.broadcast_to(goal, starts.shape)
    return jax.vmap(lambda s, g, k: plan_one(s, g, sdf, k, cfg, ctx))(starts, goals, keys)


@functools.partial(jax.jit, static_argnames=("cfg",))
def refine_batch(paths, starts, goal, sdf: SDFGrid, guide, ctx: PlanContext, cfg: ATGConfig) -> PlanResult:
    """Re-optimises planned paths `(n, k, 3)` with given orientations `(n, k, 4)` at the waypoints.

    The "arm" orientation rule (`mp_only`, `mp_vrf`) only knows its orientations once a path
    exists (the arm follows the path): the first plan uses the geodesic as a stand-in, this second
    pass, warm-started from it, clears the mesh with the arm's orientations (re-focused where
    `ctx.refocus_rotations`).

    Returns:
      Batched `PlanResult`s.
    """

    def one(x0, start, goal, g):
        params = _optimise(x0, start, goal, sdf, ctx, cfg, g)
        x, om, min_clear, table_ok, smooth = _assess(params, start, goal, sdf, ctx, cfg, g)
        ok = (min_clear >= cfg.collision_margin) & table_ok
        return PlanResult(positions=x, omega=om, feasible=ok, min_clearance=min_clear, cost=smooth)

    return jax.vmap(one)(paths, starts, jnp.broadcast_to(goal, starts.shape), guide)


@functools.partial(jax.jit, static_argnames=("cfg",))
def linear_paths(starts, goal, cfg: ATGConfig) -> PlanResult:
    """Straight lines with no collision avoidance (the `linear` variant), batched `(n, ...)`; the
    goal `(7,)` shared or `(n, 7)`, one each."""
    t = jnp.linspace(0.0, 1.0, cfg.num_waypoints)
    goals = jnp.broadcast_to(goal, starts.shape)
    x = starts[:, None, 4:] + t[None, :, None] * (goals[:, None, 4:] - starts[:, None, 4:])
    n = starts.shape[0]
    return PlanResult(
        positions=x,
        omega=jnp.zeros_like(x),
        feasible=jnp.ones((n,), bool),
        min_clearance=jnp.full((n,), jnp.nan),
        cost=jnp.zeros((n,)),
    )
