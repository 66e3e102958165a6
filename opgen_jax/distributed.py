"""Several processes, one policy training: `jax.distributed` started from the environment.

A cluster job starts one process per host (or per GPU); each runs the same `opgen train` command.
This module joins them before JAX does any work, so that `jax.devices()` lists the devices of every
process and the trainer's mesh spans them all (data parallel: the batch is split over every device
of every process, the parameters are replicated).

Where the processes learn about each other, first match wins:

1. `OPGEN_COORDINATOR=host:port`, `OPGEN_NUM_PROCESSES`, `OPGEN_PROCESS_ID` (any launcher; the
   coordinator is process 0's address and a free port);
2. Slurm (a job step of several tasks, `srun -n N`: `SLURM_STEP_NUM_TASKS` > 1; a batch script
   itself is one process, whatever its `--ntasks`) or Open MPI (`mpirun`, `OMPI_COMM_WORLD_SIZE` > 1): JAX
   reads the rest from the scheduler's own variables (`jax.distributed.initialize()`'s cluster
   detection);
3. otherwise one process: nothing to do.

On CPUs the processes exchange data through gloo (JAX's CPU collectives); GPUs use NCCL.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

from opgen_jax.errors import ConfigError

__all__ = ["launch_spec", "initialize_from_env", "is_primary"]

_EXPLICIT = ("OPGEN_COORDINATOR", "OPGEN_NUM_PROCESSES", "OPGEN_PROCESS_ID")


def launch_spec(environ: Mapping[str, str] | None = None) -> dict | None:
    """How the environment asks processes to join: None (one process), {"method": "explicit",
    "coordinator_address", "num_processes", "process_id"}, or {"method": "slurm" | "mpi"}.

    Raises:
      ConfigError: the explicit variables are set only in part, or hold bad values.
    """
    env = os.environ if environ is None else environ
    given = [k for k in _EXPLICIT if env.get(k, "") != ""]
    if given:
        missing = [k for k in _EXPLICIT if k not in given]
        if missing:
            raise ConfigError(f"multi-process launch: {', '.join(given)} set but {', '.join(missing)} missing; "
                              f"set all of {', '.join(_EXPLICIT)} (or none)")
        addr = env["OPGEN_COORDINATOR"]
        host, _, port = addr.rpartition(":")
        if not host or not port.isdigit():
            raise ConfigError(f"OPGEN_COORDINATOR={addr!r}: expected host:port, e.g. node01:12355")
        try:
            n, pid = int(env["OPGEN_NUM_PROCESSES"]), int(env["OPGEN_PROCESS_ID"])
        except ValueError:
            raise ConfigError(f"OPGEN_NUM_PROCESSES={env['OPGEN_NUM_PROCESSES']!r} and OPGEN_PROCESS_ID="
                              f"{env['OPGEN_PROCESS_ID']!r} must be integers") from None
        if n < 1 or not 0 <= pid < n:
            raise ConfigError(f"OPGEN_NUM_PROCESSES={n}, OPGEN_PROCESS_ID={pid}: need 0 <= process id < processes")
        if n == 1:
            return None
        return {"method": "explicit", "coordinator_address": addr, "num_processes": n, "process_id": pid}
    for method, var in (("slurm", "SLURM_STEP_NUM_TASKS"), ("mpi", "OMPI_COMM_WORLD_SIZE")):
        v = env.get(var, "")
        if v.isdigit() and int(v) > 1 and (method != "slurm" or "SLURM_PROCID" in env):
            return {"method": method}
    return None


def initialize_from_env(environ: Mapping[str, str] | None = None) -> bool:
    """Joins this process to the others named by the environment (see the module docstring).

    Call before any JAX computation. Returns True when several processes were joined, False for a
    single process. Idempotent.
    """
    spec = launch_spec(environ)
    if spec is None:
        return False
    import jax

    if jax.distributed.is_initialized():
        return True
    if jax.config.jax_platforms == "cpu":  # JAX_PLATFORMS=cpu
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    if spec["method"] == "explicit":
        jax.distributed.initialize(coordinator_address=spec["coordinator_address"],
                                   num_processes=spec["num_processes"], process_id=spec["process_id"])
    else:
        jax.distributed.initialize()
    return True


def is_primary() -> bool:
    """True in the process that writes files and shows progress (process 0, or the only one)."""
    import jax

    return jax.process_index() == 0
