"""The appearance gap: what a trained policy does on its own training views against the
simulator's views at the very same EEF poses, binned by the distance to the bottleneck.

    python experiments/diagnostics/appearance_gap.py runs/mug-op_gen [--per-bin 64] [--grid gap.png]

Per bin: the share of chunks whose first action commands the skill (gripper > 0.5; the label is 1
only within 1 cm), the median cosine between predicted and labelled translation, and the mean
translation error, on the training image and on the GT simulator's image of the same pose. A policy
that closes far earlier on simulator views than on training views has learnt the generator's
appearance rather than the object's shape (found on `mug`, see README "Results").
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np

BINS_CM = ((0, 1), (1, 2), (2, 3.5), (3.5, 5), (5, 8), (8, 15))


def _chunk_stats(policy, images: np.ndarray, labels: np.ndarray, key) -> tuple[float, float, float]:
    a = np.asarray(policy.act(jnp.asarray(images), key))
    t, tl = a[:, 0, :3], labels[:, 0, :3]
    cos = np.sum(t * tl, 1) / (np.linalg.norm(t, axis=1) * np.linalg.norm(tl, axis=1) + 1e-9)
    return float(np.mean(a[:, 0, 6] > 0.5)), float(np.median(cos)), float(np.mean(np.linalg.norm(t - tl, axis=1)))


def appearance_gap(run_dir: str | Path, per_bin: int = 64, seed: int = 0, grid: str | None = None) -> list[dict]:
    from omegaconf import OmegaConf

    from opgen_jax.augment.dataset import load_dataset
    from opgen_jax.demo.io import load_demo
    from opgen_jax.geometry import Cameras
    from opgen_jax.pipeline import gt_segmented_renderer
    from opgen_jax.policy import Policy
    from opgen_jax.world.tasks import get_task

    run = Path(run_dir)
    ds = load_dataset(run / "dataset" / "dataset.zarr")
    demo = load_demo(run / "demo" / "demo.zarr")
    policy = Policy.load(run / "policy")
    tcfg = OmegaConf.to_container(OmegaConf.load(run / "config.yaml"), resolve=True)["task"]
    task = get_task(tcfg["name"], mesh_path=tcfg.get("mesh"), scale=tcfg.get("scale"))
    render = gt_segmented_renderer(task.mesh, "cuda:0" if jax.default_backend() == "gpu" else "cpu")
    d = np.linalg.norm(ds.eef_pose[:, 4:] - np.asarray(demo.bottleneck_pose)[4:], axis=1)
    rng = np.random.default_rng(seed)
    T = jaxlie.SE3(jnp.asarray(np.asarray(demo.T_eef_cam, np.float32)))
    rows = []
    for lo, hi in BINS_CM:
        idx = np.flatnonzero((d >= lo / 100) & (d < hi / 100))
        if len(idx) == 0:
            continue
        idx = np.sort(rng.choice(idx, min(per_bin, len(idx)), replace=False))
        cams = (jaxlie.SE3(jnp.asarray(ds.eef_pose[idx])) @ T).wxyz_xyz
        sim = np.asarray(render(Cameras(poses=cams, intrinsics=demo.intrinsics)))
        train = ds.img[idx]
        row = {"bin_cm": [lo, hi], "n": int(len(idx)), "label_close": float(np.mean(ds.action[idx, 0, 6] > 0.5)),
               "mean_abs_pixel_diff": float(np.mean(np.abs(train.astype(float) - sim.astype(float))))}
        for name, images in (("train", train), ("sim", sim)):
            close, cos, terr = _chunk_stats(policy, images, ds.action[idx], jax.random.key(seed + 1))
            row[name] = {"close": close, "cos_median": cos, "t_err_mm": terr * 1000}
        rows.append(row)
        if grid and lo == 3.5:
            import cv2

            sheet = np.concatenate([np.concatenate(list(train[:8]), 1), np.concatenate(list(sim[:8]), 1)], 0)
            cv2.imwrite(grid, cv2.resize(sheet[..., ::-1], None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST))
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir")
    p.add_argument("--per-bin", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--grid", default=None, help="PNG: 8 training views (top) and their simulator views at 3.5-5 cm")
    a = p.parse_args()
    print("| to-go (cm) | n | label close | pixel diff | close: train / sim | cos: train / sim | t err (mm): train / sim |")
    print("|---|---|---|---|---|---|---|")
    for r in appearance_gap(a.run_dir, a.per_bin, a.seed, a.grid):
        tr, si = r["train"], r["sim"]
        print(f"| {r['bin_cm'][0]}–{r['bin_cm'][1]} | {r['n']} | {r['label_close']:.2f} | {r['mean_abs_pixel_diff']:.1f} "
              f"| {tr['close']:.2f} / {si['close']:.2f} | {tr['cos_median']:.2f} / {si['cos_median']:.2f} "
              f"| {tr['t_err_mm']:.1f} / {si['t_err_mm']:.1f} |")


if __name__ == "__main__":
    main()
