"""Density grid -> marching cubes (scikit-image) -> cleaned trimesh, OBJ export and Chamfer distance."""

from __future__ import annotations

import dataclasses
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh

from opgen_jax.errors import ConfigError

__all__ = [
    "MeshReport",
    "extract_mesh",
    "mesh_report",
    "export_obj",
    "chamfer_distance",
    "default_level",
    "surface_colours",
]


@dataclasses.dataclass(frozen=True)
class MeshReport:
    """Summary of an extracted mesh.

    Attributes:
      is_watertight: every edge shared by exactly two faces (a closed surface).
      n_faces, n_vertices: sizes.
      volume: enclosed volume in m^3 (meaningful only if watertight).
      n_components: connected components before keeping the largest.
    """

    is_watertight: bool
    n_faces: int
    n_vertices: int
    volume: float
    n_components: int = 1

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def default_level(field) -> float:
    """Iso-density of a field's surface: opacity 0.5 over 10% of the scene-box edge.

    A fitted field's density rises over a few millimetres across the true surface; a low
    level puts the mesh at the outer edge of that ramp, which errs on the safe side for
    collision checking (on the test sphere: ~2.5 mm Chamfer, volume within 2%).
    """
    return float(np.log(2.0) / (0.1 * 2.0 * field.cfg.half_size))


def _density_fn_and_bounds(source, bounds):
    from opgen_jax.nerf.field import Field, density

    if isinstance(source, Field):
        c = np.asarray(source.cfg.center, np.float64)
        h = source.cfg.half_size
        b = (c - h, c + h) if bounds is None else bounds
        return (lambda p: np.asarray(density(source, p), np.float64)), b, source
    if not callable(source):
        raise ConfigError("extract_mesh: source must be a nerf Field or a callable density_fn(points)")
    if bounds is None:
        raise ConfigError("extract_mesh: bounds=(lo, hi) is required with a density function")
    return (lambda p: np.asarray(source(p), np.float64)), bounds, None


def extract_mesh(
    source, bounds=None, resolution: int = 128, level: float | None = None, *,
    colors: bool = True, keep_largest: bool = True, fill_cavities: bool = True,
    chunk: int = 2**18,
) -> trimesh.Trimesh:
    """Iso-surface of a density field as a cleaned triangle mesh.

    The grid is padded by one empty voxel on every side so the surface is closed where the
    object touches the bounds; then the largest connected component is kept (floaters go) and
    small holes are filled. `mesh_report(mesh)` summarises the result.

    Args:
      source: a nerf `Field`, or `density_fn(points (P, 3) float) -> (P,)` (high inside).
      bounds: `(lo (3,), hi (3,))` world box; defaults to the field's scene box.
      resolution: grid samples per axis.
      level: iso-value; defaults to `default_level(field)` for a field, required otherwise.
      colors: for a field, set vertex colours from its radiance.
      keep_largest: keep only the largest connected component (by face count).
      fill_cavities: make enclosed low-density pockets solid before meshing. A radiance field
        is unsupervised inside opaque objects, so its interior density is noise; without this
        the interior pockets become inner surfaces, which a collision mesh must not have.
      chunk: points per density call.

    Returns:
      the mesh in world coordinates (metres), faces wound outward.

    Raises:
      ConfigError: bad arguments, or no surface at `level` inside the bounds.
    """
    from skimage import measure

    fn, (lo, hi), field = _density_fn_and_bounds(source, bounds)
    if level is None:
        if field is None:
            raise ConfigError("extract_mesh: level= is required with a density function")
        level = default_level(field)
    if resolution < 4:
        raise ConfigError(f"extract_mesh: resolution={resolution} must be >= 4")
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    axes = [np.linspace(lo[i], hi[i], resolution) for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    vals = np.concatenate([fn(pts[i:i + chunk]) for i in range(0, len(pts), chunk)])
    vol = vals.reshape(resolution, resolution, resolution)
    if not (vol.max() > level > vol.min()):
        raise ConfigError(
            f"extract_mesh: no surface at level={level:g} (density range [{vol.min():g}, "
            f"{vol.max():g}]); lower the level or check the bounds")
    if fill_cavities:
        from scipy import ndimage

        solid = ndimage.binary_fill_holes(vol > level)
        # Raise only the pockets: the outer surface keeps the field's own interpolated values.
        vol = np.where(solid & ~(vol > level), max(2.0 * level, level + 1.0), vol)
    vol = np.pad(vol, 1, constant_values=min(float(vol.min()), level - 1.0))
    spacing = (hi - lo) / (resolution - 1)
    verts, faces, _, _ = measure.marching_cubes(vol, level=level, spacing=tuple(spacing))
    verts = verts - spacing + lo  # undo the one-voxel pad
    mesh = trimesh.Trimesh(verts, faces, process=True)
    n_comp = 1
    if keep_largest:
        parts = mesh.split(only_watertight=False)
        n_comp = len(parts)
        if n_comp > 1:
            mesh = max(parts, key=lambda m: len(m.faces))
    trimesh.repair.fill_holes(mesh)
    trimesh.repair.fix_normals(mesh)
    if colors and field is not None:
        rgb = surface_colours(field, mesh, offset=2.0 * float(spacing.max()))
        rgba = np.concatenate([np.clip(np.rint(rgb * 255), 0, 255), np.full((len(rgb), 1), 255)], 1)
        mesh.visual.vertex_colors = rgba.astype(np.uint8)
    mesh.metadata["n_components"] = n_comp
    return mesh


def surface_colours(field, mesh: trimesh.Trimesh, offset: float, chunk: int = 2**14) -> np.ndarray:
    """What the field (a nerf `Field`) shows at each vertex, seen from outside along the vertex normal: `(V, 3)`.

    The radiance AT a vertex is a poor colour: marching cubes puts vertices where the density is
    still low, where the colour network was never supervised (measured on a mug field: vertex
    radiance averages 0.19 while the field's renders of the object average ~0.5). Instead each
    vertex gets the volume-rendered colour of a ray that starts `offset` outside it and looks
    back along the normal, un-premultiplied by its opacity.
    """
    import jax.numpy as jnp

    from opgen_jax.nerf.render import _render_flat

    n = np.asarray(mesh.vertex_normals, np.float64)
    o = np.asarray(mesh.vertices, np.float64) + offset * n
    rgb, alpha, _ = _render_flat(field, jnp.asarray(o, jnp.float32), jnp.asarray(-n, jnp.float32), chunk)
    bg = np.asarray(field.cfg.background, np.float64)
    rgb, alpha = np.asarray(rgb, np.float64), np.asarray(alpha, np.float64)[:, None]
    # the render is c * alpha + bg * (1 - alpha): recover c where the ray met the surface
    col = (rgb - bg * (1.0 - alpha)) / np.maximum(alpha, 1e-3)
    return np.clip(np.where(alpha > 0.05, col, rgb), 0.0, 1.0)


def mesh_report(mesh: trimesh.Trimesh) -> MeshReport:
    """Watertightness, size and volume of a mesh."""
    return MeshReport(
        is_watertight=bool(mesh.is_watertight), n_faces=int(len(mesh.faces)),
        n_vertices=int(len(mesh.vertices)),
        volume=float(abs(mesh.volume)) if mesh.is_watertight else float("nan"),
        n_components=int(mesh.metadata.get("n_components", 1)),
    )


def export_obj(mesh: trimesh.Trimesh, path: str | os.PathLike) -> Path:
    """Write `mesh` as Wavefront OBJ atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(trimesh.exchange.obj.export_obj(mesh, include_color=True))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def chamfer_distance(mesh_a: trimesh.Trimesh, mesh_b: trimesh.Trimesh, n: int = 20000,
                     seed: int = 0) -> float:
    """Symmetric Chamfer distance: mean of the two mean nearest-neighbour distances (metres).

    Args:
      mesh_a, mesh_b: meshes.
      n: surface points sampled (area-uniform) on each.
      seed: sampling seed.

    Returns:
      `0.5 * (mean_a min_b |a - b| + mean_b min_a |b - a|)`.
    """
    from scipy.spatial import cKDTree

    pa, _ = trimesh.sample.sample_surface(mesh_a, n, seed=seed)
    pb, _ = trimesh.sample.sample_surface(mesh_b, n, seed=seed + 1)
    d_ab, _ = cKDTree(pb).query(pa)
    d_ba, _ = cKDTree(pa).query(pb)
    return float(0.5 * (d_ab.mean() + d_ba.mean()))


DensityFn = Callable[[np.ndarray], np.ndarray]
