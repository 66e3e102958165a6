"""Property tests of the SE(3) helpers against closed forms and float64 references."""

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from opgen_jax import geometry as G

TOL = 1e-5

vec3 = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array)
# rotation vectors with angle in [0, pi - margin): log is unique there
rotvec = st.tuples(vec3, st.floats(0.0, np.pi - 1e-2)).map(
    lambda va: va[0] / (np.linalg.norm(va[0]) + 1e-12) * va[1] if np.linalg.norm(va[0]) > 1e-3 else np.zeros(3)
)
pose6 = st.tuples(vec3, rotvec).map(lambda tr: np.concatenate(tr))


@given(pose6)
def test_pose6_round_trip(p):
    out = np.asarray(G.se3_to_pose6(G.pose6_to_se3(jnp.asarray(p, jnp.float32))))
    np.testing.assert_allclose(out, p, atol=2e-4)


@given(pose6)
def test_pose6_matches_scipy_rotvec(p):
    R = np.asarray(G.pose6_to_se3(jnp.asarray(p, jnp.float32)).rotation().as_matrix())
    np.testing.assert_allclose(R, Rotation.from_rotvec(p[3:]).as_matrix(), atol=TOL * 10)


@given(pose6, pose6)
def test_relative_composes_back(pa, pb):
    Ta, Tb = G.pose6_to_se3(jnp.asarray(pa)), G.pose6_to_se3(jnp.asarray(pb))
    back = Ta @ G.relative(Ta, Tb)
    np.testing.assert_allclose(back.as_matrix(), Tb.as_matrix(), atol=1e-5)


@given(st.lists(pose6, min_size=2, max_size=6))
def test_compose_pose6_reproduces_trajectory(ps):
    T = G.pose6_to_se3(jnp.asarray(np.stack(ps), jnp.float32))
    rel = G.relative(jaxlie.SE3(T.wxyz_xyz[:-1]), jaxlie.SE3(T.wxyz_xyz[1:]))
    composed = G.compose_pose6(jaxlie.SE3(T.wxyz_xyz[0]), G.se3_to_pose6(rel))
    np.testing.assert_allclose(composed.as_matrix(), T.as_matrix(), atol=5e-5)


@pytest.mark.parametrize("batch", [(), (1,), (3, 2)])
def test_batch_shapes(batch):
    key = jax.random.PRNGKey(0)
    p = jax.random.normal(key, (*batch, 6)) * 0.5
    T = G.pose6_to_se3(p)
    assert T.wxyz_xyz.shape == (*batch, 7)
    assert G.se3_to_pose6(T).shape == (*batch, 6)
    eye = jax.random.normal(key, (*batch, 3)) + 2.0
    assert G.look_at(eye, jnp.zeros(3)).wxyz_xyz.shape == (*batch, 7)
    assert G.slerp(T, T, jnp.full(batch, 0.3)).wxyz_xyz.shape == (*batch, 7)
    assert G.perturb_rotation(key, T, 5.0).wxyz_xyz.shape == (*batch, 7)


def test_jit_and_vmap():
    f = jax.jit(jax.vmap(lambda e: G.look_at(e, jnp.zeros(3)).wxyz_xyz))
    out = f(jnp.array([[1.0, 0.0, 0.5], [0.0, 2.0, 1.0]]))
    assert out.shape == (2, 7) and np.all(np.isfinite(np.asarray(out)))


@given(vec3.map(lambda v: v * 2.0 + np.array([0.0, 0.0, 3.0])), vec3)
def test_look_at_optical_axis_hits_target(eye, target):
    T = G.look_at(jnp.asarray(eye, jnp.float32), jnp.asarray(target, jnp.float32))
    assert float(G.optical_axis_distance(T, jnp.asarray(target, jnp.float32))) < 1e-5
    # the target projects to the principal point: camera-frame coordinates (0, 0, +d)
    p_cam = np.asarray(T.inverse().apply(jnp.asarray(target, jnp.float32)))
    assert p_cam[2] > 0 and np.hypot(p_cam[0], p_cam[1]) < 1e-5


def test_look_at_opencv_axes():
    # camera on +x looking at the origin: world up (+z) must be image up, i.e. camera -y
    T = G.look_at(jnp.array([1.0, 0.0, 0.0]), jnp.zeros(3))
    R = np.asarray(T.rotation().as_matrix())
    np.testing.assert_allclose(R[:, 2], [-1, 0, 0], atol=1e-6)  # forward
    np.testing.assert_allclose(R[:, 1], [0, 0, -1], atol=1e-6)  # down
    np.testing.assert_allclose(R[:, 0], [0, 1, 0], atol=1e-6)  # right
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-6)


def test_look_at_straight_down_is_valid():
    T = G.look_at(jnp.array([0.0, 0.0, 1.0]), jnp.zeros(3))
    R = np.asarray(T.rotation().as_matrix())
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-5)
    np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-6)


@given(pose6, pose6)
def test_slerp_endpoints_and_constant_speed(pa, pb):
    T0, T1 = G.pose6_to_se3(jnp.asarray(pa, jnp.float32)), G.pose6_to_se3(jnp.asarray(pb, jnp.float32))
    ts = jnp.linspace(0.0, 1.0, 11)
    Ts = G.slerp(jaxlie.SE3(jnp.broadcast_to(T0.wxyz_xyz, (11, 7))), jaxlie.SE3(jnp.broadcast_to(T1.wxyz_xyz, (11, 7))), ts)
    np.testing.assert_allclose(Ts.as_matrix()[0], T0.as_matrix(), atol=1e-5)
    np.testing.assert_allclose(Ts.as_matrix()[-1], T1.as_matrix(), atol=2e-5)
    steps = np.asarray(G.rotation_angle(jaxlie.SE3(Ts.wxyz_xyz[:-1]), jaxlie.SE3(Ts.wxyz_xyz[1:])))
    total = float(G.rotation_angle(T0, T1))
    np.testing.assert_allclose(steps, total / 10.0, atol=2e-4)
    # translation moves linearly
    np.testing.assert_allclose(np.asarray(Ts.translation())[5], 0.5 * (pa[:3] + pb[:3]), atol=1e-5)


@given(st.integers(0, 2**31 - 1), st.floats(0.5, 30.0))
def test_perturb_rotation_is_bounded_and_keeps_position(seed, max_deg):
    key = jax.random.PRNGKey(seed)
    T = G.pose6_to_se3(jax.random.normal(key, (64, 6)))
    Tp = G.perturb_rotation(jax.random.fold_in(key, 1), T, max_deg)
    ang = np.rad2deg(np.asarray(G.rotation_angle(T, Tp)))
    assert ang.max() <= max_deg + 1e-3
    assert ang.max() > 0.3 * max_deg  # 64 draws: the bound is actually used
    np.testing.assert_allclose(np.asarray(Tp.translation()), np.asarray(T.translation()), atol=1e-6)


def test_perturb_rotation_deterministic():
    T = G.pose6_to_se3(jnp.zeros((4, 6)))
    a = G.perturb_rotation(jax.random.PRNGKey(3), T, 10.0).wxyz_xyz
    b = G.perturb_rotation(jax.random.PRNGKey(3), T, 10.0).wxyz_xyz
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
