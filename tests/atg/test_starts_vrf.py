"""Start sampling, view re-focus and point allocation against closed-form expectations."""

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
import pytest

from opgen_jax.atg import (
    ATGConfig,
    allocate_points,
    azimuth_window,
    refocus,
    sample_starts,
    variant_spec,
)
from opgen_jax.errors import ConfigError
from opgen_jax.geometry import optical_axis_distance, perturb_rotation, rotation_angle
from opgen_jax.world.task import Workspace, default_T_eef_cam

from .scene import CENTRE, box_task

T_EC = jaxlie.SE3(jnp.asarray(default_T_eef_cam(), jnp.float32))
# float32 rotations: the re-focused axis passes the target within a few micrometres per metre.
FOCUS_TOL = 1e-4


def _axis_dist(T_eef):
    return np.asarray(optical_axis_distance(jaxlie.SE3(jnp.asarray(T_eef)) @ T_EC, jnp.asarray(CENTRE)))


def test_starts_on_shell_and_focused():
    task = box_task()
    ws = task.workspace
    poses = np.asarray(sample_starts(jax.random.key(0), task, 256, perturb_deg=0.0))
    d = poses[:, 4:] - CENTRE
    r = np.linalg.norm(d, axis=-1)
    el = np.rad2deg(np.arcsin(d[:, 2] / r))
    assert np.all((r >= ws.radius[0] - 1e-5) & (r <= ws.radius[1] + 1e-5))
    assert np.all((el >= ws.elevation_deg[0] - 1e-3) & (el <= ws.elevation_deg[1] + 1e-3))
    assert np.all(_axis_dist(poses) < FOCUS_TOL)
    # Omni: every quadrant of azimuth is visited.
    az = np.rad2deg(np.arctan2(d[:, 1], d[:, 0])) % 360
    assert len(np.unique((az // 90).astype(int))) == 4
    # The world up shows upwards in the image: camera +y (image down) points down in the world.
    cam_y = np.asarray((jaxlie.SE3(jnp.asarray(poses)) @ T_EC).rotation().as_matrix())[:, :, 1]
    assert np.all(cam_y[:, 2] < 0)


def test_starts_restricted_azimuth_and_perturbation():
    lo, hi = azimuth_window(-90.0, 45.0)
    key = jax.random.key(1)
    poses = np.asarray(
        sample_starts(key, Workspace(), 200, object_center=CENTRE, azimuth_range_deg=(lo, hi), perturb_deg=4.0)
    )
    d = poses[:, 4:] - CENTRE
    az = np.rad2deg(np.arctan2(d[:, 1], d[:, 0]))
    assert np.all((az >= lo - 1e-3) & (az <= hi + 1e-3))
    # A rotation of at most 4 deg about the EEF origin moves the axis by at most |p - c| sin(4 deg)
    # plus the camera's lever arm (its distance from the EEF origin) times the same angle.
    r = np.linalg.norm(d, axis=-1)
    lever = np.linalg.norm(default_T_eef_cam()[4:])
    bound = (r + lever) * np.sin(np.deg2rad(4.0)) + 1e-4
    dist = _axis_dist(poses)
    assert np.all(dist <= bound) and np.mean(dist) > 1e-3
    # Same key, same poses.
    again = sample_starts(key, Workspace(), 200, object_center=CENTRE, azimuth_range_deg=(lo, hi), perturb_deg=4.0)
    np.testing.assert_array_equal(np.asarray(again), poses)
    with pytest.raises(ConfigError, match="azimuth"):
        sample_starts(key, Workspace(), 4, object_center=CENTRE, azimuth_range_deg=(10.0, 0.0))
    with pytest.raises(ConfigError, match="object_center"):
        sample_starts(key, Workspace(), 4)


def test_refocus_is_exact_keeps_position_and_is_minimal():
    key = jax.random.key(2)
    poses = sample_starts(key, Workspace(), 64, object_center=CENTRE, perturb_deg=0.0)
    T = perturb_rotation(jax.random.key(3), jaxlie.SE3(poses), 30.0)
    F = refocus(T, jnp.asarray(CENTRE), T_EC)
    np.testing.assert_allclose(np.asarray(F.translation()), np.asarray(T.translation()), atol=1e-6)
    assert np.all(_axis_dist(F.wxyz_xyz) < FOCUS_TOL)
    # Re-focusing a focused pose changes nothing; re-focusing never turns more than the perturbation
    # plus the angle the camera offset adds (a 30 deg perturbation, here, well under 35 deg).
    again = refocus(F, jnp.asarray(CENTRE), T_EC)
    assert float(jnp.max(rotation_angle(again, F))) < 1e-3
    assert float(jnp.max(jnp.rad2deg(rotation_angle(F, T)))) < 35.0


def test_allocate_points_sums_to_k_and_follows_length():
    lengths = jnp.asarray([0.3, 0.6, 0.1, 0.45, 0.2])
    keep = jnp.asarray([True, True, False, True, True])
    counts = np.asarray(allocate_points(lengths, keep, num_points=997))
    assert counts.sum() == 997 and counts[2] == 0 and np.all(counts[keep] >= 2)
    # Largest-remainder rounding: each share is within one point of its exact proportion.
    k = np.asarray(keep)
    exact = np.asarray(lengths)[k] / np.asarray(lengths)[k].sum() * (997 - 2 * k.sum())
    assert np.all(np.abs(counts[k] - 2 - exact) < 1.0)


def test_unknown_variant_lists_valid_ones():
    with pytest.raises(ConfigError, match="op, no_vrf, mp_only, mp_vrf, linear"):
        variant_spec("curobo")
    assert ATGConfig().variant == "op"
