"""GGMP baseline: render-and-compare start pose on the generated model, ATG plan, open-loop rollouts."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from opgen_jax.atg import ATGConfig
from opgen_jax.baselines.ggmp import (
    camera_from_params,
    make_ggmp_policy,
    params_from_camera,
    pose_scores,
)
from opgen_jax.collision import SDFConfig
from opgen_jax.demo import segment_object
from opgen_jax.evaluate.rollout import CollisionChecker, rollout
from opgen_jax.evaluate.simulator import Simulator
from opgen_jax.evaluate.starts import eval_starts
from opgen_jax.geometry import Intrinsics
from opgen_jax.world.render import build_scene, render
from opgen_jax.world.task import default_T_eef_cam
from opgen_jax.world.tasks import get_task

# 64 px is the paper's (and the demo's) wrist resolution; at 32 px the mug covers ~25 pixels and
# render-and-compare cannot pin its elevation to better than ~10 degrees.
SIZE = 64
MAX_STEPS = 150
ATG = ATGConfig(num_seeds=4, num_waypoints=12, num_iters=60, num_anchors=4)
OPTS = dict(n_candidates=512, refine_iters=16, n_local=12, max_steps=MAX_STEPS, device="cpu",
            sdf_cfg=SDFConfig(voxel_size=0.01))
WRONG_SCALE = 1.3


def _segmented(mesh):
    scene = build_scene(mesh, device="cpu")

    def fn(cams, with_masks=False):
        out = render(scene, cams)
        img = segment_object(out.rgb, out.mask)
        return (img, out.mask) if with_masks else img

    return fn


def _scaled(mesh, centre, s):
    m = mesh.copy()
    M = np.eye(4)
    M[:3, :3] *= s
    M[:3, 3] = np.asarray(centre) * (1.0 - s)
    m.apply_transform(M)
    return m


@pytest.fixture(scope="module")
def world():
    task = get_task("mug")
    T_ec = default_T_eef_cam()
    intr = Intrinsics.from_fov(70.0, SIZE, SIZE)
    gt = _segmented(task.mesh)
    sim = Simulator.from_render_fn(lambda c: gt(c, True), T_ec, intr, name="gt")
    starts = np.concatenate([eval_starts(task, 2, "narrow", seed=0), eval_starts(task, 2, "omni", seed=0)])
    return task, T_ec, intr, sim, starts, CollisionChecker(task.mesh, device="cpu")


def _run(world, model_mesh, starts=None):
    task, T_ec, intr, sim, starts0, coll = world
    starts = starts0 if starts is None else starts
    pol = make_ggmp_policy(_segmented(model_mesh), model_mesh, task.bottleneck, task.object_center, T_ec, intr,
                           task.workspace, ATG, jax.random.PRNGKey(0), **OPTS)
    shapes = []

    def recorded(images, key):
        out = pol(images, key)
        shapes.append(tuple(out.shape))
        return out

    res = rollout(recorded, sim, starts, jax.random.PRNGKey(1), bottleneck=task.bottleneck, max_steps=MAX_STEPS,
                  collision=coll)
    return pol, res, shapes


@pytest.fixture(scope="module")
def perfect(world):
    """A perfect generated model: the true object's own renderer and mesh."""
    return _run(world, world[0].mesh)


def test_camera_parameters_round_trip(world):
    task, T_ec, _, sim, starts, _ = world
    cams = np.asarray(sim.cameras(starts).poses, np.float64)
    p = params_from_camera(cams, task.object_center)
    # evaluation starts aim the camera at the centre with world up: zero roll, pan and tilt
    np.testing.assert_allclose(p[:, 3:], 0.0, atol=2e-3)
    d = cams[:, 4:] - task.object_center
    np.testing.assert_allclose(np.exp(p[:, 2]), np.linalg.norm(d, axis=1), rtol=1e-6)
    rng = np.random.default_rng(0)
    q = np.concatenate([p[:, :3], rng.uniform(-0.3, 0.3, (len(p), 3))], 1)
    back = np.asarray(camera_from_params(jnp.asarray(q, jnp.float32), jnp.asarray(task.object_center, jnp.float32)))
    np.testing.assert_allclose(params_from_camera(back, task.object_center), q, atol=1e-4)
    # and the camera of zero residuals is exactly the look-at of the evaluator's starts
    base = np.asarray(camera_from_params(jnp.asarray(p * [1, 1, 1, 0, 0, 0], jnp.float32),
                                         jnp.asarray(task.object_center, jnp.float32)))
    ang = (Rotation.from_quat(base[:, :4], scalar_first=True).inv() * Rotation.from_quat(cams[:, :4], scalar_first=True))
    assert np.degrees(ang.magnitude()).max() < 0.2


def _score_ref(o, c, thr=0.03, w=0.5, k=4):
    """float64 numpy reference of the render-and-compare score."""
    o, c = o.astype(np.float64) / 255, c.astype(np.float64) / 255
    mo, mc = o.max(-1) > thr, c.max(-1) > thr
    u = mo | mc
    iou = (mo & mc).sum() / u.sum() if u.any() else 1.0
    H, W = mo.shape
    pool = lambda m: m.astype(float).reshape(H // k, k, W // k, k).mean((1, 3))  # noqa: E731
    coarse = np.abs(pool(mo) - pool(mc)).mean()
    colour = (np.abs(o - c).mean(-1) * u).sum() / max(u.sum(), 1)
    return 1 - iou + coarse + w * colour


def test_pose_scores_match_reference():
    rng = np.random.default_rng(1)
    obs = np.zeros((2, 16, 16, 3), np.uint8)
    obs[0, 4:10, 3:9] = rng.integers(40, 255, (6, 6, 3))
    obs[1, 8:14, 8:12] = rng.integers(40, 255, (6, 4, 3))
    cands = np.zeros((3, 16, 16, 3), np.uint8)
    cands[0] = obs[0]  # identical to observation 0
    cands[1, 4:10, 5:11] = 200  # overlapping
    cands[2, 0:2, 14:16] = 90  # disjoint from both
    s = np.asarray(pose_scores(jnp.asarray(obs), jnp.asarray(cands)))
    ref = np.array([[_score_ref(o, c) for c in cands] for o in obs])
    np.testing.assert_allclose(s, ref, atol=1e-5)
    assert abs(s[0, 0]) < 1e-6 and (s[:, 2] >= 1.0).all()
    per = np.asarray(pose_scores(jnp.asarray(obs), jnp.asarray(np.broadcast_to(cands, (2, 3, 16, 16, 3)))))
    np.testing.assert_allclose(per, s, atol=1e-6)


def test_perfect_model_estimates_start_and_reaches_bottleneck(world, perfect):
    _, _, _, _, starts, _ = world
    pol, res, shapes = perfect
    err = np.linalg.norm(pol.estimated_starts[:, 4:] - starts[:, 4:], axis=1)
    assert err.max() < 0.04 and np.median(err) < 0.02, err
    assert pol.plan_feasible.all()
    # open loop: moves then close, exactly the planned number of steps
    assert res.closed.all()
    np.testing.assert_array_equal(res.steps, pol.n_moves)
    assert res.success.sum() >= 3 and (res.distance < 0.02).all(), res.distance
    assert not res.collision.any()
    assert set(shapes) == {(len(starts), 4, 7)}
    assert pol.episodes == 1


def test_wrong_scale_model_misestimates_and_misses(world, perfect):
    task, T_ec, _, sim, starts, _ = world
    pol0, res0, _ = perfect
    pol, res, _ = _run(world, _scaled(task.mesh, task.object_center, WRONG_SCALE))
    # the 1.3x model looks like the true object from 1.3x as far: the ideal estimate's camera lies at
    # 1.3x the true camera's distance from the centre, in the same direction (no metric scale)
    true_r = np.linalg.norm(np.asarray(sim.cameras(starts).poses)[:, 4:] - task.object_center, axis=1)
    est_r = np.linalg.norm(pol.estimated_cameras[:, 4:] - task.object_center, axis=1)
    np.testing.assert_allclose(est_r / true_r, WRONG_SCALE, atol=0.08)
    err = np.linalg.norm(pol.estimated_starts[:, 4:] - starts[:, 4:], axis=1)
    err0 = np.linalg.norm(pol0.estimated_starts[:, 4:] - starts[:, 4:], axis=1)
    assert err.mean() > 0.08 and err.mean() > 3 * err0.mean()
    assert res.distance.mean() > 0.08 and res.distance.mean() > 3 * res0.distance.mean()
    assert not res.success.any()


def test_new_start_set_resets_the_episode(world, perfect):
    task, _, _, sim, starts, coll = world
    pol, _, _ = perfect
    n_ep, calls = pol.episodes, pol.render_calls
    # the evaluator's next start set, same batch size: the finished batch triggers a new estimate
    other = eval_starts(task, len(starts), "omni", seed=5)
    res = rollout(pol, sim, other, jax.random.PRNGKey(2), bottleneck=task.bottleneck, max_steps=MAX_STEPS,
                  collision=coll)
    assert pol.episodes == n_ep + 1 and pol.render_calls > calls
    err_new = np.linalg.norm(pol.estimated_starts[:, 4:] - other[:, 4:], axis=1)
    err_old = np.linalg.norm(pol.estimated_starts[:, 4:] - starts[:, 4:], axis=1)
    assert err_new.max() < 0.08 and (err_new < err_old).all(), (err_new, err_old)
    assert res.closed.all() and np.median(res.distance) < 0.02, res.distance
    # explicit reset, and a batch-size change, each start an episode
    obs = sim.observe(other[:2]).images
    out = pol(obs, jax.random.PRNGKey(3))
    assert out.shape == (2, 4, 7) and pol.episodes == n_ep + 2
    pol.reset()
    pol(obs, jax.random.PRNGKey(3))
    assert pol.episodes == n_ep + 3
    # mid-episode, unchanged images of moving rollouts do not reset it
    pol(obs, jax.random.PRNGKey(4))
    assert pol.episodes == n_ep + 3
