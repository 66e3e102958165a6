"""The `mug` task with its grasp rolled 180 degrees about the approach axis, for one experiment.

A parallel gripper grasps the rim the same either way, but the wrist camera then sits over the mug
instead of outside it, and a start near the demonstration's azimuth needs a median 74 degrees of
rotation to the bottleneck instead of 158 (Omni: 120 instead of 94). Importing this module patches
the task registry in this process; run the CLI through it:

    python experiments/diagnostics/flipped_mug.py run preset=cpu task=mug rung=hull_tex run_dir=runs/mug-flipped

Not a task of the package: the runs it makes carry `task=mug` in their config, so read them only
through it (`rotation_tracking.py --flipped-mug`).
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
from scipy.spatial.transform import Rotation

from opgen_jax.world.tasks import registry

_BUILD = registry.BUILDERS["mug"]


def _flipped(scale, seed):
    spec = _BUILD(scale, seed)
    q = (Rotation.from_quat(spec.grasp[:4], scalar_first=True) * Rotation.from_euler("z", 180, degrees=True)).as_quat(
        scalar_first=True)
    return dataclasses.replace(spec, grasp=np.concatenate([q if q[0] >= 0 else -q, spec.grasp[4:]]))


registry.BUILDERS["mug"] = _flipped

if __name__ == "__main__":
    from opgen_jax.cli import main

    sys.exit(main())
