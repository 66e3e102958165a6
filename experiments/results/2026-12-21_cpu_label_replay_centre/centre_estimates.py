"""The object centre estimated from each task's demo (motion-phase masks and camera poses), against
the task's bounding-box centre: rays through each mask's centroid (the project's estimate,
`generation.centre.demo_object_center`) and rays through each mask's box centre (an alternative).

    python experiments/results/2026-12-21_cpu_label_replay_centre/centre_estimates.py [task ...]
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

from opgen_jax.compose import compose_config
from opgen_jax.generation.centre import demo_object_center
from opgen_jax.generation.protocol import cam_to_world
from opgen_jax.pipeline import Pipeline
from opgen_jax.rundir import RunDir


def box_centre_estimate(demo, min_mask_fraction=0.005):
    """As `demo_object_center`, with each ray through the mask's box centre instead of its centroid."""
    last = int(demo.bottleneck_index) if demo.bottleneck_index > 0 else demo.num_frames - 1
    masks = np.asarray(demo.masks[: last + 1], bool)
    keep = masks.reshape(len(masks), -1).mean(axis=1) >= min_mask_fraction
    T = cam_to_world(np.asarray(demo.cam_poses[: last + 1], np.float32)[keep])
    K = demo.intrinsics
    P, b = np.zeros((3, 3)), np.zeros(3)
    for m, Ti in zip(masks[keep], T, strict=True):
        v, u = np.nonzero(m)
        d = Ti[:3, :3] @ np.array([((u.min() + u.max()) / 2 + 0.5 - K.cx) / K.fx,
                                   ((v.min() + v.max()) / 2 + 0.5 - K.cy) / K.fy, 1.0])
        d /= np.linalg.norm(d)
        Pi = np.eye(3) - np.outer(d, d)
        P, b = P + Pi, b + Pi @ Ti[:3, 3]
    return np.linalg.solve(P, b)


for t in sys.argv[1:] or ["mug", "drill", "fryer", "plane", "bin", "coffee_pot"]:
    for seed in (0, 1):
        cfg = compose_config(["preset=paper", f"task={t}", f"seed={seed}"])
        with tempfile.TemporaryDirectory() as tmp:
            pipe = Pipeline(cfg, RunDir(Path(tmp) / "run"), log=lambda _: None)
            demo, c = pipe.demo(), np.asarray(pipe.task.object_center)
            a, b = demo_object_center(demo), box_centre_estimate(demo)
            print(f"{t} seed {seed}: centroid rays {100 * np.linalg.norm(a - c):.2f} cm off {np.round(100 * (a - c), 1)}, "
                  f"box-centre rays {100 * np.linalg.norm(b - c):.2f} cm off {np.round(100 * (b - c), 1)}")
