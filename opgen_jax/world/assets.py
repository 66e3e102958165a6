"""Procedural object assets: finely tessellated primitives, CSG union and vertex-colour painting.

An object is a list of `Part`s: a closed primitive mesh placed in the world plus a *painter*, a
function from points and normals in the part's own frame to RGB. `build_mesh` unions the parts
into one watertight mesh (manifold3d via trimesh, so the collision SDF and `contains` see a proper
solid, not overlapping shells) and colours every vertex with the painter of the part whose surface
it lies on. Colours are per vertex, so primitives are tessellated to a few millimetres here: at
the wrist camera's 64x64 pixels that is about one pixel, and it keeps logos and stripes crisp
without UV unwrapping a CSG result.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import trimesh
from scipy.spatial import cKDTree

__all__ = [
    "Painter",
    "Part",
    "hex_rgb",
    "solid",
    "transform",
    "grid_box",
    "revolve",
    "cylinder",
    "capsule",
    "torus",
    "sphere",
    "union",
    "difference",
    "build_mesh",
    "face_colors",
    "textured_bumpy_sphere",
]

Painter = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""`paint(points (N, 3), normals (N, 3)) -> (N, 3)` RGB in [0, 1], both in the part's frame."""

DEFAULT_EDGE = 0.006  # target edge length (m) of the primitives; ~1 px at 64x64 and 30 cm


@dataclasses.dataclass(frozen=True)
class Part:
    """One primitive of an object.

    Attributes:
      mesh: closed mesh in world coordinates.
      paint: the part's painter (see `Painter`), evaluated in the part's frame.
      T_world_part: `(4, 4)` the part's frame; the painter sees `T_world_part^-1 @ p`.
    """

    mesh: trimesh.Trimesh
    paint: Painter
    T_world_part: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(4))


def hex_rgb(code: str) -> np.ndarray:
    """'#rrggbb' -> `(3,)` float RGB in [0, 1]."""
    code = code.lstrip("#")
    return np.array([int(code[i : i + 2], 16) for i in (0, 2, 4)], dtype=np.float64) / 255.0


def solid(color: str | np.ndarray) -> Painter:
    """A painter of one colour."""
    c = hex_rgb(color) if isinstance(color, str) else np.asarray(color, np.float64)

    def paint(p: np.ndarray, n: np.ndarray) -> np.ndarray:
        del n
        return np.broadcast_to(c, p.shape).copy()

    return paint


def transform(rotation_axis_angle: tuple[tuple[float, float, float], float] | None = None,
              translation: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """`(4, 4)` rigid transform from an optional (axis, angle in rad) rotation and a translation."""
    T = np.eye(4)
    if rotation_axis_angle is not None:
        axis, angle = rotation_axis_angle
        T = trimesh.transformations.rotation_matrix(angle, np.asarray(axis, np.float64))
    T[:3, 3] = translation
    return T


def _placed(mesh: trimesh.Trimesh, T: np.ndarray | None) -> trimesh.Trimesh:
    if T is not None:
        mesh.apply_transform(T)
    return mesh


def grid_box(extents, T: np.ndarray | None = None, edge: float = DEFAULT_EDGE) -> trimesh.Trimesh:
    """A box centred at the origin whose faces are regular grids of ~`edge` cells.

    Hand-written because `trimesh.creation.box` has 12 triangles and `subdivide_to_size` refines
    by powers of two along the diagonals, which overshoots the face budget by ~10x.
    """
    ext = np.asarray(extents, np.float64)
    half = ext / 2.0
    verts, faces = [], []
    offset = 0
    for axis in range(3):
        u_ax, v_ax = [a for a in range(3) if a != axis]
        nu = max(1, int(np.ceil(ext[u_ax] / edge)))
        nv = max(1, int(np.ceil(ext[v_ax] / edge)))
        uu, vv = np.meshgrid(np.linspace(-half[u_ax], half[u_ax], nu + 1),
                             np.linspace(-half[v_ax], half[v_ax], nv + 1), indexing="ij")
        idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
        a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
        c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
        quad_faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
        for sign in (-1.0, 1.0):
            v = np.zeros((uu.size, 3))
            v[:, u_ax], v[:, v_ax], v[:, axis] = uu.ravel(), vv.ravel(), sign * half[axis]
            f = quad_faces.copy()
            # Triangles wind u -> v; flip those whose u x v points into the box.
            e_u, e_v = np.eye(3)[u_ax], np.eye(3)[v_ax]
            if np.dot(np.cross(e_u, e_v), np.eye(3)[axis]) * sign < 0:
                f = f[:, ::-1]
            verts.append(v)
            faces.append(f + offset)
            offset += len(v)
    mesh = trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=True)
    mesh.merge_vertices()
    return _placed(mesh, T)


def _resample_polyline(points: np.ndarray, edge: float) -> np.ndarray:
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / edge)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.extend(a + t * (b - a))
    return np.asarray(out)


def revolve(profile_rz, T: np.ndarray | None = None, edge: float = DEFAULT_EDGE,
            sections: int | None = None) -> trimesh.Trimesh:
    """A solid of revolution about local +z from a closed (radius, height) profile polygon.

    Args:
      profile_rz: `(n, 2)` polygon in the (r >= 0, z) half plane; closed automatically.
      T: optional `(4, 4)` placement.
      edge: target edge length along the profile and around the circumference.
      sections: number of angular sections (default: from `edge` at the largest radius).
    """
    p = np.asarray(profile_rz, np.float64)
    if not np.allclose(p[0], p[-1]):
        p = np.concatenate([p, p[:1]])
    p = _resample_polyline(p, edge)
    if sections is None:
        sections = int(np.clip(np.ceil(2 * np.pi * p[:, 0].max() / edge), 24, 128))
    mesh = trimesh.creation.revolve(p, sections=sections)
    if mesh.volume < 0:
        mesh.invert()
    return _placed(mesh, T)


def cylinder(radius: float, height: float, T: np.ndarray | None = None,
             edge: float = DEFAULT_EDGE) -> trimesh.Trimesh:
    """A solid cylinder along local z, centred at the origin."""
    h = height / 2.0
    return revolve([[0.0, -h], [radius, -h], [radius, h], [0.0, h]], T, edge)


def capsule(radius: float, length: float, T: np.ndarray | None = None,
            edge: float = DEFAULT_EDGE) -> trimesh.Trimesh:
    """A capsule along local z centred at the origin; `length` between the hemisphere centres."""
    h = length / 2.0
    a = np.linspace(-np.pi / 2, np.pi / 2, max(6, int(np.ceil(np.pi * radius / edge))) + 1)
    bottom = np.stack([radius * np.cos(a), -h + radius * np.sin(a)], 1)[: len(a) // 2 + 1]
    top = np.stack([radius * np.cos(a), h + radius * np.sin(a)], 1)[len(a) // 2 :]
    prof = np.concatenate([[[0.0, -h - radius]], bottom[1:], top[:-1], [[0.0, h + radius]]])
    return revolve(prof, T, edge)


def torus(major: float, minor: float, T: np.ndarray | None = None,
          edge: float = DEFAULT_EDGE) -> trimesh.Trimesh:
    """A torus about local z (ring in the xy plane)."""
    major_sections = int(np.clip(np.ceil(2 * np.pi * (major + minor) / edge), 24, 128))
    minor_sections = int(np.clip(np.ceil(2 * np.pi * minor / edge), 8, 32))
    mesh = trimesh.creation.torus(major, minor, major_sections=major_sections,
                                  minor_sections=minor_sections)
    return _placed(mesh, T)


def sphere(radius: float, T: np.ndarray | None = None, subdivisions: int = 3) -> trimesh.Trimesh:
    """An icosphere."""
    return _placed(trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius), T)


def union(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """Boolean union (manifold3d), returning one watertight mesh."""
    if len(meshes) == 1:
        return meshes[0].copy()
    return trimesh.boolean.union(meshes, engine="manifold")


def difference(a: trimesh.Trimesh, b: trimesh.Trimesh) -> trimesh.Trimesh:
    """Boolean difference a - b (manifold3d)."""
    return trimesh.boolean.difference([a, b], engine="manifold")


def build_mesh(parts: list[Part], *, seed: int = 0, grain: float = 0.03,
               max_faces: int = 20000) -> trimesh.Trimesh:
    """Unions the parts into one watertight, vertex-coloured mesh.

    Each vertex takes the colour of the part whose surface is nearest (parts earlier in the list
    win ties, so list decals before the bodies they sit on), times a seeded multiplicative grain
    of relative size `grain` (a little high-frequency texture for the radiance field to lock on).

    Args:
      parts: the object's parts, meshes in world coordinates.
      seed: seed of the grain.
      grain: relative amplitude of the grain.
      max_faces: the face budget; exceeding it is a bug in the asset, so it raises.

    Returns:
      A watertight `trimesh.Trimesh` with `ColorVisuals` vertex colours (uint8 RGBA).
    """
    mesh = union([p.mesh for p in parts])
    if len(mesh.faces) > max_faces:
        raise ValueError(f"asset has {len(mesh.faces)} faces, over the budget of {max_faces}")
    if not mesh.is_watertight:
        raise ValueError("asset union is not watertight")
    verts = np.asarray(mesh.vertices)
    normals = np.asarray(mesh.vertex_normals)
    # Union vertices are (almost all) input vertices, so the nearest input sample is at distance
    # 0 on the part a vertex came from; a few surface samples cover vertices created by the cuts.
    dists = np.full((len(parts), len(verts)), np.inf)
    for i, part in enumerate(parts):
        samples, _ = trimesh.sample.sample_surface(part.mesh, 4 * len(part.mesh.faces), seed=seed + i)
        tree = cKDTree(np.concatenate([part.mesh.vertices, samples]))
        dists[i], _ = tree.query(verts)
    owner = np.argmin(dists, axis=0)  # first minimum: earlier parts win ties
    colors = np.zeros_like(verts)
    for i, part in enumerate(parts):
        sel = owner == i
        if not np.any(sel):
            continue
        T_inv = np.linalg.inv(part.T_world_part)
        p_local = verts[sel] @ T_inv[:3, :3].T + T_inv[:3, 3]
        n_local = normals[sel] @ T_inv[:3, :3].T
        colors[sel] = part.paint(p_local, n_local)
    rng = np.random.default_rng(seed)
    colors = colors * (1.0 + grain * rng.standard_normal((len(verts), 1)))
    rgba = np.concatenate([np.clip(colors, 0.0, 1.0) * 255.0, np.full((len(verts), 1), 255.0)], 1)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.round(rgba).astype(np.uint8))
    return mesh


def face_colors(mesh: trimesh.Trimesh) -> np.ndarray:
    """`(F, 3)` float RGB in [0, 1] of each face (mean of its corners), for vertex colours or
    textures alike (textures are sampled at the vertices' UVs by trimesh)."""
    visual = mesh.visual
    if isinstance(visual, trimesh.visual.TextureVisuals):
        visual = visual.to_color()
    vc = np.asarray(visual.vertex_colors, np.float64)[:, :3] / 255.0
    return vc[np.asarray(mesh.faces)].mean(axis=1)


def textured_bumpy_sphere(subdivisions: int = 5) -> trimesh.Trimesh:
    """A bumpy sphere of radius ~5 cm centred 6 cm above the table, with a spherical UV texture
    (checker and gradients): a textured test and benchmark object (subdivisions 5: 20480 faces).

    Args:
      subdivisions: icosphere subdivisions (20 * 4**subdivisions faces).

    Returns:
      A `trimesh.Trimesh` with `TextureVisuals` (UVs and a 512x256 image).
    """
    from PIL import Image

    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.05)
    v = np.asarray(mesh.vertices)
    d = v / np.linalg.norm(v, axis=1, keepdims=True)
    theta = np.arccos(np.clip(d[:, 2], -1, 1))
    phi = np.arctan2(d[:, 1], d[:, 0])
    r = 0.05 * (1.0 + 0.12 * np.sin(3 * theta) * np.cos(4 * phi))
    verts = d * r[:, None] + np.array([0.0, 0.0, 0.06])
    uv = np.stack([(phi + np.pi) / (2 * np.pi), 1.0 - theta / np.pi], axis=1)
    yy, xx = np.mgrid[0:256, 0:512]
    img = np.stack([(xx // 32 + yy // 32) % 2 * 180 + 40, xx / 2, 255 - yy], axis=-1).astype(np.uint8)
    vis = trimesh.visual.TextureVisuals(uv=uv, image=Image.fromarray(img))
    return trimesh.Trimesh(verts, mesh.faces, visual=vis, process=False)
