"""The renderers the stages and the report share: the segmented ground truth, a field, its mesh, the simulator.

Each returns `render_fn(cameras)` in the form `opgen_jax.evaluate.Simulator` and the dataset
writer take. They live once here so that the evaluation, the augmentation and the report's
figures render the same way.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from opgen_jax.config import OpgenConfig

__all__ = ["warp_device", "gt_segmented_renderer", "field_mesh_renderer", "field_renderer", "make_simulator"]


def warp_device(cfg: OpgenConfig) -> str:
    """The warp device for `cfg.device` ("auto": cuda:0 when CUDA is available)."""
    from opgen_jax.warp_init import init_warp

    wp = init_warp()  # quiet: no banner, no CUDA-driver line (OPGEN_WARP_VERBOSE=1 shows them)
    if cfg.device == "cpu":
        return "cpu"
    if cfg.device.startswith("cuda") or (cfg.device == "auto" and wp.is_cuda_available()):
        return "cuda:0" if cfg.device in ("auto", "cuda") else cfg.device
    return "cpu"


def gt_segmented_renderer(mesh, device, *, with_masks: bool = False, unlit: bool = False):
    """The ground-truth renderer, the object segmented onto the constant background.

    Args:
      mesh: the object (trimesh), placed in the world frame.
      device: warp device.
      with_masks: also return the object masks (`(images, masks)`, what a simulator needs);
        else the images alone, spread over every GPU of the host (the dataset's path).
      unlit: colours as stored (ambient 1, no shadows), for meshes whose colours already hold
        the shading, such as a field's radiance-coloured mesh.
    """
    from opgen_jax.demo import SEGMENT_BACKGROUND, segment_object
    from opgen_jax.world.render import build_scene, render, render_devices, render_segmented_split

    scene = build_scene(mesh, device=device)
    light = dict(ambient=1.0, shadows=False) if unlit else {}
    # The dataset's images are spread over every GPU of the host (one scene copy per card).
    copies = [scene] if with_masks else [scene] + [build_scene(mesh, device=d) for d in render_devices(device)[1:]]

    def fn(cams):
        if not with_masks:  # composed on the device; only the images come back (the dataset's path)
            return render_segmented_split(copies, cams, fill=SEGMENT_BACKGROUND, **light)
        out = render(scene, cams, **light)
        return segment_object(out.rgb, out.mask, SEGMENT_BACKGROUND), out.mask

    return fn


def field_mesh_renderer(mesh, device):
    """Renders a radiance field's extracted, radiance-coloured mesh as the field would look:
    unlit, the object segmented onto the constant background like the field's own renders."""
    return gt_segmented_renderer(mesh, device, unlit=True)


def field_renderer(field, *, with_masks: bool = False):
    """A fitted radiance field's renders (uint8), with `alpha > 0.5` as the masks if asked."""
    from opgen_jax import nerf

    def fn(cams):
        rgb, _, alpha = nerf.render(field, cams)
        if with_masks:
            return np.asarray(nerf.to_uint8(rgb)), np.asarray(alpha) > 0.5
        return nerf.to_uint8(rgb)

    return fn


def make_simulator(kind: str, task, demo, device: str, *, field=None, render_fn=None):
    """The visual simulator of the evaluation (`eval.simulator`).

    Args:
      kind: "gt" (warp, the true mesh), "nerf" (the paper's: a field fitted to the full scan) or
        "train" (the renderer of the policy's own dataset: a diagnostic of the appearance gap).
      task: the task (its true mesh gives the masks and the collision geometry).
      demo: the demonstration (its calibration T_eef_cam and intrinsics).
      device: warp device.
      field: the full-scan field, for "nerf".
      render_fn: the dataset's renderer (`cameras -> images`), for "train".
    """
    from opgen_jax.evaluate import Simulator

    if kind == "train":
        if render_fn is None:
            raise ValueError("make_simulator: eval.simulator=train needs the dataset's renderer")
        return Simulator.from_render_fn(render_fn, demo.T_eef_cam, demo.intrinsics, mesh=task.mesh, name="train")
    if kind == "nerf":
        if field is None:
            raise ValueError("make_simulator: eval.simulator=nerf needs the full-scan field (sim/nerf)")
        return Simulator.from_render_fn(field_renderer(field, with_masks=True), demo.T_eef_cam, demo.intrinsics,
                                        mesh=task.mesh, name="nerf")
    return Simulator.from_render_fn(gt_segmented_renderer(task.mesh, device, with_masks=True),
                                    demo.T_eef_cam, demo.intrinsics, mesh=task.mesh, name="gt")
