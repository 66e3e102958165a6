"""A training run killed at any of its writes (lone: one of each distinct state a kill leaves;
grouped: every write between the models' saves) resumes to the uninterrupted result, and its
`metrics.json` names the step held in `checkpoints/best` (lone and grouped runs)."""

import jax
import numpy as np
import pytest

from opgen_jax.policy import Policy, PolicyConfig, train_policy
from opgen_jax.policy import checkpoint as ckpt
from opgen_jax.policy.group import train_group
from tests.policy.synthetic import write_synthetic
from tests.policy.test_group import TINY

CFG = TINY  # evaluations at 2, 4, 6; the config of test_group (one compilation for both files)


class Killed(Exception):
    """Stands in for a kill -9 at a write: raised just before the write happens."""


def kill_at(monkeypatch, n: int) -> list:
    """Makes the n-th write of the training stage (1-based) raise Killed; returns the writes seen."""
    seen = []

    def hook(what, path):
        seen.append((what, path))
        if len(seen) == n:
            raise Killed(f"{what} {path}")

    monkeypatch.setattr(ckpt, "WRITE_HOOK", hook)
    return seen


def killed_then_resumed(monkeypatch, n: int, train, *args, **kwargs):
    """Runs `train(*args, **kwargs)` killed at its n-th write, then again uninterrupted; returns the
    second result."""
    kill_at(monkeypatch, n)
    with pytest.raises(Killed):
        train(*args, **kwargs)
    monkeypatch.setattr(ckpt, "WRITE_HOOK", None)
    return train(*args, **kwargs)


def leaves(folder, which):
    return [np.asarray(x) for x in jax.tree.leaves(Policy.load(folder, which=which).params)]


def assert_consistent(out_dir, metrics, ref, ref_dir, atol=0.0):
    """The resumed run equals the reference and its metrics name the best checkpoint's step."""
    assert metrics["eval_steps"] == ref["eval_steps"]
    np.testing.assert_allclose(metrics["val_loss"], ref["val_loss"], rtol=atol, atol=atol)
    assert metrics["best_step"] == ref["best_step"]
    step, val = ckpt.best_record(out_dir)
    assert step == metrics["best_step"] and val == pytest.approx(metrics["best_val_loss"], abs=1e-6)
    for x, y in zip(leaves(out_dir, "best"), leaves(ref_dir, "best"), strict=True):
        np.testing.assert_allclose(x, y, rtol=atol, atol=atol)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("kill")
    paths = []
    for i, k in enumerate((64, 40)):  # two sizes: the group pads
        write_synthetic(root / f"d{i}.zarr", k=k, seed=i)
        paths.append(root / f"d{i}.zarr")
    return root, paths


@pytest.fixture(scope="module")
def lone_ref(data, tmp_path_factory):
    """The uninterrupted lone run (key 3, the 64-sample dataset) and the writes it made, in order;
    the reference of both lone-run tests."""
    _, paths = data
    out = tmp_path_factory.mktemp("lone") / "ref"
    seen = []
    ckpt.WRITE_HOOK = lambda what, path: seen.append(what)  # counts only
    try:
        ref = train_policy(paths[0], out, PolicyConfig(**CFG), jax.random.PRNGKey(3), progress=False)
    finally:
        ckpt.WRITE_HOOK = None
    return ref, out, seen


def distinct_kill_points(kinds: list[str]) -> list[int]:
    """The writes (1-based) whose kill leaves a distinct state to resume from: config.json (nothing
    on disk), each write of the first evaluation (config only; a best but no latest checkpoint,
    which a fresh start must discard; both), each write of the first later evaluation that
    improved (a best checkpoint newer than the latest one, whose step the resumed run must take
    from the best checkpoint; the previous evaluation's files), and the last write (a finished
    run without its final metrics.json). A kill at the remaining writes leaves one of these
    states at another step: the same code paths resume it."""
    evals, cur = [], []
    for n, kind in enumerate(kinds[1:], start=2):
        cur.append(n)
        if kind == "metrics":
            evals.append(cur)
            cur = []
    later = [e for e in evals[1:-1] if kinds[e[0] - 1] == "best"]
    assert later, kinds  # else the best-newer-than-latest state is never made
    return [1, *evals[0], *later[0], len(kinds)]


def test_lone_run_killed_at_every_kind_of_write(data, lone_ref, tmp_path, monkeypatch):
    root, paths = data
    cfg = PolicyConfig(**CFG)
    key = jax.random.PRNGKey(3)
    ref, ref_dir, kinds = lone_ref
    assert kinds[0] == "config" and kinds.count("latest") == 3 and kinds.count("best") >= 1
    # at each evaluation: best (when improved) before latest before metrics.json, then the final one
    assert kinds[1:4] == ["best", "latest", "metrics"] and kinds[-2:] == ["metrics", "metrics"]
    points = distinct_kill_points(kinds)
    assert len(points) == len(set(points)) == 8
    for n in points:
        out = tmp_path / f"k{n}"
        metrics = killed_then_resumed(monkeypatch, n, train_policy, paths[0], out, cfg, key, progress=False)
        assert_consistent(out, metrics, ref, ref_dir)


def test_group_killed_between_the_models_saves(data, tmp_path, monkeypatch):
    root, paths = data
    cfg = PolicyConfig(**CFG)
    keys = [jax.random.PRNGKey(5), jax.random.PRNGKey(6)]
    seen = kill_at(monkeypatch, 0)  # counts the reference run's writes
    refs = train_group(paths, [tmp_path / "ref0", tmp_path / "ref1"], [cfg] * 2, keys, progress=False)
    kinds = [w for w, _ in seen]
    # the first evaluation's writes: model 0's best, latest, metrics, then model 1's
    first = kinds.index("metrics", kinds.index("metrics") + 1) + 1
    assert kinds[2:first] == ["best", "latest", "metrics"] * 2, kinds
    # a kill before write n leaves writes 1..n-1: model 0 with a best checkpoint only and model 1
    # with nothing (n = 4), model 0 complete and model 1 with nothing (6), model 0 complete and
    # model 1 without its metrics.json (8). Every state a model can be left in (nothing, best only,
    # best and latest, complete) appears beside another state of the other model; a kill at the
    # remaining writes (3, 5, 7) leaves the same per-model states in another pairing.
    for n in (first - 4, first - 2, first):
        outs = [tmp_path / f"k{n}-0", tmp_path / f"k{n}-1"]
        metrics = killed_then_resumed(monkeypatch, n, train_group, paths, outs, [cfg] * 2, keys, progress=False)
        for i in range(2):
            assert_consistent(outs[i], metrics[i], refs[i], tmp_path / f"ref{i}", atol=2e-5)


def test_checkpoints_every_two_evaluations(data, lone_ref, tmp_path, monkeypatch):
    """checkpoint_every = 2 evaluations: the same policy and metrics as writing at every evaluation,
    writes only at steps 4 and 6 (an improvement at step 2 held on the device until 4), and a kill
    at any of those writes resumes to the same result."""
    root, paths = data
    key = jax.random.PRNGKey(3)
    ref, ref_dir, _ = lone_ref
    cfg = PolicyConfig(**{**CFG, "checkpoint_every": 4})
    seen = kill_at(monkeypatch, 0)
    sparse = train_policy(paths[0], tmp_path / "sparse", cfg, key, progress=False)
    kinds = [w for w, _ in seen]
    assert kinds.count("latest") == 2 and kinds.count("metrics") == 3  # at 4, at 6, and the end
    assert_consistent(tmp_path / "sparse", sparse, ref, ref_dir)
    assert sparse["train_loss"] == ref["train_loss"]
    for n in range(2, len(seen) + 1):
        out = tmp_path / f"k{n}"
        metrics = killed_then_resumed(monkeypatch, n, train_policy, paths[0], out, cfg, key, progress=False)
        assert_consistent(out, metrics, ref, ref_dir)
    # not a multiple of eval_every: the first evaluation past each multiple (4 for 3), and the end
    seen = kill_at(monkeypatch, 0)
    odd = train_policy(paths[0], tmp_path / "odd", PolicyConfig(**{**CFG, "checkpoint_every": 3}), key, progress=False)
    monkeypatch.setattr(ckpt, "WRITE_HOOK", None)
    assert sum(w == "latest" for w, _ in seen) == 2 and odd["val_loss"] == ref["val_loss"]
    with pytest.raises(Exception, match="checkpoint_every"):
        PolicyConfig(**{**CFG, "checkpoint_every": -1})
