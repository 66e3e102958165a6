"""Synthetic run directories (results.json, metrics.json, demo store) for the report tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from opgen_jax.io import write_replay_buffer


def set_stats(k: int, n: int, dist: float = 0.05) -> dict:
    return {"n": n, "successes": k, "sr": k / n, "wci": [0.0, 1.0], "dist_mean": dist, "collisions": 0,
            "physical_successes": None}


def make_run(root: Path, name: str, *, task: str, method: str, variant: str = "op", generator: str | None = None,
             seed: int = 0, narrow=None, omni=None, metrics: dict | None = None, demo_frames: int | None = None,
             fps: float = 20.0, scan_views: int | None = None, demo_stage_s: float | None = None,
             config: str = "") -> Path:
    """Writes `root/name/` with eval/results.json; narrow/omni are (k, n[, dist]) or None; `config`
    is more of config.yaml (YAML text)."""
    d = root / name
    (d / "eval").mkdir(parents=True)
    res = {"task": task, "method": method, "generator": generator, "variant": variant, "seed": seed,
           "timings": {"stages": {} if demo_stage_s is None else {"demo": demo_stage_s}}}
    for w, s in (("narrow", narrow), ("omni", omni)):
        if s is not None:
            res[w] = set_stats(*s)
    (d / "eval" / "results.json").write_text(json.dumps(res))
    (d / "config.yaml").write_text(f"task:\n  name: {task}\nmethod: {method}\nseed: {seed}\n{config}")
    if metrics is not None:
        (d / "generation").mkdir()
        (d / "generation" / "metrics.json").write_text(json.dumps(metrics))
    if demo_frames is not None:
        write_replay_buffer(d / "demo" / "demo.zarr", {"eef_pose": np.zeros((demo_frames, 6), np.float32)},
                            np.array([demo_frames]), {"fps": fps})
    if scan_views is not None:
        (d / "generation").mkdir(exist_ok=True)
        np.savez(d / "generation" / "views.npz", poses=np.zeros((scan_views, 7), np.float32))
    return d


def parse_table(md: str, heading: str) -> tuple[list[str], dict[str, list[str]]]:
    """The first Markdown table after the line starting with `heading`: (header, {first cell: cells})."""
    lines = md.splitlines()
    i = next(j for j, line in enumerate(lines) if line.startswith(heading))
    while not lines[i].startswith("|"):
        i += 1
    rows = []
    while i < len(lines) and lines[i].startswith("|"):
        rows.append([c.strip() for c in lines[i].strip().strip("|").split("|")])
        i += 1
    header, body = rows[0], rows[2:]
    return header, {r[0]: r[1:] for r in body}


def parse_cell(cell: str) -> tuple[float, float, float, int, int]:
    """`sr [lo, hi] k/n` -> (sr, lo, hi, k, n)."""
    sr, rest = cell.split(" [", 1)
    ci, kn = rest.split("] ", 1)
    lo, hi = ci.split(", ")
    k, n = kn.split()[0].split("/")
    return float(sr), float(lo), float(hi), int(k), int(n)
