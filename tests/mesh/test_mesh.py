"""Marching cubes on analytic densities, component cleaning, OBJ export and Chamfer distance."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from opgen_jax.errors import ConfigError
from opgen_jax.mesh import chamfer_distance, export_obj, extract_mesh, mesh_report

C = np.array([0.01, -0.02, 0.05])
R = 0.05
BOUNDS = (C - 0.08, C + 0.08)


def sphere_density(p, c=C, r=R):
    # Smooth step across the surface: 1 inside, 0 outside, 0.5 exactly at radius r.
    return 1.0 / (1.0 + np.exp((np.linalg.norm(p - c, axis=-1) - r) / 0.002))


def test_sphere_watertight_and_radius():
    mesh = extract_mesh(sphere_density, BOUNDS, resolution=64, level=0.5)
    rep = mesh_report(mesh)
    assert rep.is_watertight and rep.n_components == 1
    radii = np.linalg.norm(mesh.vertices - C, axis=1)
    # tolerance: marching cubes' linear interpolation error, well under one voxel (2.5 mm)
    assert abs(radii.mean() - R) < 2e-4 and radii.std() < 5e-4
    assert rep.volume == pytest.approx(4.0 / 3.0 * np.pi * R**3, rel=0.02)
    # outward winding: positive signed volume
    assert mesh.volume > 0


def test_keeps_largest_component():
    def two(p):
        return np.maximum(sphere_density(p), sphere_density(p, c=C + [0.0, 0.066, 0.0], r=0.01))

    mesh = extract_mesh(two, (C - 0.08, C + 0.08), resolution=64, level=0.5)
    assert mesh.metadata["n_components"] == 2
    assert np.linalg.norm(mesh.vertices - C, axis=1).max() < R + 1e-3


def test_surface_touching_bounds_is_closed():
    # bounds cut the sphere: the one-voxel pad must close it
    lo, hi = C - 0.08, C + 0.08
    lo[2] = C[2] - 0.03
    mesh = extract_mesh(sphere_density, (lo, hi), resolution=48, level=0.5)
    assert mesh_report(mesh).is_watertight
    assert mesh.vertices[:, 2].min() == pytest.approx(lo[2], abs=1e-3)


def test_errors():
    with pytest.raises(ConfigError, match="bounds"):
        extract_mesh(sphere_density)
    with pytest.raises(ConfigError, match="level"):
        extract_mesh(sphere_density, BOUNDS)
    with pytest.raises(ConfigError, match="no surface"):
        extract_mesh(sphere_density, BOUNDS, resolution=16, level=2.0)


def test_export_obj_atomic_roundtrip(tmp_path):
    mesh = extract_mesh(sphere_density, BOUNDS, resolution=32, level=0.5)
    out = export_obj(mesh, tmp_path / "mesh" / "object.obj")
    assert sorted(p.name for p in out.parent.iterdir()) == ["object.obj"]  # no temp file left
    back = trimesh.load(out, force="mesh", process=False)
    assert len(back.faces) == len(mesh.faces)
    np.testing.assert_allclose(np.sort(back.vertices, 0), np.sort(mesh.vertices, 0), atol=1e-6)


def test_chamfer_closed_forms():
    a = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    b = trimesh.creation.icosphere(subdivisions=4, radius=0.06)
    # concentric spheres: every nearest distance is ~|r1 - r2| (facets add < 0.1 mm)
    assert chamfer_distance(a, b, n=5000) == pytest.approx(0.01, abs=2e-4)
    # same surface: only the sampling gap, about half the spacing of n random points (2.5 mm)
    spacing = np.sqrt(a.area / 5000)
    assert chamfer_distance(a, a.copy(), n=5000) < 0.7 * spacing
    shifted = a.copy()
    shifted.apply_translation([0.2, 0.0, 0.0])
    assert chamfer_distance(a, shifted, n=2000) > 0.1
