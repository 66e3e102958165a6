"""The run folder: bad paths, read-only and full disks, damaged bookkeeping, user demos kept, the lock."""

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from opgen_jax.demo import load_demo, save_demo

from .conftest import SMALL, assert_one_line_error, opgen_in_process, snapshot

ENV = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONUNBUFFERED="1")


def _can_mount() -> bool:
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    probe = "/tmp/.opgen-mount-probe"
    os.makedirs(probe, exist_ok=True)
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", probe], capture_output=True).returncode == 0
    if ok:
        subprocess.run(["umount", probe], capture_output=True)
    return ok


CAN_MOUNT = _can_mount()


@pytest.fixture
def tmpfs(tmp_path):
    """A small tmpfs (root only), unmounted afterwards."""
    if not CAN_MOUNT:
        pytest.skip("mounting a tmpfs needs root")
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16m", "tmpfs", str(mnt)], check=True)
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_run_dir_is_a_file(capsys, tmp_path):
    f = tmp_path / "notes.txt"
    f.write_text("mine")
    rc, _, err = opgen_in_process(capsys, "augment", *SMALL, f"run_dir={f}")
    assert_one_line_error(rc, err, str(f), "is a file")
    assert f.read_text() == "mine"


def test_run_dir_under_a_file(capsys, tmp_path):
    f = tmp_path / "notes.txt"
    f.write_text("mine")
    rc, _, err = opgen_in_process(capsys, "augment", *SMALL, f"run_dir={f / 'run'}")
    assert_one_line_error(rc, err, str(f), "is a file")


def test_read_only_run_folder_even_for_eval_of_a_finished_run(capsys, finished_run, tmp_path, tmpfs):
    ro = tmpfs / "run"
    shutil.copytree(finished_run, ro)
    before = snapshot(ro)
    subprocess.run(["mount", "-o", "remount,ro", str(tmpfs)], check=True)
    rc, _, err = opgen_in_process(capsys, "eval", *SMALL, f"run_dir={ro}")
    assert_one_line_error(rc, err, str(ro), "not writable")
    assert snapshot(ro) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through file permissions")
def test_read_only_by_permissions(capsys, run_copy):
    before = snapshot(run_copy)
    os.chmod(run_copy, 0o555)
    try:
        rc, _, err = opgen_in_process(capsys, "augment", *SMALL, f"run_dir={run_copy}")
    finally:
        os.chmod(run_copy, 0o755)
    assert_one_line_error(rc, err, str(run_copy), "not writable")
    assert snapshot(run_copy) == before


def test_disk_full_on_a_real_tmpfs(capsys, finished_run, tmpfs):
    run = tmpfs / "run"
    shutil.copytree(finished_run, run)
    before = snapshot(run)
    with open(tmpfs / "filler", "wb") as f:  # fill the disk to the last block
        try:
            while True:
                f.write(b"\0" * (1 << 16))
                f.flush()
        except OSError as e:
            assert e.errno == errno.ENOSPC
    rc, _, err = opgen_in_process(capsys, "augment", *SMALL, f"run_dir={run}")
    assert_one_line_error(rc, err, "no space left")
    assert snapshot(run) == before  # every write is atomic: the finished files are as they were


def test_disk_full_mocked_write(capsys, run_copy, monkeypatch):
    before = snapshot(run_copy)
    real_replace = os.replace

    def full(src, dst, *a, **k):
        if str(dst).endswith("config.yaml"):
            raise OSError(errno.ENOSPC, "No space left on device", str(src))
        return real_replace(src, dst, *a, **k)

    monkeypatch.setattr(os, "replace", full)
    rc, _, err = opgen_in_process(capsys, "augment", *SMALL, f"run_dir={run_copy}")
    line = assert_one_line_error(rc, err, str(run_copy / "config.yaml"), "no space left")
    assert ".tmp-" not in line  # the file being written, not its temporary
    assert snapshot(run_copy) == before
    assert not list(run_copy.rglob(".*tmp-*"))


def test_truncated_timings_json(capsys, run_copy):
    f = run_copy / "timings.json"
    f.write_text(f.read_text()[:7])
    before = snapshot(run_copy)
    rc, _, err = opgen_in_process(capsys, "augment", *SMALL, f"run_dir={run_copy}")
    assert_one_line_error(rc, err, str(f), "not valid JSON", "delete it")
    assert snapshot(run_copy) == before


def test_a_hand_placed_demo_is_never_overwritten(capsys, tmp_path, user_demo):
    run = tmp_path / "run"
    placed = save_demo(load_demo(user_demo), run / "demo" / "demo.zarr")
    before = snapshot(run)
    rc, _, err = opgen_in_process(capsys, "demo", *SMALL, f"run_dir={run}")
    assert_one_line_error(rc, err, str(placed), f"demo={placed}")
    assert snapshot(run) == before
    # ... and the way the message gives uses it in place
    rc, out, _ = opgen_in_process(capsys, "augment", *SMALL, f"demo={placed}", f"run_dir={run}")
    assert rc == 0 and "[dataset] done" in out
    np.testing.assert_array_equal(load_demo(placed).images, load_demo(user_demo).images)


def test_another_user_demo_never_replaces_the_runs(capsys, finished_run, user_demo, tmp_path):
    other = load_demo(user_demo)
    other.images[0] = 255 - other.images[0]
    other_path = save_demo(other, tmp_path / "other.npz")
    before = snapshot(finished_run)
    rc, _, err = opgen_in_process(capsys, "augment", *SMALL, f"demo={other_path}", f"run_dir={finished_run}")
    assert_one_line_error(rc, err, str(finished_run), str(other_path), "new run_dir")
    assert snapshot(finished_run) == before


def test_the_user_demo_stays_without_demo_option(capsys, run_copy, user_demo):
    before = snapshot(run_copy)
    # a changed dataset option: the dataset stage runs again and asks for the demo
    rc, out, _ = opgen_in_process(capsys, "augment", *SMALL, "augment.gripper_radius=0.02", f"run_dir={run_copy}")
    assert rc == 0
    assert "using the user demonstration" in out and "[demo] running" not in out and "[dataset] done" in out
    after = snapshot(run_copy)
    assert {k: v for k, v in after.items() if k.startswith("demo/")} == \
        {k: v for k, v in before.items() if k.startswith("demo/")}
    np.testing.assert_array_equal(load_demo(run_copy / "demo" / "demo.zarr").images, load_demo(user_demo).images)


def test_a_damaged_user_demo_copy_is_an_error_not_a_scripted_demo(capsys, run_copy, user_demo):
    chunk = run_copy / "demo" / "demo.zarr" / "data" / "img" / "0.0.0.0"
    chunk.write_bytes(chunk.read_bytes()[:100])
    rc, _, err = opgen_in_process(capsys, "augment", *SMALL, "augment.gripper_radius=0.02", f"run_dir={run_copy}")
    assert_one_line_error(rc, err, "demo.zarr", f"demo={user_demo}")
    assert chunk.stat().st_size == 100  # not replaced by a scripted recording


# --- the lock ---------------------------------------------------------------------------------

HOLD = ("import sys, time\nfrom opgen_jax.runlock import acquire_run_lock\n"
        "acquire_run_lock(sys.argv[1], command='holder')\nprint('locked', flush=True)\ntime.sleep(120)\n")


def _holder(run):
    p = subprocess.Popen([sys.executable, "-c", HOLD, str(run)], stdout=subprocess.PIPE, text=True, env=ENV)
    assert p.stdout.readline().strip() == "locked"
    return p


def test_a_second_process_exits_at_once_naming_the_holder(run_copy):
    holder = _holder(run_copy)
    try:
        before = snapshot(run_copy)
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "opgen_jax.cli", "augment", *SMALL, f"run_dir={run_copy}"],
                           capture_output=True, text=True, env=ENV, timeout=300)
        assert time.perf_counter() - t0 < 120
        assert_one_line_error(r.returncode, r.stderr, f"pid {holder.pid}", str(run_copy))
        assert snapshot(run_copy) == before  # config.yaml was not rewritten under the holder
    finally:
        holder.kill()
        holder.wait()


def test_a_dead_holders_lock_is_taken_over(run_copy):
    from opgen_jax.runlock import acquire_run_lock, lock_holder, release_run_lock

    holder = _holder(run_copy)
    assert f"pid {holder.pid}" in lock_holder(run_copy)
    os.kill(holder.pid, signal.SIGKILL)
    holder.wait()
    try:
        acquire_run_lock(run_copy)
        assert f"pid {os.getpid()}" in lock_holder(run_copy)
    finally:
        release_run_lock(run_copy)


def test_lock_in_one_process_is_reentrant_and_released(tmp_path):
    from opgen_jax.runlock import RunLockedError, acquire_run_lock, release_run_lock

    acquire_run_lock(tmp_path)
    acquire_run_lock(tmp_path)  # the same process again: fine
    r = subprocess.run([sys.executable, "-c", HOLD.replace("time.sleep(120)", ""), str(tmp_path)],
                       capture_output=True, text=True, env=ENV)
    assert r.returncode != 0 and RunLockedError.__name__ in r.stderr
    release_run_lock(tmp_path)
    r = subprocess.run([sys.executable, "-c", HOLD.replace("time.sleep(120)", ""), str(tmp_path)],
                       capture_output=True, text=True, env=ENV)
    assert r.returncode == 0, r.stderr


def test_stage_records_carry_sizes_and_checksums(finished_run):
    rec = json.loads((finished_run / ".stages" / "dataset.json").read_text())
    files = rec["files"]
    assert files and all(k.startswith("dataset/dataset.zarr/") for k in files)
    size, crc = files["dataset/dataset.zarr/data/img/.zarray"]
    assert size == (finished_run / "dataset/dataset.zarr/data/img/.zarray").stat().st_size and crc >= 0


def test_a_sweep_job_releases_its_lock_when_it_ends(tmp_path):
    """A launcher's worker runs job after job (joblib reuses its processes), and a grouped sweep
    comes back to each folder in a later pass: a job's lock must end with the job."""
    from opgen_jax.cli import _hydra_app
    from opgen_jax.runlock import acquire_run_lock, held_run_locks

    taken = []

    def job(cfg):
        acquire_run_lock(cfg.run_dir)
        taken.append(Path(cfg.run_dir).resolve())
        assert taken[-1] in held_run_locks()  # held while the job runs

    _hydra_app("demo", ["--multirun", "seed=0,1", "preset=smoke", f"hydra.sweep.dir={tmp_path}"], fn=job)
    assert len(taken) == 2
    assert not set(taken) & set(held_run_locks())
    for run in taken:  # and another process can take it
        p = _holder(run)
        p.kill()
        p.wait()
