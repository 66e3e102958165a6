"""MuJoCo physics check: the demo's own skill passes at the bottleneck and fails 3 cm short."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from opgen_jax.evaluate.config import PhysicsConfig
from opgen_jax.evaluate.physics import PhysicsScene, check_skill, skill_targets
from opgen_jax.world.tasks import TASK_NAMES, get_task


def _offset(pose, d_eef):
    """`pose @ translation(d_eef)`: the gripper displaced in its own frame."""
    R = Rotation.from_quat(pose[:4], scalar_first=True).as_matrix()
    out = np.array(pose, np.float64)
    out[4:7] = pose[4:7] + R @ np.asarray(d_eef, np.float64)
    return out


@pytest.mark.parametrize("name", TASK_NAMES)
def test_scene_compiles_with_named_bodies(name):
    task = get_task(name)
    scene = PhysicsScene(task)
    m = scene.model
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand") >= 0
    body = {"grasp": "object", "drawer": "drawer", "place": "trash"}[task.kind]
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body) >= 0
    assert m.ngeom == len(task.physics_parts) + 4  # table, palm, two pads


def test_skill_targets_from_the_bottleneck_are_the_skill():
    task = get_task("mug")
    np.testing.assert_allclose(skill_targets(task, task.bottleneck)[:, 4:], task.skill.eef_poses[:, 4:], atol=1e-9)
    shifted = _offset(task.bottleneck, (0.0, 0.0, -0.03))
    np.testing.assert_allclose(np.diff(skill_targets(task, shifted)[:, 4:], axis=0),
                               np.diff(task.skill.eef_poses[:, 4:], axis=0), atol=1e-9)


@pytest.mark.parametrize("name", ["mug", "fryer", "drill"])
def test_demo_skill_passes_and_3cm_short_fails(name):
    task = get_task(name)
    ok, vals, _ = check_skill(task, np.stack([task.bottleneck, _offset(task.bottleneck, (0.0, 0.0, -0.03))]))
    assert ok[0], f"{name}: the demo's own skill failed physically (value {vals[0]:.4f})"
    assert not ok[1], f"{name}: stopping 3 cm short still succeeded (value {vals[1]:.4f})"
    need = task.success.get("lift_height", task.success.get("drawer_open"))
    assert vals[0] >= need > vals[1]


def test_mug_sideways_offset_fails():
    task = get_task("mug")
    ok, _, _ = check_skill(task, _offset(task.bottleneck, (0.03, 0.0, 0.0))[None], PhysicsConfig(hold_s=1.0))
    assert not ok[0]


def test_bin_trash_lands_inside_and_misses_far_off():
    task = get_task("bin")
    ok, vals, _ = check_skill(task, np.stack([task.bottleneck, _offset(task.bottleneck, (0.12, 0.0, 0.0))]))
    assert ok[0] and vals[0] == 0.0
    assert not ok[1] and vals[1] > 0.0
