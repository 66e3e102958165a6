"""Grouped training: M models trained by one vmapped step equal the same models trained alone,
a killed group resumes exactly, and incompatible configs fall into separate groups."""

import dataclasses
import json

import jax
import numpy as np
import pytest

from opgen_jax.errors import ConfigError
from opgen_jax.policy import Policy, PolicyConfig, train_policy
from opgen_jax.policy.group import group_key, partition, train_group
from tests.policy.synthetic import write_synthetic

# A tiny network at batch 16: three models, six steps, evaluations at 2, 4, 6. Parameters agree to
# ~2e-6 (the vmapped convolutions sum in another order; lr 1e-3 moves them ~1e-3 a step).
TINY = dict(image_size=32, crop_size=28, resnet_width=8, down_dims=(32, 64), diffusion_step_embed_dim=32,
            batch_size=16, warmup_steps=2, lr=1e-3, val_fraction=0.1, val_max_samples=64, num_steps=6,
            eval_every=2, steps_per_call=2)
SIZES = (96, 64, 40)  # datasets of different sizes: padding must not change a model's numbers
KEYS = (11, 12, 13)


def _params(folder, which="latest"):
    return [np.asarray(x) for x in jax.tree.leaves(Policy.load(folder, which=which).params)]


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("group")
    paths = []
    for i, k in enumerate(SIZES):
        write_synthetic(root / f"d{i}.zarr", k=k, seed=i)
        paths.append(root / f"d{i}.zarr")
    cfg = PolicyConfig(**TINY)
    keys = [jax.random.PRNGKey(k) for k in KEYS]
    group = train_group(paths, [root / f"g{i}" for i in range(3)], [cfg] * 3, keys, progress=False)
    return root, paths, cfg, keys, group


def test_group_equals_lone_runs(setup):
    root, paths, cfg, keys, group = setup
    for i in range(3):
        lone = train_policy(paths[i], root / f"l{i}", cfg, keys[i], progress=False)
        g = group[i]
        assert g["eval_steps"] == lone["eval_steps"] == [2, 4, 6]
        assert (g["num_train"], g["num_val"]) == (lone["num_train"], lone["num_val"])
        np.testing.assert_allclose(g["train_loss"], lone["train_loss"], rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose(g["val_loss"], lone["val_loss"], rtol=1e-4, atol=1e-6)
        assert g["best_step"] == lone["best_step"]
        for which in ("latest", "best"):
            for x, y in zip(_params(root / f"g{i}", which), _params(root / f"l{i}", which), strict=True):
                np.testing.assert_allclose(x, y, rtol=1e-4, atol=2e-5)
        # The same files as a lone run, and a config.json that Policy.load reads.
        for name in ("config.json", "metrics.json", "checkpoints/latest", "checkpoints/best"):
            assert (root / f"g{i}" / name).exists(), name
        assert json.loads((root / f"g{i}" / "config.json").read_text()) == json.loads(
            (root / f"l{i}" / "config.json").read_text())
    # The models differ from one another (the comparison above could fail).
    assert group[0]["train_loss"] != group[1]["train_loss"]


def test_group_resume_after_kill_equals_uninterrupted(setup, tmp_path):
    root, paths, cfg, keys, group = setup
    outs = [tmp_path / f"r{i}" for i in range(3)]
    part = train_group(paths, outs, [cfg] * 3, keys, progress=False, stop_after=3)  # mid-window
    assert all(p["eval_steps"] == [2] for p in part)
    # (models left at different steps by a kill between their saves: tests/policy/test_kill.py)
    rest = train_group(paths, outs, [cfg] * 3, keys, progress=False)
    for i in range(3):
        assert rest[i]["eval_steps"] == [2, 4, 6]
        np.testing.assert_allclose(rest[i]["train_loss"], group[i]["train_loss"], rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose(rest[i]["val_loss"], group[i]["val_loss"], rtol=1e-4, atol=1e-6)
        for x, y in zip(_params(outs[i]), _params(root / f"g{i}"), strict=True):
            np.testing.assert_allclose(x, y, rtol=1e-4, atol=2e-5)


def test_partition_by_shape_changing_fields():
    a = PolicyConfig(**TINY)
    same = dataclasses.replace(a, steps_per_call=3, num_devices=1)  # change no numbers: one group
    wide = dataclasses.replace(a, resnet_width=16)
    crop = dataclasses.replace(a, image_size=40, crop_size=36)
    lr = dataclasses.replace(a, lr=3e-4)
    assert group_key(a) == group_key(same)
    assert partition([a, wide, same, crop, lr, wide]) == [[0, 2], [1, 5], [3], [4]]
    assert partition([a, same, a], max_size=2) == [[0, 1], [2]]
    with pytest.raises(ConfigError, match=r"policy\.resnet_width.*partition"):
        train_group(["x", "y"], ["p", "q"], [a, wide], [jax.random.PRNGKey(0)] * 2, progress=False)
