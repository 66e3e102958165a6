"""MJX physics check: backend selection and wiring (fast), and the batched MJX replay against the
CPU MuJoCo path on the mug (slow: MJX compiles for minutes on the CPU)."""

import jax
import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from opgen_jax.errors import ConfigError
from opgen_jax.evaluate import EvalConfig, PhysicsConfig, evaluate_policy
from opgen_jax.evaluate.config import physics_backend
from opgen_jax.evaluate.physics import PhysicsScene, check_skill
from opgen_jax.world.tasks import get_task

# MJX's solver (and float32) differs from MuJoCo's, so the lifts are compared loosely, in metres.
# Measured 2026-12-13 on an H200 (this test, JAX_PLATFORMS=cuda): lifts 0.0995 / -0.00004 / -0.00004 m
# in MJX against 0.0999 / 0.0 / 0.0 m in MuJoCo, largest gap 0.45 mm; 124 s with the compile and the
# CPU reference. The tolerance is ~4x that gap and a 25th of the 5 cm lift threshold. On this 2-core
# CPU the replay (1975 MJX steps, ~1.2 s each after a ~3 min compile) takes ~40 min.
VALUE_TOL_M = 0.002


def _offset(pose, d_eef):
    R = Rotation.from_quat(pose[:4], scalar_first=True).as_matrix()
    out = np.array(pose, np.float64)
    out[4:7] = pose[4:7] + R @ np.asarray(d_eef, np.float64)
    return out


def test_backend_selection_and_validation():
    assert physics_backend(PhysicsConfig()) == "mujoco"  # exact, and 45 poses/s on 16 cores
    assert physics_backend(PhysicsConfig(backend="auto")) == ("mjx" if jax.default_backend() == "gpu" else "mujoco")
    assert physics_backend(PhysicsConfig(backend="mujoco")) == "mujoco"
    assert physics_backend(PhysicsConfig(backend="mjx")) == "mjx"
    with pytest.raises(ConfigError, match=r"eval\.physics\.backend.*'auto', 'mujoco', 'mjx'"):
        physics_backend(PhysicsConfig(backend="warp"))


def test_evaluate_rejects_an_unknown_backend_before_any_rollout():
    task = get_task("mug")
    cfg = EvalConfig(n_starts=1, max_steps=1, device="cpu", physics=PhysicsConfig(backend="bullet"))
    with pytest.raises(ConfigError, match=r"eval\.physics\.backend='bullet'"):
        evaluate_policy(lambda im, k: None, task, cfg, jax.random.PRNGKey(0))


def test_mjx_model_keeps_the_cpu_layout_and_replaces_cylinders():
    from opgen_jax.evaluate.physics.mjx import mjx_model

    scene = PhysicsScene(get_task("mug"))
    m, ref = mjx_model(scene), scene.model
    assert (m.nbody, m.ngeom, m.nq, m.nu) == (ref.nbody, ref.ngeom, ref.nq, ref.nu)
    assert not np.any(m.geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER)
    assert np.any(ref.geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER)
    np.testing.assert_allclose(m.body_mass, ref.body_mass, rtol=1e-3)  # equal-volume prisms


@pytest.mark.slow
def test_mjx_mug_passes_fails_and_agrees_with_mujoco():
    from opgen_jax.evaluate.physics.mjx import check_skill_mjx

    task = get_task("mug")
    cfg = PhysicsConfig(hold_s=1.0, settle_s=0.5, backend="mjx")
    poses = np.stack([task.bottleneck, _offset(task.bottleneck, (0.0, 0.0, -0.03)),
                      _offset(task.bottleneck, (0.03, 0.0, 0.0))])
    scene = PhysicsScene(task, cfg)
    ok, vals, _ = check_skill_mjx(task, poses, cfg, scene=scene)
    assert ok.shape == vals.shape == (3,)
    assert ok[0], f"MJX: the demo's own skill failed (lift {vals[0]:.4f} m)"
    assert not ok[1] and not ok[2], f"MJX: offset grasps succeeded (lifts {vals[1:]})"
    ok_cpu, vals_cpu, _ = check_skill(task, poses, cfg, scene=scene)
    print(f"MJX lifts {vals} vs MuJoCo {vals_cpu}: largest gap {np.max(np.abs(vals - vals_cpu)):.5f} m")
    np.testing.assert_array_equal(ok, ok_cpu)
    np.testing.assert_allclose(vals, vals_cpu, atol=VALUE_TOL_M)
