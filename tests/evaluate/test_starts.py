"""Narrow/Omni start sets: azimuth ranges, workspace shell, camera on the object, determinism."""

import jax.numpy as jnp
import numpy as np
import pytest

from opgen_jax.errors import ConfigError
from opgen_jax.evaluate.starts import eval_starts, start_azimuths_deg
from opgen_jax.geometry import as_se3, optical_axis_distance
from opgen_jax.world.task import default_T_eef_cam
from opgen_jax.world.tasks import get_task

N = 40


@pytest.fixture(scope="module")
def task():
    return get_task("mug")


def _ang_dist(a, b):
    return np.abs((a - b + 180.0) % 360.0 - 180.0)


def test_azimuth_ranges_and_shell(task):
    c, ws = task.object_center, task.workspace
    narrow = eval_starts(task, N, "narrow", seed=0)
    omni = eval_starts(task, N, "omni", seed=0)
    d_n = _ang_dist(start_azimuths_deg(narrow, c), ws.demo_azimuth_deg)
    d_o = _ang_dist(start_azimuths_deg(omni, c), ws.demo_azimuth_deg)
    assert d_n.max() <= 45.0 + 1e-6 and d_o.min() >= 45.0 - 1e-6
    assert d_o.max() > 120.0  # Omni covers the far side, not just the fan's edges
    for poses in (narrow, omni):
        d = poses[:, 4:7] - c
        r = np.linalg.norm(d, axis=1)
        el = np.degrees(np.arcsin(d[:, 2] / r))
        assert r.min() >= ws.radius[0] - 1e-9 and r.max() <= ws.radius[1] + 1e-9
        assert el.min() >= ws.elevation_deg[0] - 1e-6 and el.max() <= ws.elevation_deg[1] + 1e-6
        np.testing.assert_allclose(np.linalg.norm(poses[:, :4], axis=1), 1.0, atol=1e-5)


def test_cameras_look_at_object(task):
    poses = eval_starts(task, N, "omni", seed=3)
    cam = as_se3(jnp.asarray(poses, jnp.float32)) @ as_se3(jnp.asarray(default_T_eef_cam(), jnp.float32))
    d = np.asarray(optical_axis_distance(cam, jnp.asarray(task.object_center, jnp.float32)))
    assert d.max() < 2e-3  # metres off the optical axis


def test_deterministic_per_seed(task):
    a = eval_starts(task, N, "narrow", seed=7)
    np.testing.assert_array_equal(a, eval_starts(task, N, "narrow", seed=7))
    assert not np.allclose(a, eval_starts(task, N, "narrow", seed=8))
    assert not np.allclose(a[:, 4:], eval_starts(task, N, "omni", seed=7)[:, 4:])
    # the first n of a larger set are not required to match, but the same n must
    np.testing.assert_array_equal(eval_starts(task, 5, "omni", seed=1), eval_starts(task, 5, "omni", seed=1))


def test_bad_set_name(task):
    with pytest.raises(ConfigError, match="narrow"):
        eval_starts(task, 3, "wide")
