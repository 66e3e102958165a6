"""Per-view cost of the hull's view-dependent outline and texture (`view_silhouetted`,
`view_textured`), CPU: 1000 random views of 48 px around the test mug, from five inputs.

    JAX_PLATFORMS=cpu python experiments/bench/view_dependent.py [--views 1000]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--views", type=int, default=1000)
    a = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository's tests/ (its test mug)
    from opgen_jax.generation import HullConfig
    from opgen_jax.generation.hull import hull_model, render_hull
    from opgen_jax.generation.view_texture import view_silhouetted, view_textured
    from opgen_jax.world.render import build_scene, render
    from tests.generation.scene import mug_mesh
    from tests.generation.test_view_texture import _cams

    sc = build_scene(mug_mesh(), table=False, device="cpu")
    ic = _cams([-100, -80, -60, -40, -20], [30, 35, 40, 35, 30])
    inputs = render(sc, ic).to_views(ic)
    model = hull_model(inputs, HullConfig(resolution=48), device="cpu")
    rng = np.random.default_rng(0)
    q = _cams(list(rng.uniform(-110, -30, a.views)), list(rng.uniform(25, 45, a.views)))
    views = render_hull(model, q, device="cpu")
    at_inputs = np.asarray(render_hull(model, inputs.cameras, device="cpu").depth)
    t = time.perf_counter()
    outlined = view_silhouetted(views, inputs)
    t_sil = time.perf_counter() - t
    t = time.perf_counter()
    view_textured(outlined, inputs, at_inputs, accept_uncovered=True)
    t_tex = time.perf_counter() - t
    print(f"outline {t_sil / a.views * 1e3:.2f} ms/view, texture {t_tex / a.views * 1e3:.2f} ms/view")


if __name__ == "__main__":
    main()
