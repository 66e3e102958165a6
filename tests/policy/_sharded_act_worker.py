"""Run in a subprocess with 2 forced host devices: batched inference split over 2 devices vs 1."""

import sys

import jax
import numpy as np

from opgen_jax.policy import PolicyConfig
from opgen_jax.policy.policy import Policy
from opgen_jax.policy.trainer import Trainer

assert jax.local_device_count() == 2, jax.devices()
cfg = PolicyConfig(image_size=32, crop_size=28, resnet_width=8, down_dims=(16, 32),
                   diffusion_step_embed_dim=16, num_inference_steps=4)
params = Trainer(cfg, jax.devices()[:1]).init_state(jax.random.PRNGKey(3)).params
stats = {"min": -np.ones(cfg.action_dim, np.float32), "max": np.ones(cfg.action_dim, np.float32)}
rng = np.random.default_rng(0)
key = jax.random.PRNGKey(7)
for b in (4, 3):  # 3: padded to the device count inside the call
    img = rng.integers(0, 256, (b, 32, 32, 3), dtype=np.uint8)
    one = Policy(cfg, params, stats, devices=jax.devices()[:1]).act(img, key)
    two = Policy(cfg, params, stats, devices=jax.devices()).act(img, key)
    assert one.shape == two.shape == (b, cfg.pred_horizon, cfg.action_dim), (one.shape, two.shape)
    assert len(one.sharding.device_set) == 1 and len(two.sharding.device_set) == 2
    np.testing.assert_allclose(np.asarray(one), np.asarray(two), rtol=1e-5, atol=1e-5)
print("SHARDED_ACT_OK")
sys.exit(0)
