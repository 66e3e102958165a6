"""Damaged demo and dataset stores, damaged stage outputs: named in one line, or the stage reruns."""

import json
import os
import shutil
import zipfile

import numpy as np
import pytest

from opgen_jax.augment.dataset import load_dataset
from opgen_jax.cli_errors import user_error_message
from opgen_jax.demo import load_demo, save_demo
from opgen_jax.errors import DatasetError
from opgen_jax.pipeline import RunDir, run_stage

from .conftest import SMALL, assert_one_line_error, opgen_in_process, snapshot


@pytest.fixture(scope="module")
def demo_zarr(user_demo, tmp_path_factory):
    return save_demo(load_demo(user_demo), tmp_path_factory.mktemp("stores") / "demo.zarr")


def _truncate(f, keep=0.5):
    b = f.read_bytes()
    f.write_bytes(b[: int(len(b) * keep)])


def _flip_header(f):
    b = bytearray(f.read_bytes())
    b[4] ^= 0xFF  # blosc's decoded length
    f.write_bytes(bytes(b))


def _ends(p, value):
    import zarr

    zarr.open_group(str(p), mode="r+")["meta"]["episode_ends"][...] = np.array([value])


DAMAGE = {
    "truncated_img_chunk": (lambda p: _truncate(p / "data/img/0.0.0.0"), "data/img/0.0.0.0", "truncated"),
    "truncated_to_nothing": (lambda p: _truncate(p / "data/action/0.0", 0.0), "data/action/0.0", "blosc header"),
    "deleted_img_chunk": (lambda p: os.remove(p / "data/img/0.0.0.0"), "data/img", "missing"),
    "deleted_gripper_chunk": (lambda p: os.remove(p / "data/gripper/0"), "data/gripper", "missing"),
    "deleted_mask_chunk": (lambda p: os.remove(p / "data/mask/0.0.0"), "data/mask", "missing"),
    "deleted_action_chunk": (lambda p: os.remove(p / "data/action/0.0"), "data/action", "missing"),
    "header_length_changed": (lambda p: _flip_header(p / "data/mask/0.0.0"), "data/mask/0.0.0", "damaged"),
    "episode_ends_past_the_data": (lambda p: _ends(p, 100000), "episode_ends", "100000"),
    "episode_ends_short_of_the_data": (lambda p: _ends(p, 5), "episode_ends", "5"),
    "damaged_zarray": (lambda p: (p / "data/eef_pose/.zarray").write_text("{"), "data/eef_pose", ""),
}


@pytest.mark.parametrize("case", sorted(DAMAGE))
def test_damaged_user_demo_is_named_before_any_stage(capsys, tmp_path, demo_zarr, case):
    damage, where, what = DAMAGE[case]
    bad = tmp_path / "demo.zarr"
    shutil.copytree(demo_zarr, bad)
    damage(bad)
    run = tmp_path / "run"
    rc, _, err = opgen_in_process(capsys, "run", *SMALL, f"demo={bad}", f"run_dir={run}")
    assert_one_line_error(rc, err, str(bad), where, what)
    assert not run.exists()


def test_garbage_and_truncated_npz_demo(capsys, tmp_path, user_demo):
    garbage = tmp_path / "garbage.npz"
    garbage.write_text("not a zip")
    cut = tmp_path / "cut.npz"
    cut.write_bytes(user_demo.read_bytes()[: user_demo.stat().st_size // 2])
    for bad in (garbage, cut):
        rc, _, err = opgen_in_process(capsys, "run", *SMALL, f"demo={bad}", f"run_dir={tmp_path / 'run'}")
        assert_one_line_error(rc, err, str(bad))


def test_damaged_dataset_given_to_train(capsys, finished_run, tmp_path):
    ds = tmp_path / "d.zarr"
    shutil.copytree(finished_run / "dataset" / "dataset.zarr", ds)
    os.remove(ds / "data" / "action" / "0.0.0")
    with pytest.raises(DatasetError, match="data/action"):
        load_dataset(ds)
    rc, _, err = opgen_in_process(capsys, "train", *SMALL, f"dataset={ds}", f"run_dir={tmp_path / 'run'}")
    assert_one_line_error(rc, err, str(ds), "data/action", "missing")


@pytest.mark.parametrize("damage", ["truncate", "delete", "corrupt"])
def test_a_damaged_stage_output_reruns_its_stage(capsys, run_copy, finished_run, damage):
    chunk = run_copy / "dataset" / "dataset.zarr" / "data" / "img" / "0.0.0.0"
    if damage == "truncate":
        _truncate(chunk)
    elif damage == "delete":
        chunk.unlink()
    else:  # same size, other bytes: only the checksum sees it
        b = bytearray(chunk.read_bytes())
        b[len(b) // 2] ^= 0xFF
        chunk.write_bytes(bytes(b))
    rc, out, err = opgen_in_process(capsys, "augment", *SMALL, f"run_dir={run_copy}")
    assert rc == 0, err
    assert "[dataset] running" in out and "dataset/dataset.zarr/data/img/0.0.0.0" in err
    ds = {k: v for k, v in snapshot(run_copy).items() if k.startswith("dataset/dataset.zarr")}
    assert ds == {k: v for k, v in snapshot(finished_run).items() if k.startswith("dataset/dataset.zarr")}


def _npz_stage(run, key="k1"):
    def write():
        np.savez_compressed(run.path("atg", "trajectories.npz"), poses=np.arange(4000.0))
        (run.root / "atg" / "stats.json").write_text(json.dumps({"n": 1}))

    return run_stage(run, "atg", key, ["atg/trajectories.npz", "atg/stats.json"], write, log=lambda s: None)


@pytest.mark.parametrize("legacy", [False, True])
def test_truncated_trajectories_npz_reruns_the_atg_stage(tmp_path, legacy):
    run = RunDir(tmp_path / "run")
    assert _npz_stage(run) is True and _npz_stage(run) is False  # ran, then reused
    if legacy:  # a stage record of an older version: no file list, so the npz is opened to check it
        m = run.marker("atg")
        rec = json.loads(m.read_text())
        rec.pop("files")
        m.write_text(json.dumps(rec))
    _truncate(run.root / "atg" / "trajectories.npz")
    assert _npz_stage(run) is True  # damage detected: the stage ran again
    with np.load(run.root / "atg" / "trajectories.npz") as z:
        assert z["poses"].shape == (4000,)


def test_truncated_stats_json_reruns(tmp_path):
    run = RunDir(tmp_path / "run")
    _npz_stage(run)
    (run.root / "atg" / "stats.json").write_text("{")
    assert _npz_stage(run) is True


def test_damaged_files_read_elsewhere_are_named(tmp_path):
    bad_npz = tmp_path / "trajectories.npz"
    bad_npz.write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(zipfile.BadZipFile) as e:
        np.load(bad_npz)
    msg = user_error_message(e.value)
    assert msg is not None and str(bad_npz) in msg and "truncated" in msg
    bad_json = tmp_path / "results.json"
    bad_json.write_text('{"sr": ')
    with pytest.raises(json.JSONDecodeError) as e:
        json.loads(bad_json.read_text())
    assert str(bad_json) in user_error_message(e.value)
    assert user_error_message(RuntimeError("a bug")) is None  # keeps its traceback
