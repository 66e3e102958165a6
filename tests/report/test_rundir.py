"""The Run object: a run's config read back whole, recorded rollouts, and videos made from them without re-simulating."""

from __future__ import annotations

import types

import numpy as np
import pytest

from opgen_jax.cli import compose_config
from opgen_jax.evaluate.rollout import RolloutResult
from opgen_jax.evaluate.starts import eval_starts
from opgen_jax.geometry import Intrinsics
from opgen_jax.renderers import make_simulator
from opgen_jax.report.video import read_video_frames, rollout_videos
from opgen_jax.rundir import RunDir, open_run
from opgen_jax.stages import record_rollouts
from opgen_jax.world.task import default_T_eef_cam
from opgen_jax.world.tasks import get_task


def test_config_reads_back_whole(tmp_path):
    cfg = compose_config(["preset=smoke", "task=bin", "method=op_pcd", "eval.physics.hold_s=0.7", "seed=3",
                          "device=cpu"])
    RunDir(tmp_path / "r").write_config(cfg)
    run = open_run(tmp_path / "r")
    assert run.config == cfg  # every field, eval.physics included
    assert run.config.eval.physics.hold_s == 0.7 and run.config.method_spec.generator == "pcd"
    assert run.task.name == "bin"


def test_a_config_from_before_method_specs_gets_its_methods_spec(tmp_path):
    (tmp_path / "config.yaml").write_text("task:\n  name: mug\nmethod: no_aug\nseed: 0\n")
    spec = open_run(tmp_path).config.method_spec
    assert (spec.generator, spec.renderer, spec.policy) == (None, None, True)
    with pytest.raises(FileNotFoundError, match="rollouts"):
        open_run(tmp_path).rollouts()


def _fake_rollouts(task, sim, n: int, steps: list[int], max_steps: int) -> RolloutResult:
    """Rollouts that move in straight lines from the Omni starts towards the bottleneck."""
    starts = eval_starts(task, n, "omni", 0, T_eef_cam=sim.T_eef_cam)
    b = np.asarray(task.bottleneck, np.float64)
    traj = np.repeat(starts[:, None], max_steps + 1, axis=1).astype(np.float64)
    for i, s in enumerate(steps):
        for t in range(1, max_steps + 1):
            a = min(t, s) / max_steps
            traj[i, t, 4:] = (1 - a) * starts[i, 4:] + a * b[4:]
    final = traj[np.arange(n), steps]
    z = np.zeros(n, bool)
    return RolloutResult(success=np.array([True] + [False] * (n - 1)), closed=np.array([True] + [False] * (n - 1)),
                         distance=np.linalg.norm(final[:, 4:] - b[4:], axis=-1), angle_deg=np.zeros(n),
                         steps=np.asarray(steps), collision=z, first_collision_step=np.full(n, -1),
                         out_of_view=np.zeros(n, int), frames=np.asarray(steps), final_poses=final,
                         trajectory=traj, timings={})


def test_recorded_rollouts_are_the_simulators_frames_and_make_the_videos(tmp_path):
    task = get_task("mug", seed=0)
    demo = types.SimpleNamespace(T_eef_cam=default_T_eef_cam(), intrinsics=Intrinsics.from_fov(70.0, 24, 24))
    sim = make_simulator("gt", task, demo, "cpu")
    res = _fake_rollouts(task, sim, 3, [5, 2, 7], max_steps=9)
    record_rollouts(tmp_path / "eval" / "rollouts.npz", {"omni": res}, sim, task.bottleneck, n=2)
    rec = open_run(tmp_path).rollouts()["omni"]
    assert rec["frames"].shape == (2, 6, 24, 24, 3) and rec["poses"].shape == (2, 6, 7)  # T = longest kept + 1
    np.testing.assert_array_equal(rec["steps"], [5, 2])
    np.testing.assert_array_equal(rec["success"], [True, False])
    # the oracle: the simulator rendering the recorded poses again
    np.testing.assert_array_equal(rec["frames"][1, :3], sim.observe(res.trajectory[1, :3]).images)
    b = np.asarray(task.bottleneck)
    np.testing.assert_allclose(rec["distance"][0], np.linalg.norm(res.trajectory[0, :6, 4:] - b[4:], axis=-1),
                               rtol=1e-5)
    assert rec["frames"][0, 0].std() > 3  # the object is in view

    videos = rollout_videos(tmp_path, tmp_path / "v", n_rollouts=5, which=("omni", "narrow"), fps=4, scale=2)
    assert [v.name for v in videos] == [f"{tmp_path.name}_omni_0.mp4", f"{tmp_path.name}_omni_1.mp4"]
    frames = read_video_frames(videos[1])
    assert frames.shape == (3 + 4, 48, 48, 3)  # steps 0..2, then the last held for a second
    up = np.repeat(np.repeat(rec["frames"][1, 0], 2, 0), 2, 1).astype(float)
    assert np.abs(frames[0, :30].astype(float) - up[:30]).mean() < 6  # above the label strip; lossy codec
