"""`--help` of the commands that take plain arguments (`opgen table`, `opgen bench`), and their checks.

The pipeline commands take hydra overrides and get hydra's own `--help/--cfg/--info`; `table`
and `bench` take a folder and flags, and used to read `--help` as a folder name (`opgen table
--help` made `./--help/`) or an unknown argument.
"""

from __future__ import annotations

from pathlib import Path

from opgen_jax.errors import ConfigError

__all__ = ["HELP", "wants_help", "table_folder"]

HELP = {
    "table": """usage: opgen table <runs dir> [--help]

Aggregates every run folder below <runs dir> (a sweep's output; nested folders are searched)
into the paper's tables and figures: writes <runs dir>/report.md and <runs dir>/report/.
Runs without a readable eval/results.json are listed as skipped.

arguments:
  <runs dir>   a folder holding run folders (each with config.yaml or eval/results.json)
  -h, --help   show this help and exit

example:
  opgen run -m method=no_aug,op_gen preset=smoke hydra.sweep.dir=runs/sweep
  opgen table runs/sweep""",
    "bench": """usage: opgen bench [--stage NAME ...] [--small] [--out=FILE] [--help]

Benchmarks the stages on this machine (compile time apart from the steady state) and prints
the figures as JSON.

options:
  --stage NAME   a stage to run, repeatable: render, nerf, atg, policy, eval, physics
                 (default: all of them)
  --small        CI-sized problems (seconds on a CPU)
  --out=FILE     also write the figures to FILE (JSON)
  -h, --help     show this help and exit

example:
  opgen bench --stage render --small --out=bench.json""",
}


def wants_help(args: list[str]) -> bool:
    """Whether the command line asks for help (`-h`, `--help`)."""
    return any(a in ("-h", "--help") for a in args)


def table_folder(paths: list[str]) -> str:
    """The folder `opgen table` reads: exactly one existing folder, else ConfigError."""
    if not paths:
        raise ConfigError("opgen table needs a folder of runs: opgen table <runs dir> (opgen table --help)")
    if len(paths) > 1:
        raise ConfigError(f"opgen table takes one folder of runs, got {len(paths)}: {' '.join(paths)}")
    p = Path(paths[0])
    if not p.exists():
        raise ConfigError(f"opgen table: {p}: no such folder (give the folder holding the run folders)")
    if not p.is_dir():
        raise ConfigError(f"opgen table: {p} is a file; give the folder holding the run folders")
    return str(p)
