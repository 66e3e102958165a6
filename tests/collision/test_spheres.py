"""EEF collision spheres: config, frame transform, agreement with the camera calibration."""

import jax.numpy as jnp
import jaxlie
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from opgen_jax.collision import EEFSpheresConfig, eef_sphere_centres, eef_spheres
from opgen_jax.errors import ConfigError
from opgen_jax.world.task import default_T_eef_cam


def test_default_model_covers_fingers_palm_camera():
    s = eef_spheres()
    c = np.asarray(s.centres)
    assert s.num == len(EEFSpheresConfig().radii)
    # Fingers on both sides of the jaw (+-4 cm along EEF y), tips at the TCP.
    assert np.any(np.isclose(c[:, 1], 0.04)) and np.any(np.isclose(c[:, 1], -0.04))
    # The camera sphere sits where the default calibration puts the camera.
    cam = default_T_eef_cam()[4:7]
    assert np.min(np.linalg.norm(c - cam, axis=-1)) < 1e-6


@pytest.mark.parametrize("batch", [(), (1,), (3, 2)])
def test_centres_transform_like_scipy(batch):
    rng = np.random.default_rng(0)
    s = eef_spheres()
    rot = Rotation.random(int(np.prod(batch)) or 1, random_state=1)
    t = rng.normal(size=(rot.as_quat().shape[0], 3))
    q = rot.as_quat()[:, [3, 0, 1, 2]]
    poses = np.concatenate([q, t], -1).reshape(*batch, 7) if batch else np.concatenate([q, t], -1)[0]
    out = np.asarray(eef_sphere_centres(jnp.asarray(poses, jnp.float32), s))
    assert out.shape == (*batch, s.num, 3)
    want = np.einsum("nij,sj->nsi", rot.as_matrix(), np.asarray(s.centres)) + t[:, None]
    np.testing.assert_allclose(out.reshape(-1, s.num, 3), want, atol=1e-5)
    out2 = eef_sphere_centres(jaxlie.SE3(jnp.asarray(poses, jnp.float32)), s)
    np.testing.assert_allclose(np.asarray(out2), out, atol=1e-6)


def test_bad_config_raises():
    with pytest.raises(ConfigError, match="equal length"):
        eef_spheres(EEFSpheresConfig(centres=((0, 0, 0),), radii=(0.1, 0.2)))
    with pytest.raises(ConfigError, match="radius"):
        eef_spheres(EEFSpheresConfig(centres=((0, 0, 0),), radii=(-0.1,)))
