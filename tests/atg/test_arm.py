"""The JAX Franka Panda against MuJoCo (an MJCF body chain as the oracle) and its IK on reachable poses."""

import jax
import jax.numpy as jnp
import jaxlie
import mujoco
import numpy as np
import pytest

from opgen_jax.atg.arm import (
    PANDA_Q_MAX,
    PANDA_Q_MIN,
    arm_base_pose,
    endpoint_configurations,
    ik_pose,
    joint_path,
    panda_fk,
    panda_jacobian,
    place_base,
)
from opgen_jax.geometry.se3 import look_at

# Body offsets and quaternions of MuJoCo Menagerie's franka_emika_panda/panda.xml (Apache-2.0), the
# hand's TCP 0.1034 m along its z: an independent parameterisation of the same chain (body frames,
# not DH rows). The base is placed away from the origin and turned.
BASE = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4), 0.1, -0.5, 0.02])
MJCF = f"""<mujoco><worldbody><body pos="{BASE[4]} {BASE[5]} {BASE[6]}" quat="{BASE[0]} 0 0 {BASE[3]}">
<body pos="0 0 0.333"><joint axis="0 0 1"/><geom size="0.01"/>
<body quat="1 -1 0 0"><joint axis="0 0 1"/><geom size="0.01"/>
<body pos="0 -0.316 0" quat="1 1 0 0"><joint axis="0 0 1"/><geom size="0.01"/>
<body pos="0.0825 0 0" quat="1 1 0 0"><joint axis="0 0 1"/><geom size="0.01"/>
<body pos="-0.0825 0.384 0" quat="1 -1 0 0"><joint axis="0 0 1"/><geom size="0.01"/>
<body quat="1 1 0 0"><joint axis="0 0 1"/><geom size="0.01"/>
<body pos="0.088 0 0" quat="1 1 0 0"><joint axis="0 0 1"/><geom size="0.01"/>
<body pos="0 0 0.107" quat="0.9238795 0 0 -0.3826834"><geom size="0.01"/><site name="tcp" pos="0 0 0.1034"/>
</body></body></body></body></body></body></body></body></body></worldbody></mujoco>"""
FK_TOL = 1e-5  # float32 chain of 8 transforms, metres / rotation-matrix entries
IK_POS_TOL = 1e-3
IK_ROT_TOL = np.deg2rad(0.5)


@pytest.fixture(scope="module")
def mj():
    m = mujoco.MjModel.from_xml_string(MJCF)
    return m, mujoco.MjData(m)


def test_fk_and_jacobian_match_mujoco(mj):
    m, d = mj
    base = jnp.asarray(BASE, jnp.float32)
    fk = jax.jit(lambda q: panda_jacobian(q, base))
    for q in np.random.default_rng(0).uniform(PANDA_Q_MIN, PANDA_Q_MAX, (5, 7)):
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        jp, jr = np.zeros((3, 7)), np.zeros((3, 7))
        mujoco.mj_jacSite(m, d, jp, jr, 0)
        T, J = fk(jnp.asarray(q, jnp.float32))
        np.testing.assert_allclose(np.asarray(T.translation()), d.site_xpos[0], atol=FK_TOL)
        np.testing.assert_allclose(np.asarray(T.rotation().as_matrix()), d.site_xmat[0].reshape(3, 3), atol=FK_TOL)
        np.testing.assert_allclose(np.asarray(J), np.vstack([jp, jr]), atol=FK_TOL)


def test_ik_reaches_poses_of_known_configurations():
    base = jnp.asarray(BASE, jnp.float32)
    rng = np.random.default_rng(1)
    lo, hi = PANDA_Q_MIN * 0.6 + PANDA_Q_MAX * 0.4, PANDA_Q_MIN * 0.4 + PANDA_Q_MAX * 0.6  # away from the limits
    targets = jax.vmap(lambda q: panda_fk(q, base).wxyz_xyz)(jnp.asarray(rng.uniform(lo, hi, (4, 7)), jnp.float32))
    qs = jax.jit(jax.vmap(lambda t: ik_pose(t, base, 100, 0.05)))(targets)
    got = jax.vmap(lambda q: panda_fk(q, base))(qs)
    want = jaxlie.SE3(targets)
    assert np.abs(np.asarray(got.translation() - want.translation())).max() < IK_POS_TOL
    assert np.asarray(jnp.linalg.norm((got.rotation().inverse() @ want.rotation()).log(), axis=-1)).max() < IK_ROT_TOL
    assert np.all(np.asarray(qs) >= PANDA_Q_MIN - 1e-6) and np.all(np.asarray(qs) <= PANDA_Q_MAX + 1e-6)


def _plan(base, q_s, q_g, bow_m=0.08, k=24):
    """A planned path between the poses of joints `q_s` and `q_g`: the straight line between their
    TCP positions, bowed up by `bow_m` in the middle; and its arc-length fractions."""
    start, goal = panda_fk(q_s, base).wxyz_xyz, panda_fk(q_g, base).wxyz_xyz
    t = jnp.linspace(0.0, 1.0, k)
    bow = jnp.sin(jnp.pi * t)[:, None] * jnp.array([0.0, 0.0, bow_m])
    pos = start[4:] + t[:, None] * (goal[4:] - start[4:]) + bow
    seg = jnp.linalg.norm(jnp.diff(pos, axis=0), axis=-1)
    return start, goal, pos, jnp.concatenate([jnp.zeros(1), jnp.cumsum(seg)]) / jnp.sum(seg)


Q_S = jnp.asarray([0.3, -0.3, 0.1, -2.0, 0.1, 2.0, 0.7], jnp.float32)
Q_G = jnp.asarray([-0.6, 0.2, 0.6, -1.6, -0.5, 2.3, 1.5], jnp.float32)  # its line is 5 deg off the geodesic


def _angle(a: jaxlie.SO3, b: jaxlie.SO3) -> np.ndarray:
    return np.asarray(jnp.linalg.norm((a.inverse() @ b).log(), axis=-1))


def test_joint_path_holds_the_joint_space_lines_orientation_on_the_planned_positions():
    base = arm_base_pose(jnp.array([0.0, 0.0, 0.06]), (0.0, -0.3), 0.0)
    start, goal, pos, u = _plan(base, Q_S, Q_G)
    qs = jax.jit(lambda: joint_path(pos, u, Q_S, Q_G, base, iters=6, damping=0.05))()
    T = jax.vmap(lambda q: panda_fk(q, base))(qs)
    assert np.linalg.norm(np.asarray(T.translation() - pos), axis=-1).max() < 2e-3  # on the plan, not the line's own
    line = jax.vmap(lambda q: panda_fk(q, base).rotation().wxyz)(Q_S[None] + u[:, None] * (Q_G - Q_S)[None])
    assert _angle(jaxlie.SO3(line), T.rotation()).max() < np.deg2rad(1.0)  # the line's orientation
    assert _angle(jaxlie.SO3(T.rotation().wxyz[-1]), jaxlie.SO3(goal[:4])) < np.deg2rad(0.5)  # ends in the goal
    # and that orientation is not the start-goal geodesic
    R0, R1 = jaxlie.SO3(start[:4]), jaxlie.SO3(goal[:4])
    geo = R0 @ jaxlie.SO3.exp(u[:, None] * (R0.inverse() @ R1).log())
    assert _angle(geo, T.rotation()).max() > np.deg2rad(3.0)
    assert np.abs(np.diff(np.asarray(qs), axis=0)).max() < 0.2  # no jumps


def test_endpoint_configurations_take_the_goal_branch_nearest_the_plan():
    base = arm_base_pose(jnp.array([0.0, 0.0, 0.06]), (0.0, -0.3), 0.0)
    start, goal, _, u = _plan(base, Q_S, Q_G)
    # the plan is the joint-space line's own TCP path: a goal on the line's branch runs on it exactly
    line = jax.vmap(lambda q: panda_fk(q, base).translation())(Q_S[None] + u[:, None] * (Q_G - Q_S)[None])
    q0, qg, err, dev = jax.jit(lambda: endpoint_configurations(line, u, start, goal, base, iters=100, damping=0.05))()
    assert float(err) < 2e-3
    assert float(dev) < 5e-3
    for q, want in ((q0, start), (qg, goal)):
        F = panda_fk(q, base)
        assert float(jnp.linalg.norm(F.translation() - want[4:])) < IK_POS_TOL


def test_place_base_takes_a_base_that_reaches_both_ends():
    centre = jnp.array([0.0, 0.0, 0.06])
    near = arm_base_pose(centre, (0.0, -0.3), 0.0)
    start, goal, pos, u = _plan(near, Q_S, Q_G)
    far = arm_base_pose(centre, (0.0, -2.0), 0.0)  # 2 m away: out of the Panda's reach
    beyond = arm_base_pose(centre, (2.0, 0.0), 0.0)
    b, q0, qg = jax.jit(lambda: place_base(pos, u, start, goal, jnp.stack([far, near, beyond]), iters=100,
                                           damping=0.05))()
    np.testing.assert_allclose(np.asarray(b), np.asarray(near), atol=1e-6)
    assert float(jnp.linalg.norm(panda_fk(qg, b).translation() - goal[4:])) < IK_POS_TOL


def test_joint_path_on_a_fixed_base_used_to_miss_where_the_chosen_base_does_not():
    """The regression of 2026-12-21: a start 0.2 m from a fixed base, looking away from it at the
    object, is out of the arm's reach; the base chosen beside the approach reaches it."""
    from opgen_jax.atg.config import ATGConfig
    from opgen_jax.atg.curves import arm_bases

    centre = jnp.array([0.0, 0.0, 0.06])
    p0 = jnp.array([0.0, -0.22, 0.25])  # on the demonstration's side, 0.1 m from the fixed base (0, -0.3)
    # the TCP's z at the object, its x along (world up) x z
    start = look_at(p0, centre, up=jnp.array([0.0, 0.0, -1.0])).wxyz_xyz
    fixed = arm_bases(centre, p0, ATGConfig(arm_base="fixed"))
    auto = arm_bases(centre, p0, ATGConfig())
    assert fixed.shape == (1, 7) and auto.shape == (8, 7)
    d = np.linalg.norm(np.asarray(auto[:, 4:6] - centre[:2]), axis=-1)
    np.testing.assert_allclose(d, 0.4, atol=1e-6)
    # each candidate faces the object: its +x points at the centre
    fwd = np.asarray(jaxlie.SO3(auto[:, :4]).as_matrix()[:, :, 0])
    to_c = np.asarray(centre[None, :2] - auto[:, 4:6])
    np.testing.assert_allclose(fwd[:, :2], to_c / np.linalg.norm(to_c, axis=-1, keepdims=True), atol=1e-5)
    misses = []
    for bases in (fixed, auto):
        b = bases[0] if bases.shape[0] == 1 else place_base(p0[None], jnp.zeros(1), start, start, bases, iters=100,
                                                              damping=0.05)[0]
        q = ik_pose(start, b, 100, 0.05)
        misses.append(float(jnp.linalg.norm(panda_fk(q, b).translation() - p0)))
    assert misses[0] > 0.02 and misses[1] < IK_POS_TOL
