"""Batched physics check (`mujoco.rollout`) against the serial `PhysicsScene.check` (the oracle)."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from opgen_jax.bench.physics_bench import bench_physics
from opgen_jax.errors import ConfigError
from opgen_jax.evaluate.config import PhysicsConfig
from opgen_jax.evaluate.physics import PhysicsScene, check_skill, mujoco_log_file, skill_targets
from opgen_jax.world.tasks import get_task

# The rollout runs the very mj_step sequence of the serial loop (same initial states, zero warm
# start, controls equal bit for bit), so the values agree exactly: measured gap 0.0 on every task
# and pose here. The tolerance only allows for a platform whose BLAS rounds the quaternion norms
# of the two paths differently.
VALUE_TOL_M = 1e-9
SHORT = PhysicsConfig(hold_s=1.0, settle_s=0.5)


def _offset(pose, d_eef):
    """`pose @ translation(d_eef)`: the gripper displaced in its own frame."""
    R = Rotation.from_quat(pose[:4], scalar_first=True).as_matrix()
    out = np.array(pose, np.float64)
    out[4:7] = pose[4:7] + R @ np.asarray(d_eef, np.float64)
    return out


def _serial(scene, poses):
    outs = [scene.check(p) for p in poses]
    return np.array([o.success for o in outs]), np.array([o.value for o in outs])


@pytest.mark.parametrize("name, offsets, expect", [
    ("mug", [(0, 0, 0), (0, 0, -0.03), (0.03, 0, 0)], [True, False, False]),
    ("fryer", [(0, 0, 0), (0, 0, -0.03)], [True, False]),
    ("bin", [(0, 0, 0), (0.12, 0, 0)], [True, False]),
])
def test_rollout_matches_serial_pass_and_fail(name, offsets, expect):
    task = get_task(name)
    poses = np.stack([_offset(task.bottleneck, d) for d in offsets])
    scene = PhysicsScene(task, SHORT)
    ok_ref, vals_ref = _serial(scene, poses)
    ok, vals, _ = check_skill(task, poses, scene=scene)
    np.testing.assert_array_equal(ok_ref, expect)
    np.testing.assert_array_equal(ok, ok_ref)
    np.testing.assert_allclose(vals, vals_ref, rtol=0, atol=VALUE_TOL_M)


def test_rollout_chunks_and_threads_change_nothing():
    task = get_task("mug")
    cfg = PhysicsConfig(hold_s=0.5, settle_s=0.5)
    scene = PhysicsScene(task, cfg)
    poses = np.stack([task.bottleneck, _offset(task.bottleneck, (0.0, 0.01, -0.01)),
                      _offset(task.bottleneck, (0.0, 0.0, -0.03))])
    ok, vals = scene.check_batch(poses, threads=2)
    ok1, vals1 = scene.check_batch(poses, threads=1, max_bytes=1)  # one pose a rollout call
    np.testing.assert_array_equal(ok1, ok)
    np.testing.assert_array_equal(vals1, vals)
    ok_ref, vals_ref = _serial(scene, poses)
    np.testing.assert_array_equal(ok, ok_ref)
    np.testing.assert_allclose(vals, vals_ref, rtol=0, atol=VALUE_TOL_M)
    assert check_skill(task, poses[:0], scene=scene)[0].shape == (0,)


def test_rollout_redoes_a_pose_that_hits_a_mujoco_warning(tmp_path, monkeypatch):
    # A too-small arena: every step warns. mj_step goes on; rollout stops the trajectory, so that
    # pose must be redone serially for the two paths to agree.
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT to the working directory
    task = get_task("mug")
    scene = PhysicsScene(task, PhysicsConfig(hold_s=0.25, settle_s=0.5))
    scene.xml = scene.xml.replace("<compiler", '<size memory="100K"/>\n  <compiler')
    scene.model = mujoco.MjModel.from_xml_string(scene.xml)
    scene.data = mujoco.MjData(scene.model)
    ref = scene.check(task.bottleneck)
    calls = []
    check = scene.check
    monkeypatch.setattr(scene, "check", lambda p: calls.append(p) or check(p))
    ok, vals = scene.check_batch(task.bottleneck[None], threads=1)
    assert len(calls) == 1
    assert vals[0] == ref.value and ok[0] == ref.success


def test_mujoco_warnings_go_to_the_named_log_file(tmp_path, monkeypatch):
    # the same too-small arena as above, through mujoco.rollout's threads: the warning lands in the
    # file asked for, none in the working directory, and the default comes back afterwards
    monkeypatch.chdir(tmp_path)
    task = get_task("mug")
    scene = PhysicsScene(task, PhysicsConfig(hold_s=0.25, settle_s=0.5))
    scene.xml = scene.xml.replace("<compiler", '<size memory="100K"/>\n  <compiler')
    scene.model = mujoco.MjModel.from_xml_string(scene.xml)
    scene.data = mujoco.MjData(scene.model)
    before = mujoco.MjLogConfig.get().logfile
    log = tmp_path / "eval" / "mujoco_log.txt"
    log.parent.mkdir()
    with mujoco_log_file(log) as p:
        assert p == log and mujoco.MjLogConfig.get().logfile == str(log)
        scene.check_batch(task.bottleneck[None], threads=2)
    assert "Insufficient arena memory" in log.read_text()
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert mujoco.MjLogConfig.get().logfile == before


def test_schedule_phases_and_mocap_targets():
    task = get_task("mug")
    scene = PhysicsScene(task, SHORT)
    poses = np.stack([task.bottleneck, _offset(task.bottleneck, (0.01, 0.0, -0.02))])
    sch = scene.schedule(poses)
    S = len(task.skill.gripper)
    assert (sch.n_settle, sch.n_end, sch.substeps) == (4, 20, 25)
    assert sch.n_control == sch.n_settle + S - 1 + sch.n_end
    assert sch.p0.shape == sch.p1.shape == (2, sch.n_control, 7) and sch.ctrl.shape == (sch.n_control, 2)
    pos, quat = sch.mocap()
    assert pos.shape == (2, sch.n_control * sch.substeps, 3)
    np.testing.assert_allclose(np.linalg.norm(quat, axis=-1), 1.0, atol=1e-12)
    ends = slice(sch.substeps - 1, None, sch.substeps)  # each control step ends at its p1
    np.testing.assert_allclose(pos[:, ends], sch.p1[..., 4:], atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(quat[:, ends] * sch.p1[..., :4], -1)), 1.0, atol=1e-9)
    np.testing.assert_array_equal(sch.targets[1], skill_targets(task, poses[1]))  # batched = per pose


def test_check_skill_rejects_an_unknown_impl():
    task = get_task("mug")
    with pytest.raises(ConfigError, match="impl='fast'.*'rollout', 'serial'"):
        check_skill(task, task.bottleneck[None], impl="fast")


def test_physics_bench_smoke():
    bench = bench_physics
    out = bench(n=2, cfg=PhysicsConfig(hold_s=0.25, settle_s=0.5))
    assert set(out["backends"]) == {"serial", "rollout"}
    assert out["backends"]["rollout"]["flags_agree"] == 1.0
    assert out["backends"]["rollout"]["max_value_gap"] <= VALUE_TOL_M
