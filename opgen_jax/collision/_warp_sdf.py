"""Warp kernels of the collision module: exact signed distances to a triangle mesh, and SDF baking.

Nothing outside this module touches `wp.*`. The wrappers take and return numpy arrays of any batch
shape `(*, 3)` and flatten it into the launch dimension.
"""

from __future__ import annotations

import numpy as np
import trimesh
import warp as wp

__all__ = ["WarpMesh", "default_device", "SIGN_MODES"]

SIGN_MODES = ("winding", "normal")

# Points farther than this from every triangle report +_FAR: beyond any workspace of interest.
_FAR = 1.0e3
# Generalised winding number settings: accuracy 2.0 is warp's default (Barnes-Hut beta); a point
# is inside where the winding number exceeds 0.5, which stays right for meshes with small holes.
_WINDING_ACCURACY = 2.0
_WINDING_THRESHOLD = 0.5


def default_device() -> str:
    """"cuda:0" when warp sees a CUDA device, else "cpu"."""
    wp.init()
    return "cuda:0" if wp.get_cuda_device_count() > 0 else "cpu"


@wp.func
def _signed_distance(mesh: wp.uint64, p: wp.vec3, sign_mode: int) -> float:
    d = float(_FAR)
    if sign_mode == 0:
        q = wp.mesh_query_point_sign_winding_number(
            mesh, p, float(_FAR), float(_WINDING_ACCURACY), float(_WINDING_THRESHOLD)
        )
        if q.result:
            c = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
            d = wp.length(p - c) * q.sign
    else:
        q = wp.mesh_query_point_sign_normal(mesh, p, float(_FAR))
        if q.result:
            c = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
            d = wp.length(p - c) * q.sign
    return d


@wp.kernel
def _points_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    sign_mode: int,
    out: wp.array(dtype=float),
):
    tid = wp.tid()
    out[tid] = _signed_distance(mesh, points[tid], sign_mode)


@wp.kernel
def _grid_kernel(
    mesh: wp.uint64,
    origin: wp.vec3,
    voxel: float,
    sign_mode: int,
    out: wp.array3d(dtype=float),
):
    i, j, k = wp.tid()
    p = origin + wp.vec3(float(i), float(j), float(k)) * voxel
    out[i, j, k] = _signed_distance(mesh, p, sign_mode)


class WarpMesh:
    """Owns a `wp.Mesh` (BVH + winding-number data) of a trimesh on one device.

    Args:
      mesh: the triangle mesh, world coordinates; faces oriented outwards (trimesh convention).
      device: warp device, default "cuda:0" if available else "cpu".
      sign: "winding" (generalised winding number: robust to holes and open meshes) or "normal"
        (sign from the closest face's normal: faster, needs a closed, consistently oriented mesh).
    """

    def __init__(self, mesh: trimesh.Trimesh, device: str | None = None, sign: str = "winding"):
        if sign not in SIGN_MODES:
            from opgen_jax.errors import ConfigError

            raise ConfigError(f"collision sign mode {sign!r} is unknown; use one of {SIGN_MODES}")
        if len(mesh.faces) == 0:
            from opgen_jax.errors import AssetError

            raise AssetError("collision mesh has no faces; pass a non-empty trimesh.Trimesh")
        self.device = device or default_device()
        self.sign = sign
        self._sign_mode = SIGN_MODES.index(sign)
        self.bounds = np.asarray(mesh.bounds, dtype=np.float64)
        # The wp.Mesh keeps references to these buffers, so they must live as long as it does.
        self._points = wp.array(np.asarray(mesh.vertices, np.float32), dtype=wp.vec3, device=self.device)
        self._indices = wp.array(np.asarray(mesh.faces, np.int32).ravel(), dtype=wp.int32, device=self.device)
        self.mesh = wp.Mesh(self._points, self._indices, support_winding_number=(sign == "winding"))

    def query(self, points: np.ndarray) -> np.ndarray:
        """Exact signed distance (m, negative inside) of `(*, 3)` points -> `(*,)` float32."""
        pts = np.asarray(points, dtype=np.float32)
        batch = pts.shape[:-1]
        flat = np.ascontiguousarray(pts.reshape(-1, 3))
        if flat.shape[0] == 0:
            return np.zeros(batch, np.float32)
        wp_pts = wp.array(flat, dtype=wp.vec3, device=self.device)
        out = wp.empty(flat.shape[0], dtype=float, device=self.device)
        wp.launch(
            _points_kernel,
            dim=flat.shape[0],
            inputs=[self.mesh.id, wp_pts, self._sign_mode, out],
            device=self.device,
        )
        return out.numpy().reshape(batch)

    def bake(self, origin: np.ndarray, shape: tuple[int, int, int], voxel_size: float) -> np.ndarray:
        """Signed distances at the grid nodes `origin + (i, j, k) * voxel_size` -> `shape` float32."""
        out = wp.empty(shape, dtype=float, device=self.device)
        wp.launch(
            _grid_kernel,
            dim=shape,
            inputs=[self.mesh.id, wp.vec3(*np.asarray(origin, np.float32)), float(voxel_size), self._sign_mode, out],
            device=self.device,
        )
        return out.numpy()
