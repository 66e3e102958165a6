"""`scan`: the paper's full hemispherical scan of the true object (~600 GT views), the Upper Bound.

It ignores the queries: its views are its own ring cameras (`ring_scan`), at the queries' distance
to the object centre and with their intrinsics, because a full scan is what the UB has, not views
at the spiral poses. It reads the true object (`task.mesh`, `task.object_center`): with `oracle` the
only generator that does (`generation.stage.READS_TRUTH`, docs/geometry.md).
"""

from __future__ import annotations

import jax
import numpy as np

from opgen_jax.errors import ConfigError
from opgen_jax.generation.oracle import gt_renderer
from opgen_jax.generation.protocol import Generator
from opgen_jax.generation.registry import register_generator
from opgen_jax.generation.spiral import ring_scan
from opgen_jax.geometry import Cameras, Views

__all__ = ["make_scan"]


@register_generator("scan")
def make_scan(cfg, *, task=None, device: str | None = None) -> Generator:
    if task is None:
        raise ConfigError("generator 'scan' renders the true object: pass the task (get_generator(..., task=task))")
    render_views = gt_renderer(task.mesh, device=device)
    center = np.asarray(task.object_center, np.float64)

    def generate(inputs: Views, queries: Cameras, key: jax.Array) -> Views:
        del inputs, key  # deterministic GT scan
        q = np.asarray(queries.poses, np.float64)[:, 4:7]
        radius = cfg.radius or float(np.median(np.linalg.norm(q - center, axis=1)))
        cams = ring_scan(center, radius, n_rings=cfg.scan.n_rings, per_ring=cfg.scan.per_ring,
                         elevation_deg=tuple(cfg.scan.elevation_deg), intrinsics=queries.intrinsics)
        return render_views(cams)

    return Generator("scan", generate, any_pose=False)
