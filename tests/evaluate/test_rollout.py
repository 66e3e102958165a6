"""Batched closed-loop rollouts in the GT visual simulator: success criterion, batching, collisions."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from opgen_jax.demo.demo import compose_actions
from opgen_jax.evaluate.rollout import CollisionChecker, oracle_policy, rollout
from opgen_jax.evaluate.simulator import Simulator
from opgen_jax.evaluate.starts import eval_starts
from opgen_jax.geometry import Intrinsics
from opgen_jax.world.task import default_T_eef_cam
from opgen_jax.world.tasks import get_task

SIZE = 32
POSE_TOL = 1e-5


@pytest.fixture(scope="module")
def setup():
    task = get_task("mug")
    sim = Simulator.ground_truth(task.mesh, default_T_eef_cam(), Intrinsics.from_fov(70.0, SIZE, SIZE), device="cpu")
    coll = CollisionChecker(task.mesh, device="cpu")
    return task, sim, coll


def _run(setup, policy, starts, **kw):
    task, sim, coll = setup
    kw.setdefault("max_steps", 120)
    return rollout(policy, sim, starts, jax.random.PRNGKey(0), bottleneck=task.bottleneck, collision=coll, **kw)


def test_ground_truth_path_succeeds(setup):
    task, sim, _ = setup
    starts = eval_starts(task, 4, "narrow", seed=0)
    res = _run(setup, oracle_policy(sim, task.bottleneck), starts, record_trajectory=True)
    assert res.success.all() and res.closed.all()
    assert (res.distance < 0.005 + 1e-6).all()
    assert not res.collision.any()
    assert (res.out_of_view == 0).all()
    # the trajectory ends at the final pose and starts at the start
    np.testing.assert_allclose(res.trajectory[:, 0], starts, atol=POSE_TOL)
    np.testing.assert_allclose(res.trajectory[:, -1], res.final_poses, atol=POSE_TOL)
    # one frame per control cycle of 4 actions; the close comes in the last cycle
    np.testing.assert_array_equal(res.frames, res.steps // 4 + 1)


def test_close_at_once_fails(setup):
    task, _, _ = setup
    starts = eval_starts(task, 3, "narrow", seed=1)

    def close_now(images, key):
        return jnp.zeros((images.shape[0], 4, 7)).at[..., 6].set(1.0)

    res = _run(setup, close_now, starts)
    assert res.closed.all() and not res.success.any()
    assert (res.steps == 0).all() and (res.frames == 1).all()
    np.testing.assert_allclose(res.distance, np.linalg.norm(starts[:, 4:7] - task.bottleneck[4:7], axis=1), atol=1e-5)


def test_kinematics_match_composed_actions(setup):
    task, _, _ = setup
    starts = eval_starts(task, 2, "omni", seed=2)
    a = np.array([0.004, -0.002, 0.003, 0.01, -0.02, 0.015, 0.0], np.float32)

    def constant(images, key):
        return jnp.broadcast_to(jnp.asarray(a), (images.shape[0], 4, 7))

    res = _run(setup, constant, starts, max_steps=10)
    assert (res.steps == 10).all() and not res.closed.any() and not res.success.any()
    for i in range(2):
        ref = compose_actions(starts[i], np.repeat(a[None], 10, axis=0))[-1]
        np.testing.assert_allclose(res.final_poses[i, 4:], ref[4:], atol=1e-5)
        assert abs(abs(np.dot(res.final_poses[i, :4], ref[:4])) - 1.0) < 1e-5


def test_batch_equals_single_rollouts(setup):
    task, sim, _ = setup
    starts = np.concatenate([eval_starts(task, 2, "narrow", seed=4), eval_starts(task, 2, "omni", seed=4)])
    pol = oracle_policy(sim, task.bottleneck)
    batch = _run(setup, pol, starts)
    for i in range(len(starts)):
        one = _run(setup, pol, starts[i : i + 1])
        assert one.success[0] == batch.success[i] and one.steps[0] == batch.steps[i]
        assert one.collision[0] == batch.collision[i] and one.out_of_view[0] == batch.out_of_view[i]
        np.testing.assert_allclose(one.final_poses[0], batch.final_poses[i], atol=POSE_TOL)


def test_driving_through_the_object_is_flagged(setup):
    task, sim, coll = setup
    through = np.asarray(task.bottleneck, np.float64).copy()
    through[4:7] = task.object_center  # the TCP aimed at the mug's centre: through its wall
    starts = eval_starts(task, 3, "omni", seed=5)
    res = _run(setup, oracle_policy(sim, through), starts, record_trajectory=True)
    assert res.collision.all()
    assert (res.first_collision_step > 0).all() and (res.first_collision_step <= res.steps).all()
    # oracle: the exact clearance along the recorded path first drops below -margin at that step
    for i in range(3):
        clear = coll.clearance(res.trajectory[i, : res.steps[i] + 1])
        assert int(np.argmax(clear < -coll.margin)) == res.first_collision_step[i]


def test_table_collision(setup):
    _, _, coll = setup
    low = np.array([[1.0, 0.0, 0.0, 0.0, 0.3, 0.3, 0.005]])  # fingertip spheres (r 1.2 cm) under z = 0
    high = np.array([[1.0, 0.0, 0.0, 0.0, 0.3, 0.3, 0.30]])
    assert coll.collides(low)[0] and not coll.collides(high)[0]


def test_out_of_view_frames_counted(setup):
    task, sim, _ = setup
    starts = eval_starts(task, 2, "narrow", seed=6)
    turn = np.array([0.0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0], np.float32)  # tilt the camera away

    def look_away(images, key):
        return jnp.broadcast_to(jnp.asarray(turn), (images.shape[0], 4, 7))

    res = _run(setup, look_away, starts, max_steps=16, record_trajectory=True)
    assert (res.out_of_view > 0).all()
    # oracle: re-render the observed poses (steps 0, 4, 8, 12) and count empty masks
    observed = res.trajectory[:, 0:16:4]
    masks = sim.observe(observed.reshape(-1, 7)).masks.reshape(2, 4, -1)
    np.testing.assert_array_equal(res.out_of_view, (masks.sum(-1) < 8).sum(-1))


def test_render_fn_simulator_masks(setup):
    task, sim, _ = setup
    gt_render = sim.render_fn
    rgb_only = Simulator.from_render_fn(lambda cams: gt_render(cams).rgb, sim.T_eef_cam, sim.intrinsics, mesh=task.mesh)
    starts = eval_starts(task, 4, "omni", seed=7)
    a, b = sim.observe(starts), rgb_only.observe(starts)
    np.testing.assert_array_equal(a.images, b.images)
    inter = (a.masks & b.masks).sum(axis=(1, 2))
    union = (a.masks | b.masks).sum(axis=(1, 2))
    assert (inter / union > 0.6).all()


def test_stop_geometry_in_the_bottleneck_frame(setup):
    """A rollout that drives straight through the bottleneck along its approach axis, 5 mm off it
    and rolled 30 deg: its stop (5 cm past), its offsets and its nearest pose are known exactly."""
    import jaxlie

    task, _, _ = setup
    T_b = jaxlie.SE3(jnp.asarray(task.bottleneck, jnp.float32))
    off = jaxlie.SE3.from_rotation_and_translation(jaxlie.SO3.from_z_radians(np.radians(30.0)),
                                                   jnp.array([0.003, -0.004, -0.05]))
    starts = np.asarray((T_b @ off).wxyz_xyz)[None].repeat(2, 0)
    a = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0], np.float32)  # 1 cm along the EEF z per step

    def forward(images, key):
        return jnp.broadcast_to(jnp.asarray(a), (images.shape[0], 4, 7))

    res = _run(setup, forward, starts, max_steps=10, record_trajectory=True)
    np.testing.assert_allclose(res.axial, 0.05, atol=1e-5)
    np.testing.assert_allclose(res.lateral, 0.005, atol=1e-5)
    np.testing.assert_allclose(res.angle_deg, 30.0, atol=1e-2)
    np.testing.assert_allclose(res.offset_xy, [[0.003, -0.004]] * 2, atol=1e-5)  # signed, in the frame
    np.testing.assert_allclose(res.turn_deg, [[0.0, 0.0, 30.0]] * 2, atol=1e-2)  # the roll about z
    np.testing.assert_allclose(res.distance, np.hypot(0.05, 0.005), atol=1e-5)
    np.testing.assert_allclose(res.nearest, 0.005, atol=1e-5)  # step 5: in the bottleneck's plane
    np.testing.assert_allclose(res.nearest_angle_deg, 30.0, atol=1e-2)
    d_traj = np.linalg.norm(res.trajectory[..., 4:7] - task.bottleneck[4:7], axis=-1).min(axis=1)
    np.testing.assert_allclose(res.nearest, d_traj, atol=1e-6)
    # it starts 5.02 cm out (within 8 cm), is 4.03 cm out after one step (within 5) and 2.05 after three
    # (within 3), rolled 30 deg throughout
    for r in (0.08, 0.05, 0.03):
        np.testing.assert_allclose(res.angle_at[r], 30.0, atol=1e-2)
    # a tilt about the frame's x (the turn that shifts the view up or down), standing still
    tilt = jaxlie.SE3.from_rotation_and_translation(jaxlie.SO3.from_x_radians(np.radians(-10.0)),
                                                    jnp.array([-0.002, 0.001, -0.03]))
    still = _run(setup, lambda im, k: jnp.zeros((im.shape[0], 4, 7)), np.asarray((T_b @ tilt).wxyz_xyz)[None],
                 max_steps=2)
    np.testing.assert_allclose(still.offset_xy, [[-0.002, 0.001]], atol=1e-5)
    np.testing.assert_allclose(still.turn_deg, [[-10.0, 0.0, 0.0]], atol=1e-2)
    far = _run(setup, forward, starts, max_steps=1, record_trajectory=True)  # 4.03 cm out after one step
    assert np.isfinite(far.angle_at[0.05]).all() and np.isnan(far.angle_at[0.03]).all()


def test_nearest_is_the_start_when_moving_away(setup):
    task, sim, _ = setup
    starts = eval_starts(task, 3, "omni", seed=3)
    back = np.array([0.0, 0.0, -0.01, 0.0, 0.0, 0.0, 0.0], np.float32)  # retreat along the camera's view
    res = _run(setup, lambda im, k: jnp.broadcast_to(jnp.asarray(back), (im.shape[0], 4, 7)), starts, max_steps=8)
    d0 = np.linalg.norm(starts[:, 4:7] - task.bottleneck[4:7], axis=1)
    np.testing.assert_allclose(res.nearest, np.minimum(d0, res.distance), atol=1e-6)
    assert (res.distance > d0).all()  # the starts face the object: retreating moves away


def _straight_paths(task, starts, step_m=0.002):
    """Poses along the straight (SLERP) path from each start to the bottleneck, about `step_m`
    apart, episodes concatenated: (poses (K, 7) float64, episode ends)."""
    import jaxlie

    from opgen_jax.geometry import slerp

    out, ends = [], []
    T1 = jaxlie.SE3(jnp.asarray(task.bottleneck, jnp.float32))
    for s in starts:
        n = int(np.ceil(np.linalg.norm(s[4:7] - task.bottleneck[4:7]) / step_m))
        t = jnp.linspace(0.0, 1.0, n + 1)
        T0 = jaxlie.SE3(jnp.asarray(s))
        out.append(np.asarray(jax.vmap(lambda ti, T0=T0: slerp(T0, T1, ti).wxyz_xyz)(t), np.float64))
        ends.append(sum(map(len, out)))
    return np.concatenate(out), np.asarray(ends)


def test_label_replay_retraces_its_dataset_and_stops_at_the_label_onset(setup):
    """Started on a dataset trajectory, the replay policy's composed chunks retrace it pose by pose
    and close at its first pose labelled 1 (within 1 cm): the labels' own stop."""
    from opgen_jax.augment.config import AugmentConfig
    from opgen_jax.augment.stage import label_trajectories
    from opgen_jax.evaluate.rollout import label_replay_policy

    task, sim, _ = setup
    starts = eval_starts(task, 3, "narrow", seed=0)
    poses, ends = _straight_paths(task, starts)
    lab = label_trajectories(poses, ends, task.bottleneck, AugmentConfig())
    res = _run(setup, label_replay_policy(sim, lab["eef_pose"], lab["action"]), starts, max_steps=300,
               record_trajectory=True)
    assert res.closed.all() and res.success.all()
    begins = np.concatenate([[0], ends[:-1]])
    for i, (b, e) in enumerate(zip(begins, ends, strict=True)):
        onset = b + int(np.argmax(lab["gripper"][b:e] > 0.5))  # the episode's first label-1 pose
        assert res.steps[i] == onset - b
        np.testing.assert_allclose(res.trajectory[i, : onset - b + 1], poses[b : onset + 1], atol=1e-4)
        np.testing.assert_allclose(res.final_poses[i], poses[onset], atol=1e-4)
        d = np.linalg.norm(poses[onset, 4:7] - task.bottleneck[4:7])
        assert 0.01 - 0.0021 < d < 0.01  # within one pose step inside the 1 cm label radius
    # a smaller close radius moves the stop inside it
    tight = label_trajectories(poses, ends, task.bottleneck, AugmentConfig(close_radius=0.006))
    res6 = _run(setup, label_replay_policy(sim, tight["eef_pose"], tight["action"]), starts, max_steps=300)
    assert res6.success.all() and (res6.distance < 0.006).all() and (res6.distance > 0.006 - 0.0021).all()


def test_label_replay_picks_the_nearest_pose_by_position_and_rotation():
    """Two dataset poses 1 cm apart, turned 0 and 90 degrees about z: with 2 cm per radian the
    rotation decides (queries 4 mm from the first, turned 10 and 80 degrees, get the first's and
    the second's chunk); with weight 0 the position alone does (the query 6 mm out gets the second's)."""
    from opgen_jax.evaluate.rollout import label_replay_policy

    class Sim:
        last_poses = None

    def pose(deg, x):
        h = np.radians(deg) / 2
        return np.array([np.cos(h), 0.0, 0.0, np.sin(h), x, 0.0, 0.0])

    P = np.stack([pose(0, 0.0), pose(90, 0.01)])
    A = np.stack([np.full((4, 7), 1.0), np.full((4, 7), 2.0)])
    sim = Sim()
    sim.last_poses = np.stack([pose(10, 0.004), pose(80, 0.004), pose(0, 0.006)])
    picked = np.asarray(label_replay_policy(sim, P, A, rot_weight_m=0.02)(None, None))[:, 0, 0]
    np.testing.assert_array_equal(picked, [1.0, 2.0, 1.0])  # rotation decides: 1.57 rad x 2 cm > 2 mm
    picked0 = np.asarray(label_replay_policy(sim, P, A, rot_weight_m=0.0)(None, None))[:, 0, 0]
    np.testing.assert_array_equal(picked0, [1.0, 1.0, 2.0])  # position alone
    rec = []
    label_replay_policy(sim, P, A, rot_weight_m=0.02, record=rec)(None, None)
    (E, d, g), = rec  # one call: where it was, and how far the chosen pose lay
    np.testing.assert_allclose(E, sim.last_poses, atol=1e-6)
    np.testing.assert_allclose(d, [0.004, 0.006, 0.006], atol=1e-6)
    np.testing.assert_allclose(np.degrees(g), [10.0, 10.0, 0.0], atol=0.05)
    with pytest.raises(ValueError, match="actions"):
        label_replay_policy(sim, P, A[:1])
