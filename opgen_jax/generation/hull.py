"""`hull`: completion from the input frames by space carving, a table/workspace prior and symmetry.

RGB only by default, as the paper's method (its depth images are "only used for another
baseline", OP-PCD): the inputs' masks, colours, poses and intrinsics, and an object centre
estimated from the masks (`opgen_jax.generation.centre`). It never reads the true object.
Over 400 lines: carving, the symmetry completions and the revolve fit are one algorithm whose steps
share the voxel grid and its cameras; split, each part would need the whole state passed around.

1. Carve a voxel grid (the workspace cube around the object centre): a voxel survives if, in every
   input view where it is in frame, it projects inside the (slightly dilated) object mask and,
   only with the documented option `use_depth` (RGB-D inputs, off by default), not in front of the
   observed surface (free space). Voxels below the table (z < 0) or never in frame are empty.
2. Symmetry completion. Five frames from one side leave the back unconstrained: the carve extends
   behind the object along the viewing rays, while the seen side is pinned by masks and depth.
   "revolve" (default) keeps the solid of revolution about a vertical axis (fitted: the axis near
   the centre whose solid keeps the most of the carve) made of the rings filled all round, so the
   tight seen side bounds the unseen one; "mirror_view" intersects the carve with its mirror image
   through the vertical plane through the centre facing the mean view direction; "mirror_side"
   mirrors left-right; "none" keeps the raw carve. With `use_depth`, voxels holding observed depth
   points are then put back (`keep_observed`): what the depth saw is there, symmetric or not.
   On the six built-in tasks at 64 px, revolve beats the mirror on the opposite side's SSIM and on
   Chamfer distance for every object, including non-round ones (the kept observed voxels carry their
   shape); for a long horizontal object (the drill) the unseen core it adds is a disc, not the part.
3. Marching cubes (scikit-image) on the smoothed occupancy, largest component, then vertex colours
   back-projected from the input views where the vertex is visible (z-buffer of the hull itself,
   rendered with the GT renderer), weighted by how frontally each view sees it. With `relight`, the
   input colours are first divided by the hull's own shading at the inputs (the hull rendered white
   under the scene's light, self-shadows included), giving albedo. Unseen vertices take the mean
   seen colour of their ring about the axis (revolve), else of the seen vertices near their mirror
   image: a smooth guess, since a sharp pattern copied to the wrong place costs more SSIM.
4. Render the coloured mesh at the queries with the GT renderer: relit under the scene's light
   (albedo; surfaces facing away from the light darken as on the real object), or unlit with the
   baked, shaded colours when `relight` is off.
"""

from __future__ import annotations

import dataclasses
import hashlib

import cv2
import jax
import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

from opgen_jax.errors import GeneratorError
from opgen_jax.generation.centre import estimate_object_center
from opgen_jax.generation.config import HullConfig
from opgen_jax.generation.protocol import Generator, project
from opgen_jax.generation.registry import register_generator
from opgen_jax.geometry import Cameras, Views

__all__ = ["HullModel", "carve", "mirror_normal", "estimate_center", "fit_axis", "hull_model", "render_hull", "make_hull"]

estimate_center = estimate_object_center  # the name this module exported before the centre had its own module


@dataclasses.dataclass(frozen=True, eq=False)
class HullModel:
    """The completed object.

    Attributes:
      occupancy: `(R, R, R)` bool after symmetry completion, indexed `[ix, iy, iz]`.
      carved: `(R, R, R)` bool raw carve (before symmetry).
      origin: `(3,)` world centre of voxel `[0, 0, 0]`.
      voxel: voxel edge (m).
      center: `(3,)` object centre used for the bounds and the mirror plane.
      normal: `(3,)` unit normal of the mirror plane (horizontal), or zeros without symmetry.
      mesh: the vertex-coloured watertight mesh (albedo when `relit`, else shaded colours).
      relit: render under the scene's light (True) or unlit (False).
      axis: `(2,)` world xy of the fitted vertical symmetry axis ("revolve"), else None.
    """

    occupancy: np.ndarray
    carved: np.ndarray
    origin: np.ndarray
    voxel: float
    center: np.ndarray
    normal: np.ndarray
    mesh: trimesh.Trimesh
    relit: bool = False
    axis: np.ndarray | None = None

    def contains(self, points: np.ndarray, *, raw: bool = False) -> np.ndarray:
        """`(P,)` bool: the voxel containing each world point is occupied (False outside the grid)."""
        occ = self.carved if raw else self.occupancy
        idx = np.floor((np.asarray(points, np.float64) - self.origin) / self.voxel + 0.5).astype(np.int64)
        R = occ.shape[0]
        ok = np.all((idx >= 0) & (idx < R), axis=1)
        out = np.zeros(len(idx), bool)
        out[ok] = occ[idx[ok, 0], idx[ok, 1], idx[ok, 2]]
        return out


def mirror_normal(views: Views, center: np.ndarray, symmetry: str) -> np.ndarray:
    """Unit horizontal normal of the mirror plane through `center` (zeros for "none")."""
    if symmetry == "none":
        return np.zeros(3)
    d = np.asarray(center, np.float64) - np.asarray(views.cameras.poses, np.float64)[:, 4:7]
    d[:, 2] = 0.0
    d /= np.linalg.norm(d, axis=1, keepdims=True) + 1e-12
    n = d.mean(axis=0)
    n /= np.linalg.norm(n) + 1e-12
    if symmetry == "mirror_side":
        n = np.cross([0.0, 0.0, 1.0], n)
    return n


def carve(views: Views, center: np.ndarray, cfg: HullConfig) -> tuple[np.ndarray, np.ndarray, float]:
    """Space carving of the workspace cube around `center` from masks (and depth).

    Args:
      views: `N` posed input views with masks (and optional depth).
      center: `(3,)` centre of the carving cube.
      cfg: grid size, bounds, tolerances.

    Returns:
      occupancy `(R, R, R)` bool, origin `(3,)` (centre of voxel 0), voxel edge (m).
    """
    R = int(cfg.resolution)
    voxel = 2.0 * cfg.half_size / R
    origin = np.asarray(center, np.float64) - cfg.half_size + 0.5 * voxel
    ax = np.arange(R) * voxel
    gx, gy, gz = np.meshgrid(origin[0] + ax, origin[1] + ax, origin[2] + ax, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    occ = pts[:, 2] > -0.5 * voxel  # the table prior: nothing below z = 0
    seen = np.zeros(len(pts), np.int32)
    intr = views.cameras.intrinsics
    H, W = intr.height, intr.width
    uv, z = project(pts, np.asarray(views.cameras.poses), intr)
    f = 0.5 * (intr.fx + intr.fy)
    for i in range(len(views)):
        pu = np.floor(uv[i, :, 0]).astype(np.int64)
        pv = np.floor(uv[i, :, 1]).astype(np.int64)
        in_frame = (z[i] > 1e-6) & (pu >= 0) & (pu < W) & (pv >= 0) & (pv < H)
        pu, pv = np.clip(pu, 0, W - 1), np.clip(pv, 0, H - 1)
        # A voxel survives if its projected footprint (half-diagonal, in pixels) reaches the mask:
        # conservative at any distance, yet not fattened by a fixed dilation in far views.
        outside = np.asarray(views.masks[i], np.uint8) == 0
        dist = cv2.distanceTransform(outside.astype(np.uint8), cv2.DIST_L2, 5)  # px to the mask
        reach = 0.87 * voxel * f / np.maximum(z[i], 1e-6) + 0.71 + cfg.mask_margin_px
        # a negative margin trims the footprint, never a voxel whose centre projects into the mask
        # (else a far view, whose footprint is small, would carve the whole object away)
        reach = np.maximum(reach, 0.0)
        keep = ~in_frame | (dist[pv, pu] <= reach)
        if cfg.use_depth and views.depth is not None:
            d = np.asarray(views.depth[i], np.float32)
            d = np.where(d > 0, d, np.inf).astype(np.float32)
            # the nearest surface over the neighbourhood: a voxel straddling a silhouette edge is
            # tested against the object's depth, not the table's behind it
            d_min = cv2.erode(d, np.ones((5, 5), np.uint8), borderType=cv2.BORDER_REPLICATE)
            free = in_frame & (z[i] < d_min[pv, pu] - cfg.depth_margin - 0.87 * voxel)
            keep &= ~free
        occ &= keep
        seen += in_frame
    occ &= seen > 0
    return occ.reshape(R, R, R), origin, voxel


def _mirror(occ: np.ndarray, origin: np.ndarray, voxel: float, center: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Occupancy of the mirror image of `occ` through the plane (center, n), nearest voxel."""
    R = occ.shape[0]
    idx = np.stack(np.meshgrid(*(np.arange(R),) * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    p = origin + idx * voxel
    p_m = p - 2.0 * ((p - center) @ n)[:, None] * n
    j = np.floor((p_m - origin) / voxel + 0.5).astype(np.int64)
    ok = np.all((j >= 0) & (j < R), axis=1)
    out = np.zeros(len(p), bool)
    out[ok] = occ[j[ok, 0], j[ok, 1], j[ok, 2]]
    return out.reshape(occ.shape)


def _revolve(occ: np.ndarray, origin: np.ndarray, voxel: float, axis_xy: np.ndarray, min_fraction: float) -> np.ndarray:
    """Occupancy of the solid of revolution about the vertical axis through `axis_xy` that keeps, in
    each horizontal layer, the rings (one voxel wide) of which at least `min_fraction` is occupied.

    A voxel carve of a rotationally symmetric object is tight where the object was seen and too fat
    where it was not; a ring is occupied only if the object fills it all round, so the tight,
    seen side bounds the unseen one.
    """
    R = occ.shape[0]
    c = origin[0] + np.arange(R) * voxel - axis_xy[0], origin[1] + np.arange(R) * voxel - axis_xy[1]
    rb = np.floor(np.hypot(c[0][:, None], c[1][None, :]) / voxel).astype(np.int64).ravel()  # (R*R,)
    counts = np.bincount(rb)
    flat = occ.reshape(R * R, R).astype(np.float64)
    filled = np.stack([np.bincount(rb, weights=flat[:, k], minlength=len(counts)) for k in range(R)], axis=1)
    frac = filled / np.maximum(counts, 1)[:, None]  # (rings, R)
    return (frac[rb] >= min_fraction - 1e-9).reshape(R, R, R)


def fit_axis(occ: np.ndarray, origin: np.ndarray, voxel: float, center: np.ndarray, cfg: HullConfig) -> np.ndarray:
    """`(2,)` world xy of the vertical axis, near `center`, whose solid of revolution keeps the most
    volume of the carve (coarse-to-fine search over whole and then half voxels).

    (Scoring by how much of the seen surface the solid covers instead, which an RGB-only carve
    might seem to need since it widens behind the object, lowered the far IoU on the built-in
    tasks, fryer 0.79 -> 0.53, at equal near-bottleneck size: docs/geometry.md.)
    """
    best = np.asarray(center[:2], np.float64)
    reach = int(np.ceil(cfg.axis_search_m / voxel))
    for step, k in ((voxel * max(1, reach // 4), 4), (voxel, max(1, reach // 4)), (0.5 * voxel, 1)):
        cands = [best + step * np.array([i, j]) for i in range(-k, k + 1) for j in range(-k, k + 1)]
        vols = [_revolve(occ, origin, voxel, a, cfg.revolve_min_fraction).sum() for a in cands]
        best = cands[int(np.argmax(vols))]
    return best


def _observed(views: Views, origin: np.ndarray, voxel: float, R: int, dilate: int) -> np.ndarray:
    """`(R, R, R)` bool: voxels holding a back-projected object pixel with depth, dilated."""
    from opgen_jax.generation.pcd import back_project

    pts, _ = back_project(views)
    out = np.zeros((R, R, R), bool)
    j = np.floor((pts - origin) / voxel + 0.5).astype(np.int64)
    j = j[np.all((j >= 0) & (j < R), axis=1)]
    out[j[:, 0], j[:, 1], j[:, 2]] = True
    if dilate > 0:
        out = ndimage.binary_dilation(out, iterations=dilate)
    return out


def _with_carve_depth(views: Views, carved: np.ndarray, origin: np.ndarray, voxel: float, sigma: float,
                      device: str | None) -> Views:
    """The input views with, as depth, the raw carve's surface z-buffer at their cameras (0 off it)."""
    from opgen_jax.world.render import build_scene, render

    mesh = _mesh_from_occupancy(carved, origin, voxel, sigma)
    depth = np.asarray(render(build_scene(mesh, table=False, device=device), views.cameras, shadows=False).depth)
    return Views(images=views.images, masks=views.masks, cameras=views.cameras, depth=depth.astype(np.float32))


def _largest_component(occ: np.ndarray) -> np.ndarray:
    lab, n = ndimage.label(occ)
    if n <= 1:
        return occ
    sizes = ndimage.sum(occ, lab, index=np.arange(1, n + 1))
    return lab == (1 + int(np.argmax(sizes)))


def _mesh_from_occupancy(occ: np.ndarray, origin: np.ndarray, voxel: float, sigma: float) -> trimesh.Trimesh:
    from skimage.measure import marching_cubes

    vol = np.pad(occ.astype(np.float32), 2)  # padding closes the surface at the grid's faces
    if sigma > 0:
        vol = ndimage.gaussian_filter(vol, sigma)
    verts, faces, _, _ = marching_cubes(vol, level=0.5, spacing=(voxel,) * 3)
    mesh = trimesh.Trimesh(verts + origin - 2 * voxel, faces[:, ::-1], process=True)
    parts = mesh.split(only_watertight=False)
    if len(parts) > 1:
        mesh = max(parts, key=lambda m: abs(m.volume) if m.is_watertight else m.area * 1e-6)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _vertex_colours(mesh: trimesh.Trimesh, views: Views, hull_depth: np.ndarray, cfg: HullConfig,
                    voxel: float, center: np.ndarray, n: np.ndarray, shade: np.ndarray | None = None,
                    axis: np.ndarray | None = None) -> np.ndarray:
    """`(V, 3)` uint8 vertex colours back-projected from the views where each vertex is visible."""
    v = np.asarray(mesh.vertices)
    normals = np.asarray(mesh.vertex_normals)
    intr = views.cameras.intrinsics
    H, W = intr.height, intr.width
    poses = np.asarray(views.cameras.poses, np.float64)
    uv, z = project(v, poses, intr)
    acc = np.zeros((len(v), 3))
    wsum = np.zeros(len(v))
    r = max(0, int(cfg.color_erode_px))
    kernel = np.ones((2 * r + 1, 2 * r + 1), np.uint8)
    for i in range(len(views)):
        pu = np.floor(uv[i, :, 0]).astype(np.int64)
        pv = np.floor(uv[i, :, 1]).astype(np.int64)
        ok = (z[i] > 1e-6) & (pu >= 0) & (pu < W) & (pv >= 0) & (pv < H)
        pu, pv = np.clip(pu, 0, W - 1), np.clip(pv, 0, H - 1)
        mask = cv2.erode(np.asarray(views.masks[i], np.uint8), kernel) > 0
        vis = ok & mask[pv, pu] & (np.abs(z[i] - hull_depth[i][pv, pu]) < cfg.visibility_tol * voxel)
        to_cam = poses[i, 4:7] - v
        to_cam /= np.linalg.norm(to_cam, axis=1, keepdims=True) + 1e-12
        # frontal views, and near views (more pixels per surface area), dominate the blend
        scale = (intr.fx / np.maximum(z[i], 1e-6)) ** 2
        w = np.where(vis, (np.maximum(np.sum(normals * to_cam, axis=1), 0.0) + 0.05) * scale, 0.0)
        img = np.asarray(views.images[i], np.float64)
        if shade is not None:  # de-shade: the albedo that the hull's own shading turns into the image
            img = img / np.maximum(shade[i], cfg.min_shade)[..., None]
        acc += w[:, None] * img[pv, pu]
        wsum += w
    seen = wsum > 0
    colours = np.full((len(v), 3), 153.0)
    colours[seen] = acc[seen] / wsum[seen, None]
    if seen.any() and not seen.all():
        colours[~seen] = _fill_unseen(v, seen, colours, cfg, voxel, center, n, axis)
    return np.clip(np.rint(colours), 0, 255).astype(np.uint8)


def _fill_unseen(v: np.ndarray, seen: np.ndarray, colours: np.ndarray, cfg: HullConfig, voxel: float,
                 center: np.ndarray, n: np.ndarray, axis: np.ndarray | None) -> np.ndarray:
    """Colours of the vertices no input saw: the mean seen colour of the same ring (height, radius)
    about the symmetry axis, else of the seen vertices near the mirror image, else the nearest.

    Nothing says what the unseen side looks like; the mean over where its symmetric counterpart
    might be is the least-squares guess, and a smooth guess costs SSIM far less than a sharp
    pattern (a logo) copied to the wrong place.
    """
    q = v[~seen]
    out = np.full((len(q), 3), np.nan)
    if axis is not None and cfg.fill_rings:
        step = cfg.fill_ring_voxels * voxel
        def ring(p):
            r = np.hypot(p[:, 0] - axis[0], p[:, 1] - axis[1])
            return np.floor(p[:, 2] / step).astype(np.int64) * 100003 + np.floor(r / step).astype(np.int64)
        keys, inv = np.unique(ring(v[seen]), return_inverse=True)
        sums = np.stack([np.bincount(inv, weights=colours[seen][:, c]) for c in range(3)], axis=1)
        means = sums / np.bincount(inv)[:, None]
        kq = ring(q)
        j = np.clip(np.searchsorted(keys, kq), 0, len(keys) - 1)
        hit = keys[j] == kq
        out[hit] = means[j[hit]]
    rest = np.isnan(out[:, 0])
    if rest.any():
        qm = q[rest]
        if np.any(n):
            qm = qm - 2.0 * ((qm - center) @ n)[:, None] * n
        tree = cKDTree(v[seen])
        k = int(min(cfg.fill_neighbors, seen.sum()))
        d, j = tree.query(qm, k=max(k, 1))
        d, j = d.reshape(len(qm), -1), j.reshape(len(qm), -1)
        w = d <= np.maximum(cfg.fill_radius_m, d[:, :1])  # the ball, or at least the nearest
        out[rest] = np.einsum("pk,pkc->pc", w.astype(np.float64), colours[seen][j]) / w.sum(1, keepdims=True)
    return out


def _inputs_digest(views: Views, center, cfg: HullConfig) -> str:
    h = hashlib.sha1()
    depth = views.depth if cfg.use_depth else None  # unused without use_depth: not part of the key
    for a in (views.images, views.masks, views.cameras.poses, depth, center):
        if a is not None:
            h.update(np.ascontiguousarray(np.asarray(a)).tobytes())
    h.update(repr(dataclasses.asdict(cfg)).encode())
    return h.hexdigest()


_MODEL_CACHE: dict[str, HullModel] = {}


def hull_model(views: Views, cfg: HullConfig, *, center: np.ndarray | None = None,
               device: str | None = None) -> HullModel:
    """Carves, completes, meshes and colours the object seen in `views` (memoised on the inputs).

    Args:
      views: the posed input frames (masks required; depth used only when present and
        `cfg.use_depth`).
      cfg: hull options.
      center: `(3,)` object centre (bounds and mirror plane); default `estimate_object_center`
        of the inputs (the point nearest to the rays through their masks' centroids).
      device: warp device for the z-buffer renders.

    Returns:
      The `HullModel`.

    Raises:
      GeneratorError: the carve is empty (masks empty, or the object outside the workspace cube).
    """
    from opgen_jax.world.render import build_scene, render

    center = estimate_object_center(views) if center is None else np.asarray(center, np.float64)
    digest = _inputs_digest(views, center, cfg)
    if digest in _MODEL_CACHE:
        return _MODEL_CACHE[digest]
    carved, origin, voxel = carve(views, center, cfg)
    if not carved.any():
        raise GeneratorError(
            "generator 'hull': space carving left no voxel; check the input masks and that the object lies "
            f"within generation.hull.half_size={cfg.half_size} m of the centre {np.round(center, 3).tolist()}"
        )
    sym = cfg.symmetry
    n = mirror_normal(views, center, "mirror_view" if sym == "revolve" else sym)
    occ, axis = carved, None
    if sym in ("mirror_view", "mirror_side"):
        occ = carved & _mirror(carved, origin, voxel, center, n)
    seen = None
    if sym != "none" and cfg.keep_observed:
        # what the inputs saw: the measured depth with `use_depth`, else the raw carve's own
        # surface as the inputs see it (RGB only: the visual hull's front, which the masks pin down)
        with_depth = views if (cfg.use_depth and views.depth is not None) else _with_carve_depth(
            views, carved, origin, voxel, cfg.smooth_sigma, device)
        seen = carved & _observed(with_depth, origin, voxel, R=carved.shape[0], dilate=cfg.keep_observed_dilate)
    if sym == "revolve":
        axis = fit_axis(carved, origin, voxel, center, cfg)
        occ = carved & _revolve(carved, origin, voxel, axis, cfg.revolve_min_fraction)
        n = mirror_normal(views, np.array([axis[0], axis[1], center[2]]), "mirror_view")  # colour fill
    if np.any(n) and seen is not None:
        occ |= seen  # what the inputs saw is there, symmetric or not (a mug's handle, a plane's wings)
    if not occ.any():  # the object is far from symmetric about that plane: keep the raw carve
        occ = carved
    occ = _largest_component(occ)
    mesh = _mesh_from_occupancy(occ, origin, voxel, cfg.smooth_sigma)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.full((len(mesh.vertices), 4), 255, np.uint8))
    scene = build_scene(mesh, table=False, device=device)
    hull_depth = render(scene, views.cameras, shadows=False).depth
    shade = None
    if cfg.relight:
        # the scene's shading of the hull (white albedo) at the inputs, self-shadows included
        shade = render(scene, views.cameras, background=(0.0, 0.0, 0.0)).rgb[..., 0].astype(np.float64) / 255.0
    colours = _vertex_colours(mesh, views, hull_depth, cfg, voxel, center, n, shade, axis)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.concatenate(
        [colours, np.full((len(colours), 1), 255, np.uint8)], axis=1))
    model = HullModel(occupancy=occ, carved=carved, origin=origin, voxel=voxel, center=center, normal=n, mesh=mesh,
                      relit=bool(cfg.relight), axis=axis)
    _MODEL_CACHE.clear()  # one entry: a stage asks for the same inputs' model a few times
    _MODEL_CACHE[digest] = model
    return model


def render_hull(model: HullModel, cameras: Cameras, *, background=(1.0, 1.0, 1.0),
                device: str | None = None) -> Views:
    """The coloured hull seen from `cameras` (GT renderer, no table; relit or unlit as the model says)."""
    from opgen_jax.world.render import build_scene, render

    scene = build_scene(model.mesh, table=False, device=device)
    if model.relit:  # albedo under the scene's light, as the GT renders
        out = render(scene, cameras, background=tuple(background))
    else:  # baked colours already hold the inputs' shading
        out = render(scene, cameras, background=tuple(background), ambient=1.0, shadows=False)
    return out.to_views(cameras)


def view_dependent(views: Views, model: HullModel, inputs: Views, cfg, *, device: str | None = None) -> Views:
    """The hull's `views` made view-dependent as `cfg.hull` asks: the outline moved to the input masks'
    (`view_silhouette`), then the inputs' own pixels where they see the surface (`view_texture`)."""
    hc = cfg.hull
    if hc.view_silhouette:
        from opgen_jax.generation.view_texture import view_silhouetted

        views = view_silhouetted(views, inputs, background=cfg.background, sigma_deg=hc.view_silhouette_sigma_deg,
                                 max_deg=hc.view_max_deg, band_px=hc.view_silhouette_band_px)
    if hc.view_texture:
        from opgen_jax.generation.view_texture import textured_views

        at_inputs = render_hull(model, inputs.cameras, device=device)
        views = textured_views(views, inputs, np.asarray(at_inputs.depth), sigma_deg=hc.view_sigma_deg,
                               max_deg=hc.view_max_deg, depth_tol=hc.visibility_tol * model.voxel,
                               erode_px=hc.view_erode_px, accept_uncovered=hc.view_silhouette)
    return views


@register_generator("hull")
def make_hull(cfg, *, task=None, device: str | None = None) -> Generator:
    """The `hull` generator: RGB (and masks) of the inputs only; `task` (the true object) is ignored."""
    del task  # the method's own estimate of the centre, from the inputs' masks, not the truth

    def generate(inputs: Views, queries: Cameras, key: jax.Array) -> Views:
        del key  # deterministic
        model = hull_model(inputs, cfg.hull, device=device)
        views = render_hull(model, queries, background=cfg.background, device=device)
        return view_dependent(views, model, inputs, cfg, device=device)

    return Generator("hull", generate)
