"""No leaks: what a method produces from a demo does not change when the true object does.

The same recorded demonstration (its RGB frames, masks, poses, intrinsics and calibration) is
given to each method twice: once with the task's true object, once with a perturbed truth (the
mesh moved by a few millimetres and rescaled by 4 %, the task's and the demo file's
`object_center` moved with it). Every method except the ones allowed to read the true object
(`oracle`, `scan`/`ub`) must produce bit-identical generated views, radiance field, extracted
mesh, anchored trajectories and dataset; the oracle's views must differ, so the test can fail.
"""

from __future__ import annotations

import dataclasses
import shutil

import jax
import numpy as np
import pytest
import trimesh

from opgen_jax.cli import compose_config
from opgen_jax.pipeline import Pipeline, RunDir, load_task

# smoke preset, shrunk to seconds per stage; every stage still runs for real
TINY = [
    "preset=smoke", "device=cpu", "seed=0", "task=mug",
    "demo.motion_seconds=2.0", "demo.fps=10", "demo.image_size=32",
    "generator.n_queries=8", "generator.metrics_renderer=none", "generator.hull.resolution=24",
    "generator.scan.n_rings=1", "generator.scan.per_ring=8",
    "nerf.n_steps=60", "nerf.steps_per_chunk=30", "nerf.occ_warmup_steps=16", "nerf.batch_rays=512",
    "nerf.occ_resolution=16", "mesh_resolution=24",
    "atg.num_trajectories=2", "atg.num_seeds=1", "atg.num_iters=4", "atg.num_waypoints=8", "atg.check_points=16",
    "augment.num_points=12", "augment.render_batch=12",
]
SHIFT = np.array([0.004, -0.003, 0.002])
SCALE = 1.04


def perturbed(task):
    """The same task with its true object rescaled about its centre and moved."""
    c = np.asarray(task.object_center, np.float64)
    mesh = task.mesh.copy()
    T = trimesh.transformations.translation_matrix(c + SHIFT) @ np.diag([SCALE] * 3 + [1.0]) \
        @ trimesh.transformations.translation_matrix(-c)
    mesh.apply_transform(T)
    return dataclasses.replace(task, mesh=mesh, object_center=c + SHIFT)


def _move_demo_centre(run_root):
    """The demo file's `object_center` attribute (the simulator's truth) moved with the object;
    its frames, masks and poses untouched."""
    import zarr

    root = zarr.open_group(str(run_root / "demo" / "demo.zarr"), mode="r+")
    meta = root.attrs if "object_center" in root.attrs else root["data"].attrs
    meta["object_center"] = (np.asarray(meta["object_center"]) + SHIFT).tolist()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One recorded demo (run dir with its demo stage done)."""
    root = tmp_path_factory.mktemp("leaks")
    cfg = compose_config([*TINY, "method=no_aug"])
    Pipeline(cfg, RunDir(root / "demo_run"), log=lambda s: None).demo()
    return root, root / "demo_run"


def _pipeline(recorded, name, overrides, truth):
    """A pipeline on a copy of the recorded demo; `truth="perturbed"` hands it the perturbed task
    and a demo file whose `object_center` attribute moved."""
    root, demo_run = recorded
    run = root / name / truth
    shutil.copytree(demo_run, run)
    cfg = compose_config([*TINY, *overrides])
    pipe = Pipeline(cfg, RunDir(run), log=lambda s: None)
    if truth == "perturbed":
        _move_demo_centre(run)
        pipe._task = perturbed(load_task(cfg))
    return pipe


def _npz(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _assert_same_arrays(a: dict, b: dict, what: str):
    assert a.keys() == b.keys(), what
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=f"{what}: {k}")


def _field_leaves(run):
    from opgen_jax import nerf

    return {str(i): np.asarray(x) for i, x in enumerate(jax.tree_util.tree_leaves(nerf.load_field(run / "nerf")))}


def _dataset(run):
    from opgen_jax.augment.dataset import load_dataset

    ds = load_dataset(run / "dataset" / "dataset.zarr")
    return {"img": ds.img, "action": ds.action, "weight": ds.weight}


def _outputs(pipe, stages):
    run = pipe.run.root
    out = {}
    if "generate" in stages:
        pipe.generate()
        out["views"] = _npz(run / "generation" / "views.npz")
        out["field"] = _field_leaves(run)
        out["mesh"] = {"obj": np.frombuffer((run / "mesh" / "object.obj").read_bytes(), np.uint8)}
        out["centre"] = {"c": pipe.object_center()}
    if "views" in stages:
        from opgen_jax.generation.stage import run_generation
        from opgen_jax.pipeline import generator_name

        gcfg = dataclasses.replace(pipe.cfg.generator, generator=generator_name(pipe.cfg))
        res = run_generation(pipe.demo(), pipe.task, gcfg, jax.random.key(0), pipe.run.folder("generation"),
                             nerf_cfg=pipe.nerf_cfg(), device="cpu")
        out["views"] = _npz(run / "generation" / "views.npz")
        out["inputs"] = {"images": np.asarray(res["inputs"].images), "masks": np.asarray(res["inputs"].masks),
                         "depth": np.asarray(res["inputs"].depth if res["inputs"].depth is not None else 0)}
        out["nerf_cfg"] = {"center": np.asarray(pipe.nerf_cfg().center), "half_size": np.asarray(pipe.nerf_cfg().half_size)}
    if "render" in stages:
        from opgen_jax.geometry import Cameras

        demo = pipe.demo()
        cams = Cameras(poses=np.asarray(demo.cam_poses[::4], np.float32), intrinsics=demo.intrinsics)
        out["render"] = {"img": np.asarray(pipe.render_fn(demo)(cams))}
    if "atg" in stages:
        pipe.atg()
        out["atg"] = _npz(run / "atg" / "trajectories.npz")
    if "dataset" in stages:
        pipe.dataset()
        out["dataset"] = _dataset(run)
    return out


# method -> (overrides, stages compared). op_gen runs the whole chain (generation, the field and
# its mesh, ATG, dataset). ATG and the mesh-rendered dataset then run the same code for spartn
# (the field's mesh and the estimated centre in), and the field is a deterministic function of
# the generated views, the field's config (its box centre) and the key, so for spartn and op_pcd
# the test compares those inputs ("views") instead of fitting two more fields; op_pcd's dataset
# renderer (its generator) is compared on the demo's own camera poses ("render").
METHODS = {
    "op_gen": (["method=op_gen", "generator.generator=hull"], ("generate", "atg", "dataset")),
    "op_pcd": (["method=op_pcd"], ("views", "render")),
    "spartn": (["method=spartn"], ("views",)),
    "no_aug": (["method=no_aug"], ("dataset",)),
    # the ladder's hull_tex: the views re-coloured and re-outlined from the input frames and masks, and
    # the dataset rendered by that generator itself
    "hull_tex": (["rung=hull_tex"], ("views", "render")),
}


@pytest.fixture(scope="module")
def compared(recorded):
    """method -> (outputs with the true object, outputs with the perturbed one, the perturbed pipeline)."""
    return {}


def _compare(recorded, compared, method):
    if method not in compared:
        overrides, stages = METHODS[method]
        ref = _outputs(_pipeline(recorded, method, overrides, "true"), stages)
        pipe = _pipeline(recorded, method, overrides, "perturbed")
        compared[method] = (ref, _outputs(pipe, stages), pipe)
    return compared[method]


@pytest.mark.parametrize("method", list(METHODS))
def test_method_output_ignores_the_true_object(recorded, compared, method):
    ref, got, _ = _compare(recorded, compared, method)
    assert ref.keys() == got.keys() and ref
    for what in ref:
        _assert_same_arrays(ref[what], got[what], f"{method} {what}")


def test_ggmp_inputs_ignore_the_true_object(recorded, compared):
    """GGMP plans on op_gen's generated field and mesh (the same generation stage, compared above)
    from the same estimated centre and the demo's bottleneck."""
    _, _, op_gen = _compare(recorded, compared, "op_gen")
    pipes = []
    for truth in ("true", "perturbed"):
        run = recorded[0] / "op_gen" / truth
        cfg = compose_config([*TINY, "method=ggmp", "generator.generator=hull"])
        pipe = Pipeline(cfg, RunDir(run), log=lambda s: None)
        if truth == "perturbed":
            pipe._task = op_gen.task
        assert pipe.keys["generate"] == op_gen.keys["generate"]  # op_gen's generated field and mesh
        pipes.append(pipe)
    a, b = pipes
    np.testing.assert_array_equal(a.object_center(), b.object_center())
    np.testing.assert_array_equal(a.demo().bottleneck_pose, b.demo().bottleneck_pose)
    assert np.linalg.norm(a.object_center() - b.task.object_center) > 1e-3  # not the truth it was handed


def test_oracle_output_follows_the_true_object(recorded):
    """The control: the oracle reads the true object, so its views change with it."""
    from opgen_jax.generation.stage import run_generation

    root, demo_run = recorded
    cfg = compose_config([*TINY, "method=op_gen", "generator.generator=oracle"])
    pipe = Pipeline(cfg, RunDir(demo_run), log=lambda s: None)
    demo, task = pipe.demo(), pipe.task
    views = {}
    for truth, t in (("true", task), ("perturbed", perturbed(task))):
        res = run_generation(demo, t, cfg.generator, jax.random.key(0), root / "oracle" / truth, device="cpu")
        views[truth] = np.asarray(res["views"].masks)
    assert not np.array_equal(views["true"], views["perturbed"])
    assert views["true"].sum() < views["perturbed"].sum()  # the rescaled object looks larger
