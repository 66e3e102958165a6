"""Run in a subprocess with 2 forced host devices: a 2-device data-parallel run vs a 1-device run."""

import sys

import jax
import numpy as np

from opgen_jax.policy import PolicyConfig
from opgen_jax.policy.trainer import Trainer

assert jax.local_device_count() == 2, jax.devices()
cfg = PolicyConfig(image_size=32, crop_size=28, resnet_width=8, down_dims=(16, 32),
                   diffusion_step_embed_dim=16, batch_size=8, num_steps=10, warmup_steps=2)
rng = np.random.default_rng(0)
img = rng.integers(0, 256, (40, 32, 32, 3), dtype=np.uint8)
act = rng.uniform(-1, 1, (40, 4, 7)).astype(np.float32)
results = []
for devices in (jax.devices()[:1], jax.devices()):
    tr = Trainer(cfg, devices)
    state = tr.init_state(jax.random.PRNGKey(3))
    data = tr.device_data(img, act, np.arange(32), rng.random(40) * 0 + 1, np.arange(32, 40))
    state, losses = tr.run(state, data, 3)
    sharding = data.img.sharding
    results.append((np.asarray(losses), jax.tree.leaves(jax.device_get(state.params)),
                    tr.val_loss(state, data), len(sharding.device_set)))
(l1, p1, v1, n1), (l2, p2, v2, n2) = results
assert (n1, n2) == (1, 2), (n1, n2)
np.testing.assert_allclose(l1, l2, rtol=1e-5, atol=1e-6)
np.testing.assert_allclose(v1, v2, rtol=1e-5, atol=1e-6)
for a, b in zip(p1, p2, strict=True):
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-5)
print("SHARDED_OK", l1.tolist(), l2.tolist())
sys.exit(0)
