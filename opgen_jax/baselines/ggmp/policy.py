"""GGMP's policy: estimate the start pose by render-and-compare, plan on the generated mesh, replay
the plan open loop (see the package docstring for the method and its episodes)."""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
import trimesh

from opgen_jax.atg.config import ATGConfig
from opgen_jax.atg.planner import PlanContext, linear_paths, plan_batch
from opgen_jax.atg.starts import sample_starts
from opgen_jax.atg.variants import variant_spec
from opgen_jax.baselines.ggmp.estimate import camera_from_params, params_from_camera, pose_scores
from opgen_jax.baselines.ggmp.plan import plan_actions, where_rows
from opgen_jax.collision import SDFConfig, bake_sdf, eef_spheres
from opgen_jax.errors import ConfigError
from opgen_jax.geometry import Cameras, Intrinsics
from opgen_jax.world.task import Workspace

__all__ = ["GGMPPolicy", "make_ggmp_policy"]

# Initial std of the local search per parameter: azimuth, elevation (rad), log radius, roll, pan,
# tilt (rad). The grid spacing of the coarse stage is ~10 deg in azimuth, so the first steps must
# reach across a cell.
_SIGMA0 = np.array([np.deg2rad(6.0), np.deg2rad(4.0), 0.05, np.deg2rad(4.0), np.deg2rad(2.0), np.deg2rad(2.0)],
                   np.float32)


# --- the policy --------------------------------------------------------------------------------

@dataclasses.dataclass
class _Episode:
    """Per-episode state (numpy)."""

    actions: np.ndarray  # (B, M + horizon, 7)
    n_moves: np.ndarray  # (B,)
    index: np.ndarray  # (B,) next action row
    steps: np.ndarray  # (B,) moves executed
    finished: np.ndarray  # (B,) closed (or stopped by the step limit)
    finished_before_last: np.ndarray  # (B,) finished before the previous call: images frozen since
    last_images: np.ndarray  # (B, H, W, 3)


class GGMPPolicy:
    """The GGMP baseline as a `PolicyFn` (see the module docstring); build with `make_ggmp_policy`.

    Attributes (after the first call of an episode, numpy):
      estimated_starts: `(B, 7)` estimated EEF start poses, wxyz_xyz.
      estimated_cameras: `(B, 7)` the matching wrist-camera poses.
      estimate_scores: `(B,)` render-and-compare score of each estimate (0 = perfect).
      plan_poses: `(B, M + 1, 7)` planned EEF poses in the estimated frame (padded with the goal).
      plan_feasible: `(B,)` the planner's path clears the generated mesh's SDF grid.
      n_moves: `(B,)` planned motion steps before the close command.
      episodes: episodes started so far.
      render_calls: `render_fn` calls so far.
    """

    def __init__(
        self,
        render_fn,
        mesh: trimesh.Trimesh,
        bottleneck,
        object_center,
        T_eef_cam,
        intrinsics: Intrinsics,
        workspace: Workspace,
        atg_cfg: ATGConfig,
        key: jax.Array,
        *,
        n_candidates: int = 512,
        refine_iters: int = 24,
        n_local: int = 16,
        n_keep: int = 4,
        n_rescale: int = 32,
        step_m: float = 0.01,
        step_rad: float = 0.05,
        max_moves: int = 256,
        max_steps: int | None = None,
        horizon: int = 4,
        radius_widen: float = 1.5,
        elevation_widen_deg: float = 10.0,
        colour_weight: float = 0.5,
        mask_threshold: float = 0.03,
        sdf_cfg: SDFConfig | None = None,
        device: str | None = None,
    ):
        if n_candidates < 16 or refine_iters < 0 or n_local < 1 or n_keep < 1:
            raise ConfigError("ggmp: need n_candidates >= 16, refine_iters >= 0, n_local >= 1, n_keep >= 1")
        if step_m <= 0 or step_rad <= 0 or max_moves < 1 or horizon < 1:
            raise ConfigError("ggmp: need step_m > 0, step_rad > 0, max_moves >= 1, horizon >= 1")
        self.render_fn = render_fn
        self.intrinsics = intrinsics
        self.T_eef_cam = np.asarray(T_eef_cam, np.float64).reshape(7)
        self.centre = np.asarray(object_center, np.float64).reshape(3)
        self.bottleneck = np.asarray(bottleneck, np.float64).reshape(7)
        self.workspace = workspace
        self.key = key
        self.n_local, self.n_keep, self.refine_iters = int(n_local), int(n_keep), int(refine_iters)
        self.n_rescale = int(n_rescale)
        self.step_m, self.step_rad = float(step_m), float(step_rad)
        self.max_moves, self.max_steps, self.horizon = int(max_moves), max_steps, int(horizon)
        self.colour_weight, self.mask_threshold = float(colour_weight), float(mask_threshold)
        H, W = intrinsics.height, intrinsics.width
        self._blur = next(k for k in (4, 2, 1) if H % k == 0 and W % k == 0)
        self.spec = variant_spec(atg_cfg.variant)
        # No random re-focus perturbation: this is a plan to execute, not augmentation data.
        self.atg_cfg = dataclasses.replace(atg_cfg, variant="", vrf_perturb_deg=0.0)
        sdf_cfg = sdf_cfg or SDFConfig()
        self.sdf = bake_sdf(mesh, voxel_size=sdf_cfg.voxel_size, padding=sdf_cfg.padding, device=device,
                            sign=sdf_cfg.sign)
        self.ctx = PlanContext(
            spheres=eef_spheres(),
            T_eef_cam=jnp.asarray(self.T_eef_cam, jnp.float32),
            target=jnp.asarray(self.centre, jnp.float32),
            refocus_rotations=self.spec.refocus,
            optimise_rotation=not self.spec.refocus,
        )
        self._grid = self._candidate_grid(n_candidates, radius_widen, elevation_widen_deg)
        self._grid_images: np.ndarray | None = None  # rendered lazily, once for all episodes
        self._ep: _Episode | None = None
        self.episodes = 0
        self.render_calls = 0
        self.estimated_starts = self.estimated_cameras = self.estimate_scores = None
        self.plan_poses = self.plan_feasible = self.n_moves = None

    # -- candidates ------------------------------------------------------------------------------
    def _candidate_grid(self, n: int, radius_widen: float, el_widen_deg: float) -> np.ndarray:
        """`(n_az * n_el * n_r, 6)` coarse parameters over the camera shell of the workspace.

        The camera-shell ranges come from EEF starts sampled on the workspace shell with the camera
        aimed at the object (`atg.sample_starts`), widened so that a generated model of the wrong
        scale can still be matched (the estimate then lands off the workspace, as it should).
        """
        eef = sample_starts(jax.random.PRNGKey(0), self.workspace, 256, object_center=self.centre,
                            perturb_deg=0.0, T_eef_cam=self.T_eef_cam)
        cams = np.asarray((jaxlie.SE3(eef) @ jaxlie.SE3(jnp.asarray(self.T_eef_cam, jnp.float32))).wxyz_xyz)
        p = params_from_camera(cams, self.centre)
        r_lo, r_hi = np.exp(p[:, 2].min()) / radius_widen, np.exp(p[:, 2].max()) * radius_widen
        el_lo = max(p[:, 1].min() - np.deg2rad(el_widen_deg), np.deg2rad(-10.0))
        el_hi = min(p[:, 1].max() + np.deg2rad(el_widen_deg), np.deg2rad(85.0))
        n_r = n_el = 4
        n_az = max(n // (n_r * n_el), 4)
        az = (np.arange(n_az) + 0.5) / n_az * 2 * np.pi - np.pi
        el = np.linspace(el_lo, el_hi, n_el)
        logr = np.linspace(np.log(r_lo), np.log(r_hi), n_r)
        A, E, R = np.meshgrid(az, el, logr, indexing="ij")
        grid = np.stack([A.ravel(), E.ravel(), R.ravel()], 1)
        return np.concatenate([grid, np.zeros((len(grid), 3))], 1).astype(np.float32)

    def _render(self, params: np.ndarray) -> np.ndarray:
        """`(N, 6)` parameters -> `(N, H, W, 3)` uint8 renders of the generated model (one call)."""
        cams = Cameras(poses=camera_from_params(jnp.asarray(params, jnp.float32), jnp.asarray(self.centre, jnp.float32)),
                       intrinsics=self.intrinsics)
        out = self.render_fn(cams)
        self.render_calls += 1
        if hasattr(out, "rgb"):
            out = out.rgb
        elif isinstance(out, tuple):
            out = out[0]
        img = np.asarray(out)
        H, W = self.intrinsics.height, self.intrinsics.width
        if img.shape != (len(params), H, W, 3) or img.dtype != np.uint8:
            raise ConfigError(f"ggmp: render_fn must return uint8 images {(len(params), H, W, 3)}, "
                              f"got {img.dtype} {img.shape}")
        return img

    def _areas(self, images: np.ndarray) -> np.ndarray:
        """`(..., H, W, 3)` uint8 -> `(...,)` object pixels (brightest channel above the threshold)."""
        return (images.max(axis=-1) > self.mask_threshold * 255.0).sum(axis=(-2, -1))

    def _scores(self, obs, cands):
        return np.asarray(pose_scores(jnp.asarray(obs), jnp.asarray(cands), threshold=self.mask_threshold,
                                      colour_weight=self.colour_weight, blur=self._blur))

    # -- estimation ------------------------------------------------------------------------------
    def estimate(self, images: np.ndarray, key: jax.Array) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Render-and-compare estimate of the wrist cameras that took `images`.

        Coarse: the cached grid renders scored against every image; the `n_keep` best per image
        seed a population. Refinement: `refine_iters` rounds of `n_local` Gaussian perturbations
        per image around the population (std shrinking geometrically to 3 % of its start), all
        `B * n_local` rendered in one call, the population keeping the `n_keep` best.

        Args:
          images: `(B, H, W, 3)` uint8 observations.
          key: PRNG key of the local search.

        Returns:
          `(B, 6)` parameters, `(B, 7)` camera poses `T_world_cam`, `(B,)` scores.
        """
        images = np.asarray(images, np.uint8)
        B = len(images)
        if self._grid_images is None:
            self._grid_images = self._render(self._grid)
            self._grid_areas = self._areas(self._grid_images)
        s = self._scores(images, self._grid_images)  # (B, K)
        # The grid is coarse in radius, and the silhouette's size is what pins the radius: rescale
        # the best `n_rescale` candidates' radii so their mask areas match the observation's
        # (pinhole: area ~ 1 / r^2), re-render them and rank again.
        n1 = min(self.n_rescale, s.shape[1])
        top = np.argsort(s, axis=1)[:, :n1]
        cand = self._grid[top].copy()  # (B, n1, 6)
        a_obs = self._areas(images)[:, None]
        a_c = self._grid_areas[top]
        ok = (a_obs > 0) & (a_c > 0)
        cand[..., 2] += np.where(ok, 0.5 * np.log(np.maximum(a_c, 1) / np.maximum(a_obs, 1)), 0.0)
        imgs = self._render(cand.reshape(-1, 6)).reshape(B, n1, *images.shape[1:])
        cand = np.concatenate([self._grid[top], cand], 1)
        cs = np.concatenate([np.take_along_axis(s, top, axis=1), self._scores(images, imgs)], 1)
        k = min(self.n_keep, cs.shape[1])
        order = np.argsort(cs, axis=1, kind="stable")[:, :k]
        pop = np.take_along_axis(cand, order[..., None], axis=1)  # (B, k, 6)
        pop_s = np.take_along_axis(cs, order, axis=1)
        # Adaptive local search (hand-written: a few lines, and it must batch renders over all
        # rollouts, which no optimiser library does): each sample perturbs a random subset of the
        # parameters at one of several step scales; a rollout's step grows after an improvement
        # and shrinks after a miss.
        parent = np.arange(self.n_local) % k
        mult = np.array([0.25, 0.5, 1.0, 2.0], np.float32)[np.arange(self.n_local) % 4]
        step = np.ones(B, np.float32)
        # A numpy Generator seeded from the key: eager jax.random calls on small host arrays cost
        # more (dispatch, one compilation per shape) than the whole search.
        rng = np.random.default_rng(np.asarray(jax.random.key_data(key), np.uint32).ravel().tolist())
        for _ in range(self.refine_iters):
            noise = rng.standard_normal((B, self.n_local, 6)).astype(np.float32)
            subset = rng.random((B, self.n_local, 6)) < 0.5
            subset[np.arange(B)[:, None], np.arange(self.n_local)[None], rng.integers(0, 6, (B, self.n_local))] = True
            cand = pop[:, parent] + noise * subset * _SIGMA0 * (step[:, None] * mult)[..., None]
            imgs = self._render(cand.reshape(-1, 6)).reshape(B, self.n_local, *images.shape[1:])
            cs = self._scores(images, imgs)
            improved = cs.min(axis=1) < pop_s[:, 0]
            step = np.clip(np.where(improved, step * 1.5, step * 0.6), 0.01, 2.0)
            allp = np.concatenate([pop, cand], 1)
            alls = np.concatenate([pop_s, cs], 1)
            order = np.argsort(alls, axis=1, kind="stable")[:, :k]
            pop = np.take_along_axis(allp, order[..., None], axis=1)
            pop_s = np.take_along_axis(alls, order, axis=1)
        best = pop[:, 0]
        cams = np.asarray(camera_from_params(jnp.asarray(best), jnp.asarray(self.centre, jnp.float32)), np.float64)
        return best, cams, pop_s[:, 0]

    # -- planning --------------------------------------------------------------------------------
    def plan(self, starts: np.ndarray, key: jax.Array):
        """Plans from `(B, 7)` EEF poses to the bottleneck on the generated mesh.

        Returns:
          actions `(B, max_moves + horizon, 7)`, move counts `(B,)`, poses `(B, max_moves + 1, 7)`,
          feasible `(B,)`.
        """
        starts_j = jnp.asarray(starts, jnp.float32)
        goal = jnp.asarray(self.bottleneck, jnp.float32)
        B = len(starts)
        cfg = self.atg_cfg
        k_plan, k_curve = jax.random.split(key)
        if self.spec.plan:
            plan = plan_batch(starts_j, goal, self.sdf, jax.random.split(k_plan, B), self.ctx, cfg)
            feas = np.asarray(plan.feasible)
            for r in range(cfg.reseed_rounds):  # fresh seeds for the starts that failed
                if feas.all():
                    break
                again = plan_batch(starts_j, goal, self.sdf, jax.random.split(jax.random.fold_in(k_plan, r + 1), B),
                                   self.ctx, cfg)
                take = jnp.asarray(~feas & np.asarray(again.feasible))
                plan = jax.tree.map(functools.partial(where_rows, take), again, plan)
                feas = np.asarray(plan.feasible)
        else:
            plan = linear_paths(starts_j, goal, cfg)
            feas = np.ones(B, bool)
        acts, n, poses = plan_actions(plan.positions, plan.omega, starts_j, goal, jax.random.split(k_curve, B),
                                       self.ctx, cfg, self.spec._replace(plan=True), self.step_m, self.step_rad,
                                       self.max_moves, self.horizon)
        return np.asarray(acts, np.float32), np.asarray(n), np.asarray(poses), feas

    # -- episodes --------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forgets the current episode: the next call estimates and plans anew."""
        self._ep = None

    def _is_new_episode(self, images: np.ndarray) -> bool:
        ep = self._ep
        if ep is None or len(images) != len(ep.index):
            return True
        if ep.finished.all():  # the rollout loop ends once every rollout has finished
            return True
        frozen = ep.finished_before_last
        if frozen.any():
            diff = np.abs(images[frozen].astype(np.int16) - ep.last_images[frozen].astype(np.int16))
            if diff.reshape(int(frozen.sum()), -1).mean(axis=1).max() > 1.0:
                return True
        return False

    def _start_episode(self, images: np.ndarray, key: jax.Array) -> None:
        del key  # deterministic per episode: the constructor's key folded with the episode count
        k_est, k_plan = jax.random.split(jax.random.fold_in(self.key, self.episodes))
        params, cams, scores = self.estimate(images, k_est)
        T_ce = jaxlie.SE3(jnp.asarray(self.T_eef_cam, jnp.float32)).inverse()
        starts = np.asarray((jaxlie.SE3(jnp.asarray(cams, jnp.float32)) @ T_ce).wxyz_xyz, np.float64)
        acts, n, poses, feas = self.plan(starts, k_plan)
        B = len(images)
        self.estimated_params, self.estimated_cameras, self.estimate_scores = params, cams, scores
        self.estimated_starts, self.plan_poses, self.plan_feasible, self.n_moves = starts, poses, feas, n
        self._ep = _Episode(actions=acts, n_moves=n.astype(np.int64), index=np.zeros(B, np.int64),
                            steps=np.zeros(B, np.int64), finished=np.zeros(B, bool),
                            finished_before_last=np.zeros(B, bool), last_images=images.copy())
        self.episodes += 1

    def __call__(self, images, key: jax.Array) -> jax.Array:
        """`images (B, H, W, 3)` uint8, `key` -> `(B, horizon, 7)` actions (see the module docstring)."""
        images = np.asarray(images, np.uint8)
        if images.ndim != 4 or images.shape[-1] != 3:
            raise ConfigError(f"ggmp: expected (B, H, W, 3) uint8 images, got {images.shape}")
        if self._is_new_episode(images):
            self._start_episode(images, key)
        ep = self._ep
        rows = np.minimum(ep.index[:, None] + np.arange(self.horizon)[None], ep.actions.shape[1] - 1)
        out = np.take_along_axis(ep.actions, rows[..., None], axis=1)
        moves = np.clip(ep.n_moves - ep.index, 0, self.horizon)
        was_finished = ep.finished.copy()
        ep.steps += np.where(was_finished, 0, moves)
        closes = ep.index + self.horizon > ep.n_moves  # a close row is among the emitted ones
        ep.index = np.minimum(ep.index + self.horizon, ep.n_moves)
        ep.finished = was_finished | closes
        if self.max_steps is not None:
            ep.finished |= ep.steps >= self.max_steps
        ep.finished_before_last = was_finished
        ep.last_images = images.copy()
        return jnp.asarray(out)


def make_ggmp_policy(
    render_fn,
    mesh: trimesh.Trimesh,
    bottleneck,
    object_center,
    T_eef_cam,
    intrinsics: Intrinsics,
    workspace: Workspace,
    atg_cfg: ATGConfig,
    key: jax.Array,
    *,
    n_candidates: int = 512,
    refine_iters: int = 24,
    device: str | None = None,
    **kwargs: Any,
) -> GGMPPolicy:
    """The GGMP baseline policy (paper Table I): render-and-compare start pose, ATG plan, open loop.

    Args:
      render_fn: `render_fn(Cameras) -> (N, H, W, 3) uint8` renders of the GENERATED model, the
        object segmented onto black (e.g. the run's fitted field); a tuple `(images, masks)` or
        an object with `.rgb` is accepted too.
      mesh: the generated mesh (the planner's SDF is baked from it).
      bottleneck: `(7,)` wxyz_xyz bottleneck EEF pose (the demo's).
      object_center: `(3,)` object centre (the demo's): candidates aim at it, the planner
        re-focuses on it.
      T_eef_cam: `(7,)` wrist-camera calibration.
      intrinsics: the wrist camera's intrinsics (those of the observations).
      workspace: the task's start shell (sets the candidate ranges, widened).
      atg_cfg: the planner's config; `variant` picks the orientation rule ("op" by default,
        "linear" plans straight lines); its re-focus perturbation is switched off.
      key: PRNG key of the estimation and planning (folded with the episode count).
      n_candidates: coarse candidates (azimuth x 4 elevations x 4 radii), rendered once.
      refine_iters: rounds of the local search.
      device: warp device of the SDF baking.
      **kwargs: further `GGMPPolicy` options: n_local, n_keep, step_m, step_rad, max_moves,
        max_steps (pass the evaluator's step limit), horizon, radius_widen, elevation_widen_deg,
        colour_weight, mask_threshold, sdf_cfg.

    Returns:
      A `GGMPPolicy`: `policy(images (B, H, W, 3) uint8, key) -> (B, horizon, 7)`.
    """
    return GGMPPolicy(render_fn, mesh, bottleneck, object_center, T_eef_cam, intrinsics, workspace, atg_cfg, key,
                      n_candidates=n_candidates, refine_iters=refine_iters, device=device, **kwargs)
