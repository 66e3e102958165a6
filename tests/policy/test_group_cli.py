"""`opgen train -m ... policy.group=N` end to end through the CLI: the sweep's policies train in
groups, each run's policy stage is cached as a lone run's would be."""

import json
import os
import subprocess
import sys

from tests.policy.synthetic import write_synthetic

# smoke preset on the 32-pixel synthetic dataset; four steps per policy
FIXED = ["preset=smoke", "device=cpu", "policy.image_size=32", "policy.crop_size=28", "policy.batch_size=16",
         "policy.num_steps=4", "policy.eval_every=2", "policy.steps_per_call=2", "policy.warmup_steps=2"]


def opgen(*args, timeout=1200):
    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONUNBUFFERED="1")
    r = subprocess.run([sys.executable, "-m", "opgen_jax.cli", *args], capture_output=True, text=True,
                       timeout=timeout, env=env)
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr[-3000:])
    return r.stdout


def test_sweep_trains_groups_then_each_job_reuses_its_policy(tmp_path):
    data = tmp_path / "d.zarr"
    write_synthetic(data, k=64)
    sweep = tmp_path / "sweep"
    out = opgen("train", "-m", "seed=0,1,2", "policy.group=2", f"dataset={data}", *FIXED,
                f"hydra.sweep.dir={sweep}")
    # groups of at most 2: seeds 0 and 1 together, seed 2 alone; then every job reuses its policy
    assert out.count("training a group of 2") == 1 and out.count("training a group of 1") == 1
    assert out.count("[policy] reusing") == 3
    runs = sorted(p.parent for p in sweep.glob("*/config.yaml"))
    assert [r.name for r in runs] == ["seed=0", "seed=1", "seed=2"]
    losses = []
    for r in runs:
        metrics = json.loads((r / "policy" / "metrics.json").read_text())
        assert metrics["eval_steps"] == [2, 4]
        assert (r / "policy" / "checkpoints" / "best").is_dir() and (r / "policy" / "config.json").is_file()
        assert "group" not in json.loads((r / "policy" / "config.json").read_text())["policy"]
        losses.append(metrics["train_loss"])
    assert losses[0] != losses[1]  # each job trained with its own seed
    # policy.group is not in the stage key: the same job without it finds its policy trained
    again = opgen("train", "seed=2", f"dataset={data}", *FIXED, f"run_dir='{runs[2]}'")  # quoted: '=' in it
    assert "[policy] reusing" in again
