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
from opgen_jax.pipeline import Pipeline
from opgen_jax.rundir import RunDir

for t in sys.argv[1:] or ["mug", "drill", "fryer", "plane", "bin", "coffee_pot"]:
    for seed in (0, 1):
        cfg = compose_config(["preset=paper", f"task={t}", f"seed={seed}"])
        with tempfile.TemporaryDirectory() as tmp:
            pipe = Pipeline(cfg, RunDir(Path(tmp) / "run"), log=lambda _: None)
            demo, c = pipe.demo(), np.asarray(pipe.task.object_center)
            a, b = demo_object_center(demo), demo_object_center(demo, rays="box")
            print(f"{t} seed {seed}: centroid rays {100 * np.linalg.norm(a - c):.2f} cm off {np.round(100 * (a - c), 1)}, "
                  f"box-centre rays {100 * np.linalg.norm(b - c):.2f} cm off {np.round(100 * (b - c), 1)}")
