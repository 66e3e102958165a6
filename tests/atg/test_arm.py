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
    ik_pose,
    joint_path,
    panda_fk,
    panda_jacobian,
)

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


def test_joint_path_tracks_positions_frees_orientation_and_ends_in_the_goal():
    centre = jnp.array([0.0, 0.0, 0.06])
    base = arm_base_pose(centre, (0.0, -0.3), 0.0)
    q_s = jnp.asarray([0.3, -0.3, 0.1, -2.0, 0.1, 2.0, 0.7], jnp.float32)
    q_g = jnp.asarray([-0.2, 0.1, -0.1, -1.8, 0.0, 1.9, 0.9], jnp.float32)
    start, goal = panda_fk(q_s, base).wxyz_xyz, panda_fk(q_g, base).wxyz_xyz
    k = 24
    t = jnp.linspace(0.0, 1.0, k)
    bow = jnp.sin(jnp.pi * t)[:, None] * jnp.array([0.0, 0.0, 0.08])
    pos = start[4:] + t[:, None] * (goal[4:] - start[4:]) + bow
    seg = jnp.linalg.norm(jnp.diff(pos, axis=0), axis=-1)
    u = jnp.concatenate([jnp.zeros(1), jnp.cumsum(seg)]) / jnp.sum(seg)
    qs = jax.jit(lambda: joint_path(pos, u, start, goal, base, blend=0.3, iters=8, start_iters=100, damping=0.05))()
    T = jax.vmap(lambda q: panda_fk(q, base))(qs)
    err = np.linalg.norm(np.asarray(T.translation() - pos), axis=-1)
    assert err[1:-1].max() < 5e-3  # position-only IK follows the path
    R_g = jaxlie.SO3(goal[:4])
    assert float(jnp.linalg.norm((jaxlie.SO3(T.rotation().wxyz[-1]).inverse() @ R_g).log())) < np.deg2rad(2.0)  # ends in the goal pose
    # orientation free in the middle: not the start-goal geodesic
    R0 = jaxlie.SO3(start[:4])
    geo = R0 @ jaxlie.SO3.exp(u[:, None] * (R0.inverse() @ R_g).log())
    dev = np.asarray(jnp.linalg.norm((geo.inverse() @ T.rotation()).log(), axis=-1))
    assert dev.max() > np.deg2rad(3.0)
    # minimal joint motion: no step larger than the path needs
    assert np.abs(np.diff(np.asarray(qs), axis=0)).max() < 0.5
