"""evaluate_policy end to end on a tiny set; bench smoke; config errors."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from opgen_jax.errors import ConfigError
from opgen_jax.evaluate import EvalConfig, PhysicsConfig, Simulator, evaluate_policy, oracle_policy
from opgen_jax.evaluate.bench import bench_rollouts
from opgen_jax.evaluate.metrics import wilson_interval
from opgen_jax.geometry import Intrinsics
from opgen_jax.world.task import default_T_eef_cam
from opgen_jax.world.tasks import get_task

KEYS = {"n", "successes", "sr", "wci", "dist_mean", "collisions", "physical_successes", "out_of_view_frac"}


@pytest.fixture(scope="module")
def task():
    return get_task("mug")


def test_oracle_and_close_now(task):
    sim = Simulator.ground_truth(task.mesh, default_T_eef_cam(), Intrinsics.from_fov(70.0, 24, 24), device="cpu")
    cfg = EvalConfig(n_starts=3, max_steps=100, device="cpu", physics=PhysicsConfig(hold_s=0.5), record_trajectory=True)
    good = evaluate_policy(oracle_policy(sim, task.bottleneck), task, cfg, jax.random.PRNGKey(0), simulator=sim)
    assert good["simulator"] == "gt" and {"narrow", "omni", "timings"} <= set(good)
    for which in ("narrow", "omni"):
        s = good[which]
        assert KEYS <= set(s)
        assert s["n"] == 3 and s["successes"] == 3 and s["physical_successes"] == 3
        assert s["wci"] == list(wilson_interval(3, 3))
        assert len(s["per_rollout"]["success"]) == 3
        assert s["per_rollout"]["closed"] == [True] * 3  # the oracle commands the skill at the goal
        per = s["per_rollout"]
        assert all(n <= d + 1e-9 for n, d in zip(per["nearest"], per["distance"], strict=True))
        assert s["nearest_median"] == pytest.approx(np.median(per["nearest"]))
        assert s["angle_median_deg"] == pytest.approx(np.median(per["angle_deg"]))
        assert s["lateral_median"] < 0.005 + 1e-6  # the oracle closes within 5 mm of the bottleneck
        assert set(per["angle_at"]) == {"8cm", "5cm", "3cm"} and len(per["angle_at"]["3cm"]) == 3
    bad = evaluate_policy(lambda im, k: jnp.zeros((im.shape[0], 4, 7)).at[..., 6].set(1.0), task, cfg,
                          jax.random.PRNGKey(0), simulator=sim)
    for which in ("narrow", "omni"):
        assert bad[which]["successes"] == 0 and bad[which]["physical_successes"] == 0
        assert bad[which]["dist_mean"] > 0.2
        # a close at once: every rollout closed, none within 1 cm
        assert bad[which]["per_rollout"]["closed"] == [True] * 3 and sum(bad[which]["per_rollout"]["success"]) == 0


def test_nerf_needs_a_simulator(task):
    with pytest.raises(ConfigError, match="from_render_fn"):
        evaluate_policy(lambda im, k: None, task, EvalConfig(simulator="nerf"), jax.random.PRNGKey(0))
    with pytest.raises(ConfigError, match="unknown"):
        evaluate_policy(lambda im, k: None, task, EvalConfig(simulator="blender"), jax.random.PRNGKey(0))


def test_bench_smoke():
    out = bench_rollouts(n=4, steps=8, device="cpu", image_size=16)
    assert out["n"] == 4 and out["steps"] == 8 and out["cycles"] == 2 and out["seconds"] > 0
