"""Benchmark of the closed-loop evaluation: N rollouts x S steps with a trivial jitted policy."""

from __future__ import annotations

import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["bench_rollouts"]


def bench_rollouts(
    n: int = 200,
    steps: int = 200,
    device: str | None = None,
    *,
    task_name: str = "mug",
    image_size: int = 64,
    repeats: int = 1,
    collisions: bool = True,
) -> dict:
    """Times `n` rollouts of `steps` 20 Hz steps in the GT visual simulator (warm-up excluded).

    The policy is a jitted function of the images (it reads their mean, so every frame crosses to
    the policy's device) that never closes, so every rollout runs all `steps` steps, i.e.
    `steps / 4` control cycles, each one render call of `n` views and one policy call.

    Args:
      n: rollouts stepped together.
      steps: steps per rollout.
      device: warp device for rendering and collisions (None: best available).
      task_name: built-in task whose mesh is rendered.
      image_size: square image side, pixels.
      repeats: timed repeats; the median is reported.
      collisions: include the exact collision check of every pose.

    Returns:
      {n, steps, seconds (median), per_step_ms, render_s, policy_s, collision_s, jax_device, warp_device}.
    """
    from opgen_jax.evaluate.rollout import CollisionChecker, rollout
    from opgen_jax.evaluate.simulator import Simulator
    from opgen_jax.evaluate.starts import eval_starts
    from opgen_jax.geometry import Intrinsics
    from opgen_jax.world.task import default_T_eef_cam
    from opgen_jax.world.tasks import get_task

    task = get_task(task_name)
    sim = Simulator.ground_truth(task.mesh, default_T_eef_cam(), Intrinsics.from_fov(70.0, image_size, image_size),
                                 device=device)
    coll = CollisionChecker(task.mesh, device=device) if collisions else None
    starts = eval_starts(task, n, "omni", seed=0)

    @jax.jit
    def policy(images, key):
        m = jnp.mean(images.astype(jnp.float32), axis=(1, 2, 3)) / 255.0  # (n,)
        a = jnp.zeros((images.shape[0], 4, 7)).at[..., 2].set(1e-4 * m[:, None])
        return a.at[..., 3].set(1e-3)

    def run(k):
        return rollout(policy, sim, starts, jax.random.PRNGKey(0), bottleneck=task.bottleneck, max_steps=k,
                       collision=coll)

    run(8)  # warm-up: compiles the policy, the integrator and the warp kernels for this n
    times, last = [], None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        last = run(steps)
        times.append(time.perf_counter() - t0)
    assert last is not None and int(np.min(last.steps)) == steps
    sec = statistics.median(times)
    return {
        "n": n,
        "steps": steps,
        "seconds": sec,
        "per_step_ms": 1e3 * sec / steps,
        "render_s": last.timings["render_s"],
        "policy_s": last.timings["policy_s"],
        "collision_s": last.timings["collision_s"],
        "cycles": last.timings["cycles"],
        "jax_device": str(jax.devices()[0].device_kind),
        "warp_device": sim.device,
    }


if __name__ == "__main__":
    import json

    print(json.dumps(bench_rollouts(), indent=1))
