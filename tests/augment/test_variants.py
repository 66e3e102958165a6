"""Every ATG variant's dataset has the requested K and the requested gripper balance."""

import dataclasses

import jax
import numpy as np
import pytest

from opgen_jax.atg import VARIANTS, ATGConfig, generate_trajectories
from opgen_jax.augment.config import AugmentConfig
from opgen_jax.augment.dataset import load_dataset
from opgen_jax.augment.stage import build_dataset
from opgen_jax.collision import WarpMesh, bake_sdf
from opgen_jax.demo import segment_object
from opgen_jax.geometry import Intrinsics
from opgen_jax.world.render import build_scene, render
from opgen_jax.world.task import default_T_eef_cam
from tests.world.synthetic import box_task

K = 160
CFG = ATGConfig(num_points=K, num_trajectories=4, num_seeds=2, num_waypoints=10, num_iters=30,
                num_anchors=3, check_points=24)


@pytest.fixture(scope="module")
def scene():
    task = box_task()
    handle = WarpMesh(task.mesh, device="cpu")
    sdf = bake_sdf(handle, voxel_size=0.01, padding=0.05)
    r = build_scene(task.mesh, device="cpu")

    def render_fn(cams):
        out = render(r, cams)
        return segment_object(out.rgb, out.mask)

    return task, handle, sdf, render_fn


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_variant_dataset_size_and_gripper_balance(scene, tmp_path, variant):
    task, handle, sdf, render_fn = scene
    traj, _ = generate_trajectories(jax.random.key(1), task, sdf, handle, dataclasses.replace(CFG, variant=variant),
                                    default_T_eef_cam())
    acfg = AugmentConfig(num_points=K, oversample_fraction=0.3, render_batch=80)
    build_dataset(tmp_path / "d.zarr", traj.poses, traj.episode_ends, bottleneck=task.bottleneck,
                  T_eef_cam=default_T_eef_cam(), intrinsics=Intrinsics.from_fov(70.0, 16, 16),
                  render_fn=render_fn, cfg=acfg, progress=False)
    ds = load_dataset(tmp_path / "d.zarr")
    assert len(ds.img) == K and ds.episode_ends[-1] == K
    near = ds.action[:, 0, 6] > 0.5
    assert 0 < near.sum() < K  # every trajectory ends at the bottleneck: some, not all, are near
    assert (ds.weight * near).sum() / ds.weight.sum() == pytest.approx(0.3, rel=1e-5)
    # each episode ends at the bottleneck, so its last sample is labelled "close"
    assert np.all(ds.action[ds.episode_ends - 1, 0, 6] == 1.0)
