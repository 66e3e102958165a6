"""Warp SDF baking, exact queries and the JAX lookup against analytic sphere and box SDFs."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh

from opgen_jax.collision import (
    WarpMesh,
    bake_sdf,
    query_sdf,
    sdf_lookup,
    sphere_clearance,
)
from opgen_jax.errors import ConfigError

RADIUS = 0.1
HALF = np.array([0.06, 0.04, 0.08])
VOXEL = 0.01
# Faceting of an icosphere with 4 subdivisions: the chord sag r * theta^2 / 8 is ~1e-4 m; the
# exact query measures the faceted mesh, so it may deviate from the analytic sphere by that much.
SPHERE_SAG_TOL = 4e-4
# A box mesh is exact: only float32 rounding separates warp from the closed form.
EXACT_TOL = 1e-5
# Trilinear interpolation of a 1-Lipschitz SDF away from its kinks (sphere centre, box medial
# axis): error well under half a voxel; near box edges/medial axis up to ~ voxel / 2.
GRID_TOL_SMOOTH = 0.15 * VOXEL
GRID_TOL_BOX = 0.5 * VOXEL


def sphere_sdf(p):
    return np.linalg.norm(p, axis=-1) - RADIUS


def box_sdf(p):
    q = np.abs(p) - HALF
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


@pytest.fixture(scope="module")
def sphere():
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=RADIUS)
    handle = WarpMesh(mesh, device="cpu")
    return mesh, handle, bake_sdf(handle, voxel_size=VOXEL, padding=0.05)


@pytest.fixture(scope="module")
def box():
    mesh = trimesh.creation.box(extents=2 * HALF)
    handle = WarpMesh(mesh, device="cpu")
    return mesh, handle, bake_sdf(handle, voxel_size=VOXEL, padding=0.05)


def _points(rng, n, lo, hi):
    return rng.uniform(lo, hi, size=(n, 3)).astype(np.float32)


def test_exact_query_sphere_matches_analytic(sphere):
    _, handle, _ = sphere
    p = _points(np.random.default_rng(0), 2000, -0.2, 0.2)
    np.testing.assert_allclose(query_sdf(p, handle), sphere_sdf(p), atol=SPHERE_SAG_TOL)


def test_exact_query_box_matches_analytic(box):
    mesh, handle, _ = box
    p = _points(np.random.default_rng(1), 2000, -0.15, 0.15)
    np.testing.assert_allclose(query_sdf(p, handle), box_sdf(p), atol=EXACT_TOL)
    # A raw trimesh works too (builds its own handle); batch shape is kept.
    out = query_sdf(p[:6].reshape(3, 2, 3), mesh, device="cpu")
    assert out.shape == (3, 2)
    np.testing.assert_allclose(out, box_sdf(p[:6]).reshape(3, 2), atol=EXACT_TOL)


def test_grid_nodes_match_analytic(sphere, box):
    for (_, _, grid), fn, tol in ((sphere, sphere_sdf, SPHERE_SAG_TOL), (box, box_sdf, EXACT_TOL)):
        n = np.array(grid.shape)
        idx = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), -1)
        nodes = np.asarray(grid.origin) + idx * float(grid.voxel_size)
        np.testing.assert_allclose(np.asarray(grid.values), fn(nodes), atol=tol)


def test_grid_covers_bounds_with_padding(box):
    mesh, _, grid = box
    assert np.all(np.asarray(grid.origin) <= mesh.bounds[0] - 0.05 + 1e-6)
    assert np.all(np.asarray(grid.upper()) >= mesh.bounds[1] + 0.05 - 1e-6)


def test_jax_lookup_vs_warp_and_analytic(sphere, box):
    rng = np.random.default_rng(2)
    # Sphere: stay clear of the kink at the centre.
    p = _points(rng, 4000, -0.14, 0.14)
    p = p[np.linalg.norm(p, axis=-1) > 0.03]
    _, handle, grid = sphere
    look = np.asarray(jax.jit(sdf_lookup)(grid, p))
    np.testing.assert_allclose(look, query_sdf(p, handle), atol=GRID_TOL_SMOOTH + SPHERE_SAG_TOL)
    np.testing.assert_allclose(look, sphere_sdf(p), atol=GRID_TOL_SMOOTH + SPHERE_SAG_TOL)
    _, handle, grid = box
    p = (rng.uniform(-1, 1, size=(4000, 3)) * (HALF + 0.04)).astype(np.float32)  # inside the grid
    look = np.asarray(query_sdf(p, grid))  # impl inferred: "jax"
    np.testing.assert_allclose(look, query_sdf(p, handle, impl="warp"), atol=GRID_TOL_BOX)
    np.testing.assert_allclose(look, box_sdf(p), atol=GRID_TOL_BOX)


def test_lookup_outside_grid_is_positive_upper_bound(sphere):
    _, handle, grid = sphere
    rng = np.random.default_rng(3)
    d = rng.normal(size=(500, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    p = (d * rng.uniform(0.2, 3.0, size=(500, 1))).astype(np.float32)
    look = np.asarray(sdf_lookup(grid, p))
    exact = query_sdf(p, handle)
    assert np.all(look > 0)
    # Triangle inequality: value at the nearest grid point + distance to it bounds the truth.
    assert np.all(look >= exact - GRID_TOL_SMOOTH - SPHERE_SAG_TOL)
    # ... and is not far off for a round object; the overestimate is largest off the grid's
    # corners, where the nearest grid point is farthest from the straight line to the object.
    EXTRAPOLATION_RTOL = 0.25
    np.testing.assert_allclose(look, exact, rtol=EXTRAPOLATION_RTOL, atol=0.01)


def test_lookup_gradient_matches_finite_differences_and_normal(sphere):
    _, _, grid = sphere
    rng = np.random.default_rng(4)
    p = _points(rng, 64, -0.14, 0.14)
    p = p[np.linalg.norm(p, axis=-1) > 0.05]
    f = jax.jit(lambda x: sdf_lookup(grid, x))
    g = np.asarray(jax.jit(jax.vmap(jax.grad(lambda x: sdf_lookup(grid, x))))(p))
    # Central differences in float64 on the same piecewise-trilinear function; h well inside a cell.
    h = 1e-4
    fd = np.stack(
        [
            (np.asarray(f(p + h * e), np.float64) - np.asarray(f(p - h * e), np.float64)) / (2 * h)
            for e in np.eye(3, dtype=np.float32)
        ],
        axis=-1,
    )
    FD_TOL = 0.02  # float32 evaluation noise ~1e-7 / 1e-4 plus rare cell-boundary crossings
    assert np.mean(np.abs(g - fd) < FD_TOL) > 0.97
    normal = p / np.linalg.norm(p, axis=-1, keepdims=True)
    NORMAL_TOL = 0.1  # trilinear gradients of a cone-like SDF on a 1 cm grid
    np.testing.assert_allclose(g, normal, atol=NORMAL_TOL)
    # Outside the grid the gradient points away and has unit length.
    far = np.array([[1.0, 0.5, -0.3]], np.float32)
    gf = np.asarray(jax.grad(lambda x: sdf_lookup(grid, x).sum())(far))
    assert np.all(np.isfinite(gf)) and abs(np.linalg.norm(gf) - 1.0) < 0.05
    assert gf @ far[0] > 0


@pytest.mark.parametrize("kind", ["open_box", "holed_sphere"])
def test_sign_robust_to_non_watertight(kind):
    if kind == "open_box":
        full = trimesh.creation.box(extents=2 * HALF)
        keep = full.face_normals[:, 2] < 0.5  # drop the two +z triangles: a box without a lid
        inside = np.array([[0, 0, 0], [0.03, -0.02, -0.04], [0, 0, 0.03]], np.float32)
    else:
        full = trimesh.creation.icosphere(subdivisions=3, radius=RADIUS)
        keep = full.triangles_center[:, 0] < 0.09  # cut a cap off: a hole of radius ~4 cm
        inside = np.array([[0, 0, 0], [0.05, 0, 0], [-0.06, 0.03, 0.02]], np.float32)
    mesh = trimesh.Trimesh(full.vertices, full.faces[keep], process=False)
    assert not mesh.is_watertight
    handle = WarpMesh(mesh, device="cpu")
    assert np.all(query_sdf(inside, handle) < 0)
    outside = np.array([[0.3, 0, 0], [0, 0, -0.3], [0.1, 0.1, 0.1]], np.float32)
    assert np.all(query_sdf(outside, handle) > 0)
    grid = bake_sdf(handle, voxel_size=VOXEL, padding=0.03)
    assert np.all(np.asarray(sdf_lookup(grid, inside)) < 0)


def test_sphere_clearance_is_distance_minus_radius(box):
    _, handle, grid = box
    centres = np.array([[[0.2, 0, 0], [0, 0.1, 0]], [[0, 0, 0.13], [0.0, 0.0, 0.0]]], np.float32)
    radii = np.array([0.05, 0.01], np.float32)
    want = box_sdf(centres) - radii
    np.testing.assert_allclose(sphere_clearance(centres, radii, handle), want, atol=EXACT_TOL)
    np.testing.assert_allclose(
        np.asarray(sphere_clearance(centres, radii, grid)), want, atol=GRID_TOL_BOX
    )


def test_bad_arguments_raise_config_errors(box):
    mesh, handle, grid = box
    with pytest.raises(ConfigError, match="impl"):
        query_sdf(np.zeros((1, 3)), handle, impl="torch")
    with pytest.raises(ConfigError, match="SDFGrid"):
        query_sdf(np.zeros((1, 3)), handle, impl="jax")
    with pytest.raises(ConfigError, match="voxel_size"):
        bake_sdf(mesh, voxel_size=0.0, device="cpu")
    assert isinstance(jnp.asarray(grid.voxel_size), jax.Array)
