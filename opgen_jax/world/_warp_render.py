"""Warp kernels of the ground-truth renderer: one ray per pixel of every camera in one launch.

Nothing outside this module touches `wp.*`; `render.py` hands it plain numpy arrays and gets back
warp arrays (or numpy copies) of the outputs.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import warp as wp

__all__ = [
    "HIT_NONE",
    "HIT_TABLE",
    "WarpScene",
    "default_device",
    "upload_scene",
    "upload_cameras",
    "allocate_outputs",
    "allocate_segmented",
    "launch_render",
    "copy_to_host",
    "to_numpy",
    "to_jax",
    "synchronize",
    "device_name",
]

# Per-pixel hit codes written to `out_id`; mesh hits write their object id (0 = target, 1.. extras).
HIT_NONE = -1
HIT_TABLE = -2

# Procedural table: light-wood checker of 5 cm squares, so camera motion over it is visible.
_TABLE_SQUARE = 0.05
_TABLE_LIGHT = wp.constant(wp.vec3(0.84, 0.70, 0.52))
_TABLE_DARK = wp.constant(wp.vec3(0.68, 0.52, 0.36))


def default_device() -> str:
    """"cuda:0" when warp sees a CUDA device, else "cpu"."""
    wp.init()
    return "cuda:0" if wp.get_cuda_device_count() > 0 else "cpu"


@dataclasses.dataclass(eq=False)
class WarpScene:
    """Device-side scene: the BVH mesh and the appearance buffers it indexes (refs kept alive)."""

    device: str
    mesh: wp.Mesh
    points: wp.array
    indices: wp.array
    corner_colors: wp.array  # (3F,) vec3, per face corner
    corner_uvs: wp.array  # (3F,) vec2, per face corner
    face_tex: wp.array  # (F,) int32 texture index, -1 = use corner colours
    face_obj: wp.array  # (F,) int32 object id
    texels: wp.array  # (sum H*W,) vec3, all textures flattened one after another
    tex_offset: wp.array  # (T,) int32 first texel of each texture
    tex_width: wp.array  # (T,) int32
    tex_height: wp.array  # (T,) int32


def upload_scene(
    points: np.ndarray,
    faces: np.ndarray,
    corner_colors: np.ndarray,
    corner_uvs: np.ndarray,
    face_tex: np.ndarray,
    face_obj: np.ndarray,
    textures: list[np.ndarray],
    device: str,
) -> WarpScene:
    """Copies a validated, concatenated scene to `device` and builds its BVH.

    Args:
      points: `(V, 3)` float vertex positions.
      faces: `(F, 3)` int vertex indices.
      corner_colors: `(F, 3, 3)` float RGB in [0, 1] per face corner.
      corner_uvs: `(F, 3, 2)` float UV per face corner.
      face_tex: `(F,)` int texture index into `textures`, -1 where the face uses corner colours.
      face_obj: `(F,)` int object id.
      textures: list of `(H, W, 3)` float32 images in [0, 1], row 0 at the top.
      device: warp device string.
    """
    wp.init()
    pts = wp.array(np.ascontiguousarray(points, dtype=np.float32), dtype=wp.vec3, device=device)
    idx = wp.array(np.ascontiguousarray(faces, dtype=np.int32).reshape(-1), dtype=wp.int32, device=device)
    mesh = wp.Mesh(points=pts, indices=idx)
    if textures:
        sizes = [t.shape[0] * t.shape[1] for t in textures]
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int32)
        flat = np.concatenate([t.reshape(-1, 3) for t in textures]).astype(np.float32)
        widths = np.array([t.shape[1] for t in textures], dtype=np.int32)
        heights = np.array([t.shape[0] for t in textures], dtype=np.int32)
    else:  # warp wants non-empty buffers; a 1-texel dummy is never indexed (face_tex is all -1)
        offsets = np.zeros(1, np.int32)
        flat = np.zeros((1, 3), np.float32)
        widths = heights = np.ones(1, np.int32)
    return WarpScene(
        device=device,
        mesh=mesh,
        points=pts,
        indices=idx,
        corner_colors=wp.array(np.ascontiguousarray(corner_colors, np.float32).reshape(-1, 3), dtype=wp.vec3,
                               device=device),
        corner_uvs=wp.array(np.ascontiguousarray(corner_uvs, np.float32).reshape(-1, 2), dtype=wp.vec2,
                            device=device),
        face_tex=wp.array(np.ascontiguousarray(face_tex, np.int32), dtype=wp.int32, device=device),
        face_obj=wp.array(np.ascontiguousarray(face_obj, np.int32), dtype=wp.int32, device=device),
        texels=wp.array(flat, dtype=wp.vec3, device=device),
        tex_offset=wp.array(offsets, dtype=wp.int32, device=device),
        tex_width=wp.array(widths, dtype=wp.int32, device=device),
        tex_height=wp.array(heights, dtype=wp.int32, device=device),
    )


def upload_cameras(rotations: np.ndarray, positions: np.ndarray, device: str) -> tuple[wp.array, wp.array]:
    """`(N, 3, 3)` camera-to-world rotations and `(N, 3)` camera centres -> warp arrays."""
    R = wp.array(np.ascontiguousarray(rotations, np.float32), dtype=wp.mat33, device=device)
    t = wp.array(np.ascontiguousarray(positions, np.float32), dtype=wp.vec3, device=device)
    return R, t


def allocate_outputs(n_rays: int, device: str) -> tuple[wp.array, wp.array, wp.array]:
    """Uninitialised `rgb (n, 3) uint8`, `depth (n,) float32`, `ids (n,) int32` (every ray writes all)."""
    rgb = wp.empty((n_rays, 3), dtype=wp.uint8, device=device)
    depth = wp.empty(n_rays, dtype=wp.float32, device=device)
    ids = wp.empty(n_rays, dtype=wp.int32, device=device)
    return rgb, depth, ids


def allocate_segmented(n_rays: int, device: str) -> tuple[wp.array, wp.array, wp.array]:
    """Outputs of a segmented launch: `rgb (n, 3) uint8`, plus 1-element depth and ids arrays that
    only fill the kernel's argument slots (a segmented launch writes neither)."""
    rgb = wp.empty((n_rays, 3), dtype=wp.uint8, device=device)
    return rgb, wp.empty(1, dtype=wp.float32, device=device), wp.empty(1, dtype=wp.int32, device=device)


@wp.func
def _texel(texels: wp.array(dtype=wp.vec3), offset: int, w: int, h: int, x: int, y: int) -> wp.vec3:
    # Wrap addressing; the double modulo keeps negative indices positive whatever `%` rounds to.
    xi = ((x % w) + w) % w
    yi = ((y % h) + h) % h
    return texels[offset + yi * w + xi]


@wp.func
def _sample_texture(
    texels: wp.array(dtype=wp.vec3), offset: int, w: int, h: int, uv: wp.vec2
) -> wp.vec3:
    # Bilinear between texel centres; UV origin bottom-left (OpenGL/trimesh), image row 0 on top.
    px = uv[0] * float(w) - 0.5
    py = (1.0 - uv[1]) * float(h) - 0.5
    fx = wp.floor(px)
    fy = wp.floor(py)
    ax = px - fx
    ay = py - fy
    x0 = int(fx)
    y0 = int(fy)
    c00 = _texel(texels, offset, w, h, x0, y0)
    c10 = _texel(texels, offset, w, h, x0 + 1, y0)
    c01 = _texel(texels, offset, w, h, x0, y0 + 1)
    c11 = _texel(texels, offset, w, h, x0 + 1, y0 + 1)
    top = c00 * (1.0 - ax) + c10 * ax
    bottom = c01 * (1.0 - ax) + c11 * ax
    return top * (1.0 - ay) + bottom * ay


@wp.func
def _table_albedo(x: float, y: float) -> wp.vec3:
    i = int(wp.floor(x / _TABLE_SQUARE)) + int(wp.floor(y / _TABLE_SQUARE))
    if (i % 2) == 0:
        return _TABLE_LIGHT
    return _TABLE_DARK


@wp.func
def _to_u8(c: float) -> wp.uint8:
    return wp.uint8(int(wp.clamp(c * 255.0 + 0.5, 0.0, 255.0)))


@wp.kernel
def _render_kernel(
    mesh_id: wp.uint64,
    corner_colors: wp.array(dtype=wp.vec3),
    corner_uvs: wp.array(dtype=wp.vec2),
    face_tex: wp.array(dtype=wp.int32),
    face_obj: wp.array(dtype=wp.int32),
    texels: wp.array(dtype=wp.vec3),
    tex_offset: wp.array(dtype=wp.int32),
    tex_width: wp.array(dtype=wp.int32),
    tex_height: wp.array(dtype=wp.int32),
    cam_rot: wp.array(dtype=wp.mat33),
    cam_pos: wp.array(dtype=wp.vec3),
    cam_first: int,
    out_first: int,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    width: int,
    height: int,
    background: wp.vec3,
    light: wp.vec3,
    ambient: float,
    table: int,
    table_half: float,
    shadows: int,
    eps: float,
    max_t: float,
    segment: int,
    fill: wp.vec3i,
    out_rgb: wp.array2d(dtype=wp.uint8),
    out_depth: wp.array(dtype=wp.float32),
    out_id: wp.array(dtype=wp.int32),
):
    tid = wp.tid()
    n_pix = width * height
    cam = cam_first + tid / n_pix
    p = tid % n_pix
    row = p / width
    col = p % width
    # Un-normalised direction with camera-frame z = 1: the hit parameter t is then the depth along +z.
    d_cam = wp.vec3((float(col) + 0.5 - cx) / fx, (float(row) + 0.5 - cy) / fy, 1.0)
    o = cam_pos[cam]
    d = cam_rot[cam] * d_cam

    t_best = max_t
    kind = int(HIT_NONE)
    # The table is a finite square in the plane z = 0, intersected analytically.
    if table != 0 and wp.abs(d[2]) > 1.0e-12:
        tt = -o[2] / d[2]
        if tt > 0.0:
            xt = o + tt * d
            if wp.abs(xt[0]) <= table_half and wp.abs(xt[1]) <= table_half:
                t_best = tt
                kind = int(HIT_TABLE)

    q = wp.mesh_query_ray(mesh_id, o, d, t_best)
    if q.result:
        t_best = q.t
        kind = face_obj[q.face]
    # Segmented launch: only the target's pixels are shaded (no shadow ray elsewhere); the rest get
    # `fill`, and neither depth nor ids are written.
    if segment != 0 and kind != 0:
        out_rgb[out_first + tid, 0] = wp.uint8(fill[0])
        out_rgb[out_first + tid, 1] = wp.uint8(fill[1])
        out_rgb[out_first + tid, 2] = wp.uint8(fill[2])
        return

    albedo = background
    n = wp.vec3(0.0, 0.0, 1.0)
    depth = 0.0
    if q.result:
        f = q.face
        # warp's barycentrics: u weights the face's first vertex, v the second, 1-u-v the third.
        b0 = q.u
        b1 = q.v
        b2 = 1.0 - q.u - q.v
        tex = face_tex[f]
        if tex >= 0:
            uv = corner_uvs[3 * f] * b0 + corner_uvs[3 * f + 1] * b1 + corner_uvs[3 * f + 2] * b2
            albedo = _sample_texture(texels, tex_offset[tex], tex_width[tex], tex_height[tex], uv)
        else:
            albedo = corner_colors[3 * f] * b0 + corner_colors[3 * f + 1] * b1 + corner_colors[3 * f + 2] * b2
        n = q.normal
    elif kind == HIT_TABLE:
        xt = o + t_best * d
        albedo = _table_albedo(xt[0], xt[1])

    c = background
    if kind != HIT_NONE:
        depth = t_best
        # Two-sided: face the normal towards the viewer so open (non-watertight) meshes shade right.
        if wp.dot(n, d) > 0.0:
            n = -n
        ndl = wp.max(wp.dot(n, light), 0.0)
        if shadows != 0 and ndl > 0.0:
            start = o + t_best * d + n * eps
            if wp.mesh_query_ray_anyhit(mesh_id, start, light, max_t):
                ndl = 0.0
        c = albedo * (ambient + (1.0 - ambient) * ndl)
    if segment == 0:
        out_depth[out_first + tid] = depth
        out_id[out_first + tid] = kind
    out_rgb[out_first + tid, 0] = _to_u8(c[0])
    out_rgb[out_first + tid, 1] = _to_u8(c[1])
    out_rgb[out_first + tid, 2] = _to_u8(c[2])


def launch_render(
    scene: WarpScene,
    cam_rot: wp.array,
    cam_pos: wp.array,
    cam_first: int,
    n_cams: int,
    out_first: int,
    intrinsics: tuple[float, float, float, float, int, int],
    background: np.ndarray,
    light: np.ndarray,
    ambient: float,
    table_half: float | None,
    shadows: bool,
    eps: float,
    outputs: tuple[wp.array, wp.array, wp.array],
    fill: tuple[int, int, int] | None = None,
) -> None:
    """Renders cameras `[cam_first, cam_first + n_cams)` in one launch of `n_cams * H * W` threads.

    Args:
      scene: uploaded scene.
      cam_rot, cam_pos: `(N,)` mat33 / vec3 warp arrays of all cameras (camera-to-world).
      cam_first, n_cams: the camera range of this launch.
      out_first: flat ray index in `outputs` where this launch's first ray is written.
      intrinsics: `(fx, fy, cx, cy, W, H)`.
      background: `(3,)` RGB in [0, 1].
      light: `(3,)` unit vector towards the light.
      ambient: ambient term in [0, 1]; the diffuse weight is `1 - ambient`.
      table_half: half side of the table square, or None for no table.
      shadows: cast one shadow ray per lit hit (the object shadows itself and the table).
      eps: shadow-ray offset along the normal (metres).
      outputs: `(rgb, depth, ids)` from `allocate_outputs`, or from `allocate_segmented` with `fill`.
      fill: segmented launch: every pixel but the target's (object id 0) gets this uint8 RGB, and
        depth and ids are not written; None renders everything.
    """
    fx, fy, cx, cy, W, H = intrinsics
    rgb, depth, ids = outputs
    wp.launch(
        _render_kernel,
        dim=n_cams * W * H,
        inputs=[
            scene.mesh.id, scene.corner_colors, scene.corner_uvs, scene.face_tex, scene.face_obj,
            scene.texels, scene.tex_offset, scene.tex_width, scene.tex_height,
            cam_rot, cam_pos, int(cam_first), int(out_first),
            float(fx), float(fy), float(cx), float(cy), int(W), int(H),
            wp.vec3(*[float(x) for x in background]), wp.vec3(*[float(x) for x in light]), float(ambient),
            int(table_half is not None), float(table_half or 0.0), int(bool(shadows)), float(eps), 1.0e6,
            int(fill is not None), wp.vec3i(*(fill or (0, 0, 0))),
        ],
        outputs=[rgb, depth, ids],
        device=scene.device,
    )


def copy_to_host(dst: np.ndarray, src: wp.array, dst_offset: int, count: int) -> None:
    """Queues a copy of the first `count` elements of the contiguous uint8 warp array `src` into the
    flat, contiguous uint8 numpy array `dst` from element `dst_offset` (asynchronous from a CUDA
    device: `synchronize` before reading `dst`)."""
    host = wp.array(dst, dtype=wp.uint8, device="cpu", copy=False)
    wp.copy(host, src, dest_offset=int(dst_offset), src_offset=0, count=int(count))


def to_numpy(a: wp.array) -> np.ndarray:
    """Host numpy view/copy of a warp array (a view on CPU, a copy from CUDA)."""
    return a.numpy()


def to_jax(a: wp.array):
    """Zero-copy jax array of a warp array (same device)."""
    return wp.to_jax(a)


def device_name(device: str) -> str:
    """Human-readable name of a warp device (the GPU model, or the CPU)."""
    wp.init()
    return str(wp.get_device(device).name)


def synchronize(device: str) -> None:
    """Waits for all work queued on `device`."""
    wp.synchronize_device(device)
