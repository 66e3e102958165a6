"""Augmented dataset: save/load round trip, action statistics, and one validation error per case."""

import numpy as np
import pytest

from opgen_jax.augment.dataset import load_dataset, save_dataset
from opgen_jax.errors import DatasetError
from opgen_jax.io import read_replay_buffer, write_replay_buffer


def _arrays(k=12, seed=0):
    rng = np.random.default_rng(seed)
    return dict(
        img=rng.integers(0, 256, (k, 64, 64, 3), dtype=np.uint8),
        action=rng.normal(size=(k, 4, 7)).astype(np.float32),
        eef_pose=rng.normal(size=(k, 7)).astype(np.float32),
        cam_pose=rng.normal(size=(k, 7)).astype(np.float32),
        gripper=(rng.random(k) > 0.5).astype(np.float32),
        weight=rng.random(k).astype(np.float32) + 0.1,
        episode_ends=np.array([5, 9, k]),
    )


@pytest.mark.parametrize("suffix", [".zarr", ".npz"])
def test_round_trip_and_stats(tmp_path, suffix):
    a = _arrays()
    path = save_dataset(tmp_path / f"dataset{suffix}", **a, attrs={"task": "mug"})
    ds = load_dataset(path)
    for k in ("img", "action", "eef_pose", "cam_pose", "gripper", "weight", "episode_ends"):
        np.testing.assert_array_equal(getattr(ds, k), a[k])
    flat = a["action"].astype(np.float64).reshape(-1, 7)
    np.testing.assert_allclose(ds.stats["min"], flat.min(0), rtol=1e-6)
    np.testing.assert_allclose(ds.stats["max"], flat.max(0), rtol=1e-6)
    np.testing.assert_allclose(ds.stats["mean"], flat.mean(0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(ds.stats["std"], flat.std(0), rtol=1e-5)
    assert ds.attrs["task"] == "mug" and ds.attrs["num_points"] == 12
    np.testing.assert_allclose(ds.attrs["action_stats"]["max"], flat.max(0), rtol=1e-6)
    np.testing.assert_array_equal(ds.episode_ids(), [0] * 5 + [1] * 4 + [2] * 3)


def test_weight_absent_is_uniform(tmp_path):
    a = _arrays()
    a["weight"] = None
    ds = load_dataset(save_dataset(tmp_path / "d.zarr", **a))
    np.testing.assert_array_equal(ds.weight, np.ones(12, np.float32))


def _write_raw(tmp_path, mutate):
    a = _arrays()
    ends = a.pop("episode_ends")
    data = dict(a)
    ends = mutate(data) if mutate else ends
    if ends is None:
        ends = np.array([5, 9, 12])
    return write_replay_buffer(tmp_path / "d.zarr", data, ends)


def test_missing_path(tmp_path):
    with pytest.raises(DatasetError, match="not found"):
        load_dataset(tmp_path / "nope.zarr")


def test_missing_key(tmp_path):
    def mutate(d):
        del d["cam_pose"]
    path = _write_raw(tmp_path, mutate)
    with pytest.raises(DatasetError, match=r"data/cam_pose.*\(K, 7\)"):
        load_dataset(path)


def test_missing_episode_ends(tmp_path):
    import zarr

    path = _write_raw(tmp_path, None)
    root = zarr.open_group(str(path), mode="a")
    del root["meta"]["episode_ends"]
    with pytest.raises(DatasetError, match="meta/episode_ends"):
        load_dataset(path)


def test_wrong_shape(tmp_path):
    def mutate(d):
        d["action"] = d["action"][:, :, :6]
    path = _write_raw(tmp_path, mutate)
    with pytest.raises(DatasetError, match=r"data/action has shape \(12, 4, 6\), expected \(K, A, 7\)"):
        load_dataset(path)


def test_wrong_image_dtype(tmp_path):
    def mutate(d):
        d["img"] = d["img"].astype(np.float32)
    path = _write_raw(tmp_path, mutate)
    with pytest.raises(DatasetError, match=r"data/img has dtype float32, expected \(K, H, W, 3\) uint8"):
        load_dataset(path)


def test_inconsistent_lengths(tmp_path):
    def mutate(d):
        d["gripper"] = d["gripper"][:-1]
    path = _write_raw(tmp_path, mutate)
    with pytest.raises(DatasetError, match=r"data/gripper has 11 rows"):
        load_dataset(path)


def test_nan(tmp_path):
    def mutate(d):
        d["eef_pose"][7, 2] = np.nan
    path = _write_raw(tmp_path, mutate)
    with pytest.raises(DatasetError, match=r"data/eef_pose contains NaN.*row 7"):
        load_dataset(path)


def test_bad_episode_ends(tmp_path):
    path = _write_raw(tmp_path, lambda d: np.array([5, 9, 11]))
    with pytest.raises(DatasetError, match="episode_ends"):
        load_dataset(path)


def test_negative_weight(tmp_path):
    def mutate(d):
        d["weight"][0] = -1.0
    path = _write_raw(tmp_path, mutate)
    with pytest.raises(DatasetError, match="data/weight"):
        load_dataset(path)


def test_save_validates(tmp_path):
    a = _arrays()
    a["action"] = a["action"][..., None]
    with pytest.raises(DatasetError, match="data/action"):
        save_dataset(tmp_path / "d.zarr", **a)
    assert not (tmp_path / "d.zarr").exists()


def test_store_readable_as_replay_buffer(tmp_path):
    path = save_dataset(tmp_path / "d.zarr", **_arrays())
    data, ends, attrs = read_replay_buffer(path)
    assert set(data) == {"img", "action", "eef_pose", "cam_pose", "gripper", "weight"}
    assert ends.tolist() == [5, 9, 12] and "action_stats" in attrs
