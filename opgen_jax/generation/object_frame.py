"""Object-centred camera geometry for generators with a fixed camera model (EscherNet, Zero123++).

Such generators were trained on renders whose cameras look at the object's centre with one fixed
focal length; the demo's wrist frames look anywhere, at another focal length. The exact bridge is a
rotation about each camera's own centre: re-aiming a camera at the object and changing its
intrinsics maps pixels by a homography (no parallax, no depth needed), so a demo frame becomes the
frame a generator-style camera at the same place would have taken, and a generated view keeps its
true pose and intrinsics.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from opgen_jax.errors import GeneratorError
from opgen_jax.generation.protocol import cam_to_world
from opgen_jax.geometry import Intrinsics, Views

__all__ = [
    "run_model",
    "aim_point",
    "object_center",
    "angular_radius",
    "bounding_radius",
    "aimed_c2w",
    "pose7",
    "reaim",
    "half_fov",
]


def aim_point(c2w: np.ndarray) -> np.ndarray | None:
    """The point nearest (least squares) to the optical axes of `(N, 4, 4)` OpenCV cameras, or None
    when the axes do not fix one (fewer than two cameras, or all axes parallel)."""
    c2w = np.asarray(c2w, np.float64)
    if len(c2w) < 2:
        return None
    o, d = c2w[:, :3, 3], c2w[:, :3, 2]
    P = np.eye(3)[None] - d[:, :, None] * d[:, None, :]  # projectors orthogonal to each axis
    A, b = P.sum(0), np.einsum("nij,nj->i", P, o)
    if np.linalg.cond(A) > 1e8:
        return None
    return np.linalg.solve(A, b)


def object_center(inputs: Views, queries_c2w: np.ndarray) -> np.ndarray:
    """The object centre a generator works around, from what it is given: the point the query
    cameras look at (the stage aims them at the demo's object centre), else the point the input
    cameras look at.

    Raises:
      GeneratorError: neither set of cameras fixes a point.
    """
    c = aim_point(queries_c2w)
    if c is None:
        c = aim_point(cam_to_world(np.asarray(inputs.cameras.poses)))
    if c is None:
        raise GeneratorError("cannot locate the object: give at least two query or input cameras that look at it")
    return c


def half_fov(intrinsics: Intrinsics) -> float:
    """Half the smaller field of view (radians) of centred intrinsics."""
    return float(min(np.arctan(0.5 * intrinsics.width / intrinsics.fx), np.arctan(0.5 * intrinsics.height / intrinsics.fy)))


def angular_radius(views: Views, center: np.ndarray) -> np.ndarray:
    """`(N,)` radians: per view, the largest angle between the ray to `center` and a ray through the
    object mask: through the mask pixels' centres, plus half a pixel (where the object's edge lies on
    average, so the estimate does not grow with the pixel size). 0 where the mask is empty."""
    intr = views.cameras.intrinsics
    c2w = cam_to_world(np.asarray(views.cameras.poses))
    masks = np.asarray(views.masks, bool)
    out = np.zeros(len(masks))
    for i, m in enumerate(masks):
        v, u = np.nonzero(m)
        if not len(u):
            continue
        uu, vv = u + 0.5, v + 0.5  # pixel centres, continuous coordinates
        rays = np.stack([(uu - intr.cx) / intr.fx, (vv - intr.cy) / intr.fy, np.ones_like(uu)], 1)
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        to_c = c2w[i, :3, :3].T @ (np.asarray(center, np.float64) - c2w[i, :3, 3])
        to_c /= np.linalg.norm(to_c)
        out[i] = float(np.arccos(np.clip(rays @ to_c, -1.0, 1.0)).max()) + 0.5 / min(intr.fx, intr.fy)
    return out


def bounding_radius(views: Views, center: np.ndarray) -> float:
    """Radius (m) of a sphere about `center` that holds the object as the masks show it: the largest
    `d_i sin(angular radius_i)` over the views (exact for a sphere; the widest view of an elongated
    object sets it)."""
    d = np.linalg.norm(np.asarray(views.cameras.poses, np.float64)[:, 4:7] - np.asarray(center), axis=1)
    th = np.minimum(angular_radius(views, center), 0.5 * np.pi)
    return float(np.max(d * np.sin(th))) if len(d) else 0.0


def aimed_c2w(positions: np.ndarray, center: np.ndarray) -> np.ndarray:
    """`(N, 4, 4)` OpenCV camera-to-world matrices at `positions` looking at `center`, without roll
    (world +z appears upwards), as generators' training cameras are (Blender's TRACK_TO with UP_Y).

    Hand-written in numpy rather than `geometry.look_at` because the conversions here are float64.
    """
    p = np.asarray(positions, np.float64).reshape(-1, 3)
    z = np.asarray(center, np.float64)[None] - p
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    up = np.array([0.0, 0.0, 1.0])
    x = np.cross(z, up)
    bad = np.linalg.norm(x, axis=1) < 1e-9  # looking straight down or up: world +y as reference
    x[bad] = np.cross(z[bad], np.array([0.0, 1.0, 0.0]))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    T = np.tile(np.eye(4), (len(p), 1, 1))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3] = x, y, z, p
    return T


def pose7(c2w: np.ndarray) -> np.ndarray:
    """`(N, 4, 4)` camera-to-world -> `(N, 7)` wxyz_xyz float64."""
    c2w = np.asarray(c2w, np.float64).reshape(-1, 4, 4)
    q = Rotation.from_matrix(c2w[:, :3, :3]).as_quat(scalar_first=True)
    return np.concatenate([q, c2w[:, :3, 3]], axis=1)


def _pixel_shift() -> np.ndarray:
    # continuous pixel coordinates (centres at +0.5, ours) from OpenCV's integer-centred ones
    return np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]])


def reaim(
    image: np.ndarray, mask: np.ndarray, K_src: Intrinsics, R_src: np.ndarray, K_dst: Intrinsics,
    R_dst: np.ndarray, background=(255, 255, 255),
) -> tuple[np.ndarray, np.ndarray]:
    """The image a camera at the same centre with rotation `R_dst` and intrinsics `K_dst` sees.

    Exact for a pure rotation: `x_dst ~ K_dst R_dst^T R_src K_src^-1 x_src`. The object is composited
    over `background` first; pixels the source never saw are background.

    Args:
      image: `(H, W, 3)` uint8. mask: `(H, W)` bool object mask.
      K_src, K_dst: intrinsics. R_src, R_dst: `(3, 3)` camera-to-world rotations (OpenCV axes).

    Returns:
      `(K_dst.height, K_dst.width, 3)` uint8 and the warped mask (bool).
    """
    H = K_dst.as_matrix() @ np.asarray(R_dst).T @ np.asarray(R_src) @ np.linalg.inv(K_src.as_matrix())
    S = _pixel_shift()
    H_int = np.linalg.inv(S) @ H @ S
    size = (int(K_dst.width), int(K_dst.height))
    bg = np.asarray(background, np.uint8)
    rgb = np.where(np.asarray(mask, bool)[..., None], np.asarray(image, np.uint8), bg)
    out = cv2.warpPerspective(rgb, H_int, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                              borderValue=tuple(int(b) for b in bg))
    m = cv2.warpPerspective(np.asarray(mask, np.float32), H_int, size, flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=0.0) >= 0.5
    out = np.where(m[..., None], out, bg)
    return out, m


def run_model(cmd: list[str], *, name: str, key: str, timeout_s: float, cwd=None, env=None):
    """Runs an external generator's inference (`cmd`, in its own Python environment) and returns
    the finished `subprocess.CompletedProcess`.

    Args:
      cmd: the command line; `cmd[0]` is the interpreter (`generator.<key>.python`).
      name: the model's name in messages ("EscherNet").
      key: its config key (`eschernet`), named in the hints.
      timeout_s: seconds before it is stopped.
      cwd, env: as `subprocess.run`'s.

    Raises:
      GeneratorError: the interpreter is missing, it timed out, or it exited non-zero (with the
        end of its output, and a hint where a package was missing).
    """
    import subprocess

    try:
        proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout_s)
    except FileNotFoundError as e:
        raise GeneratorError(f"generator.{key}.python={cmd[0]!r} not found: {e}") from e
    except subprocess.TimeoutExpired as e:
        raise GeneratorError(f"{name} timed out after {timeout_s} s (generator.{key}.timeout_s)") from e
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout or "").strip()[-2000:]
        hint = (f"\nhint: set generator.{key}.python to the interpreter of {name}'s environment"
                if "No module named" in tail else "")
        raise GeneratorError(f"{name} ({' '.join(cmd[:2])} ...) exited with status {proc.returncode}:\n{tail}{hint}")
    return proc
