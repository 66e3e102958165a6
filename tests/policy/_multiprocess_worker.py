"""One of two processes of a CPU training run joined through opgen_jax.distributed (OPGEN_* env).

    python -m tests.policy._multiprocess_worker <dataset.zarr> <out_dir> <policy config json>
"""

import json
import sys

from opgen_jax.distributed import initialize_from_env

assert initialize_from_env(), "the OPGEN_* variables were not set"

import jax  # noqa: E402

from opgen_jax.policy import PolicyConfig, train_policy  # noqa: E402

assert jax.process_count() == 2 and len(jax.devices()) == 2 and len(jax.local_devices()) == 1, jax.devices()
dataset, out, cfg = sys.argv[1], sys.argv[2], PolicyConfig.from_dict(json.loads(sys.argv[3]))
metrics = train_policy(dataset, out, cfg, jax.random.PRNGKey(7), progress=False)
print("METRICS", json.dumps({k: metrics[k] for k in ("train_loss", "val_loss", "num_devices")}), flush=True)
jax.distributed.shutdown()
