"""Tests of the six procedural tasks, the registry and the custom mesh import."""

from __future__ import annotations

import functools

import jax.numpy as jnp
import numpy as np
import pytest
import trimesh
from PIL import Image
from scipy.spatial.transform import Rotation

from opgen_jax.errors import AssetError, ConfigError
from opgen_jax.geometry import Cameras, Intrinsics, look_at
from opgen_jax.world import assets
from opgen_jax.world.task import TASK_KINDS, Task
from opgen_jax.world.tasks import BUILDERS, TASK_NAMES, TaskSpec, get_task, load_custom_task

FPS = 20.0
COLOUR_MARGIN = 0.15  # min L2 RGB distance (in [0, 1]) between the demo side and the far side
TCP_CLEARANCE = 0.05  # min TCP-to-mesh distance at the bottleneck, m
GRIPPER_CLEARANCE = 0.005  # min gripper-to-mesh distance at the bottleneck and the grasp, m


@functools.cache
def _task(name: str) -> Task:
    return get_task(name)


def _rot(pose: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(np.asarray(pose[:4]), scalar_first=True).as_matrix()


def _grid(lo, hi, n) -> np.ndarray:
    axes = [np.linspace(a, b, k) for a, b, k in zip(lo, hi, n, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


# A Franka-like hand in the EEF frame (TCP at the origin, +z approach, +y finger opening): two open
# fingers 8 cm apart (1 cm thick, 5 cm long, reaching 5 mm past the TCP) and the palm behind them.
FINGERS = np.concatenate(
    [_grid([-0.01, s * 0.045 - 0.005, -0.045], [0.01, s * 0.045 + 0.005, 0.005], [3, 5, 11]) for s in (-1, 1)]
)
PALM = _grid([-0.03, -0.10, -0.11], [0.03, 0.10, -0.05], [4, 11, 4])


def _in_world(pose: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ _rot(pose).T + pose[4:]


def _grasp_index(task: Task) -> int:
    """First skill frame where the gripper command changes (closes, or opens for "place")."""
    g = task.skill.gripper
    return int(np.argmax(g != g[0]))


def _clearance(mesh: trimesh.Trimesh, pts: np.ndarray) -> np.ndarray:
    """Distance to the surface, negative inside (the mesh is watertight)."""
    d = trimesh.proximity.closest_point(mesh, pts)[1]
    return np.where(mesh.contains(pts), -d, d)


@pytest.mark.parametrize("name", TASK_NAMES)
def test_task_builds(name):
    task = _task(name)
    assert isinstance(task, Task)
    assert task.name == name
    assert task.kind in TASK_KINDS
    assert task.kind == {"bin": "place", "fryer": "drawer"}.get(name, "grasp")
    assert task.bottleneck.shape == (7,) and task.object_center.shape == (3,)
    S = len(task.skill.gripper)
    assert task.skill.eef_poses.shape == (S, 7)
    assert 2.0 <= S / FPS <= 3.5
    assert len(task.physics_parts) > 0
    assert all(p.kind in ("box", "cylinder", "capsule", "sphere") for p in task.physics_parts)
    bodies = {p.body for p in task.physics_parts}
    expected = {"grasp": {"object"}, "place": {"fixed", "trash"}, "drawer": {"fixed", "drawer"}}[task.kind]
    assert bodies == expected


@pytest.mark.parametrize("name", TASK_NAMES)
def test_mesh_on_table_and_sized(name):
    mesh = _task(name).mesh
    lo, hi = mesh.bounds
    assert abs(lo[2]) < 1e-6
    assert 0.10 <= float(np.max(hi - lo)) <= 0.25
    assert np.all(np.abs((lo + hi)[:2] / 2) < 0.06)
    assert mesh.is_watertight and mesh.is_volume
    assert len(mesh.faces) <= 20000
    assert mesh.vertices.dtype == np.float64 and np.all(np.isfinite(mesh.vertices))
    assert mesh.faces.min() >= 0 and mesh.faces.max() < len(mesh.vertices)
    np.testing.assert_allclose(_task(name).object_center, (lo + hi) / 2)
    # Physics primitives roughly cover the mesh: their centres lie in the mesh's bounding box.
    for p in _task(name).physics_parts:
        if p.body != "trash":
            assert np.all(np.asarray(p.pos) >= lo - 0.01) and np.all(np.asarray(p.pos) <= hi + 0.01)


def _side_colours(task: Task) -> tuple[np.ndarray, np.ndarray]:
    mesh = task.mesh
    az = np.radians(task.workspace.demo_azimuth_deg)
    d = np.array([np.cos(az), np.sin(az), 0.0])
    cols = assets.face_colors(mesh)
    n = mesh.face_normals
    area = mesh.area_faces
    out = []
    for sign in (1.0, -1.0):
        sel = (n @ (sign * d)) > 0.5
        out.append((cols[sel] * area[sel, None]).sum(0) / area[sel].sum())
    return out[0], out[1]


@pytest.mark.parametrize("name", TASK_NAMES)
def test_front_and_back_colours_differ(name):
    front, back = _side_colours(_task(name))
    assert np.linalg.norm(front - back) > COLOUR_MARGIN, (front, back)


@pytest.mark.parametrize("name", ["mug", "fryer"])
def test_front_and_back_renders_differ(name):
    """Same check through the GT renderer: the object's pixels seen from the demo side and from
    the opposite side have clearly different mean colours."""
    from opgen_jax.world.render import build_scene, render

    task = _task(name)
    c = task.object_center
    eyes = []
    for daz in (0.0, 180.0):
        az, el = np.radians(task.workspace.demo_azimuth_deg + daz), np.radians(30.0)
        eyes.append(c + 0.4 * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]))
    poses = look_at(jnp.asarray(np.array(eyes)), jnp.asarray(np.stack([c, c]))).wxyz_xyz
    out = render(build_scene(task.mesh, device="cpu"),
                 Cameras(poses=poses, intrinsics=Intrinsics.from_fov(45.0, 48, 48)))
    means = [out.rgb[i][out.mask[i]].mean(0) / 255.0 for i in range(2)]
    assert out.mask.sum(axis=(1, 2)).min() > 100
    assert np.linalg.norm(means[0] - means[1]) > COLOUR_MARGIN / 2


@pytest.mark.parametrize("name", TASK_NAMES)
def test_threshold_skill_and_workspace(name):
    task = _task(name)
    c = task.object_center
    d_b = task.bottleneck_distance()
    d_skill = np.linalg.norm(task.skill.eef_poses[:, 4:] - c, axis=1)
    assert d_b < task.bottleneck_threshold < d_b + 0.02
    assert np.all(d_skill < task.bottleneck_threshold)
    assert task.workspace.radius[0] > task.bottleneck_threshold + 0.08
    assert task.workspace.radius[0] < task.workspace.radius[1]
    assert 0.0 < task.workspace.elevation_deg[0] < task.workspace.elevation_deg[1] < 90.0
    np.testing.assert_array_equal(task.skill.eef_poses[0], task.bottleneck)
    g = task.skill.gripper
    assert set(np.unique(g)) <= {0.0, 1.0}
    assert np.count_nonzero(np.diff(g)) == 1  # one switch
    assert (g[0], g[-1]) == ((1.0, 0.0) if task.kind == "place" else (0.0, 1.0))
    step = np.linalg.norm(np.diff(task.skill.eef_poses[:, 4:], axis=0), axis=1)
    assert step.max() < 0.015  # smooth at 20 Hz
    # Orientation is held through the skill.
    np.testing.assert_allclose(task.skill.eef_poses[:, :4], np.broadcast_to(task.bottleneck[:4], (len(g), 4)))
    # Post-grasp motion: lift 10 cm, pull 10 cm back along the approach, retreat after release.
    k = _grasp_index(task)
    p_grasp, p_end = task.skill.eef_poses[k, 4:], task.skill.eef_poses[-1, 4:]
    z = _rot(task.bottleneck)[:, 2]
    if task.kind == "grasp":
        np.testing.assert_allclose(p_end - p_grasp, [0, 0, 0.10], atol=1e-9)
    else:
        np.testing.assert_allclose(np.dot(p_end - p_grasp, -z), np.linalg.norm(p_end - p_grasp), atol=1e-9)
        assert np.linalg.norm(p_end - p_grasp) >= 0.05


@pytest.mark.parametrize("name", TASK_NAMES)
def test_bottleneck_points_at_grasp(name):
    task = _task(name)
    q = task.bottleneck[:4]
    assert abs(np.linalg.norm(q) - 1.0) < 1e-9
    z = _rot(task.bottleneck)[:, 2]
    p_b = task.bottleneck[4:]
    to_grasp = task.skill.eef_poses[_grasp_index(task), 4:] - p_b
    dist = np.linalg.norm(to_grasp)
    assert 0.08 <= dist <= 0.12
    assert np.degrees(np.arccos(np.clip(np.dot(z, to_grasp / dist), -1, 1))) < 1.0
    # Independent of the skill: the ray along the EEF +z hits the object, within 15 cm for grasps
    # (the part in the gripper), anywhere below for the bin (its inside).
    hits, _, _ = task.mesh.ray.intersects_location(p_b[None], z[None])
    assert len(hits) > 0
    first = np.linalg.norm(hits - p_b, axis=1).min()
    assert first < (0.4 if task.kind == "place" else 0.15)
    if task.kind != "place":
        assert first > 0.06


@pytest.mark.parametrize("name", TASK_NAMES)
def test_gripper_collision_free(name):
    task = _task(name)
    assert _clearance(task.mesh, task.bottleneck[None, 4:])[0] > TCP_CLEARANCE
    for pose in (task.bottleneck, task.skill.eef_poses[_grasp_index(task)]):
        pts = _in_world(pose, np.concatenate([FINGERS, PALM]))
        assert _clearance(task.mesh, pts).min() > GRIPPER_CLEARANCE


def test_gripper_model_detects_collision():
    """The collision check above can fail: shifting the mug's rim grasp 3 cm toward +y puts the
    inner finger (in the cavity) into the far wall."""
    task = _task("mug")
    pose = task.skill.eef_poses[_grasp_index(task)].copy()
    pose[5] += 0.03
    assert _clearance(task.mesh, _in_world(pose, FINGERS)).min() < 0.0


def test_deterministic_and_seeded():
    a, b = get_task("mug"), get_task("mug")
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
    np.testing.assert_array_equal(a.mesh.faces, b.mesh.faces)
    np.testing.assert_array_equal(a.mesh.visual.vertex_colors, b.mesh.visual.vertex_colors)
    np.testing.assert_array_equal(a.bottleneck, b.bottleneck)
    np.testing.assert_array_equal(a.skill.eef_poses, b.skill.eef_poses)
    np.testing.assert_array_equal(a.skill.gripper, b.skill.gripper)
    c = get_task("mug", seed=1)
    np.testing.assert_array_equal(a.mesh.vertices, c.mesh.vertices)
    assert not np.array_equal(a.mesh.visual.vertex_colors, c.mesh.visual.vertex_colors)


def test_scale():
    a, b = _task("drill"), get_task("drill", scale=0.8)
    # Tessellation is set in metres, not scaled, so curved extents differ by a fraction of a mm.
    np.testing.assert_allclose(b.mesh.extents, 0.8 * a.mesh.extents, atol=1e-3)
    assert abs(b.mesh.bounds[0, 2]) < 1e-9
    # The approach distance belongs to the gripper and is not scaled.
    k = _grasp_index(b)
    assert abs(np.linalg.norm(b.skill.eef_poses[k, 4:] - b.bottleneck[4:]) - 0.10) < 1e-9
    np.testing.assert_allclose(b.skill.eef_poses[k, 4:], 0.8 * a.skill.eef_poses[k, 4:], atol=1e-9)


def test_unknown_name_and_bad_options():
    with pytest.raises(ConfigError) as e:
        get_task("spoon")
    for n in TASK_NAMES:
        assert n in str(e.value)
    with pytest.raises(ConfigError, match="task.mesh"):
        get_task("custom")
    with pytest.raises(ConfigError, match="task.scale"):
        get_task("mug", scale=-1.0)
    with pytest.raises(ConfigError, match="task.mesh"):
        get_task("mug", mesh_path="x.obj")


def test_registry_is_one_explicit_dict():
    # The paper's six tasks, in its order; each key's builder builds the task of that name.
    assert TASK_NAMES == ("drill", "mug", "plane", "coffee_pot", "bin", "fryer") == tuple(BUILDERS)
    for name, build in BUILDERS.items():
        spec = build(1.0, 0)
        assert isinstance(spec, TaskSpec) and spec.name == name


# ---------------------------------------------------------------------------------------------
# Custom import


def _textured_box(extents) -> trimesh.Trimesh:
    """A box whose +x half is red and -x half blue in a UV texture."""
    m = trimesh.creation.box(extents)
    uv = np.stack([np.where(m.vertices[:, 0] > 0, 0.75, 0.25), np.full(len(m.vertices), 0.5)], 1)
    img = np.zeros((8, 8, 3), np.uint8)
    img[:, :4] = (0, 0, 255)
    img[:, 4:] = (255, 0, 0)
    m.visual = trimesh.visual.TextureVisuals(uv=uv, image=Image.fromarray(img))
    return m


def _check_placed(task: Task, target: float):
    lo, hi = task.mesh.bounds
    assert abs(lo[2]) < 1e-9
    np.testing.assert_allclose((lo + hi)[:2] / 2, 0.0, atol=1e-9)
    assert abs(float(np.max(hi - lo)) - target) < 1e-9
    assert task.kind == "grasp" and task.name == "custom"
    # Rule: top-down, 10 cm above the top, aimed at the bbox centre's vertical.
    z = _rot(task.bottleneck)[:, 2]
    np.testing.assert_allclose(z, [0, 0, -1], atol=1e-9)
    np.testing.assert_allclose(task.bottleneck[4:], [0, 0, hi[2] + 0.10], atol=1e-9)
    d = np.linalg.norm(task.skill.eef_poses[:, 4:] - task.object_center, axis=1)
    assert np.all(d < task.bottleneck_threshold) and task.workspace.radius[0] > task.bottleneck_threshold


def test_custom_obj_with_texture(tmp_path):
    box = _textured_box([2.0, 1.0, 0.5])
    box.apply_transform(trimesh.transformations.rotation_matrix(np.radians(30), [0, 0, 1]))
    path = tmp_path / "box.obj"
    box.export(path)
    assert (tmp_path / "material.mtl").exists()
    task = get_task("custom", mesh_path=str(path))
    _check_placed(task, 0.18)
    # The texture came along: red faces on one half, blue on the other.
    cols = assets.face_colors(task.mesh)
    assert (cols[:, 0] > 0.9).any() and (cols[:, 2] > 0.9).any()
    # Fingers open along the box's narrow side (its rotated y axis).
    y = _rot(task.bottleneck)[:, 1]
    narrow = np.array([-np.sin(np.radians(30)), np.cos(np.radians(30)), 0.0])
    assert abs(np.dot(y, narrow)) > 0.999
    assert task.success["graspable"] == (task.success["grasp_width"] <= 0.08)


def test_custom_obj_renders_with_texture(tmp_path):
    """Import -> GT renderer: seen from above, the textured box shows its red and blue halves."""
    from opgen_jax.world.render import build_scene, render

    _textured_box([2.0, 1.0, 0.5]).export(tmp_path / "box.obj")
    task = get_task("custom", mesh_path=str(tmp_path / "box.obj"))
    c = task.object_center
    pose = look_at(jnp.asarray(c + np.array([0.0, -0.05, 0.4])), jnp.asarray(c)).wxyz_xyz[None]
    out = render(build_scene(task.mesh, device="cpu"),
                 Cameras(poses=pose, intrinsics=Intrinsics.from_fov(45.0, 48, 48)))
    px = out.rgb[0][out.mask[0]].astype(int)
    red = (px[:, 0] > 100) & (px[:, 2] < 40)
    blue = (px[:, 2] > 100) & (px[:, 0] < 40)
    assert red.sum() > 20 and blue.sum() > 20


def test_custom_obj_extents_exact(tmp_path):
    box = _textured_box([3.0, 1.0, 2.0])
    box.export(tmp_path / "b.obj")
    task = load_custom_task(tmp_path / "b.obj", target_size=0.15)
    np.testing.assert_allclose(task.mesh.extents, [0.15, 0.05, 0.10], atol=1e-9)
    _check_placed(task, 0.15)


def test_custom_ply_vertex_colours(tmp_path):
    m = trimesh.creation.cylinder(radius=1.0, height=4.0)
    m.visual.vertex_colors = np.tile([10, 200, 30, 255], (len(m.vertices), 1))
    m.export(tmp_path / "c.ply")
    task = load_custom_task(str(tmp_path / "c.ply"), scale=0.02)
    np.testing.assert_allclose(task.mesh.extents, [0.04, 0.04, 0.08], atol=2e-3)
    assert abs(task.mesh.bounds[0, 2]) < 1e-9
    np.testing.assert_allclose(assets.face_colors(task.mesh).mean(0), np.array([10, 200, 30]) / 255, atol=1e-6)


def test_custom_glb_y_up(tmp_path):
    box = _textured_box([1.0, 3.0, 2.0])  # y-up file: 3 units tall
    box.export(tmp_path / "b.glb")
    task = load_custom_task(str(tmp_path / "b.glb"), up="y", target_size=0.15)
    np.testing.assert_allclose(sorted(task.mesh.extents), [0.05, 0.10, 0.15], atol=1e-6)
    assert abs(task.mesh.extents[2] - 0.15) < 1e-6  # y became z
    cols = assets.face_colors(task.mesh)
    assert (cols[:, 0] > 0.9).any() and (cols[:, 2] > 0.9).any()


@pytest.mark.parametrize(
    "fname,content",
    [
        ("missing.obj", None),
        ("text.obj", "hello\nthis is not a mesh\n"),
        ("empty.obj", "# no geometry\n"),
        ("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
        ("weird.foo", "abc"),
        ("points.glb", "POINTCLOUD_SCENE"),
        ("flat.obj", "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n"),
    ],
)
def test_custom_errors(tmp_path, fname, content):
    path = tmp_path / fname
    if content == "POINTCLOUD_SCENE":  # a scene with no triangle geometry
        trimesh.Scene([trimesh.PointCloud(np.eye(3))]).export(path)
    elif content is not None:
        path.write_text(content)
    with pytest.raises(AssetError) as e:
        get_task("custom", mesh_path=str(path))
    assert str(path) in str(e.value)
    assert "OBJ" in str(e.value)  # says what to do
