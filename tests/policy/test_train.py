"""Training on a synthetic dataset: it learns, resumes exactly, and round-trips through Policy.load."""

import dataclasses
import json
import logging

import jax
import numpy as np
import orbax.checkpoint as ocp
import pytest

from opgen_jax.errors import CheckpointError, DatasetError
from opgen_jax.policy import Policy, PolicyConfig, train_policy
from opgen_jax.policy.checkpoint import restore_checkpoint
from opgen_jax.policy.trainer import get_trainer
from tests.policy.synthetic import ACTIONS, make_images, write_synthetic

TINY = dict(image_size=32, crop_size=28, resnet_width=8, down_dims=(32, 64),
            diffusion_step_embed_dim=32, batch_size=32, warmup_steps=20, lr=1e-3, val_fraction=0.1,
            val_max_samples=64)
# The short run shared by the resume and round-trip tests (one compiled scan length: 2 steps).
SHORT = dict(TINY, num_steps=12, eval_every=4, steps_per_call=2)

# Mean |error| of the predicted action chunk, in units of each dimension's range in the data,
# averaged over the non-constant dimensions: chance (a random colour's action) is about 0.45.
# Observed 0.19 after 1500 steps on CPU.
LEARN_THRESHOLD = 0.25


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("policy")
    write_synthetic(root / "dataset.zarr", k=96)
    cfg = PolicyConfig(**SHORT)
    metrics = train_policy(root / "dataset.zarr", root / "policy", cfg, jax.random.PRNGKey(7),
                           progress=False)
    return root, cfg, metrics


def test_metrics_written(trained):
    root, _, metrics = trained
    assert metrics["eval_steps"] == [4, 8, 12]
    assert len(metrics["train_loss"]) == len(metrics["val_loss"]) == 3
    assert metrics["best_step"] in metrics["eval_steps"] and metrics["steps_per_s"] > 0
    assert metrics["best_val_loss"] == min(metrics["val_loss"])
    assert metrics["num_train"] + metrics["num_val"] == 96 and metrics["num_val"] % 8 == 0
    on_disk = json.loads((root / "policy" / "metrics.json").read_text())
    assert on_disk["val_loss"] == metrics["val_loss"]


def test_colour_jitter_changes_training_not_evaluation(tmp_path, trained):
    """With jitter the same seed trains to other weights (the augmentation is applied); without it
    the random stream is the one it always was (the same weights as the shared run)."""
    root, cfg, metrics = trained
    again = train_policy(root / "dataset.zarr", tmp_path / "plain", cfg, jax.random.PRNGKey(7), progress=False)
    assert again["val_loss"] == metrics["val_loss"]
    jit = train_policy(root / "dataset.zarr", tmp_path / "jitter", dataclasses.replace(cfg, colour_jitter=0.3),
                       jax.random.PRNGKey(7), progress=False)
    assert jit["train_loss"] != metrics["train_loss"]
    assert np.all(np.isfinite(jit["val_loss"]))


@pytest.mark.slow
def test_learns_image_to_action(tmp_path):
    write_synthetic(tmp_path / "dataset.zarr", k=240)
    cfg = PolicyConfig(**TINY, num_steps=1500, eval_every=100, steps_per_call=50)
    metrics = train_policy(tmp_path / "dataset.zarr", tmp_path / "policy", cfg, jax.random.PRNGKey(0),
                           progress=False)
    assert metrics["val_loss"][-1] < 0.2 * metrics["val_loss"][0]
    policy = Policy.load(tmp_path / "policy")
    rng = np.random.default_rng(123)  # fresh images: new square positions
    labels = rng.integers(0, 3, 96)
    pred = np.asarray(policy.act(make_images(labels, rng), jax.random.PRNGKey(1)))
    assert pred.shape == (96, 4, 7)
    rng_dim = ACTIONS.max(0) - ACTIONS.min(0)
    err = np.abs(pred - ACTIONS[labels][:, None, :]) / np.where(rng_dim > 0, rng_dim, 1.0)
    assert err[..., rng_dim > 0].mean() < LEARN_THRESHOLD, err.mean()


def test_act_is_deterministic_per_key_and_unnormalised(trained):
    root, _, _ = trained
    policy = Policy.load(root / "policy", which="latest")
    img = make_images([0, 1], np.random.default_rng(0))
    a1 = np.asarray(policy.act(img, jax.random.PRNGKey(5)))
    a2 = np.asarray(policy.act(img, jax.random.PRNGKey(5)))
    np.testing.assert_array_equal(a1, a2)
    # DDIM clips normalised x0 to [-1, 1], so actions stay inside the data's per-dim range (+ slack).
    lo, hi = ACTIONS.min(0), ACTIONS.max(0)
    assert np.all(a1 >= lo - 0.05 * (hi - lo + 1e-3) - 1e-3)
    assert np.all(a1 <= hi + 0.05 * (hi - lo + 1e-3) + 1e-3)
    with pytest.raises(ValueError, match="uint8"):
        policy.act(img.astype(np.float32), jax.random.PRNGKey(0))


def test_exact_resume(tmp_path, trained):
    root, cfg, full = trained
    key = jax.random.PRNGKey(7)
    # Interrupted mid-window (step 6 of the window 4..8) and restarted.
    part = train_policy(root / "dataset.zarr", tmp_path / "b", cfg, key, progress=False, stop_after=6)
    assert part["eval_steps"] == [4]
    rest = train_policy(root / "dataset.zarr", tmp_path / "b", cfg, key, progress=False)
    assert rest["eval_steps"] == full["eval_steps"] == [4, 8, 12]
    assert rest["train_loss"] == full["train_loss"]
    assert rest["val_loss"] == full["val_loss"]
    pa = Policy.load(root / "policy", which="latest").params
    pb = Policy.load(tmp_path / "b", which="latest").params
    for x, y in zip(jax.tree.leaves(pa), jax.tree.leaves(pb), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    # A fresh run in another folder with another key differs (the check above can fail).
    other = train_policy(root / "dataset.zarr", tmp_path / "c", cfg, jax.random.PRNGKey(8), progress=False,
                         stop_after=4)
    assert other["train_loss"][0] != full["train_loss"][0]


def test_incompatible_checkpoint_and_missing_files(tmp_path, trained, caplog):
    root, cfg, _ = trained
    with pytest.raises(CheckpointError, match="no policy folder"):
        Policy.load(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(CheckpointError, match="config.json"):
        Policy.load(tmp_path / "empty")
    # A config.json claiming another architecture than the checkpoint's arrays.
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(root / "policy", bad)
    blob = json.loads((bad / "config.json").read_text())
    blob["policy"]["down_dims"] = [32, 128]
    (bad / "config.json").write_text(json.dumps(blob))
    with caplog.at_level(logging.ERROR, logger="asyncio"):
        with pytest.raises(CheckpointError, match=r"incompatible config.*arrays of other shapes.*stored"):
            Policy.load(bad)
        import gc

        gc.collect()  # an orbax read task left failed would log "Task exception was never retrieved" here
    assert not [r for r in caplog.records if "never retrieved" in r.getMessage()]
    # Resuming a folder with another config is refused.
    other = PolicyConfig(**{**SHORT, "lr": 3e-3})
    with pytest.raises(CheckpointError, match=r"different config.*\['lr'\]"):
        train_policy(root / "dataset.zarr", root / "policy", other, jax.random.PRNGKey(0), progress=False)


def test_dataset_shape_mismatch_with_config(tmp_path):
    write_synthetic(tmp_path / "d.zarr", k=32)
    cfg = PolicyConfig(**{**TINY, "image_size": 64, "crop_size": 58}, num_steps=2)
    with pytest.raises(DatasetError, match=r"data/img has shape \(32, 32, 32, 3\), expected \(K, 64, 64, 3\)"):
        train_policy(tmp_path / "d.zarr", tmp_path / "p", cfg, jax.random.PRNGKey(0), progress=False)


def test_restored_state_is_the_saved_one_on_the_steps_sharding(trained):
    """Checkpoints go through host arrays (policy/checkpoint.py); what comes back must be device
    arrays on exactly the sharding the jitted steps return, or the next step would compile again."""
    root, cfg, _ = trained
    trainer = get_trainer(cfg, jax.local_devices()[:1])
    state, meta = restore_checkpoint(root / "policy" / "checkpoints" / "latest", trainer)
    assert int(state.step) == 12 and isinstance(meta, dict)
    want = trainer.abstract_state()
    for got, w in zip(jax.tree.leaves(state), jax.tree.leaves(want), strict=True):
        assert isinstance(got, jax.Array) and got.sharding == trainer.replicated
        assert got.shape == w.shape and got.dtype == w.dtype
    # the oracle: orbax's own restore into device arrays, without the host path
    latest = (root / "policy" / "checkpoints" / "latest").absolute()
    with ocp.CheckpointManager(latest, item_handlers={"state": ocp.StandardCheckpointHandler()}) as mgr:
        ref = mgr.restore(12, args=ocp.args.Composite(state=ocp.args.StandardRestore(want)))["state"]
    for x, y in zip(jax.tree.leaves(state), jax.tree.leaves(ref), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_crop_size_zero_feeds_the_whole_image():
    """`crop_size=0` (the default since 2026-12-21) is the network on the whole image: in training and
    in validation the same loss as an explicit full-size crop with the same parameters and key, and
    not the loss of a real crop (which would see other pixels)."""
    import jax.numpy as jnp

    rng = np.random.default_rng(0)
    img = jnp.asarray(make_images(rng.integers(0, 2, 8), rng, size=32))
    cfgs = {c: PolicyConfig(**{**TINY, "crop_size": c}, num_steps=2) for c in (0, 32, 28)}
    assert PolicyConfig().crop_size == 0 and PolicyConfig().input_size == PolicyConfig().image_size
    state = get_trainer(cfgs[32], jax.local_devices()[:1])._fresh_state(jax.random.PRNGKey(0))
    act = jnp.asarray(rng.normal(size=(8, cfgs[0].pred_horizon, cfgs[0].action_dim)), jnp.float32)
    key = jax.random.PRNGKey(3)
    for train in (True, False):
        loss = {c: np.asarray(get_trainer(cfg, jax.local_devices()[:1])._per_sample_loss(
            state.params, img, act, key, train=train)) for c, cfg in cfgs.items()}
        np.testing.assert_array_equal(loss[0], loss[32])
        assert not np.allclose(loss[0], loss[28])
