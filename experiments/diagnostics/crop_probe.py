"""Can the policy's encoder, trained with the random crop, read a sideways offset at the bottleneck?

A probe, not the policy: the project's image encoder (`ResNet18GN`, small width) with a linear head
is trained to regress the EEF's sideways offset (2-D, in the camera's image plane) from true views
of poses scattered about the task's bottleneck (up to `--radius` cm sideways, up to 2 cm back along
the optical axis, orientation kept), once with the policy's training crop (`random_crop` to
`--crop`, the centre crop at test) and once without (the whole image). The held-out error of the
sideways offset, against the 1 cm criterion, says how much of the position the crop leaves
readable; `opgen_jax.report.crop_ambiguity` says why (the crop's shifts stand for 1.3-2.1 cm).

    JAX_PLATFORMS=cpu python experiments/diagnostics/crop_probe.py --task mug --json out.json
    JAX_PLATFORMS=cpu python experiments/diagnostics/crop_probe.py --task mug --rot-deg 5   # the EEF turned too

`--rot-deg` turns each EEF by up to that angle as well: a camera rotation shifts the view as the
crop does, so the probe then asks whether the sideways offset can be told from a turn.

It reads the true object (ground-truth renders): a measurement, never part of the method.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np


def views(task_name: str, n: int, radius_cm: float, seed: int, fov_deg: float = 70.0, size: int = 64,
          rot_deg: float = 0.0):
    """`n` true views about the bottleneck and their sideways offsets (cm, camera x and y).

    `rot_deg` > 0 also turns each EEF about its own point by up to that angle (uniform in the ball
    of rotation vectors), as the dataset's trajectories still turn near the goal; the camera, held
    by the EEF, then moves and turns with it, and the label stays the EEF's sideways offset."""
    import jax.numpy as jnp
    import jaxlie

    from opgen_jax.augment.stage import camera_poses, render_in_batches
    from opgen_jax.geometry import Intrinsics
    from opgen_jax.renderers import gt_segmented_renderer
    from opgen_jax.world.task import default_T_eef_cam
    from opgen_jax.world.tasks import get_task

    task = get_task(task_name)
    T = default_T_eef_cam()
    bn = np.asarray(task.bottleneck, np.float32)
    cam0 = camera_poses(bn[None], T)[0]
    R = np.asarray(jaxlie.SO3(jnp.asarray(cam0[:4])).as_matrix(), np.float64)
    rng = np.random.default_rng(seed)
    r = radius_cm * np.sqrt(rng.uniform(size=n))  # uniform over the disc
    a = rng.uniform(0, 2 * np.pi, n)
    xy = np.stack([r * np.cos(a), r * np.sin(a)], 1)  # cm
    back = rng.uniform(0.0, 2.0, n)  # cm back along the optical axis
    eef = np.repeat(bn[None].astype(np.float64), n, 0)
    eef[:, 4:] += (xy[:, :1] * R[:, 0] + xy[:, 1:] * R[:, 1] - back[:, None] * R[:, 2]) / 100.0
    if rot_deg > 0:
        axis = rng.normal(size=(n, 3))
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        ang = np.deg2rad(rot_deg) * np.cbrt(rng.uniform(size=n))  # uniform in the ball
        turn = jaxlie.SO3.exp(jnp.asarray((axis * ang[:, None]).astype(np.float32)))
        eef[:, :4] = np.asarray((jaxlie.SO3(jnp.asarray(eef[:, :4].astype(np.float32))) @ turn).wxyz)
    cams = camera_poses(eef, T)
    imgs = render_in_batches(gt_segmented_renderer(task.mesh, "cpu"), cams, Intrinsics.from_fov(fov_deg, size, size),
                             256, progress=False)
    return imgs, xy.astype(np.float32)


def probe(train_x, train_y, test_x, test_y, *, crop: int, width: int, steps: int, batch: int, key) -> dict:
    """Trains the encoder + linear head on (image -> sideways offset) and returns the held-out error."""
    import flax.linen as nn
    import jax
    import jax.numpy as jnp
    import optax

    from opgen_jax.policy.data import center_crop, random_crop, to_unit_range
    from opgen_jax.policy.encoder import ResNet18GN

    class Net(nn.Module):
        @nn.compact
        def __call__(self, x):
            return nn.Dense(2)(ResNet18GN(width=width)(x))

    net = Net()
    k_init, k_loop = jax.random.split(key)
    params = net.init(k_init, jnp.zeros((1, crop, crop, 3)))
    opt = optax.adam(optax.cosine_decay_schedule(1e-3, steps))
    state = opt.init(params)
    X, Y = jnp.asarray(train_x), jnp.asarray(train_y)

    @jax.jit
    def step(params, state, key):
        ki, kc = jax.random.split(key)
        idx = jax.random.randint(ki, (batch,), 0, X.shape[0])
        imgs = jax.vmap(random_crop, (0, 0, None))(X[idx], jax.random.split(kc, batch), crop)

        def loss(p):
            return jnp.mean((net.apply(p, to_unit_range(imgs)) - Y[idx]) ** 2)

        val, g = jax.value_and_grad(loss)(params)
        upd, state = opt.update(g, state, params)
        return optax.apply_updates(params, upd), state, val

    t0 = time.time()
    for k in jax.random.split(k_loop, steps):
        params, state, last = step(params, state, k)
    pred = np.concatenate([np.asarray(net.apply(params, to_unit_range(jax.vmap(center_crop, (0, None))(
        jnp.asarray(test_x[i:i + 256]), crop)))) for i in range(0, len(test_x), 256)])
    err = np.linalg.norm(pred - test_y, axis=1)
    # the same held-out views under the training's crop: how far the crop alone moves the
    # prediction, i.e. the spread of the labels among training images that look alike, which a
    # diffusion policy samples from rather than averages
    kc = jax.random.split(jax.random.fold_in(key, 1), len(test_x))
    pr = np.concatenate([np.asarray(net.apply(params, to_unit_range(jax.vmap(random_crop, (0, 0, None))(
        jnp.asarray(test_x[i:i + 256]), kc[i:i + 256], crop)))) for i in range(0, len(test_x), 256)])
    err_r = np.linalg.norm(pr - test_y, axis=1)
    return {"err_random_crop_median_cm": float(np.median(err_r)), "within_1cm_random_crop": float((err_r < 1.0).mean()),"crop": crop, "steps": steps, "train_s": time.time() - t0, "final_train_mse": float(last),
            "err_median_cm": float(np.median(err)), "err_mean_cm": float(err.mean()),
            "err_p90_cm": float(np.percentile(err, 90)), "within_1cm": float((err < 1.0).mean()),
            "baseline_median_cm": float(np.median(np.linalg.norm(test_y - test_y.mean(0), axis=1)))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default="mug")
    p.add_argument("--n-train", type=int, default=3000)
    p.add_argument("--n-test", type=int, default=500)
    p.add_argument("--radius", type=float, default=3.0, help="sideways scatter (cm)")
    p.add_argument("--crops", type=int, nargs="+", default=[58, 64])
    p.add_argument("--rot-deg", type=float, default=0.0, help="also turn each EEF by up to this angle")
    p.add_argument("--width", type=int, default=8)
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    import jax

    tx, ty = views(a.task, a.n_train, a.radius, a.seed, rot_deg=a.rot_deg)
    vx, vy = views(a.task, a.n_test, a.radius, a.seed + 1, rot_deg=a.rot_deg)
    rows = []
    for c in a.crops:
        r = probe(tx, ty, vx, vy, crop=c, width=a.width, steps=a.steps, batch=a.batch, key=jax.random.key(a.seed))
        print(json.dumps(r), flush=True)
        rows.append(r)
    out = {"task": a.task, "n_train": a.n_train, "n_test": a.n_test, "radius_cm": a.radius, "rot_deg": a.rot_deg,
           "width": a.width,
           "batch": a.batch, "seed": a.seed, "rows": rows}
    print("| crop | held-out sideways error, centre crop: median (cm) | p90 (cm) | within 1 cm "
          "| under a training crop: median (cm) | within 1 cm | predicting the mean (cm) |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(f"| {r['crop']} | {r['err_median_cm']:.2f} | {r['err_p90_cm']:.2f} | {100 * r['within_1cm']:.0f} % "
              f"| {r['err_random_crop_median_cm']:.2f} | {100 * r['within_1cm_random_crop']:.0f} % "
              f"| {r['baseline_median_cm']:.2f} |")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
