"""Ground-truth renderer against closed forms: analytic spheres, planes, textures and colours."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import numpy as np
import pytest
import scipy.ndimage
import trimesh
from PIL import Image

from opgen_jax.errors import AssetError, ConfigError
from opgen_jax.geometry.cameras import Cameras, Intrinsics, pixel_rays
from opgen_jax.geometry.se3 import look_at
from opgen_jax.world.assets import textured_bumpy_sphere
from opgen_jax.world.render import build_scene, render, render_segmented, render_warp

K = Intrinsics.from_fov(60, 64, 64)
# CPU by default (CI); OPGEN_TEST_WARP_DEVICE=cuda:0 runs the same oracles on the GPU machine.
DEVICE = os.environ.get("OPGEN_TEST_WARP_DEVICE", "cpu")


def cams_look_at(eyes, targets, intrinsics=K) -> Cameras:
    poses = np.asarray(look_at(np.asarray(eyes, np.float32), np.asarray(targets, np.float32)).wxyz_xyz)
    return Cameras(poses=poses, intrinsics=intrinsics)


def top_down(height: float, intrinsics=K) -> Cameras:
    """Camera at (0, 0, height) looking down -z; image right = world +x, image down = world -y."""
    # R = diag(1, -1, -1) is a rotation by pi about x: quaternion wxyz (0, 1, 0, 0).
    return Cameras(poses=np.array([[0.0, 1.0, 0.0, 0.0, 0.0, 0.0, height]]), intrinsics=intrinsics)


def rays_np(cams: Cameras):
    """Float64 unit rays through pixel centres and their camera-z components (the oracle side).

    Written in numpy rather than taken from `pixel_rays` so the oracle stays float64 on any JAX
    backend (TF32 matmuls on a GPU would cost it 1e-3); `test_oracle_rays_match_pixel_rays`
    checks it follows the same convention.
    """
    from scipy.spatial.transform import Rotation

    k = cams.intrinsics
    u = (np.arange(k.width) + 0.5 - k.cx) / k.fx
    v = (np.arange(k.height) + 0.5 - k.cy) / k.fy
    uu, vv = np.meshgrid(u, v)
    d_cam = np.stack([uu, vv, np.ones_like(uu)], -1)
    d_cam /= np.linalg.norm(d_cam, axis=-1, keepdims=True)
    poses = np.asarray(cams.poses, np.float64)
    R = Rotation.from_quat(poses[:, :4], scalar_first=True).as_matrix()
    d = np.einsum("nij,hwj->nhwi", R, d_cam)
    o = np.broadcast_to(poses[:, None, None, 4:], d.shape)
    return o, d, np.broadcast_to(d_cam[..., 2], d.shape[:-1])


def test_oracle_rays_match_pixel_rays():
    import jax

    cams = cams_look_at([[0.3, -0.2, 0.4], [0.0, 0.5, 0.1]], [[0.0, 0.0, 0.1], [0.05, 0.0, 0.0]])
    with jax.default_matmul_precision("highest"):
        o_ref, d_ref = pixel_rays(cams.intrinsics, cams.poses)
    o, d, _ = rays_np(cams)
    np.testing.assert_allclose(o, np.asarray(o_ref), atol=1e-6)
    np.testing.assert_allclose(d, np.asarray(d_ref), atol=1e-5)


def quad(half: float, z: float = 0.0, flip: bool = False, uv_scale: float = 1.0, visual=None) -> trimesh.Trimesh:
    """Square [-half, half]^2 at height z; UV (0,0) at (-half,-half), (uv_scale, uv_scale) at (+half,+half)."""
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    if flip:
        f = f[:, ::-1]
    uv = (v[:, :2] + half) / (2 * half) * uv_scale
    m = trimesh.Trimesh(v, f, process=False)
    if visual == "uv":
        return m, uv
    return m


def textured_quad(half, image, uv_scale=1.0, flip=False, z=0.0):
    m, uv = quad(half, z=z, flip=flip, uv_scale=uv_scale, visual="uv")
    m.visual = trimesh.visual.TextureVisuals(uv=uv, image=Image.fromarray(image))
    return m


# ----------------------------------------------------------------------------------------- geometry


def test_sphere_depth_and_mask_match_analytic():
    r, c = 0.1, np.array([0.02, -0.01, 0.3])
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=r)
    sphere.apply_translation(c)
    scene = build_scene(sphere, table=False, device=DEVICE)
    cams = cams_look_at([[0.45, 0.2, 0.5], [-0.3, -0.35, 0.25]], [c, c + [0.03, 0.0, 0.0]])
    out = render(scene, cams)

    o, d, dz = rays_np(cams)
    oc = o - c
    b = np.einsum("...i,...i", oc, d)
    disc = b**2 - (np.einsum("...i,...i", oc, oc) - r**2)
    hit = disc > 0
    s = -b - np.sqrt(np.where(hit, disc, 0.0))
    depth_ref = np.where(hit, s * dz, 0.0)
    # Inscribed tessellation: faces lie inside the sphere by at most the sagitta of a face
    # (~1.1e-3 r at subdivision 4, at face centroids), so only silhouette pixels may disagree.
    verts = sphere.triangles_center - c
    sagitta = r - np.linalg.norm(verts, axis=1).min()
    assert 0 < sagitta < 2e-3 * r
    disagree = out.mask != hit
    assert disagree.sum() <= 0.03 * hit.sum()
    # Away from the silhouette the depth error is the radial gap divided by the incidence cosine.
    p = o + s[..., None] * d
    cos_inc = np.abs(np.einsum("...i,...i", (p - c) / r, d))
    interior = hit & out.mask & (cos_inc > 0.3)
    err = np.abs(out.depth - depth_ref)[interior]
    assert interior.sum() > 500
    assert np.all(err <= (sagitta / cos_inc[interior]) * dz[interior] + 1e-5)
    # Back-projected hits lie on the polyhedron: between the inscribed radius and r.
    pts = o + (out.depth / dz)[..., None] * d
    rad = np.linalg.norm(pts - c, axis=-1)[out.mask]
    assert rad.min() >= r - sagitta - 1e-5 and rad.max() <= r + 1e-5
    assert np.all(out.depth[~out.mask] == 0)


def test_sphere_mask_area_matches_projected_disc():
    r, D = 0.1, 0.45
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=r)
    scene = build_scene(sphere, table=False, device=DEVICE)
    cams = cams_look_at([[0.0, -D, 0.0]], [[0.0, 0.0, 0.0]])
    out = render(scene, cams)
    # A sphere seen centred subtends a cone of half-angle asin(r / D): a disc of radius f tan(.)
    r_img = K.fx * np.tan(np.arcsin(r / D))
    area = np.pi * r_img**2
    assert abs(out.mask.sum() - area) / area < 0.02


def test_box_depth_is_exact():
    ext = np.array([0.2, 0.16, 0.12])
    box = trimesh.creation.box(extents=ext)
    box.apply_translation([0.0, 0.0, 0.2])
    scene = build_scene(box, table=False, device=DEVICE)
    # Facing the +x face squarely: constant depth D - ext_x / 2 over the face.
    D = 0.6
    cams = cams_look_at([[D, 0.0, 0.2], [0.4, 0.3, 0.5]], [[0.0, 0.0, 0.2], [0.0, 0.0, 0.2]])
    out = render(scene, cams)
    front = out.depth[0][out.mask[0]]
    assert front.size > 200
    np.testing.assert_allclose(front, D - ext[0] / 2, atol=2e-6)
    # Oblique view: every back-projected hit lies on the box surface (max-norm in box units = 1).
    o, d, dz = rays_np(Cameras(poses=cams.poses[1:], intrinsics=K))
    pts = o[0] + (out.depth[1] / dz[0])[..., None] * d[0] - [0.0, 0.0, 0.2]
    on_box = np.abs(pts / (ext / 2)).max(-1)[out.mask[1]]
    assert out.mask[1].sum() > 200
    np.testing.assert_allclose(on_box, 1.0, atol=5e-5)
    # Three faces are visible and shade differently under the default light.
    assert len(np.unique(out.rgb[1][out.mask[1]].reshape(-1, 3), axis=0)) >= 3


def test_camera_looking_away_or_behind_sees_nothing():
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.1)
    scene = build_scene(sphere, table=False, device=DEVICE)
    # Looking away from the sphere, and a camera whose target is on the far side of its own eye.
    cams = cams_look_at([[0.5, 0.0, 0.0], [0.0, 0.0, -0.5]], [[1.5, 0.0, 0.0], [0.0, 0.0, -1.0]])
    out = render(scene, cams, background=(0.2, 0.4, 0.6))
    assert not out.mask.any()
    assert np.all(out.depth == 0)
    assert np.all(out.rgb == np.round(np.array([0.2, 0.4, 0.6]) * 255).astype(np.uint8))


# ----------------------------------------------------------------------------------------- appearance


def _filling_height(half):
    """Height at which a quad of half side `half` fills the 64x64 view exactly (pixel edge to edge)."""
    return half * K.fx / (K.width / 2)


def test_textured_quad_shows_texture_texel_for_pixel():
    rng = np.random.default_rng(0)
    tex = rng.integers(0, 256, (64, 64, 3), dtype=np.uint8)
    half = 0.1
    # Wound both ways: the normal is turned towards the viewer, so both render the same.
    for flip in (False, True):
        scene = build_scene(textured_quad(half, tex, flip=flip), table=False, device=DEVICE)
        out = render(scene, top_down(_filling_height(half)), light_dir=(0, 0, 1), shadows=False)
        assert out.mask.all()
        # Pixel centres land on texel centres, image rows run along -y = decreasing v: the texture
        # appears upright, texel for pixel, with full light (n . l = 1).
        diff = np.abs(out.rgb[0].astype(int) - tex.astype(int))
        assert diff.max() <= 1, flip


def test_texture_bilinear_wrap_matches_scipy():
    rng = np.random.default_rng(1)
    tex = rng.integers(0, 256, (16, 24, 3), dtype=np.uint8)
    half, uv_scale = 0.1, 2.5  # UVs run to 2.5: the texture tiles (wrap addressing)
    scene = build_scene(textured_quad(half, tex, uv_scale=uv_scale), table=False, device=DEVICE)
    ambient = 0.35
    light = np.array([1.0, 0.0, 1.0])  # 45 degrees off the quad normal
    out = render(scene, top_down(_filling_height(half)), light_dir=light, ambient=ambient, shadows=False)
    shade = ambient + (1 - ambient) * np.cos(np.pi / 4)
    # Oracle: scipy bilinear interpolation with grid-wrap on texel-centre coordinates.
    px = (np.arange(64) + 0.5) / 64
    u, v = np.meshgrid(px * uv_scale, (1 - px) * uv_scale)  # image row 0 is the quad's +y edge
    cx = u * tex.shape[1] - 0.5
    cy = (1 - v) * tex.shape[0] - 0.5
    ref = np.stack(
        [scipy.ndimage.map_coordinates(tex[..., k].astype(np.float64), [cy, cx], order=1, mode="grid-wrap")
         for k in range(3)], -1)
    expected = np.clip(np.round(ref * shade), 0, 255)
    assert np.abs(out.rgb[0].astype(int) - expected).max() <= 1


def test_vertex_colours_are_barycentric():
    # One triangle with red, green, blue corners: warp's (u, v) must weight the right vertices.
    v = np.array([[-0.1, -0.1, 0.0], [0.12, -0.08, 0.0], [-0.05, 0.11, 0.0]])
    cols = np.array([[255, 0, 0, 255], [0, 255, 0, 255], [0, 0, 255, 255]], np.uint8)
    tri = trimesh.Trimesh(v, [[0, 1, 2]], vertex_colors=cols, process=False)
    scene = build_scene(tri, table=False, device=DEVICE)
    cams = top_down(0.25)
    out = render(scene, cams, light_dir=(0, 0, 1), shadows=False)
    o, d, _ = rays_np(cams)
    p = o[0] + (-o[0][..., 2:3] / d[0][..., 2:3]) * d[0]  # hit on the plane z = 0
    # Barycentrics of p in float64: solve p = v0 + b1 (v1 - v0) + b2 (v2 - v0).
    A = np.stack([v[1, :2] - v[0, :2], v[2, :2] - v[0, :2]], 1)
    b12 = np.linalg.solve(A, (p[..., :2] - v[0, :2]).reshape(-1, 2).T).T.reshape(64, 64, 2)
    bary = np.concatenate([1 - b12.sum(-1, keepdims=True), b12], -1)
    inside = (bary > 0.02).all(-1)  # away from the edges, where the analytic and mesh masks agree
    assert inside.sum() > 300
    assert out.mask[0][inside].all()
    expected = bary @ (cols[:, :3].astype(np.float64))
    assert np.abs(out.rgb[0][inside].astype(int) - np.round(expected[inside])).max() <= 1


def test_face_colours_and_no_visual_grey():
    box = trimesh.creation.box(extents=[0.1, 0.1, 0.1])
    fc = np.tile(np.array([[10, 200, 30, 255]], np.uint8), (len(box.faces), 1))
    box.visual = trimesh.visual.ColorVisuals(box, face_colors=fc)
    plain = quad(0.3, z=-0.3)  # no visuals: neutral grey
    scene = build_scene(box, [plain], table=False, device=DEVICE)
    out = render(scene, top_down(0.5), light_dir=(0, 0, 1), shadows=False)
    np.testing.assert_array_equal(np.unique(out.rgb[0][out.object_id[0] == 0], axis=0), [[10, 200, 30]])
    g = round(0.6 * 255)
    assert np.all(np.abs(out.rgb[0][out.object_id[0] == 1].astype(int) - g) <= 1)


def test_two_textured_meshes_keep_their_own_textures():
    red = np.zeros((4, 4, 3), np.uint8)
    red[..., 0] = 250
    blue = np.zeros((8, 8, 3), np.uint8)
    blue[..., 2] = 240
    a = textured_quad(0.05, red, z=0.01)
    a.apply_translation([-0.06, 0, 0])
    b = textured_quad(0.05, blue, z=0.01)
    b.apply_translation([0.06, 0, 0])
    scene = build_scene(a, [b], table=False, device=DEVICE)
    out = render(scene, top_down(0.4), light_dir=(0, 0, 1), shadows=False)
    np.testing.assert_array_equal(np.unique(out.rgb[0][out.object_id[0] == 0], axis=0), [[250, 0, 0]])
    np.testing.assert_array_equal(np.unique(out.rgb[0][out.object_id[0] == 1], axis=0), [[0, 0, 240]])
    assert out.mask[0].sum() == (out.object_id[0] == 0).sum() > 100


# ----------------------------------------------------------------------------------------- table, extras


def test_table_visible_not_in_mask_and_depth_is_the_plane():
    r = 0.05
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=r)
    sphere.apply_translation([0, 0, r])
    extra = trimesh.creation.box(extents=[0.04, 0.04, 0.04])
    extra.apply_translation([0.12, 0.0, 0.02])
    scene = build_scene(sphere, [extra], table=True, table_size=1.2, device=DEVICE)
    cams = cams_look_at([[0.3, -0.3, 0.3]], [[0.03, 0.0, 0.03]])
    out = render(scene, cams)
    ids = out.object_id[0]
    assert (ids == 0).sum() > 50 and (ids == 1).sum() > 20 and (ids == -2).sum() > 1000
    np.testing.assert_array_equal(out.mask[0], ids == 0)
    # Analytic plane depth where the renderer says "table".
    o, d, dz = rays_np(cams)
    s = -o[0][..., 2] / d[0][..., 2]
    table = ids == -2
    np.testing.assert_allclose(out.depth[0][table], (s * dz[0])[table], rtol=1e-5)
    # The table is textured (the checker shows two albedos) and never the background colour.
    assert len(np.unique(out.rgb[0][table], axis=0)) >= 2
    assert not np.any(np.all(out.rgb[0][table] == 255, axis=-1))


def test_table_edge_and_shadow():
    r = 0.05
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=r)
    sphere.apply_translation([0.0, 0.0, 2 * r])  # floats r above the table
    scene = build_scene(sphere, table=True, table_size=0.3, device=DEVICE)
    cams = top_down(0.4)
    light = np.array([1.0, 0.0, 1.0]) / np.sqrt(2)
    lit = render(scene, cams, light_dir=light, shadows=False, ambient=0.35)
    shd = render(scene, cams, light_dir=light, shadows=True, ambient=0.35)
    # Finite table: rays beyond |x|,|y| <= 0.15 see the background.
    o, d, _ = rays_np(cams)
    p = o[0] + (-o[0][..., 2:3] / d[0][..., 2:3]) * d[0]
    outside = (np.abs(p[..., :2]) > 0.155).any(-1)
    assert outside.sum() > 100 and np.all(lit.object_id[0][outside] == -1)
    # The shadow centre on the table is where the light ray through the sphere centre meets z = 0.
    shadow_xy = np.array([0.0, 0.0]) - light[:2] * (2 * r / light[2])
    pix = np.argmin(np.linalg.norm(p[..., :2] - shadow_xy, axis=-1))
    row, col = np.unravel_index(pix, (64, 64))
    assert lit.object_id[0, row, col] == -2
    ratio = shd.rgb[0, row, col].astype(float) / lit.rgb[0, row, col].astype(float)
    np.testing.assert_allclose(ratio, 0.35 / (0.35 + 0.65 * light[2]), atol=0.02)
    # Far from the shadow nothing changes.
    far = np.linalg.norm(p[..., :2] - shadow_xy, axis=-1) > 3 * r
    np.testing.assert_array_equal(shd.rgb[0][far], lit.rgb[0][far])


# ----------------------------------------------------------------------------------------- batching


def test_batch_equals_one_by_one_and_chunking():
    box = trimesh.creation.box(extents=[0.1, 0.14, 0.08])
    box.apply_translation([0, 0, 0.04])
    scene = build_scene(box, table=True, device=DEVICE)
    eyes = [[0.3, 0.1, 0.2], [-0.2, 0.25, 0.3], [0.05, -0.3, 0.15], [0.0, 0.01, 0.4]]
    cams = cams_look_at(eyes, [[0, 0, 0.04]] * 4)
    batch = render(scene, cams)
    chunked = render(scene, cams, max_rays_per_launch=64 * 64 + 7)  # one camera per launch
    for i in range(4):
        single = render(scene, Cameras(poses=cams.poses[i:i + 1], intrinsics=K))
        for name in ("rgb", "depth", "mask", "object_id"):
            np.testing.assert_array_equal(getattr(batch, name)[i], getattr(single, name)[0])
            np.testing.assert_array_equal(getattr(batch, name)[i], getattr(chunked, name)[i])
    dev = render_warp(scene, cams, max_rays_per_launch=2 * 64 * 64)
    np.testing.assert_array_equal(np.asarray(dev.rgb), batch.rgb)
    np.testing.assert_array_equal(np.asarray(dev.depth), batch.depth)
    np.testing.assert_array_equal(np.asarray(dev.mask), batch.mask)
    views = batch.to_views(cams)
    assert views.images is batch.rgb and views.masks is batch.mask and views.depth is batch.depth
    # Non-square intrinsics and zero cameras.
    wide = Intrinsics.from_fov(70, 48, 32)
    assert render(scene, Cameras(poses=cams.poses[:2], intrinsics=wide)).rgb.shape == (2, 32, 48, 3)
    assert render(scene, Cameras(poses=np.zeros((0, 7)), intrinsics=K)).rgb.shape == (0, 64, 64, 3)


# ----------------------------------------------------------------------------------------- segmented


def segmented_scene():
    """Textured bumpy sphere (object 0) partly hidden behind a box (extra 1), on the table."""
    extra = trimesh.creation.box(extents=[0.03, 0.03, 0.08])
    extra.apply_translation([0.09, 0.0, 0.04])
    return build_scene(textured_bumpy_sphere(subdivisions=3), [extra], table=True, device=DEVICE)


SEG_K = Intrinsics.from_fov(60, 32, 24)  # non-square, small: 7 cameras in 4 launches stay fast
SEG_EYES = [[0.2, 0.02, 0.1], [-0.14, 0.1, 0.14], [0.04, -0.17, 0.08], [0.0, 0.01, 0.21],
            [0.13, 0.13, 0.05], [0.07, -0.07, 0.18], [0.3, 0.0, 0.1]]


def test_render_segmented_equals_render_masked():
    from opgen_jax.demo import SEGMENT_BACKGROUND, segment_object

    scene = segmented_scene()
    targets = [[0, 0, 0.06]] * 6 + [[0.6, 0.0, 0.1]]  # the last camera looks away: all fill
    cams = cams_look_at(SEG_EYES, targets, SEG_K)
    per_launch = 2 * 32 * 24 + 5  # 2 cameras per launch: 4 launches, the last with one camera
    for light in ({}, {"ambient": 1.0, "shadows": False}, {"light_dir": (0.0, 1.0, 0.3), "ambient": 0.1}):
        ref = render(scene, cams, **light)
        ids = ref.object_id
        assert (ids == 0).sum() > 1000 and (ids == 1).sum() > 100 and (ids == -2).sum() > 1000 and (ids == -1).any()
        for fill in ((0, 0, 0), (7, 200, 255)):
            want = np.where(ref.mask[..., None], ref.rgb, np.asarray(fill, np.uint8))
            for max_rays in (per_launch, 1 << 24):
                got = render_segmented(scene, cams, fill=fill, max_rays_per_launch=max_rays, **light)
                assert got.shape == (7, 24, 32, 3) and got.dtype == np.uint8 and got.flags.c_contiguous
                np.testing.assert_array_equal(got, want)
    # The default fill is the dataset's segmentation background (`segment_object`'s default).
    ref = render(scene, cams)
    np.testing.assert_array_equal(render_segmented(scene, cams, fill=SEGMENT_BACKGROUND), segment_object(ref.rgb, ref.mask))
    np.testing.assert_array_equal(render_segmented(scene, cams), segment_object(ref.rgb, ref.mask))


def test_render_segmented_edge_cases_and_errors():
    scene = segmented_scene()
    assert render_segmented(scene, Cameras(poses=np.zeros((0, 7)), intrinsics=SEG_K)).shape == (0, 24, 32, 3)
    one = cams_look_at(SEG_EYES[:1], [[0, 0, 0.06]], SEG_K)
    ref = render(scene, one)
    np.testing.assert_array_equal(render_segmented(scene, one, max_rays_per_launch=1),
                                  np.where(ref.mask[..., None], ref.rgb, 0))
    for fill in ((0, 0), (0, 0, 256), (-1, 0, 0), (0.5, 0, 0), (np.nan, 0, 0)):
        with pytest.raises(ConfigError, match="fill"):
            render_segmented(scene, one, fill=fill)
    with pytest.raises(ConfigError, match="light_dir"):
        render_segmented(scene, one, light_dir=(0, 0, 0))
    with pytest.raises(ConfigError, match="ambient"):
        render_segmented(scene, one, ambient=1.5)
    with pytest.raises(ValueError, match="poses"):
        render_segmented(scene, Cameras(poses=np.zeros((2, 6)), intrinsics=SEG_K))
    with pytest.raises(ValueError, match="intrinsics"):
        render_segmented(scene, Cameras(poses=one.poses, intrinsics=Intrinsics(fx=-1.0, fy=1.0, cx=0.0, cy=0.0,
                                                                                width=4, height=4)))


# ----------------------------------------------------------------------------------------- errors


def test_bad_inputs_raise():
    good = trimesh.creation.box()
    with pytest.raises(AssetError, match="object_mesh.*empty"):
        build_scene(trimesh.Trimesh(), device=DEVICE)
    bad = trimesh.creation.box()
    bad.vertices[0, 1] = np.nan
    with pytest.raises(AssetError, match="non-finite"):
        build_scene(bad, device=DEVICE)
    with pytest.raises(AssetError, match=r"extras\[1\]"):
        build_scene(good, [good, trimesh.Trimesh(np.zeros((3, 3)), np.zeros((0, 3), int))], device=DEVICE)
    with pytest.raises(AssetError, match="faces"):
        build_scene(trimesh.Trimesh(np.zeros((3, 3)), [[0, 1, 5]], process=False), device=DEVICE)
    with pytest.raises(AssetError, match="force='mesh'"):
        build_scene(trimesh.Scene([good]), device=DEVICE)
    with pytest.raises(ConfigError, match="table_size"):
        build_scene(good, table_size=0.0, device=DEVICE)
    scene = build_scene(good, device=DEVICE)
    with pytest.raises(ConfigError, match="light_dir"):
        render(scene, top_down(1.0), light_dir=(0, 0, 0))


def test_render_segmented_split_over_scene_copies_equals_one_render():
    """The multi-GPU path's split and join, on copies of one scene on this machine's warp device."""
    from opgen_jax.world.render import render_devices, render_segmented_split

    copies = [segmented_scene() for _ in range(3)]
    targets = [[0, 0, 0.06]] * 6 + [[0.6, 0.0, 0.1]]
    cams = cams_look_at(SEG_EYES, targets, SEG_K)
    want = render_segmented(copies[0], cams, fill=(7, 200, 255), shadows=False)
    for n_copies in (1, 2, 3):
        for n in (7, 2, 1, 0):  # 2 and 1 camera over 3 copies: some parts are empty
            sub = Cameras(poses=cams.poses[:n], intrinsics=SEG_K)
            got = render_segmented_split(copies[:n_copies], sub, fill=(7, 200, 255), shadows=False)
            assert got.shape == (n, 24, 32, 3) and got.dtype == np.uint8
            np.testing.assert_array_equal(got, want[:n])
    with pytest.raises(ValueError, match="no scenes"):
        render_segmented_split([], cams)
    assert render_devices("cpu") == ["cpu"] and render_devices("cuda:1") == ["cuda:1"]


def test_render_bench_smoke():
    """`opgen bench`'s render stage (opgen_jax/bench/render_bench.py) on a few tiny images."""
    from opgen_jax.bench.render_bench import bench_render

    res = bench_render(n_cameras=3, repeats=2, device=DEVICE, size=16)
    assert res["device"] == DEVICE and res["rays"] == 3 * 16 * 16 and res["n_faces"] == 20480
    assert 0.0 < res["object_pixel_fraction"] < 1.0
    for path in ("host", "segmented", "device"):
        assert len(res[f"{path}_times_s"]) == 2 and res[f"{path}_rays_per_s"] > 0
