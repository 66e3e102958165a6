"""Data parallelism over 2 forced host devices: the training step and batched inference equal the single-device ones."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _run_on_two_host_devices(module: str) -> str:
    """Runs `python -m <module>` with 2 forced CPU devices; returns its stdout (it must exit 0)."""
    env = dict(os.environ, JAX_PLATFORMS="cpu",
               XLA_FLAGS=(os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip())
    out = subprocess.run([sys.executable, "-m", module], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-4000:]
    return out.stdout


@pytest.mark.slow  # a fresh process compiles the step twice: minutes on a loaded 2-core CPU
def test_two_device_step_equals_single_device():
    assert "SHARDED_OK" in _run_on_two_host_devices("tests.policy._sharded_worker")


def test_two_device_inference_equals_single_device():
    assert "SHARDED_ACT_OK" in _run_on_two_host_devices("tests.policy._sharded_act_worker")


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


@pytest.mark.slow  # two processes compile the step at once: ~2 min on the 2-core CPU
def test_two_process_training_equals_one_process(tmp_path):
    """Two processes joined through OPGEN_COORDINATOR/..., one CPU device each, train one policy
    (gloo collectives): the losses equal a single-process run's, only process 0 writes, and the
    checkpoint they saved together loads in a single process."""
    import json

    import jax
    import numpy as np

    from opgen_jax.policy import Policy, PolicyConfig, train_policy
    from tests.policy.synthetic import write_synthetic

    write_synthetic(tmp_path / "dataset.zarr", k=96)
    cfg = PolicyConfig(image_size=32, crop_size=28, resnet_width=8, down_dims=(16, 32), diffusion_step_embed_dim=16,
                       batch_size=8, num_steps=6, eval_every=3, steps_per_call=3, warmup_steps=2, val_fraction=0.1,
                       val_max_samples=16, num_inference_steps=4)
    port = _free_port()
    procs = []
    for pid in range(2):
        env = dict(os.environ, JAX_PLATFORMS="cpu", OPGEN_COORDINATOR=f"localhost:{port}", OPGEN_NUM_PROCESSES="2",
                   OPGEN_PROCESS_ID=str(pid))
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "tests.policy._multiprocess_worker", str(tmp_path / "dataset.zarr"),
             str(tmp_path / "multi"), json.dumps(cfg.to_dict())], cwd=ROOT, env=env,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
    outs = []
    for p in procs:
        out, _ = p.communicate(timeout=900)
        assert p.returncode == 0, out[-4000:]
        outs.append(json.loads(next(ln for ln in out.splitlines() if ln.startswith("METRICS"))[8:]))
    assert outs[0] == outs[1] and outs[0]["num_devices"] == 2
    ref = train_policy(tmp_path / "dataset.zarr", tmp_path / "single", cfg, jax.random.PRNGKey(7), progress=False,
                       devices=jax.devices()[:1])
    np.testing.assert_allclose(outs[0]["train_loss"], ref["train_loss"], rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(outs[0]["val_loss"], ref["val_loss"], rtol=1e-4, atol=1e-6)
    on_disk = json.loads((tmp_path / "multi" / "metrics.json").read_text())
    assert on_disk["val_loss"] == outs[0]["val_loss"]
    multi, single = Policy.load(tmp_path / "multi"), Policy.load(tmp_path / "single")
    for a, b in zip(jax.tree.leaves(multi.params), jax.tree.leaves(single.params), strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-4, atol=1e-5)
