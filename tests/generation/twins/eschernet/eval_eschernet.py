"""A test twin of EscherNet's `eval_eschernet.py`: its CLI, inputs and outputs, with the true object
rendered in place of the diffusion model.

It stands where EscherNet's checkout would (`generator.eschernet.repo=tests/generation/twins/eschernet`)
and runs as EscherNet's script does: from a working directory holding `./6DoF/` (it imports
`get_pose` from there, as the original does), over every object folder in `--data_dir`, reading the
GSO layout with the original's own steps (`plt.imread`, transparent pixels to white, a bilinear
resize to `--resolution`, `get_pose` on the 3x4 `.npy` matrices, `pose[1:3, :] *= -1` on the
OpenCV target poses), and writing `logs_6DoF/<data_type>/N<T_in>M<T_out>/<obj>/` as it does (`0.png`
side by side for T_out < 100, else `<i>.png` and `output.gif`; `input.png`; `gt.png`).

In place of the model it renders the true object (opgen_jax's GT renderer) from the target poses,
read in EscherNet's convention: 4x4 world-to-camera, Blender camera axes, fx = 280 at 256 px
(`6DoF/dataset.py`), white background. The object sits as in EscherNet's training renders: the
centre of its bounding box at the origin that every camera looks at (`normalize_scene`), upright
(+z). Its size in those units is what a perfect model would take it to be: the one whose
silhouettes match the input images at the input poses (EscherNet's own recipes scale the cameras
to its training radius, never the object, so the object's size reaches the model only through
the pixels). Cameras far outside the training radii [1.5, 2.2], where the real model's output is
meaningless, make the twin refuse (exit status 3) rather than imitate garbage.

"Weights" (`--pretrained_model_name_or_path`): the object, see `tests/generation/twins/true_object.py`
(a mesh file, `task:<name>[:<seed>]`, or for anything else such as EscherNet's default
`kxic/eschernet-6dof`, `$OPGEN_TWIN_TASK`, default `task:mug:0`).
"""

import argparse
import os
import sys

import cv2
import matplotlib.pyplot as plt
import numpy as np
from PIL import Image
from skimage.io import imsave

# beyond these camera distances (EscherNet units) the twin refuses: 2/3 of the smallest training
# radius to 1.5x the largest
RADIUS_LIMITS = (1.0, 3.3)
FOCAL_256 = 280.0  # EscherNet 6DoF/dataset.py: fx = fy = 560 / (512 / 256)
FIT_SIZE = 128  # silhouettes are matched at (at most) this size when the twin infers the object's scale


def parse_args(input_args=None):
    # the original's arguments, same names and defaults
    parser = argparse.ArgumentParser(description="EscherNet eval twin (renders the true object)")
    parser.add_argument("--pretrained_model_name_or_path", type=str, default="lambdalabs/sd-image-variations-diffusers",
                        required=True)
    parser.add_argument("--revision", type=str, default=None, required=False)
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--num_train_epochs", type=int, default=1)
    parser.add_argument("--T_in", type=int, default=1)
    parser.add_argument("--T_out", type=int, default=1)
    parser.add_argument("--guidance_scale", type=float, default=3.0)
    parser.add_argument("--data_dir", type=str, default=".")
    parser.add_argument("--data_type", type=str, default="GSO25")
    parser.add_argument("--cape_type", type=str, default="6DoF")
    parser.add_argument("--output_dir", type=str, default="logs_eval")
    parser.add_argument("--mixed_precision", type=str, default=None, choices=["no", "fp16", "bf16"])
    parser.add_argument("--enable_xformers_memory_efficient_attention", default=True)
    args = parser.parse_args(input_args)
    if args.resolution % 8 != 0:
        raise ValueError("`--resolution` must be divisible by 8 for consistently sized encoded images.")
    return args


def cameras(w2c_blender: np.ndarray, size: int, scale: float = 1.0):
    """opgen_jax cameras for 4x4 world-to-camera matrices in Blender axes, positions divided by
    `scale` (a metric object seen from cameras at p / s looks as the s-scaled object from p)."""
    from scipy.spatial.transform import Rotation

    from opgen_jax.geometry import Cameras, Intrinsics

    c2w = np.linalg.inv(np.diag([1.0, -1.0, -1.0, 1.0]) @ np.asarray(w2c_blender, np.float64))  # OpenCV axes
    f = FOCAL_256 * size / 256.0
    poses = np.concatenate([Rotation.from_matrix(c2w[:, :3, :3]).as_quat(scalar_first=True),
                            c2w[:, :3, 3] / scale], axis=1)
    return Cameras(poses=poses.astype(np.float32), intrinsics=Intrinsics(fx=f, fy=f, cx=size / 2, cy=size / 2,
                                                                        width=size, height=size))


def infer_scale(scene, pose_in: np.ndarray, images_in: np.ndarray) -> float:
    """The object size (units per metre) whose silhouettes best match the input images (IoU)."""
    from opgen_jax.world.render import render

    size = min(FIT_SIZE, images_in.shape[1])
    target = np.stack([cv2.resize((~np.all(im >= 250, axis=-1)).astype(np.float32), (size, size),
                                  interpolation=cv2.INTER_AREA) >= 0.5 for im in images_in])

    def iou(log_s):
        m = render(scene, cameras(pose_in, size, float(np.exp(log_s))), shadows=False).mask
        return float((m & target).sum() / max((m | target).sum(), 1))

    grid = np.log(np.geomspace(1e-2, 1e3, 71))
    scores = [iou(g) for g in grid]
    i = int(np.argmax(scores))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    g = (np.sqrt(5.0) - 1.0) / 2.0
    for _ in range(18):  # golden-section search within the best grid cell's neighbours
        c, d = b - g * (b - a), a + g * (b - a)
        if iou(c) >= iou(d):
            b = d
        else:
            a = c
    return float(np.exp(0.5 * (a + b)))


def main(args):
    CaPE_TYPE = args.cape_type
    if CaPE_TYPE != "6DoF":
        raise ValueError("the twin implements CaPE_TYPE 6DoF only")
    sys.path.insert(0, "./6DoF/")
    from dataset import get_pose  # noqa: E402  (EscherNet's own import, from the working directory)

    DATA_DIR = args.data_dir
    DATA_TYPE = args.data_type
    if DATA_TYPE == "GSO25":
        T_in_DATA_TYPE, T_out_DATA_TYPE, T_out = "render_mvs_25", "render_mvs_25", 25
    elif DATA_TYPE == "GSO3D":
        T_in_DATA_TYPE, T_out_DATA_TYPE, T_out = "render_mvs_25", "render_sync_36_single", 36
    elif DATA_TYPE == "GSO100":
        T_in_DATA_TYPE, T_out_DATA_TYPE, T_out = "render_mvs_25", "render_spiral_100", 100
    else:
        raise NotImplementedError
    T_in = args.T_in
    OUTPUT_DIR = f"logs_{CaPE_TYPE}/{DATA_TYPE}/N{T_in}M{T_out}"
    os.makedirs(OUTPUT_DIR, exist_ok=True)
    obj_names = [f for f in os.listdir(DATA_DIR) if os.path.isdir(os.path.join(DATA_DIR, f))]
    h = args.resolution
    bg_color = [1.0, 1.0, 1.0, 1.0]

    import sys as _sys
    from pathlib import Path as _Path

    from opgen_jax.world.render import build_scene, render

    # a test fixture run as a script by another interpreter: the repository root holds `tests`
    _sys.path.insert(0, str(_Path(__file__).resolve().parents[4]))
    from tests.generation.twins.true_object import load_object

    scene = build_scene(load_object(args.pretrained_model_name_or_path), table=False)

    def load_image(img_path):  # the original's steps
        img = plt.imread(img_path)
        img[img[:, :, -1] == 0.0] = bg_color
        img = Image.fromarray(np.uint8(img[:, :, :3] * 255.0)).convert("RGB")
        return np.asarray(img.resize((args.resolution, args.resolution), Image.BILINEAR))

    for obj_name in obj_names:
        input_image, pose_in, pose_out, gt_image = [], [], [], []
        for T_in_index in np.arange(T_in):
            base = os.path.join(DATA_DIR, obj_name, T_in_DATA_TYPE, f"model/{T_in_index:03d}")
            pose_in.append(get_pose(np.concatenate([np.load(base + ".npy")[:3, :], np.array([[0, 0, 0, 1]])], axis=0)))
            input_image.append(load_image(base + ".png"))
        for T_out_index in np.arange(T_out):
            base = os.path.join(DATA_DIR, obj_name, T_out_DATA_TYPE, f"model/{T_out_index:03d}")
            pose = get_pose(np.concatenate([np.load(base + ".npy")[:3, :], np.array([[0, 0, 0, 1]])], axis=0))
            if T_out_DATA_TYPE != "render_mvs_25":  # opencv coordinate
                pose[1:3, :] *= -1
            pose_out.append(pose)
            gt_image.append(load_image(base + ".png"))
        pose_in, pose_out = np.stack(pose_in), np.stack(pose_out)
        assert T_in == len(input_image) == pose_in.shape[0] and T_out == pose_out.shape[0]

        # the "model": the true object, its size read off the inputs, seen from the targets
        centres = -np.einsum("nji,nj->ni", np.concatenate([pose_in, pose_out])[:, :3, :3],
                             np.concatenate([pose_in, pose_out])[:, :3, 3])
        dist = np.linalg.norm(centres, axis=1)
        if dist.min() < RADIUS_LIMITS[0] or dist.max() > RADIUS_LIMITS[1]:
            print(f"twin: camera distances {dist.min():.3f}..{dist.max():.3f} lie outside {RADIUS_LIMITS}, far from "
                  "EscherNet's training radius [1.5, 2.2]", file=sys.stderr)
            sys.exit(3)
        s = infer_scale(scene, pose_in, np.stack(input_image))
        print(f"twin: {obj_name}: object scale {s:.4f} units per metre", file=sys.stderr)
        image = render(scene, cameras(pose_out, h, s)).rgb  # (T_out, h, w, 3) uint8 on white

        output_dir = os.path.join(OUTPUT_DIR, obj_name)
        os.makedirs(output_dir, exist_ok=True)
        imsave(os.path.join(output_dir, "input.png"), np.concatenate(input_image, 1), check_contrast=False)
        if T_out >= 100:
            for i in range(T_out):
                imsave(os.path.join(output_dir, f"{i}.png"), image[i], check_contrast=False)
            frames = [Image.fromarray(image[i]) for i in range(T_out)]
            frames[0].save(os.path.join(output_dir, "output.gif"), format="GIF", append_images=frames,
                           save_all=True, duration=50, loop=1)
        else:
            imsave(os.path.join(output_dir, "0.png"), np.concatenate(image, 1), check_contrast=False)
            imsave(os.path.join(output_dir, "gt.png"), np.concatenate(gt_image, 1), check_contrast=False)


if __name__ == "__main__":
    main(parse_args())
