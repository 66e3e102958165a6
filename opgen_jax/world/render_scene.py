"""The ground-truth renderer's scene: the target object, extra meshes and their appearance
(texture, vertex or face colours, per face corner) concatenated into one warp BVH mesh on a device.

The appearance model that the kernel applies to these buffers is documented in `render`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import trimesh

from opgen_jax.errors import AssetError, ConfigError
from opgen_jax.world import _warp_render as _wr

__all__ = ["NEUTRAL_GREY", "Scene", "build_scene"]

NEUTRAL_GREY = 0.6


@dataclasses.dataclass(frozen=True, eq=False)
class Scene:
    """A renderable scene: target object, extras and table, already on the warp device.

    Attributes:
      object_mesh: the target object as given (kept for collision, SDF and evaluation code).
      extras: the other meshes (object ids 1, 2, ...).
      table: whether the table square is drawn.
      table_size: side of the table square (metres).
      device: warp device the scene lives on.
      face_object_id: `(F,)` int32 object id of each face of the concatenated mesh (0 = target).
      corner_colors: `(F, 3, 3)` float32 RGB in [0, 1] per face corner.
      corner_uvs: `(F, 3, 2)` float32 UV per face corner (0 where the face is not textured).
      face_texture: `(F,)` int32 index into `textures`, -1 for colour-only faces.
      textures: one float32 `(H, W, 3)` image in [0, 1] per textured mesh, row 0 on top.
      extent: diagonal of the scene's bounding box (metres), sets the shadow-ray offset.
    """

    object_mesh: trimesh.Trimesh
    extras: tuple[trimesh.Trimesh, ...]
    table: bool
    table_size: float
    device: str
    face_object_id: np.ndarray
    corner_colors: np.ndarray
    corner_uvs: np.ndarray
    face_texture: np.ndarray
    textures: tuple[np.ndarray, ...]
    extent: float
    _warp: _wr.WarpScene = dataclasses.field(repr=False)


def _as_image(img, name: str) -> np.ndarray:
    """A PIL image or array -> float32 `(H, W, 3)` in [0, 1]."""
    if hasattr(img, "convert"):  # PIL image, in any mode (P, L, RGBA, ...)
        arr = np.asarray(img.convert("RGB"), dtype=np.float32) / 255.0
    else:
        arr = np.asarray(img)
        scale = 255.0 if arr.dtype == np.uint8 else 1.0
        arr = arr.astype(np.float32) / scale
        if arr.ndim == 2:
            arr = np.repeat(arr[..., None], 3, axis=-1)
        arr = arr[..., :3]
    if arr.ndim != 3 or arr.shape[-1] != 3 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise AssetError(f"{name}: texture image has shape {arr.shape}; expected a non-empty (H, W, 3) image")
    if not np.isfinite(arr).all():
        raise AssetError(f"{name}: texture image has non-finite values")
    return np.ascontiguousarray(arr)


def _appearance(mesh: trimesh.Trimesh, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Per-corner colours `(F, 3, 3)`, per-corner UVs `(F, 3, 2)` and the texture (or None) of a mesh."""
    faces = np.asarray(mesh.faces)
    F = len(faces)
    grey = np.full((F, 3, 3), NEUTRAL_GREY, np.float32)
    no_uv = np.zeros((F, 3, 2), np.float32)
    vis = getattr(mesh, "visual", None)
    if isinstance(vis, trimesh.visual.TextureVisuals):
        mat = vis.material
        image = getattr(mat, "image", None)
        if image is None:
            image = getattr(mat, "baseColorTexture", None)
        uv = None if vis.uv is None else np.asarray(vis.uv, dtype=np.float64)
        if image is not None and uv is not None:
            if uv.ndim != 2 or uv.shape[0] != len(mesh.vertices) or uv.shape[1] < 2:
                raise AssetError(
                    f"{name}: UV array has shape {uv.shape}, expected ({len(mesh.vertices)}, 2) (one UV per vertex)"
                )
            if not np.isfinite(uv).all():
                raise AssetError(f"{name}: UV coordinates contain NaN or inf")
            tex = _as_image(image, name)
            factor = getattr(mat, "baseColorFactor", None)  # glTF: the texture is multiplied by it
            if factor is not None:
                f = np.asarray(factor, np.float32)[:3]
                tex = tex * (f / 255.0 if f.max() > 1.0 else f)
            return grey, uv[:, :2][faces].astype(np.float32), np.ascontiguousarray(tex, dtype=np.float32)
        colour = np.asarray(getattr(mat, "main_color", [153, 153, 153, 255]), np.float32)[:3] / 255.0
        return np.broadcast_to(colour, (F, 3, 3)).astype(np.float32), no_uv, None
    if isinstance(vis, trimesh.visual.ColorVisuals) and vis.kind == "face":
        fc = np.asarray(vis.face_colors, np.float32)[:, :3] / 255.0
        return np.repeat(fc[:, None, :], 3, axis=1), no_uv, None
    if isinstance(vis, trimesh.visual.ColorVisuals) and vis.kind == "vertex":
        vc = np.asarray(vis.vertex_colors, np.float32)[:, :3] / 255.0
        return vc[faces], no_uv, None
    return grey, no_uv, None


def _check_mesh(mesh, name: str) -> None:
    if not isinstance(mesh, trimesh.Trimesh):
        hint = " (load files with trimesh.load(path, force='mesh'))" if isinstance(mesh, trimesh.Scene) else ""
        raise AssetError(f"{name}: expected a trimesh.Trimesh, got {type(mesh).__name__}{hint}")
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.faces)
    if len(v) == 0 or len(f) == 0:
        raise AssetError(f"{name}: mesh is empty ({len(v)} vertices, {len(f)} faces); check the asset file")
    if not np.isfinite(v).all():
        raise AssetError(f"{name}: mesh has {int((~np.isfinite(v)).any(axis=1).sum())} non-finite vertices")
    if f.ndim != 2 or f.shape[1] != 3 or f.min() < 0 or f.max() >= len(v):
        raise AssetError(f"{name}: faces must be (F, 3) indices into the {len(v)} vertices")


def build_scene(
    object_mesh: trimesh.Trimesh,
    extras: Sequence[trimesh.Trimesh] = (),
    *,
    table: bool = True,
    table_size: float = 1.2,
    device: str | None = None,
) -> Scene:
    """Concatenates the target object, extra meshes and their appearance into one warp BVH mesh.

    Args:
      object_mesh: the target object (object id 0, the only one in the mask), world frame, metres.
      extras: further meshes (object ids 1, 2, ... in order), e.g. a drawer body or a bin.
      table: draw the table square at z = 0.
      table_size: side of the table square (metres).
      device: warp device; default "cuda:0" if available, else "cpu".

    Returns:
      The `Scene`.

    Raises:
      AssetError: a mesh is not a Trimesh, is empty, has non-finite vertices, bad faces or bad UVs.
      ConfigError: `table_size` is not positive.
    """
    if not (np.isfinite(table_size) and table_size > 0):
        raise ConfigError(f"table_size must be a positive number of metres, got {table_size!r}")
    meshes = [object_mesh, *extras]
    names = ["object_mesh"] + [f"extras[{i}]" for i in range(len(extras))]
    points, faces, colors, uvs, face_tex, face_obj, textures = [], [], [], [], [], [], []
    n_verts = 0
    for obj_id, (mesh, name) in enumerate(zip(meshes, names, strict=True)):
        _check_mesh(mesh, name)
        f = np.asarray(mesh.faces, dtype=np.int64)
        c, uv, tex = _appearance(mesh, name)
        points.append(np.asarray(mesh.vertices, np.float64))
        faces.append(f + n_verts)
        colors.append(c)
        uvs.append(uv)
        face_obj.append(np.full(len(f), obj_id, np.int32))
        if tex is not None:
            face_tex.append(np.full(len(f), len(textures), np.int32))
            textures.append(tex)
        else:
            face_tex.append(np.full(len(f), -1, np.int32))
        n_verts += len(mesh.vertices)
    pts = np.concatenate(points)
    fcs = np.concatenate(faces)
    corner_colors = np.clip(np.concatenate(colors), 0.0, 1.0).astype(np.float32)
    corner_uvs = np.concatenate(uvs).astype(np.float32)
    face_tex = np.concatenate(face_tex)
    face_obj = np.concatenate(face_obj)
    lo, hi = pts.min(0), pts.max(0)
    if table:
        half = 0.5 * table_size
        lo = np.minimum(lo, [-half, -half, 0.0])
        hi = np.maximum(hi, [half, half, 0.0])
    extent = float(np.linalg.norm(hi - lo)) or 1.0
    device = device or _wr.default_device()
    ws = _wr.upload_scene(pts, fcs, corner_colors, corner_uvs, face_tex, face_obj, textures, device)
    return Scene(
        object_mesh=object_mesh,
        extras=tuple(extras),
        table=bool(table),
        table_size=float(table_size),
        device=device,
        face_object_id=face_obj,
        corner_colors=corner_colors,
        corner_uvs=corner_uvs,
        face_texture=face_tex,
        textures=tuple(textures),
        extent=extent,
        _warp=ws,
    )
