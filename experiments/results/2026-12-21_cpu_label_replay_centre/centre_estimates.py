"""The object centre estimated from each task's demo (motion-phase masks and camera poses), against
the task's bounding-box centre: rays through each mask's centroid (the project's estimate,
`generation.centre.demo_object_center`) and rays through each mask's box centre (an alternative).

    python experiments/results/2026-12-21_cpu_label_replay_centre/centre_estimates.py [task ...]
"""

import dataclasses
import sys
import tempfile
from pathlib import Path

import numpy as np

from opgen_jax.compose import compose_config
from opgen_jax.generation.centre import demo_object_center
from opgen_jax.pipeline import Pipeline
from opgen_jax.rundir import RunDir


def box_centre_estimate(demo):
    """As `demo_object_center`, with each ray through the mask's box centre instead of its centroid:
    the same estimate on masks filled out to their bounding boxes (a filled box's centroid is its
    centre). The frames kept are the original masks' (`min_mask_fraction` of the object's area)."""
    masks = np.asarray(demo.masks, bool)
    boxed = np.zeros_like(masks)
    for m, out in zip(masks, boxed, strict=True):
        if m.mean() >= 0.005:  # demo_object_center's min_mask_fraction, on the original area
            v, u = np.nonzero(m)
            out[v.min(): v.max() + 1, u.min(): u.max() + 1] = True
    return demo_object_center(dataclasses.replace(demo, masks=boxed))


for t in sys.argv[1:] or ["mug", "drill", "fryer", "plane", "bin", "coffee_pot"]:
    for seed in (0, 1):
        cfg = compose_config(["preset=paper", f"task={t}", f"seed={seed}"])
        with tempfile.TemporaryDirectory() as tmp:
            pipe = Pipeline(cfg, RunDir(Path(tmp) / "run"), log=lambda _: None)
            demo, c = pipe.demo(), np.asarray(pipe.task.object_center)
            a, b = demo_object_center(demo), box_centre_estimate(demo)
            print(f"{t} seed {seed}: centroid rays {100 * np.linalg.norm(a - c):.2f} cm off {np.round(100 * (a - c), 1)}, "
                  f"box-centre rays {100 * np.linalg.norm(b - c):.2f} cm off {np.round(100 * (b - c), 1)}")
