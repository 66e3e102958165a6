"""Ground-truth renderer: Warp ray casting of textured trimesh objects on a table, many cameras at once.

The scene (meshes and appearance buffers on a warp device, `build_scene`) is built in `render_scene`
and re-exported here; the kernels are in `_warp_render`.

Appearance model (documented here because generators and tests rely on it):
  * Colours are used as stored (sRGB values, no gamma); a pixel is
    `albedo * (ambient + (1 - ambient) * max(0, n . light))`, with `n` the geometric face normal
    turned to face the viewer (two-sided, so open meshes look right), and `max(0, .)` set to 0 where
    the optional shadow ray towards the light hits the mesh.
  * Albedo is bilinearly sampled (wrap addressing) from the mesh's own texture for TextureVisuals
    with UVs and an image; barycentric-interpolated vertex colours for ColorVisuals (face colours are
    constant per face); the material's main colour for a texture material without image/UVs; and
    neutral grey (0.6) for a mesh without visuals.
  * Textures are kept per mesh, not packed in an atlas: every face stores the index of its mesh's
    texture (-1 for colour-only faces) and the kernel samples that image, so each texture keeps its
    own wrap addressing.
  * Colours and UVs are stored per face corner, `(F, 3, ...)`, which represents vertex colours,
    face colours and UV seams alike.
  * The table is the square `|x|, |y| <= table_size / 2` of the plane z = 0, a light-wood checker of
    5 cm squares. It receives shadows but does not cast any. It is not part of the mask.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from opgen_jax.errors import ConfigError
from opgen_jax.geometry.cameras import Cameras, Intrinsics, Views
from opgen_jax.geometry.host import quat_to_rotation
from opgen_jax.world import _warp_render as _wr
from opgen_jax.world.render_scene import NEUTRAL_GREY, Scene, build_scene

__all__ = [
    "NEUTRAL_GREY",
    "DEFAULT_LIGHT_DIR",
    "MAX_RAYS_PER_LAUNCH",
    "Scene",
    "RenderOutput",
    "build_scene",
    "render_devices",
    "render_segmented_split",
    "render",
    "render_segmented",
    "render_warp",
]

# Towards the light: from above, a little to the side, so faces of a box shade differently.
DEFAULT_LIGHT_DIR = (0.35, -0.25, 1.0)
MAX_RAYS_PER_LAUNCH = 1 << 24


@dataclasses.dataclass(frozen=True, eq=False)
class RenderOutput:
    """Rendered views.

    Attributes:
      rgb: `(N, H, W, 3)` uint8.
      depth: `(N, H, W)` float32 metres along the camera +z axis, 0 where the ray hits nothing.
      mask: `(N, H, W)` bool, the target object only (not extras, not the table).
      object_id: `(N, H, W)` int32: 0 target, k >= 1 extra k, -2 table, -1 nothing.
    Arrays are numpy from `render`, and warp or jax arrays on the device from `render_warp`.
    """

    rgb: object
    depth: object
    mask: object
    object_id: object

    def to_views(self, cameras: Cameras) -> Views:
        """Packs the renders with their cameras as a `Views` (images, masks, depth)."""
        return Views(images=self.rgb, masks=self.mask, cameras=cameras, depth=self.depth)


def _camera_arrays(cameras: Cameras) -> tuple[np.ndarray, np.ndarray]:
    """`(N, 3, 3)` camera-to-world rotations and `(N, 3)` centres from wxyz_xyz poses."""
    poses = np.asarray(cameras.poses, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] != 7:
        raise ValueError(f"cameras.poses must have shape (N, 7) wxyz_xyz, got {poses.shape}")
    if not np.isfinite(poses).all():
        raise ValueError("cameras.poses contain NaN or inf")
    if len(poses) == 0:
        return np.zeros((0, 3, 3)), np.zeros((0, 3))
    # scipy normalises the quaternions, so slightly denormalised poses from float32 maths are fine.
    R = quat_to_rotation(poses[:, :4])
    return R, poses[:, 4:]


def _check_intrinsics(k: Intrinsics) -> tuple[float, float, float, float, int, int]:
    vals = (float(k.fx), float(k.fy), float(k.cx), float(k.cy))
    if not (np.isfinite(vals).all() and vals[0] > 0 and vals[1] > 0 and k.width > 0 and k.height > 0):
        raise ValueError(f"invalid intrinsics {k.to_dict()}: need positive fx, fy, width, height")
    return (*vals, int(k.width), int(k.height))


def _light(light_dir) -> np.ndarray:
    v = np.asarray(light_dir, np.float64).reshape(-1)
    norm = np.linalg.norm(v) if v.shape == (3,) else 0.0
    if not np.isfinite(norm) or norm < 1e-12:
        raise ConfigError(f"light_dir must be a non-zero 3-vector, got {light_dir!r}")
    return v / norm


def _launch_all(scene, cameras, background, light_dir, ambient, shadows, max_rays) -> tuple:
    """Validates the arguments and uploads the cameras; returns what every launch needs."""
    intr = _check_intrinsics(cameras.intrinsics)
    if not 0.0 <= ambient <= 1.0:
        raise ConfigError(f"ambient must lie in [0, 1], got {ambient!r}")
    bg = np.asarray(background, np.float64).reshape(-1)
    if bg.shape != (3,) or not np.isfinite(bg).all():
        raise ConfigError(f"background must be an (r, g, b) triple in [0, 1], got {background!r}")
    light = _light(light_dir)
    R, t = _camera_arrays(cameras)
    n_pix = intr[4] * intr[5]
    per_launch = max(1, int(max_rays) // n_pix)
    cam_R, cam_t = _wr.upload_cameras(R, t, scene.device) if len(R) else (None, None)
    params = dict(
        intrinsics=intr, background=bg, light=light, ambient=float(ambient),
        table_half=0.5 * scene.table_size if scene.table else None, shadows=shadows,
        eps=1e-5 * scene.extent,
    )
    return intr, len(R), per_launch, cam_R, cam_t, params


def render(
    scene: Scene,
    cameras: Cameras,
    *,
    background: Sequence[float] = (1.0, 1.0, 1.0),
    light_dir: Sequence[float] = DEFAULT_LIGHT_DIR,
    ambient: float = 0.35,
    shadows: bool = True,
    max_rays_per_launch: int = MAX_RAYS_PER_LAUNCH,
) -> RenderOutput:
    """Renders every camera, returning host numpy arrays.

    All cameras go in one kernel launch of `N * H * W` rays (split into launches of at most
    `max_rays_per_launch` rays, whole cameras each, so device memory stays bounded for any N).

    Args:
      scene: from `build_scene`.
      cameras: `N` OpenCV cameras, poses `(N, 7)` wxyz_xyz `T_world_cam`; rays through pixel centres.
      background: RGB in [0, 1] where a ray hits nothing.
      light_dir: `(3,)` direction towards the (directional) light, normalised here.
      ambient: ambient fraction in [0, 1]; the Lambert term gets weight `1 - ambient`.
      shadows: cast one shadow ray per lit hit towards the light.
      max_rays_per_launch: chunk size of the launch (rays).

    Returns:
      `RenderOutput` with `rgb (N, H, W, 3) uint8`, `depth (N, H, W) float32`, `mask (N, H, W) bool`,
      `object_id (N, H, W) int32`.
    """
    intr, N, per_launch, cam_R, cam_t, params = _launch_all(
        scene, cameras, background, light_dir, ambient, shadows, max_rays_per_launch
    )
    W, H = intr[4], intr[5]
    rgb = np.empty((N, H, W, 3), np.uint8)
    depth = np.empty((N, H, W), np.float32)
    ids = np.empty((N, H, W), np.int32)
    if N:
        bufs = _wr.allocate_outputs(min(N, per_launch) * H * W, scene.device)
        for first in range(0, N, per_launch):
            n = min(per_launch, N - first)
            _wr.launch_render(scene._warp, cam_R, cam_t, first, n, 0, outputs=bufs, **params)
            m = n * H * W
            rgb[first:first + n] = _wr.to_numpy(bufs[0])[:m].reshape(n, H, W, 3)
            depth[first:first + n] = _wr.to_numpy(bufs[1])[:m].reshape(n, H, W)
            ids[first:first + n] = _wr.to_numpy(bufs[2])[:m].reshape(n, H, W)
    return RenderOutput(rgb=rgb, depth=depth, mask=ids == 0, object_id=ids)


def _check_fill(fill) -> tuple[int, int, int]:
    v = np.asarray(fill).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.any(v != np.round(v)) or v.min() < 0 or v.max() > 255:
        raise ConfigError(f"fill must be an (r, g, b) triple of integers in [0, 255], got {fill!r}")
    return int(v[0]), int(v[1]), int(v[2])


def render_segmented(
    scene: Scene,
    cameras: Cameras,
    *,
    fill: Sequence[int] = (0, 0, 0),
    light_dir: Sequence[float] = DEFAULT_LIGHT_DIR,
    ambient: float = 0.35,
    shadows: bool = True,
    max_rays_per_launch: int = MAX_RAYS_PER_LAUNCH,
) -> np.ndarray:
    """The target object segmented onto `fill`: `render`'s rgb where its mask holds, `fill` elsewhere.

    Equal to `np.where(out.mask[..., None], out.rgb, fill)` for `out = render(...)` with the same
    arguments, but composed on the device: pixels off the target (extras, table, nothing) are not
    shaded (no shadow ray), depth and ids are not written, and only the rgb (3 B per pixel, instead
    of `render`'s 11) is copied into the returned array, once per launch. The background colour does
    not appear (it is never in the mask), hence no `background` argument.

    Args:
      scene: from `build_scene`.
      cameras: `N` cameras, as for `render`.
      fill: uint8 RGB of the pixels outside the mask (`opgen_jax.demo.SEGMENT_BACKGROUND` is black).
      light_dir, ambient, shadows, max_rays_per_launch: as for `render`.

    Returns:
      `(N, H, W, 3)` uint8 numpy array.
    """
    fill = _check_fill(fill)
    intr, N, per_launch, cam_R, cam_t, params = _launch_all(
        scene, cameras, (0.0, 0.0, 0.0), light_dir, ambient, shadows, max_rays_per_launch
    )
    W, H = intr[4], intr[5]
    rgb = np.empty((N, H, W, 3), np.uint8)
    if N:
        flat = rgb.reshape(-1)
        bufs = _wr.allocate_segmented(min(N, per_launch) * H * W, scene.device)
        for first in range(0, N, per_launch):
            n = min(per_launch, N - first)
            _wr.launch_render(scene._warp, cam_R, cam_t, first, n, 0, outputs=bufs, fill=fill, **params)
            # Queued on the launch's stream: the next launch overwrites the buffer only after it.
            _wr.copy_to_host(flat, bufs[0], first * H * W * 3, n * H * W * 3)
        _wr.synchronize(scene.device)
    return rgb


def render_warp(
    scene: Scene,
    cameras: Cameras,
    *,
    to_jax: bool = True,
    background: Sequence[float] = (1.0, 1.0, 1.0),
    light_dir: Sequence[float] = DEFAULT_LIGHT_DIR,
    ambient: float = 0.35,
    shadows: bool = True,
    max_rays_per_launch: int = MAX_RAYS_PER_LAUNCH,
) -> RenderOutput:
    """As `render`, but the outputs stay on the scene's device (for GPU pipelines).

    The full output is allocated on the device (`N * H * W * 8` bytes); launches are still chunked.
    With `to_jax` the arrays are zero-copy jax arrays (`wp.to_jax`; `mask` is a jax bool array
    computed from `object_id`); otherwise `rgb`, `depth`, `object_id` are warp arrays
    (`(N*H*W, 3)`, `(N*H*W,)`, `(N*H*W,)`) and `mask` is None. Work is queued asynchronously:
    call `block_until_ready` on the jax arrays (or `warp.synchronize`) before timing.

    Args: as `render`, plus `to_jax`.
    """
    intr, N, per_launch, cam_R, cam_t, params = _launch_all(
        scene, cameras, background, light_dir, ambient, shadows, max_rays_per_launch
    )
    W, H = intr[4], intr[5]
    bufs = _wr.allocate_outputs(max(N, 1) * H * W, scene.device)
    for first in range(0, N, per_launch):
        n = min(per_launch, N - first)
        _wr.launch_render(scene._warp, cam_R, cam_t, first, n, first * H * W, outputs=bufs, **params)
    if not to_jax:
        return RenderOutput(rgb=bufs[0], depth=bufs[1], mask=None, object_id=bufs[2])
    m = N * H * W
    rgb = _wr.to_jax(bufs[0])[:m].reshape(N, H, W, 3)
    depth = _wr.to_jax(bufs[1])[:m].reshape(N, H, W)
    ids = _wr.to_jax(bufs[2])[:m].reshape(N, H, W)
    return RenderOutput(rgb=rgb, depth=depth, mask=ids == 0, object_id=ids)


def render_devices(device: str) -> list[str]:
    """Every warp device a render on `device` may be spread over: all CUDA devices when `device`
    is "cuda" or "cuda:0" and the host has several, else `[device]` alone (a CPU, one card, or a
    card named explicitly, such as "cuda:1")."""
    if device not in ("cuda", "cuda:0"):
        return [device]
    import warp as wp

    n = wp.get_cuda_device_count()
    return [f"cuda:{i}" for i in range(n)] if n > 1 else ["cuda:0"]


def render_segmented_split(scenes: Sequence[Scene], cameras: Cameras, **kwargs) -> np.ndarray:
    """`render_segmented` with the cameras split over several copies of one scene.

    The `N` cameras are cut into `len(scenes)` contiguous, near-equal parts; each part is rendered
    on its scene's device from its own thread (warp launches on different devices run at once) and
    the parts are joined in order, so the result equals one `render_segmented` call on any of the
    scenes. With one scene this is `render_segmented` itself.

    Args:
      scenes: the same scene built on each device (`build_scene(..., device=d)` per `render_devices`).
      cameras: `N` cameras.
      **kwargs: `render_segmented`'s options (fill, light_dir, ambient, shadows, max_rays_per_launch).

    Returns:
      `(N, H, W, 3)` uint8 numpy array.
    """
    if not scenes:
        raise ValueError("render_segmented_split: no scenes")
    poses = cameras.poses
    bounds = np.linspace(0, poses.shape[0], len(scenes) + 1).round().astype(int)
    parts = [(sc, int(a), int(b)) for sc, a, b in zip(scenes, bounds[:-1], bounds[1:], strict=True) if b > a]
    if len(parts) <= 1:  # one scene, or fewer cameras than that to split
        return render_segmented(scenes[0], cameras, **kwargs)
    with ThreadPoolExecutor(len(parts)) as pool:
        futures = [pool.submit(render_segmented, sc, Cameras(poses=poses[a:b], intrinsics=cameras.intrinsics), **kwargs)
                   for sc, a, b in parts]
        return np.concatenate([f.result() for f in futures])
