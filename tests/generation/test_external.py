"""`external`: folder + command protocol driven by tests/generation/fake_generator.py."""

import sys
from pathlib import Path

import jax
import numpy as np
import pytest

from opgen_jax.errors import ConfigError, GeneratorError
from opgen_jax.generation import ExternalConfig, GenerationConfig, get_generator
from opgen_jax.generation.spiral import cameras_on_sphere
from opgen_jax.geometry import Cameras, Intrinsics, Views

SCRIPT = str(Path(__file__).with_name("fake_generator.py"))


def _inputs(n=3, size=32):
    intr = Intrinsics.from_fov(60, size, size)
    cams = cameras_on_sphere(np.zeros(3), 0.3, np.deg2rad(np.arange(n) * 40.0), np.full(n, 0.4), intr)
    rng = np.random.default_rng(0)
    images = rng.integers(0, 255, (n, size, size, 3), dtype=np.uint8)
    masks = rng.random((n, size, size)) > 0.5
    return Views(images=images, masks=masks, cameras=cams)


def _gen(*extra, command=None):
    cmd = command if command is not None else [sys.executable, SCRIPT, "{in_dir}", "{out_dir}", *extra]
    return get_generator("external", GenerationConfig(external=ExternalConfig(command=cmd)))


def test_success_reprojects_the_nearest_input():
    inp = _inputs()
    # queries: the input poses themselves (reversed), plus one near input 1
    poses = np.concatenate([np.asarray(inp.cameras.poses)[::-1], np.asarray(inp.cameras.poses)[1:2]])
    queries = Cameras(poses=poses, intrinsics=inp.cameras.intrinsics)
    out = _gen().generate(inp, queries, jax.random.key(0))
    assert out.images.shape == (4, 32, 32, 3) and out.images.dtype == np.uint8
    np.testing.assert_array_equal(out.images[0], inp.images[2])  # PNG round trip is lossless
    np.testing.assert_array_equal(out.images[3], inp.images[1])
    np.testing.assert_array_equal(out.masks[1], inp.masks[1])  # alpha channel -> mask
    assert out.cameras is queries


def test_query_size_differs_from_inputs():
    inp = _inputs()
    queries = cameras_on_sphere(np.zeros(3), 0.3, np.array([0.1, 1.0]), np.array([0.4, 0.4]),
                                Intrinsics.from_fov(60, 24, 20))
    out = _gen().generate(inp, queries, jax.random.key(0))
    assert out.images.shape == (2, 20, 24, 3) and out.masks.shape == (2, 20, 24)


def test_missing_command():
    with pytest.raises(GeneratorError, match="not found"):
        _gen(command=["/nonexistent/eschernet_wrapper", "{in_dir}", "{out_dir}"]).generate(
            _inputs(), _inputs().cameras, jax.random.key(0))
    with pytest.raises(ConfigError, match="generation.external.command"):
        _gen(command=[]).generate(_inputs(), _inputs().cameras, jax.random.key(0))


def test_nonzero_exit_reports_stderr():
    with pytest.raises(GeneratorError, match=r"status 3[\s\S]*CUDA out of memory"):
        _gen("--mode", "fail").generate(_inputs(), _inputs().cameras, jax.random.key(0))


def test_wrong_count():
    with pytest.raises(GeneratorError, match="wrote 2 images.*expected 3"):
        _gen("--mode", "wrong_count").generate(_inputs(), _inputs().cameras, jax.random.key(0))


def test_wrong_size():
    with pytest.raises(GeneratorError, match="33x32 pixels, expected 32x32"):
        _gen("--mode", "wrong_size").generate(_inputs(), _inputs().cameras, jax.random.key(0))
