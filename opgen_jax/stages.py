"""Stage bodies that need no Pipeline state: the demo stage, figures, the simulator's field, recorded rollouts.

`opgen_jax.pipeline.Pipeline` orders the stages and caches them; what a stage computes from its
inputs alone lives here, so that the orchestration stays short.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from opgen_jax.io import atomic_path, write_json
from opgen_jax.renderers import warp_device
from opgen_jax.rundir import RunDir, load_task

if TYPE_CHECKING:
    from opgen_jax.config import OpgenConfig

__all__ = ["stage_demo", "dataset_contact_sheet", "fit_sim_field", "true_collision_fraction",
           "record_rollouts", "RECORDED_ROLLOUTS"]

# Rollouts per start set whose frames and poses the evaluation keeps (eval/rollouts.npz) for the
# report's videos: a few, so the file stays small at paper scale (300 steps of 64x64 frames each).
RECORDED_ROLLOUTS = 2


def stage_demo(cfg: OpgenConfig, run: RunDir):
    """Records the scripted demonstration and writes `demo/demo.zarr` and `demo/contact_sheet.png`."""
    import jax

    from opgen_jax.demo import save_demo
    from opgen_jax.report.images import contact_sheet, save_png
    from opgen_jax.world.demonstrator import record_demo

    t0 = time.perf_counter()
    task = load_task(cfg)
    demo = record_demo(jax.random.PRNGKey(cfg.seed), task, cfg.demo, device=warp_device(cfg))
    save_demo(demo, run.artefact("demo"))
    idx = np.unique(np.linspace(0, demo.num_frames - 1, 24).round().astype(int))
    idx = np.unique(np.concatenate([idx, [demo.bottleneck_index]]))
    labels, colours = [], []
    for i in idx:
        phase = "skill" if i >= demo.bottleneck_index else "motion"
        labels.append(f"t={i / demo.fps:.2f}s {phase}\ng={demo.actions[i, 6]:.0f} grip={demo.gripper[i]:.0f}")
        colours.append((255, 200, 80) if phase == "skill" else (255, 255, 255))
    sheet = contact_sheet(demo.images[idx], labels, cols=8, scale=2, colours=colours,
                          title=f"{task.name}: {demo.num_frames} frames at {demo.fps:.0f} Hz, "
                                f"bottleneck at frame {demo.bottleneck_index}")
    save_png(sheet, run.artefact("demo_sheet"))
    run.record("demo", time.perf_counter() - t0)
    return demo


def dataset_contact_sheet(run: RunDir, method: str, summary: dict) -> None:
    """`dataset/contact_sheet.png`: 32 samples of the written dataset with their labels."""
    from opgen_jax.augment.dataset import load_dataset
    from opgen_jax.report.images import contact_sheet, save_png

    ds = load_dataset(run.artefact("dataset"))
    idx = np.linspace(0, len(ds.img) - 1, min(32, len(ds.img))).round().astype(int)
    labels = [f"#{i} g={ds.action[i, 0, 6]:.0f}\nw={ds.weight[i]:.2f}" for i in idx]
    save_png(contact_sheet(ds.img[idx], labels, cols=8, scale=2,
                           title=f"{method}: {len(ds.img)} samples, "
                                 f"{summary['near_fraction'] * 100:.1f}% near the bottleneck"),
             run.artefact("dataset_sheet"))


def fit_sim_field(run: RunDir, demo, task, gcfg, nerf_cfg, key, *, device: str, log=print) -> None:
    """The paper's visual simulator: a field fitted to the full ground-truth scan (`gcfg.scan`),
    written to `sim/nerf`, with its PSNR on the demo's own frames in `sim/metrics.json`."""
    import jax

    from opgen_jax import nerf
    from opgen_jax.demo import segment_object
    from opgen_jax.generation import get_generator
    from opgen_jax.generation.metrics import psnr
    from opgen_jax.generation.stage import generation_inputs
    from opgen_jax.geometry import Cameras

    k_gen, k_fit = jax.random.split(key)
    _, inputs, queries, _, _ = generation_inputs(demo, gcfg)
    views = get_generator("scan", gcfg, task=task, device=device).generate(inputs, queries, k_gen)
    log(f"[simfield] fitting the simulator's field to {len(views)} ground-truth scan views")
    field = nerf.fit(views, nerf_cfg, k_fit)
    # fidelity where it matters: the demo's own (segmented, ground-truth) frames
    idx = np.linspace(0, len(demo.images) - 1, min(16, len(demo.images))).round().astype(int)
    rgb, _, _ = nerf.render(field, Cameras(poses=np.asarray(demo.cam_poses[idx], np.float32),
                                            intrinsics=demo.intrinsics))
    ref = segment_object(demo.images[idx], demo.masks[idx])
    pooled = float(psnr(nerf.to_uint8(rgb).reshape(1, -1), ref.reshape(1, -1))[0])  # over all frames
    nerf.save_field(field, run.artefact("sim_nerf"))
    write_json({"n_views": len(views), "psnr_demo_frames": pooled, "n_frames": len(idx)},
               run.artefact("sim_metrics"))


def true_collision_fraction(mesh, eef_poses: np.ndarray, *, device: str, margin: float = 0.0) -> float:
    """Share of poses at which any EEF sphere penetrates the TRUE object (exact warp query)."""
    import jax.numpy as jnp

    from opgen_jax.collision import WarpMesh, eef_sphere_centres, eef_spheres, query_sdf

    spheres = eef_spheres()
    handle = WarpMesh(mesh, device=device)
    centres = np.asarray(eef_sphere_centres(jnp.asarray(eef_poses, jnp.float32), spheres))  # (K, S, 3)
    d = np.asarray(query_sdf(centres.reshape(-1, 3), handle, impl="warp")).reshape(centres.shape[:-1])
    clear = d - np.asarray(spheres.radii)[None]
    return float(np.mean(np.any(clear < -margin, axis=-1)))


def record_rollouts(path, rollouts: dict, simulator, bottleneck, *, n: int = RECORDED_ROLLOUTS) -> None:
    """Writes the first `n` rollouts of each start set to `path` (eval/rollouts.npz): per set
    `<set>/frames (R, T, H, W, 3)` rendered by the evaluation's own simulator at every step,
    `<set>/poses (R, T, 7)`, `<set>/distance (R, T)` to the bottleneck (m), and `<set>/steps`,
    `<set>/success`, `<set>/closed` `(R,)`; T is the longest of those rollouts plus one.

    Args:
      rollouts: {start set: `RolloutResult` with `trajectory`} from `evaluate_policy(rollouts=...)`.
      simulator: the evaluation's simulator (the frames are what the policy saw).
      bottleneck: `(7,)` the task's bottleneck pose.
    """
    b = np.asarray(bottleneck, np.float64)
    arrays = {}
    shape = (simulator.intrinsics.height, simulator.intrinsics.width, 3)
    for which, res in rollouts.items():
        r = min(n, len(res.success))
        if r == 0:
            continue
        steps = np.asarray(res.steps[:r], np.int64)
        T = int(steps.max()) + 1
        poses = np.asarray(res.trajectory[:r, :T], np.float32)
        flat = poses.reshape(-1, 7)
        # in batches of at most 256 views, the size of one evaluation render call at paper scale
        frames = np.concatenate([simulator.observe(flat[i:i + 256]).images for i in range(0, len(flat), 256)])
        frames = frames.reshape(r, T, *shape)
        arrays.update({f"{which}/frames": frames, f"{which}/poses": poses,
                       f"{which}/distance": np.linalg.norm(poses[..., 4:7] - b[4:7], axis=-1).astype(np.float32),
                       f"{which}/steps": steps, f"{which}/success": np.asarray(res.success[:r], bool),
                       f"{which}/closed": np.asarray(res.closed[:r], bool)})
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
